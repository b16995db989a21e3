<!--
  PAL Robotics TIAGo (PMB-2 differential-drive base, torso lift, 7-DoF arm, Hey5 hand, pan-tilt
  head with an Xtion RGB-D camera) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_robot_mjcf.py from the official URDF
    example-robot-data 6.0.0: cmeel.prefix/share/example-robot-data/robots/tiago_description/robots/tiago.urdf
    sha256 71f7582a95bc27425dee30aeda2f82bf5a93cb5caebc631c061a6f3d56388bfc
  Regenerate (from the repository root, with that package installed):
    python scripts/build_robot_mjcf.py tiago

  Joints (qpos order): base_x base_y base_yaw torso_lift_joint arm_1_joint
                       arm_2_joint arm_3_joint arm_4_joint arm_5_joint arm_6_joint
                       arm_7_joint head_1_joint head_2_joint
    base_x, base_y, base_yaw: the planar base (slides along world x, y; hinge about world z),
      unlimited, as stretch3.xml; base_footprint's frame is the URDF base_footprint frame
      (z = 0 on the floor). The differential drive is not modelled: its wheels are frozen and
      the planar joints stand in for the drive (the planner's base pose is x, y, yaw).
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    Frozen at 0: the wheels (continuous) and every Hey5 hand joint (hand_*: the open hand).
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_new_robots.py), and grasp_center, the tool frame: no URDF frame but
    hand_grasping_frame (on the palm's surface at the finger roots) moved 3 cm along its +y,
    in front of the palm, where the closing Hey5 holds the object (the recipe says why).
    xtion_rgb_optical_frame is the head camera (optical convention: z forward, x right, y down).
  Collision geometry (class tiago_collision, group 3): boxes fitted to the URDF collision
    geometry, contype 2 / conaffinity 1 as stretch3.xml (collides with default world geoms,
    never with itself). Densities give each box its URDF link masses (inertias are the boxes',
    approximate).
  Quaternions are (w, x, y, z).
-->
<mujoco model="tiago">
  <compiler angle="radian" inertiafromgeom="true"/>
  <default>
    <default class="tiago_collision">
      <geom type="box" contype="2" conaffinity="1" group="3" rgba="0.55 0.6 0.7 0.5"/>
    </default>
    <default class="tiago_frame">
      <site size="0.01" group="4" rgba="1 0.4 0 1"/>
    </default>
  </default>
  <worldbody>
    <body name="base_footprint">
      <joint name="base_x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="base_y" type="slide" axis="0 1 0" limited="false"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" limited="false"/>
      <site name="base_footprint" class="tiago_frame"/>
      <site name="base_link" class="tiago_frame" pos="0 0 0.0985"/>
      <geom name="col_base" class="tiago_collision" type="box" size="0.24999 0.249776 0.150001" pos="-1.1e-05 0 0.15" density="427.883"/>
      <geom name="col_antennas" class="tiago_collision" type="box" size="0.005001 0.111201 0.085001" pos="-0.201 0 0.3785" density="0.00528989"/>
      <geom name="col_torso_fixed" class="tiago_collision" type="box" size="0.205001 0.125001 0.276001" pos="0.018 0 0.5675" density="247.854"/>
      <body name="torso_lift_link" pos="-0.062 0 0.8885">
        <joint name="torso_lift_joint" type="slide" axis="0 0 1" range="0 0.35"/>
        <site name="torso_lift_link" class="tiago_frame"/>
        <geom name="col_torso_lift" class="tiago_collision" type="box" size="0.139889 0.167296 0.233498" pos="-0.022882 0.000263 -0.233468" density="146.173"/>
        <geom name="col_torso_shoulder" class="tiago_collision" type="box" size="0.054843 0.055639 0.047508" pos="0.154139 0.014341 -0.211696" density="146.173"/>
        <geom name="col_torso_neck" class="tiago_collision" type="box" size="0.080026 0.065437 0.060839" pos="0.159509 -7.9e-05 -0.060845" density="146.173"/>
        <body name="arm_1_link" pos="0.15505 0.014 -0.151" quat="0.7071067811882787 0 0 -0.7071067811848163">
          <joint name="arm_1_joint" type="hinge" axis="0 0 1" range="0 2.74889357189"/>
          <site name="arm_1_link" class="tiago_frame"/>
          <geom name="col_arm_1" class="tiago_collision" type="box" size="0.113798 0.069481 0.060443" pos="0.062296 0.017979 -0.022441" density="544.874"/>
          <body name="arm_2_link" pos="0.125 0.0165 -0.031" quat="0.7071067811882787 0.7071067811848163 0 0">
            <joint name="arm_2_joint" type="hinge" axis="0 0 1" range="-1.57079632679 1.0908307825"/>
            <site name="arm_2_link" class="tiago_frame"/>
            <geom name="col_arm_2" class="tiago_collision" type="box" size="0.066738 0.051871 0.053817" pos="0.014764 -8.7e-05 0.002471" density="1202.78"/>
            <body name="arm_3_link" pos="0.0895 0 0.0015" quat="0.5000000000024483 -0.5 -0.49999999999755174 0.5">
              <joint name="arm_3_joint" type="hinge" axis="0 0 1" range="-3.53429173529 1.57079632679"/>
              <site name="arm_3_link" class="tiago_frame"/>
              <geom name="col_arm_3" class="tiago_collision" type="box" size="0.060264 0.054012 0.141485" pos="-0.011715 0.004375 -0.132483" density="617.775"/>
              <body name="arm_4_link" pos="-0.02 -0.027 -0.222" quat="0.5000000000024483 -0.5 -0.5 -0.49999999999755174">
                <joint name="arm_4_joint" type="hinge" axis="0 0 1" range="-0.392699081699 2.35619449019"/>
                <site name="arm_4_link" class="tiago_frame"/>
                <geom name="col_arm_4" class="tiago_collision" type="box" size="0.121723 0.060485 0.054126" pos="-0.069779 0.009178 0.022791" density="593.763"/>
                <body name="arm_5_link" pos="-0.162 0.02 0.027" quat="0.7071067811882787 0 -0.7071067811848163 0">
                  <joint name="arm_5_joint" type="hinge" axis="0 0 1" range="-2.09439510239 2.09439510239"/>
                  <site name="arm_5_link" class="tiago_frame"/>
                  <geom name="col_arm_5" class="tiago_collision" type="box" size="0.055239 0.066105 0.090044" pos="-0.000772 -3.3e-05 0.099519" density="408.421"/>
                  <body name="arm_6_link" pos="0 0 0.15" quat="0.5000000000024483 -0.49999999999755174 -0.5 -0.5">
                    <joint name="arm_6_joint" type="hinge" axis="0 0 1" range="-1.41371669412 1.41371669412"/>
                    <site name="arm_6_link" class="tiago_frame"/>
                    <geom name="col_arm_6" class="tiago_collision" type="box" size="0.044502 0.041673 0.022292" pos="0.002829 0 0" density="868.553"/>
                    <body name="arm_7_link" quat="0.5000000000024483 0.5 0.49999999999755174 0.5">
                      <joint name="arm_7_joint" type="hinge" axis="0 0 1" range="-2.09439510239 2.09439510239"/>
                      <site name="arm_7_link" class="tiago_frame"/>
                      <site name="arm_tool_link" class="tiago_frame" pos="0 0 0.046" quat="-0.4999999999976035 0.4999999999999484 0.5000000000000517 0.5000000000023965"/>
                      <site name="wrist_ft_tool_link" class="tiago_frame" pos="-1.6305640904259447e-13 6.230909324563873e-14 0.066575" quat="-0.4999999999976035 0.4999999999999484 0.5000000000024999 0.4999999999999484"/>
                      <site name="hand_palm_link" class="tiago_frame" pos="-1.6305640904259447e-13 6.230909324563873e-14 0.066575" quat="-0.4999999999976035 0.4999999999999484 0.5000000000024999 0.4999999999999484"/>
                      <site name="hand_grasping_frame" class="tiago_frame" pos="0.019999999999200387 7.03002107206309e-13 0.19657500000009792" quat="-0.4999999999976035 0.4999999999999484 0.5000000000024999 0.4999999999999484"/>
                      <site name="grasp_center" class="tiago_frame" pos="0.049999999999200385 7.092068004188961e-13 0.19657500000024483" quat="-0.4999999999976035 0.4999999999999484 0.5000000000024999 0.4999999999999484"/>
                      <geom name="col_wrist" class="tiago_collision" type="box" size="0.025001 0.025001 0.013476" pos="0 0 0.057975" density="4452.69"/>
                      <geom name="col_palm" class="tiago_collision" type="box" size="0.027975 0.045486 0.071732" pos="-0.005526 0.003484 0.138305" density="547.841"/>
                      <geom name="col_thumb" class="tiago_collision" type="box" size="0.043752 0.008547 0.007138" pos="0.017371 0.072356 0.174688" quat="0.24508904077406213 0.6632732182828746 0.49755057828443433 0.5024374807376073" density="2717.23"/>
                      <geom name="col_fingers" class="tiago_collision" type="box" size="0.060445 0.072487 0.008502" pos="0.0062 0.009434 0.24228" quat="-0.18301270189263602 0.6830127018905935 -0.18301270188825416 0.683012701894796" density="1087.51"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="head_1_link" pos="0.182 0 0">
          <joint name="head_1_joint" type="hinge" axis="0 0 1" range="-1.308996939 1.308996939"/>
          <site name="head_1_link" class="tiago_frame"/>
          <geom name="col_head_1" class="tiago_collision" type="box" size="0.079939 0.043002 0.084467" pos="0.009988 0 0.088466" density="267.881"/>
          <body name="head_2_link" pos="0.005 0 0.098" quat="0.7071067811882787 0.7071067811848163 0 0">
            <joint name="head_2_joint" type="hinge" axis="0 0 1" range="-1.0471975512 0.785398163397"/>
            <site name="head_2_link" class="tiago_frame"/>
            <site name="xtion_rgb_optical_frame" class="tiago_frame" pos="0.0908 0.08000000000010772 -0.022" quat="-3.4624111877007495e-12 0.7071067811882787 0 0.7071067811848163"/>
            <site name="xtion_depth_optical_frame" class="tiago_frame" pos="0.0908 0.08000000000023014 -0.047" quat="-3.4624111877007495e-12 0.7071067811882787 0 0.7071067811848163"/>
            <geom name="col_head_2" class="tiago_collision" type="box" size="0.096002 0.086635 0.129939" pos="0.012 0.038366 -4.4e-05" density="76.4839"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
