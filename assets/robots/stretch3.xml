<!--
  Hello Robot Stretch 3 (DexWrist 3 + SG3 gripper) for joinjax.
  GENERATED FILE, do not edit: written by scripts/build_stretch_mjcf.py from the official URDF
    hello-robot-stretch-urdf 0.1.2: stretch_urdf/SE3/stretch_description_SE3_eoa_wrist_dw3_tool_sg3.urdf
    sha256 14ef56041efaa5cae405ce2ae4aa7a6ac45c98cc0bdc0c3ff2a873c6241627f1
  Regenerate (from the repository root, with that package installed):
    python scripts/build_stretch_mjcf.py

  Joints (qpos order): base_x base_y base_yaw joint_lift joint_arm
                       joint_wrist_yaw joint_wrist_pitch joint_wrist_roll joint_head_pan joint_head_tilt
    base_x, base_y, base_yaw: the planar base (slides along world x, y; hinge about world z),
      unlimited; base_link's frame is the URDF base_link frame (z = 0 on the floor).
    joint_arm = joint_arm_l3 + l2 + l1 + l0 (each 0..0.13 in the URDF); exact when each is q/4.
    Every body frame is the URDF frame of the link it is named after; qpos0 = 0.
    Frozen at 0: the wheels (continuous) and the gripper fingers (URDF limits 0..0).
  Facts: the lift moves link_lift along base_link +z; the arm extends link_arm_l0 along
    base_link -y (axis in the link_arm_l0 frame: 2.85e-15 1.91e-30 1).
  Sites: the URDF frames of the same names, exact (checked against Pinocchio in
    tests/robots/test_stretch3_model.py).
  Collision geometry (class stretch3_collision, group 3): boxes fitted to the URDF collision
    geometry, contype 2 / conaffinity 1 (collides with default world geoms, never with itself).
    The telescoping arm is col_arm_outer (fixed on the lift: the l4 tube, reaching forward to the
    retracted inner tubes) plus col_arm_inner (on link_arm_l0: the l3..l1 tubes' cross-section,
    reaching back to meet col_arm_outer at full extension), so with the arm retracted
    col_arm_inner sticks out behind the l4 tube; col_arm_l0 is the wrist end of the arm.
    Densities give each box its URDF link masses (inertias are the boxes', approximate).
  Quaternions are (w, x, y, z).
-->
<mujoco model="stretch3">
  <compiler angle="radian" inertiafromgeom="true"/>
  <default>
    <default class="stretch3_collision">
      <geom type="box" contype="2" conaffinity="1" group="3" rgba="0.55 0.6 0.7 0.5"/>
    </default>
    <default class="stretch3_frame">
      <site size="0.01" group="4" rgba="1 0.4 0 1"/>
    </default>
  </default>
  <worldbody>
    <body name="base_link">
      <joint name="base_x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="base_y" type="slide" axis="0 1 0" limited="false"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" limited="false"/>
      <site name="base_link" class="stretch3_frame"/>
      <site name="link_mast" class="stretch3_frame" pos="-0.067 0.135 0.0284" quat="0.7071054825112364 0.7071080798594737 1.6972715240866946e-17 1.697265289671721e-17"/>
      <geom name="col_base" class="stretch3_collision" type="box" size="0.172499 0.180999 0.0855" pos="-0.114 0.0005 0.085498" density="833.982"/>
      <geom name="col_laser" class="stretch3_collision" type="box" size="0.042002 0.042002 0.025501" pos="0.004 0 0.1709" quat="-3.6732051033465744e-06 0 0 0.9999999999932538" density="600.259"/>
      <geom name="col_mast" class="stretch3_collision" type="box" size="0.019064 0.642502 0.019064" pos="-0.067 0.134997 0.7359" quat="0.7071054825112364 0.7071080798594737 1.6972715240866946e-17 1.697265289671721e-17" density="944.432"/>
      <geom name="col_head" class="stretch3_collision" type="box" size="0.096362 0.066901 0.025901" pos="-0.0383 0.073856 1.383964" quat="-0.7071067811758156 -3.8960223570774435e-06 1.2986741198938086e-06 0.7071067811853537" density="510.489"/>
      <body name="link_lift" pos="-0.104385 0.1349993880440298 0.19499999999887607" quat="0.7071054825112362 -8.761168587371417e-18 -2.597353007525809e-06 0.7071080798547034">
        <joint name="joint_lift" type="slide" axis="0 0 1" range="0 1.1"/>
        <site name="link_lift" class="stretch3_frame"/>
        <site name="link_arm_l4" class="stretch3_frame" pos="-0.2547 0 0" quat="-0.49999816339744774 -0.49999999999662753 0.5000018366025512 0.49999999999662753"/>
        <geom name="col_lift" class="stretch3_collision" type="box" size="0.085502 0.114801 0.062822" pos="-0.0496 0.039106 0.02382" density="402.843"/>
        <geom name="col_arm_outer" class="stretch3_collision" type="box" size="0.037726 0.037727 0.130751" pos="-0.16295 0 0" quat="-0.49999816339744774 -0.49999999999662753 0.5000018366025512 0.49999999999662753" density="158.283"/>
        <body name="link_arm_l0" pos="-0.2799500000004606 9.274842885999403e-08 -9.274842886209652e-08" quat="-0.4999981633974474 -0.4999999999966259 0.5000018366025527 0.4999999999966278">
          <joint name="joint_arm" type="slide" axis="2.850908466483015e-15 1.9093669468655042e-30 1" range="0 0.52"/>
          <site name="link_arm_l0" class="stretch3_frame"/>
          <geom name="col_arm_inner" class="stretch3_collision" type="box" size="0.035626 0.035627 0.260001" pos="0 0 -0.24625" density="148.132"/>
          <geom name="col_arm_l0" class="stretch3_collision" type="box" size="0.06205 0.029644 0.028752" pos="0.042952 -0.000357 -0.0035" density="1011.11"/>
          <body name="link_wrist_yaw" pos="0.0830000000000654 -0.0307500000000129 0" quat="-4.7535751788630916e-15 4.753575178863108e-15 0.7071067811865488 -0.7071067811865462">
            <joint name="joint_wrist_yaw" type="hinge" axis="0 0 -1" range="-1.75 4"/>
            <site name="link_wrist_yaw" class="stretch3_frame"/>
            <geom name="col_wrist_yaw" class="stretch3_collision" type="box" size="0.015002 0.015002 0.019001" pos="0 0 -0.019" density="1591.29"/>
            <geom name="col_wrist_yaw_bottom" class="stretch3_collision" type="box" size="0.027501 0.039251 0.026377" pos="0.048455 0.01725 0.029375" density="634.686"/>
            <body name="link_wrist_pitch" pos="0.019454999999999903 -7.019801406826751e-17 0.030500000000000062" quat="0.5000027549029844 -0.5000009182936881 -0.4999972450953291 0.49999908169113305">
              <joint name="joint_wrist_pitch" type="hinge" axis="0 0 -1" range="-1.57 0.56"/>
              <site name="link_wrist_pitch" class="stretch3_frame"/>
              <geom name="col_wrist_pitch" class="stretch3_collision" type="box" size="0.027346 0.039998 0.019127" pos="0.001345 -0.016996 0.018175" density="696.747"/>
              <body name="link_wrist_roll" pos="-0.018859 -0.024 0.01955" quat="2.5973434669646147e-06 -0.707105482506466 2.597353007557415e-06 0.7071080798547034">
                <joint name="joint_wrist_roll" type="hinge" axis="0 0 1" range="-3.14 3.14"/>
                <site name="link_wrist_roll" class="stretch3_frame"/>
                <site name="link_gripper_s3_body" class="stretch3_frame" pos="0 0 0.0209999999993159" quat="-2.1599559017685404e-14 0 0 1"/>
                <site name="link_grasp_center" class="stretch3_frame" pos="0 0 0.2509999999993159" quat="0.49999999999996597 0.4999999999999858 -0.5000000000000142 0.5000000000000341"/>
                <site name="link_gripper_fingertip_left" class="stretch3_frame" pos="-0.020416450451437588 4.015930737872785e-15 0.23624859263845915" quat="0.7674449639860358 -1.956311054585437e-14 0.641114831564886 3.852497705337735e-15"/>
                <site name="link_gripper_fingertip_right" class="stretch3_frame" pos="0.02060645044759519 4.33526404676264e-15 0.23624859263840225" quat="-2.368299372545045e-14 -0.6411148315731559 -7.591808861395452e-15 0.7674449639791274"/>
                <site name="gripper_camera_color_optical_frame" class="stretch3_frame" pos="-0.009000069046659046 -0.06293937153413935 0.07739808790508435" quat="0.9961962928038375 -0.08713751316464069 1.6003697706054236e-07 -1.8296166318196027e-06"/>
                <geom name="col_wrist_roll" class="stretch3_collision" type="box" size="0.020001 0.020001 0.004752" pos="0 0 0.02075" density="1459.98"/>
                <geom name="col_gripper" class="stretch3_collision" type="box" size="0.036893 0.069151 0.0488" pos="0 -0.022525 0.074198" density="362.484"/>
                <geom name="col_finger_left" class="stretch3_collision" type="box" size="0.100753 0.027202 0.021501" pos="-0.03238 0.0015 0.159944" quat="0.520290353430356 -0.520290353430349 -0.4788506532597991 -0.47885065325976284" density="110.724"/>
                <geom name="col_finger_right" class="stretch3_collision" type="box" size="0.101188 0.027453 0.020001" pos="0.032856 0 0.159532" quat="-0.5202903534355017 0.5202903534355322 -0.4788506532541632 -0.47885065325417603" density="117.434"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="link_head_pan" pos="0.006100023478706959 -4.873623509454861e-06 1.3552038298755529" quat="0.9999999999915673 1.8366025516154674e-06 -3.673205105072238e-06 -6.742585640911461e-12">
        <joint name="joint_head_pan" type="hinge" axis="0 0 1" range="-3.9 1.5"/>
        <site name="link_head_pan" class="stretch3_frame"/>
        <geom name="col_head_pan" class="stretch3_collision" type="box" size="0.022501 0.030512 0.054002" pos="0 0.00801 -0.0135" density="210.622"/>
        <body name="link_head_tilt" pos="-0.00130000001785262 0.0277624999926072 -0.0533107920897029" quat="0.7071067811865462 0.7071067811865488 1.1597615639855287e-15 -1.2193646477144618e-15">
          <joint name="joint_head_tilt" type="hinge" axis="0 0 1" range="-1.53 0.79"/>
          <site name="link_head_tilt" class="stretch3_frame"/>
          <site name="camera_color_optical_frame" class="stretch3_frame" pos="0.0406 0.0203 0.0307" quat="0.5000000000000001 -0.5 0.4999999999999999 -0.5"/>
          <site name="camera_depth_optical_frame" class="stretch3_frame" pos="0.0406 0.005300000000000001 0.0307" quat="0.5000000000000001 -0.5 0.4999999999999999 -0.5"/>
          <geom name="col_head_tilt" class="stretch3_collision" type="box" size="0.038861 0.065923 0.058368" pos="0.015681 -0.027973 0.00644" density="320.951"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
