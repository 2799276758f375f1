<!--
  UR5e-like 6-DoF arm, mesh-free, for mjx_ctrl.

  Kinematics: public UR5e DH parameters (metres / radians)
      d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996
      alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  Body ur5e_link<i> is DH frame i-1 rotated by q_i about its z axis (the joint
  ur5e_joint<i> sits at its origin, axis +z); its child is placed at
  Tz(d_i) Tx(a_i) Rx(alpha_i). The flange (DH frame 6) is at z = d6 in
  ur5e_link6; the tool site ur5e_tool_site is 5 cm further along the flange z.
  Masses: public UR5e values (3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg), COMs:
  public UR5e DH-frame COMs mapped into the body frames; inertias: solid
  cylinder approximations of each link (not manufacturer data).

  Collision bit scheme (same as panda.xml; MuJoCo: A,B collide iff
  (A.contype & B.conaffinity) || (B.contype & A.conaffinity)):
    robot collision geoms : contype=2, conaffinity=1, group 3
    world objects         : contype=1, conaffinity=1 (MuJoCo default)
    visual geoms          : contype=0, conaffinity=0, group 1
    robot-robot -> 0 (no self-collision); robot-world -> 1; world-world -> 1.
  Only capsules / spheres / boxes are used (all have MJX collision functions
  against planes, boxes, spheres and capsules).
-->
<mujoco model="ur5e">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <!-- Same option block as panda.xml (robosuite base.xml values). Cone: see
       panda.xml; elliptic is what robosuite uses, but MJX 3.17 (JAX backend)
       fails to trace mjx.step with cone="elliptic" when the model has no
       possible contact pair (as for this bare arm): solver._update_constraint
       builds an empty float index array. Scenes that add world geoms can set
       m.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC before mjx.put_model. -->
  <option timestep="0.002" integrator="Euler" gravity="0 0 -9.81" density="0"
          viscosity="0" impratio="20" cone="pyramidal" solver="Newton"
          iterations="5" tolerance="1e-06" ls_iterations="4"/>

  <default>
    <default class="ur5e">
      <joint damping="0.1" armature="0.1" frictionloss="0"/>
      <default class="ur5e_visual">
        <geom group="1" contype="0" conaffinity="0" density="0" rgba="0.6 0.65 0.7 1"/>
      </default>
      <default class="ur5e_collision">
        <geom group="3" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
              solref="0.02 1" rgba="0 0.5 0 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="ur5e_base" pos="0 0 0" quat="1 0 0 0" childclass="ur5e">
      <inertial pos="0 0 0.025" mass="4.0" diaginertia="0.00443333 0.00443333 0.0072"/>
      <site name="ur5e_base_site" pos="0 0 0" size="0.01" rgba="1 0.3 0.3 1" group="2"/>
      <geom name="ur5e_base_visual" class="ur5e_visual" type="box" pos="0 0 0.04" size="0.075 0.075 0.04"/>
      <geom name="ur5e_base_collision" class="ur5e_collision" type="box" pos="0 0 0.04" size="0.075 0.075 0.04"/>

      <body name="ur5e_link1" pos="0 0 0">
        <inertial pos="0 -0.00193 0.13689" mass="3.761" diaginertia="0.010436775 0.010436775 0.0067698"/>
        <joint name="ur5e_joint1" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
        <geom name="ur5e_link1_visual" class="ur5e_visual" type="capsule" fromto="0 0 0.09 0 0 0.1625" size="0.06"/>
        <geom name="ur5e_link1_visual_1" class="ur5e_visual" type="capsule" fromto="0 0 0.1625 0 -0.12 0.1625" size="0.06"/>
        <geom name="ur5e_link1_collision" class="ur5e_collision" type="capsule" fromto="0 0 0.09 0 0 0.1625" size="0.06"/>
        <geom name="ur5e_link1_collision_1" class="ur5e_collision" type="capsule" fromto="0 0 0.1625 0 -0.12 0.1625" size="0.06"/>

        <body name="ur5e_link2" pos="0 0 0.1625" quat="0.7071067811865476 0.7071067811865476 0 0">
          <inertial pos="-0.2125 0 0.11336" mass="8.058" diaginertia="0.011748564 0.1271639695 0.1271639695"/>
          <joint name="ur5e_joint2" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
          <geom name="ur5e_link2_visual" class="ur5e_visual" type="capsule" fromto="-0.015 0 0.138 -0.41 0 0.138" size="0.054"/>
          <geom name="ur5e_link2_visual_1" class="ur5e_visual" type="capsule" fromto="-0.425 0 0.138 -0.425 0 0.03" size="0.05"/>
          <geom name="ur5e_link2_collision" class="ur5e_collision" type="capsule" fromto="-0.015 0 0.138 -0.41 0 0.138" size="0.054"/>
          <geom name="ur5e_link2_collision_1" class="ur5e_collision" type="capsule" fromto="-0.425 0 0.138 -0.425 0 0.03" size="0.05"/>

          <body name="ur5e_link3" pos="-0.425 0 0">
            <inertial pos="-0.2422 0 0.0265" mass="2.846" diaginertia="0.0022768 0.037582378666666667 0.037582378666666667"/>
            <joint name="ur5e_joint3" axis="0 0 1" range="-3.141592653589793 3.141592653589793"/>
            <geom name="ur5e_link3_visual" class="ur5e_visual" type="capsule" fromto="-0.03 0 0.007 -0.3922 0 0.007" size="0.04"/>
            <geom name="ur5e_link3_collision" class="ur5e_collision" type="capsule" fromto="-0.03 0 0.007 -0.3922 0 0.007" size="0.04"/>

            <body name="ur5e_link4" pos="-0.3922 0 0">
              <inertial pos="0 -0.01634 0.1315" mass="1.37" diaginertia="0.0023375625 0.0023375625 0.001387125"/>
              <joint name="ur5e_joint4" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
              <geom name="ur5e_link4_visual" class="ur5e_visual" type="capsule" fromto="0 0 0.04 0 0 0.1333" size="0.045"/>
              <geom name="ur5e_link4_collision" class="ur5e_collision" type="capsule" fromto="0 0 0.04 0 0 0.1333" size="0.045"/>

              <body name="ur5e_link5" pos="0 0 0.1333" quat="0.7071067811865476 0.7071067811865476 0 0">
                <inertial pos="0 0.01634 0.0979" mass="1.3" diaginertia="0.002218125 0.002218125 0.00131625"/>
                <joint name="ur5e_joint5" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
                <geom name="ur5e_link5_visual" class="ur5e_visual" type="capsule" fromto="0 0 0 0 0 0.0997" size="0.045"/>
                <geom name="ur5e_link5_collision" class="ur5e_collision" type="capsule" fromto="0 0 0 0 0 0.0997" size="0.045"/>

                <body name="ur5e_link6" pos="0 0 0.0997" quat="0.7071067811865476 -0.7071067811865476 0 0">
                  <inertial pos="0 0 0.098441" mass="0.365" diaginertia="0.00016452375 0.00016452375 0.000256640625"/>
                  <joint name="ur5e_joint6" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
                  <geom name="ur5e_link6_visual" class="ur5e_visual" type="capsule" fromto="0 0 0.02 0 0 0.0846" size="0.04"/>
                  <geom name="ur5e_link6_collision" class="ur5e_collision" type="capsule" fromto="0 0 0.02 0 0 0.0846" size="0.04"/>
                  <!-- massless 5 cm tool stub on the flange -->
                  <geom name="ur5e_tool_visual" class="ur5e_visual" type="capsule" fromto="0 0 0.0996 0 0 0.1346" size="0.015" rgba="0.2 0.2 0.2 1"/>
                  <geom name="ur5e_tool_collision" class="ur5e_collision" type="capsule" fromto="0 0 0.0996 0 0 0.1346" size="0.015"/>
                  <site name="ur5e_flange_site" pos="0 0 0.0996" size="0.01" rgba="0 0 1 0.5" group="2"/>
                  <site name="ur5e_tool_site" pos="0 0 0.1496" size="0.01" rgba="1 0 0 0.5" group="2"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="ur5e_torq_j1" joint="ur5e_joint1" ctrllimited="true" ctrlrange="-150.0 150.0" gear="1"/>
    <motor name="ur5e_torq_j2" joint="ur5e_joint2" ctrllimited="true" ctrlrange="-150.0 150.0" gear="1"/>
    <motor name="ur5e_torq_j3" joint="ur5e_joint3" ctrllimited="true" ctrlrange="-150.0 150.0" gear="1"/>
    <motor name="ur5e_torq_j4" joint="ur5e_joint4" ctrllimited="true" ctrlrange="-28.0 28.0" gear="1"/>
    <motor name="ur5e_torq_j5" joint="ur5e_joint5" ctrllimited="true" ctrlrange="-28.0 28.0" gear="1"/>
    <motor name="ur5e_torq_j6" joint="ur5e_joint6" ctrllimited="true" ctrlrange="-28.0 28.0" gear="1"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0.0 -1.7 2.0 -1.8707963267948966 -1.5707963267948966 0.0"/>
  </keyframe>
</mujoco>
