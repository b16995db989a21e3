<!--
  Kinova Gen3 7-DoF (spherical wrist): the JOIN anchor arm. Written for joinjax from the published
  kinematic parameters (Kinova's kortex_description; see shared/robots/kinova_gen3.md).

  Frames (sites) on bracelet_link:
    flange      the tool interface, at the bracelet_link origin (its z axis points into the arm).
    pinch_site  61.525 mm out of the flange, z pointing out of the arm: the tool point of a bare arm.
    tcp         the gripper's tool centre point: pinch_site moved a further TOOL_OFFSET along its
                own +z. TOOL_OFFSET is a documented parameter (joinjax.robots.kinova_gen3.TOOL_OFFSET,
                default 0.120 m, the Robotiq 2F-85 tool frame of Kinova's kortex configuration).
                load_robot("kinova_gen3", tool_offset=...) rewrites the site below at load time.

  Joints 1, 3, 5 and 7 are continuous (limited="false"); 2, 4 and 6 carry their published ranges.
  Collision geometry: one capsule per link from its origin to its child's origin (radius from the
  actuator size), plus a capsule for the gripper from the flange to the tcp. contype/conaffinity are
  0: the planner places these capsules itself; the world model opts them into contacts if needed.
  Quaternions below are (w, x, y, z), not normalised (MuJoCo normalises them).
-->
<mujoco model="kinova_gen3">
  <compiler angle="radian" inertiafromgeom="true" autolimits="true"/>
  <default>
    <joint type="hinge" axis="0 0 1" damping="0"/>
    <geom type="capsule" density="1000" contype="0" conaffinity="0" group="3" rgba="0.6 0.6 0.65 1"/>
    <site size="0.01" group="4"/>
  </default>
  <worldbody>
    <body name="base_link">
      <site name="base_link"/>
      <geom name="col_base_link" fromto="0 0 0 0 0 0.15643" size="0.05"/>
      <body name="shoulder_link" pos="0 0 0.15643" quat="0 1 0 0">
        <joint name="joint_1" limited="false"/>
        <geom name="col_shoulder_link" fromto="0 0 0 0 0.005375 -0.12838" size="0.05"/>
        <body name="half_arm_1_link" pos="0 0.005375 -0.12838" quat="1 1 0 0">
          <joint name="joint_2" range="-2.24 2.24"/>
          <geom name="col_half_arm_1_link" fromto="0 0 0 0 -0.21038 -0.006375" size="0.045"/>
          <body name="half_arm_2_link" pos="0 -0.21038 -0.006375" quat="1 -1 0 0">
            <joint name="joint_3" limited="false"/>
            <geom name="col_half_arm_2_link" fromto="0 0 0 0 0.006375 -0.21038" size="0.045"/>
            <body name="forearm_link" pos="0 0.006375 -0.21038" quat="1 1 0 0">
              <joint name="joint_4" range="-2.57 2.57"/>
              <geom name="col_forearm_link" fromto="0 0 0 0 -0.20843 -0.006375" size="0.04"/>
              <body name="spherical_wrist_1_link" pos="0 -0.20843 -0.006375" quat="1 -1 0 0">
                <joint name="joint_5" limited="false"/>
                <geom name="col_spherical_wrist_1_link" fromto="0 0 0 0 0.00017505 -0.10593" size="0.04"/>
                <body name="spherical_wrist_2_link" pos="0 0.00017505 -0.10593" quat="1 1 0 0">
                  <joint name="joint_6" range="-2.09 2.09"/>
                  <geom name="col_spherical_wrist_2_link" fromto="0 0 0 0 -0.10593 -0.00017505" size="0.04"/>
                  <body name="bracelet_link" pos="0 -0.10593 -0.00017505" quat="1 -1 0 0">
                    <joint name="joint_7" limited="false"/>
                    <site name="flange"/>
                    <site name="pinch_site" pos="0 0 -0.061525" quat="0 1 0 0"/>
                    <site name="tcp" pos="0 0 -0.181525" quat="0 1 0 0"/>
                    <geom name="col_bracelet_link" fromto="0 0 0 0 0 -0.061525" size="0.04"/>
                    <geom name="col_gripper" fromto="0 0 -0.061525 0 0 -0.161525" size="0.045"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
