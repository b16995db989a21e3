<!--
  Kinova JACO2 6-DoF spherical-wrist arm with the two-finger hand (j2s6s200) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_robot_mjcf.py from the official URDF
    example-robot-data 6.0.0: cmeel.prefix/share/example-robot-data/robots/kinova_description/robots/kinova.urdf
    sha256 a9a0a8a1a21b82419b15293fca47b8a35c57e7200eaf1e39dadb6bfd7e44eabb
  Regenerate (from the repository root, with that package installed):
    python scripts/build_robot_mjcf.py jaco2

  Joints (qpos order): j2s6s200_joint_1 j2s6s200_joint_2 j2s6s200_joint_3 j2s6s200_joint_4 j2s6s200_joint_5
                       j2s6s200_joint_6
    Joints 1, 4 and 6 are continuous in the URDF (limited="false" here); 2, 3 and 5 carry the
    URDF's ranges (off-centre: the URDF's zero is not Kinova's "home").
    The root body `base` is the URDF root (the mounting frame); it has no joints (welded).
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    The fingers are fixed joints in the URDF (at 0, open), so they ride on j2s6s200_link_6.
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_new_robots.py). j2s6s200_end_effector is the tool frame: x along the
    approach (link_6 -z), the fingers on its +-y, their joint axes along its z.
  Collision geometry (class jaco2_collision, group 3): one box per link fitted to the URDF
    collision meshes, contype 0 / conaffinity 0 like kinova_gen3.xml (the planner places them
    itself; the world model opts them into contacts). Densities give each box its URDF link
    masses (inertias are the boxes', approximate).
  Quaternions are (w, x, y, z).
-->
<mujoco model="jaco2">
  <compiler angle="radian" inertiafromgeom="true"/>
  <default>
    <default class="jaco2_collision">
      <geom type="box" contype="0" conaffinity="0" group="3" rgba="0.55 0.6 0.7 0.5"/>
    </default>
    <default class="jaco2_frame">
      <site size="0.01" group="4" rgba="1 0.4 0 1"/>
    </default>
  </default>
  <worldbody>
    <body name="base">
      <site name="base" class="jaco2_frame"/>
      <site name="j2s6s200_link_base" class="jaco2_frame" quat="0.7071067811882787 0 0 0.7071067811848163"/>
      <geom name="col_link_base" class="jaco2_collision" type="box" size="0.041251 0.041251 0.078376" pos="0 0 0.078375" density="438.513"/>
      <body name="j2s6s200_link_1" pos="0 0 0.15675" quat="-7.312301077203117e-14 -0.7071067811848163 0.7071067811882787 -7.312301077167311e-14">
        <joint name="j2s6s200_joint_1" type="hinge" axis="0 0 1" limited="false"/>
        <site name="j2s6s200_link_1" class="jaco2_frame"/>
        <geom name="col_link_1" class="jaco2_collision" type="box" size="0.041251 0.041283 0.079939" pos="0 -3.2e-05 -0.079938" density="686.601"/>
        <body name="j2s6s200_link_2" pos="0 0.0016 -0.11875" quat="-7.312301077203117e-14 7.312301077167311e-14 -0.7071067811848163 0.7071067811882787">
          <joint name="j2s6s200_joint_2" type="hinge" axis="0 0 1" range="0.820304748437 5.46288055874"/>
          <site name="j2s6s200_link_2" class="jaco2_frame"/>
          <geom name="col_link_2" class="jaco2_collision" type="box" size="0.041251 0.246251 0.021502" pos="0 -0.205 -0.0215" density="566.634"/>
          <body name="j2s6s200_link_3" pos="0 -0.41 0" quat="-1.0341155355510722e-13 0 1 0">
            <joint name="j2s6s200_joint_3" type="hinge" axis="0 0 1" range="0.331612557879 5.9515727493"/>
            <site name="j2s6s200_link_3" class="jaco2_frame"/>
            <geom name="col_link_3" class="jaco2_collision" type="box" size="0.041251 0.124251 0.031501" pos="0 0.083 -0.0115" density="523.63"/>
            <body name="j2s6s200_link_4" pos="0 0.2073 -0.0114" quat="-7.312301077203117e-14 7.312301077167311e-14 -0.7071067811848163 0.7071067811882787">
              <joint name="j2s6s200_joint_4" type="hinge" axis="0 0 1" limited="false"/>
              <site name="j2s6s200_link_4" class="jaco2_frame"/>
              <geom name="col_link_4" class="jaco2_collision" type="box" size="0.031501 0.03956 0.067564" pos="0 0.00798 -0.067562" density="687.442"/>
              <body name="j2s6s200_link_5" pos="0 0 -0.10375" quat="-7.312301077203117e-14 -7.312301077167311e-14 0.7071067811848163 0.7071067811882787">
                <joint name="j2s6s200_joint_5" type="hinge" axis="0 0 1" range="0.523598775598 5.75958653158"/>
                <site name="j2s6s200_link_5" class="jaco2_frame"/>
                <geom name="col_link_5" class="jaco2_collision" type="box" size="0.031501 0.067564 0.03956" pos="0 0.036062 -0.007855" density="687.442"/>
                <body name="j2s6s200_link_6" pos="0 0.10375 0" quat="-7.312301077203117e-14 7.312301077167311e-14 -0.7071067811848163 0.7071067811882787">
                  <joint name="j2s6s200_joint_6" type="hinge" axis="0 0 1" limited="false"/>
                  <site name="j2s6s200_link_6" class="jaco2_frame"/>
                  <site name="j2s6s200_end_effector" class="jaco2_frame" pos="0 0 -0.16" quat="-7.312301077203117e-14 0.7071067811882787 -7.312301077167311e-14 -0.7071067811848163"/>
                  <site name="j2s6s200_link_finger_1" class="jaco2_frame" pos="-0.0025 0.03095 -0.11482" quat="-0.31440455031560316 0.6333638596737597 0.3144045504455104 -0.6333638596092753"/>
                  <site name="j2s6s200_link_finger_tip_1" class="jaco2_frame" pos="-0.002500000000615439 0.06781111373954782 -0.13903277129698538" quat="-0.31440455031560316 0.6333638596737597 0.3144045504455104 -0.6333638596092753"/>
                  <site name="j2s6s200_link_finger_2" class="jaco2_frame" pos="-0.0025 -0.03095 -0.11482" quat="0.6333638596092742 -0.31440455044550825 0.6333638596737609 -0.3144045503156054"/>
                  <site name="j2s6s200_link_finger_tip_2" class="jaco2_frame" pos="-0.0024999999993848185 -0.06781111373954782 -0.13903277129698538" quat="0.6333638596092742 -0.31440455044550825 0.6333638596737609 -0.3144045503156054"/>
                  <geom name="col_hand" class="jaco2_collision" type="box" size="0.031502 0.054268 0.0602" pos="0 0 -0.060199" density="1202.58"/>
                  <geom name="col_finger_1" class="jaco2_collision" type="box" size="0.047505 0.013246 0.011473" pos="-0.0025 0.067788 -0.132711" quat="-0.31440455031560316 0.6333638596737597 0.3144045504455104 -0.6333638596092753" density="346.404"/>
                  <geom name="col_finger_2" class="jaco2_collision" type="box" size="0.047505 0.013246 0.011473" pos="-0.0025 -0.067788 -0.132711" quat="0.6333638596092742 -0.31440455044550825 0.6333638596737609 -0.3144045503156054" density="346.404"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
