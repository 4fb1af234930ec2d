<!--
  Franka Emika Panda with the Franka Hand, written by hand for sec (sec_format.execution.robot) from the
  robot's PUBLISHED data, not copied from any model file:

  * kinematics: Franka's documented modified (Craig) Denavit-Hartenberg parameters (Franka Control Interface
    documentation, "Robot and interface specifications": d1 = 0.333, d3 = 0.316, a4 = 0.0825, a5 = -0.0825,
    d5 = 0.384, a7 = 0.088, flange d = 0.107; alpha = 0, -pi/2, pi/2, pi/2, -pi/2, pi/2, pi/2). Body i sits at
    Trans_x(a) Rot_x(alpha) Trans_z(d) of its parent and turns about its own z axis: pos = (a, -sin(alpha) d,
    cos(alpha) d), quat = Rot_x(alpha).
  * limits (same documentation): joint positions q1..q7 below; velocities 2.175 rad/s (joints 1-4) and
    2.61 rad/s (5-7); accelerations 15, 7.5, 10, 12.5, 15, 20, 20 rad/s^2 and jerks 7500, 3750, 5000, 6250,
    7500, 10000, 10000 rad/s^3 (used by the time parametrisation, sec_format/execution/robot.py); torques
    87 Nm (joints 1-4) and 12 Nm (5-7), the actuators' forcerange.
  * Franka Hand (product data sheet): mounted at the flange turned by -45 degrees about z, the TCP 0.1034 m
    from the flange, 0-0.08 m opening (two fingers 0-0.04 m each), 70 N continuous grasping force.
  * link masses: the identified values of Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, "Dynamic
    identification of the Franka Emika Panda robot with retrieval of feasible parameters using penalty-based
    optimization", IEEE RA-L 4(4), 2019 (rounded); inertias follow from the simple collision shapes.

  Collision geometry is simple capsules and boxes of about the links' size (not the vendor's meshes). Robot
  geoms have contype 2 / conaffinity 1: they touch the table and the objects, not each other (two arms in one
  model collide with each other: robot.two_arm_mjcf adds a contype bit to each that only the other's conaffinity has). Gravity is
  compensated per body (gravcomp) through the actuators (actuatorgravcomp), as the robot's own controller
  does, within the torque limits. The arm's joint actuators are PD position servos: force = kp (ctrl - q) -
  kv qdot, limited to the joint torque; the executor sends ctrl = q_ref + (kv / kp) qdot_ref, so that the
  servo tracks the reference velocity (kp (q_ref - q) + kv (qdot_ref - qdot)). The two finger slides are
  coupled by an equality and driven together by one actuator on the tendon of their sum (the opening width),
  limited to 70 N (their armature, the drive's reflected inertia, keeps that 70 N servo stable at the 2 ms step). Nothing here is a mocap body or a weld: an object is held by finger friction only.
-->
<mujoco model="panda">
  <compiler angle="radian"/>
  <default>
    <default class="panda">
      <joint armature="0.1" damping="1" limited="true" actuatorgravcomp="true"/>
      <geom contype="2" conaffinity="1" rgba="0.92 0.92 0.95 1" friction="1 0.005 0.0001"/>
      <default class="finger">
        <joint type="slide" range="0 0.04" armature="0.5" damping="5"/>
        <geom type="box" condim="4" friction="1 0.005 0.0001" solref="0.004 1" rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="link0" childclass="panda" gravcomp="1">
      <geom name="link0" type="cylinder" fromto="0 0 0.005 0 0 0.14" size="0.06" mass="2.8"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom name="link1" type="capsule" fromto="0 0 -0.16 0 0 -0.02" size="0.06" mass="4.97"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <joint name="joint2" axis="0 0 1" range="-1.7628 1.7628"/>
          <geom name="link2" type="capsule" fromto="0 0 0 0 -0.22 0" size="0.06" mass="0.65"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
            <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom name="link3" type="capsule" fromto="0 0 -0.1 0 0 -0.03" size="0.055" mass="3.23"/>
            <geom name="link3b" type="capsule" fromto="0 0 0 0.0825 0 0" size="0.055" mass="0"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <joint name="joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
              <geom name="link4" type="capsule" fromto="0 0 0 -0.0825 0.08 0" size="0.055" mass="3.59"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
                <joint name="joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom name="link5" type="capsule" fromto="0 0 -0.26 0 0 -0.08" size="0.05" mass="1.23"/>
                <geom name="link5b" type="capsule" fromto="0 0.08 -0.2 0 0.08 -0.07" size="0.03" mass="0"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                  <joint name="joint6" axis="0 0 1" range="-0.0175 3.7525"/>
                  <geom name="link6" type="capsule" fromto="0 0 -0.02 0.088 0 -0.02" size="0.045" mass="1.67"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                    <joint name="joint7" axis="0 0 1" range="-2.8973 2.8973"/>
                    <geom name="link7" type="cylinder" fromto="0 0 -0.01 0 0 0.1" size="0.045" mass="0.74"/>
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343" gravcomp="1">
                      <geom name="hand" type="box" pos="0 0 0.03" size="0.022 0.1 0.028" mass="0.73"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.004"/>
                      <body name="left_finger" pos="0 0 0.0584" gravcomp="1">
                        <joint name="finger_joint1" class="finger" axis="0 1 0"/>
                        <geom name="left_finger" class="finger" pos="0 0.006 0.027" size="0.009 0.006 0.027" mass="0.015"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" gravcomp="1">
                        <joint name="finger_joint2" class="finger" axis="0 -1 0"/>
                        <geom name="right_finger" class="finger" pos="0 -0.006 0.027" size="0.009 0.006 0.027" mass="0.015"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="width">
      <joint joint="finger_joint1" coef="1"/>
      <joint joint="finger_joint2" coef="1"/>
    </fixed>
  </tendon>
  <equality>
    <joint name="fingers" joint1="finger_joint1" joint2="finger_joint2" polycoef="0 1 0 0 0" solref="0.005 1"/>
  </equality>
  <actuator>
    <position name="joint1" joint="joint1" kp="2000" kv="100" forcelimited="true" forcerange="-87 87"/>
    <position name="joint2" joint="joint2" kp="2000" kv="100" forcelimited="true" forcerange="-87 87"/>
    <position name="joint3" joint="joint3" kp="2000" kv="100" forcelimited="true" forcerange="-87 87"/>
    <position name="joint4" joint="joint4" kp="2000" kv="100" forcelimited="true" forcerange="-87 87"/>
    <position name="joint5" joint="joint5" kp="500" kv="25" forcelimited="true" forcerange="-12 12"/>
    <position name="joint6" joint="joint6" kp="500" kv="25" forcelimited="true" forcerange="-12 12"/>
    <position name="joint7" joint="joint7" kp="500" kv="25" forcelimited="true" forcerange="-12 12"/>
    <general name="gripper" tendon="width" ctrllimited="true" ctrlrange="0 0.08" forcelimited="true"
             forcerange="-70 70" gainprm="5000" biastype="affine" biasprm="0 -5000 -100"/>
  </actuator>
</mujoco>
