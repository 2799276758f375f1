<!--
  Franka Emika Panda + Panda gripper, mesh-free, for mjx_ctrl.

  Dynamics parity with robosuite 1.5.1: kinematic tree, body frames, inertials,
  joint properties (damping / armature / frictionloss / ranges) and actuators
  are copied verbatim (same decimal strings, hence bit-identical compiled
  values) from the model that robosuite assembles for
  robosuite.make("Lift", robots="Panda") (env.model.get_xml()).
  Names are the robosuite names (robot0_*, gripper0_right_*).

  Differences from robosuite (none of them affect the robot dynamics):
    * The robot base body sits at the world origin with identity orientation
      (robosuite: robot0_base at (-0.56, 0, 0.912) in Lift). The RethinkMount
      (fixed_mount0_*, no dofs) and all meshes/materials/textures are dropped.
    * Collision meshes are replaced by primitive capsules/spheres/boxes sized
      from the AABBs / vertices of robosuite's collision meshes. Finger pads are
      robosuite's pad boxes (same size, pose, friction, solref).
    * Visual geoms are the same primitives in geom group 1.
    * robosuite's wrist force/torque sensors gripper0_right_force_ee /
      gripper0_right_torque_ee on site gripper0_right_ft_frame are kept
      (sensors never change the dynamics; MJX computes them in sensor_acc,
      i.e. with sim.finish(..., sensors=True)). MuJoCo convention: the force
      and torque that the parent (robot0_right_hand) exerts on the subtree of
      gripper0_right_right_gripper (gripper + fingers), in the site frame,
      torque about the site point; it includes that subtree's weight
      (0.52 kg) and inertia (see mjx_ctrl.wrench).
    * inertiafromgeom="false": every body carries an explicit <inertial>, so
      the primitive geoms can never change the mass matrix.
    * Self-collisions of the robot are disabled (see the bit scheme below).
    * options: pyramidal cone, no fluid forces, a small solver budget (MJX speed, see <option>).

  Collision bit scheme (MuJoCo: geoms A,B collide iff
  (A.contype & B.conaffinity) || (B.contype & A.conaffinity)):
    robot collision geoms : contype=2 (0b10), conaffinity=1 (0b01), group 3
    world objects         : contype=1 (0b01), conaffinity=1 (0b01)  (MuJoCo default)
    visual geoms          : contype=0, conaffinity=0, group 1
    robot-robot : (2&1)|(2&1) = 0 -> never collide (no self-collision)
    robot-world : (2&1)|(1&1) = 1 -> collide
    world-world : (1&1)       = 1 -> collide
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <!-- Simulation options, chosen for MJX speed (models.robosuite_options(mj) restores robosuite's):
       robosuite base.xml has density=1.2, viscosity=2e-5 (air drag on every body, a few mN*m on
       the arm) and MuJoCo's default solver budget (100 Newton iterations, 50 line-search
       iterations). Under jax.vmap MJX's solver loop runs until the slowest arm of the batch is done,
       and the fluid model costs more than the rest of fwd_velocity; on a 2-core CPU at B=1024 the
       substep went from 48 ms to 26 ms and its compile from 18 s to 11 s with density=0,
       viscosity=0, iterations=5, ls_iterations=8 (MuJoCo Playground's Panda budget). ls_iterations=4
       then cut the constraint solve a further 12-24 % (B=4096, arm and arm + cube) with the same
       qacc: within 4e-6 of a 100 / 50 solve in float32, as with 8. tolerance 1e-6 (robosuite:
       1e-8, which float32 never reaches, so every world ran to the cap) lets a batch stop
       early: 10 % more controlled substeps/s at B=4096, qpos after 100 substeps as close to a
       100 / 50 solve as with 1e-8 (1.6e-6 rad). None of these
       options enter J, M, qfrc_bias or the controllers (the parity fixtures are unaffected).
       timestep 0.002 (robosuite SIMULATION_TIMESTEP), Euler, Newton, impratio 20 are robosuite's.
       Cone: robosuite uses cone="elliptic". MJX 3.17 (JAX backend) supports
       elliptic cones, but jax.jit(mjx.step) fails to trace on this bare-arm model
       (TypeError "Indexer must have integer or boolean type ... float32[0]" in
       mjx/_src/solver.py:_update_constraint, which builds an empty index array
       when the model has no possible contact pair: robot geoms never collide
       with each other and there is no world geometry here). Hence pyramidal.
       The cone only matters for contacts; a scene that adds world geoms (table,
       cube, floor) can restore robosuite's choice with
       m.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC before mjx.put_model
       (verified to step in MJX 3.17 with a floor + free cube added).
       frictionloss (0.1 per arm joint) is kept: it is part of robosuite's dynamics. -->
  <option timestep="0.002" integrator="Euler" gravity="0 0 -9.81" density="0"
          viscosity="0" impratio="20" cone="pyramidal" solver="Newton"
          iterations="5" tolerance="1e-06" ls_iterations="4"/>

  <default>
    <default class="robot0_visual">
      <geom group="1" contype="0" conaffinity="0" density="0" rgba="0.9 0.9 0.9 1"/>
    </default>
    <default class="robot0_collision">
      <geom group="3" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            solref="0.02 1" rgba="0 0.5 0 1"/>
    </default>
  </default>

  <worldbody>
    <body name="robot0_base" pos="0 0 0" quat="1 0 0 0">
      <camera mode="fixed" name="robot0_robotview" pos="1.0 0 0.4" quat="0.653 0.271 0.271 0.653"/>
      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>

      <body name="robot0_link0" pos="0 0 0">
        <site name="robot0_right_center" pos="0 0 0" size="0.01" rgba="1 0.3 0.3 1" group="2"/>
        <inertial pos="0 0 0.05" mass="4" diaginertia="0.4 0.4 0.4"/>
        <geom name="robot0_link0_visual" class="robot0_visual" type="box" pos="-0.041 0 0.07" size="0.113 0.095 0.07"/>
        <geom name="robot0_link0_collision" class="robot0_collision" type="box" pos="-0.041 0 0.07" size="0.113 0.095 0.07"/>

        <body name="robot0_link1" pos="0 0 0.333">
          <inertial pos="0 0 -0.07" mass="3" diaginertia="0.3 0.3 0.3"/>
          <joint name="robot0_joint1" pos="0 0 0" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.1" frictionloss="0.1" armature="5.0"/>
          <geom name="robot0_link1_visual" class="robot0_visual" type="capsule" fromto="0 0 -0.18 0 0 -0.05" size="0.064"/>
          <geom name="robot0_link1_visual_1" class="robot0_visual" type="capsule" fromto="0 -0.11 0 0 -0.01 0" size="0.06"/>
          <geom name="robot0_link1_visual_2" class="robot0_visual" type="sphere" pos="0 -0.045 -0.045" size="0.064"/>
          <geom name="robot0_link1_collision" class="robot0_collision" type="capsule" fromto="0 0 -0.18 0 0 -0.05" size="0.064"/>
          <geom name="robot0_link1_collision_1" class="robot0_collision" type="capsule" fromto="0 -0.11 0 0 -0.01 0" size="0.06"/>
          <geom name="robot0_link1_collision_2" class="robot0_collision" type="sphere" pos="0 -0.045 -0.045" size="0.064"/>

          <body name="robot0_link2" pos="0 0 0" quat="0.707107 -0.707107 0 0">
            <inertial pos="0 -0.1 0" mass="3" diaginertia="0.3 0.3 0.3"/>
            <joint name="robot0_joint2" pos="0 0 0" axis="0 0 1" limited="true" range="-1.7628 1.7628" damping="0.1" frictionloss="0.1" armature="2.5"/>
            <geom name="robot0_link2_visual" class="robot0_visual" type="capsule" fromto="0 0 0 0 -0.17 0" size="0.061"/>
            <geom name="robot0_link2_visual_1" class="robot0_visual" type="capsule" fromto="0 0 0 0 0 0.11" size="0.056"/>
            <geom name="robot0_link2_collision" class="robot0_collision" type="capsule" fromto="0 0 0 0 -0.17 0" size="0.061"/>
            <geom name="robot0_link2_collision_1" class="robot0_collision" type="capsule" fromto="0 0 0 0 0 0.11" size="0.056"/>

            <body name="robot0_link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0">
              <inertial pos="0.04 0 -0.05" mass="2" diaginertia="0.2 0.2 0.2"/>
              <joint name="robot0_joint3" pos="0 0 0" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.1" frictionloss="0.1" armature="1.6666666666666667"/>
              <geom name="robot0_link3_visual" class="robot0_visual" type="capsule" fromto="0 0 -0.1 0 0 0" size="0.06"/>
              <geom name="robot0_link3_visual_1" class="robot0_visual" type="capsule" fromto="0.0825 0 0 0.0825 0.09 0" size="0.056"/>
              <geom name="robot0_link3_collision" class="robot0_collision" type="capsule" fromto="0 0 -0.1 0 0 0" size="0.06"/>
              <geom name="robot0_link3_collision_1" class="robot0_collision" type="capsule" fromto="0.0825 0 0 0.0825 0.09 0" size="0.056"/>

              <body name="robot0_link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0">
                <inertial pos="-0.04 0.05 0" mass="2" diaginertia="0.2 0.2 0.2"/>
                <joint name="robot0_joint4" pos="0 0 0" axis="0 0 1" limited="true" range="-3.0718 -0.0698" damping="0.1" frictionloss="0.1" armature="1.25"/>
                <geom name="robot0_link4_visual" class="robot0_visual" type="capsule" fromto="0 0 0 0 0 0.09" size="0.056"/>
                <geom name="robot0_link4_visual_1" class="robot0_visual" type="capsule" fromto="-0.0825 0 0 -0.0825 0.1 0" size="0.061"/>
                <geom name="robot0_link4_collision" class="robot0_collision" type="capsule" fromto="0 0 0 0 0 0.09" size="0.056"/>
                <geom name="robot0_link4_collision_1" class="robot0_collision" type="capsule" fromto="-0.0825 0 0 -0.0825 0.1 0" size="0.061"/>

                <body name="robot0_link5" pos="-0.0825 0.384 0" quat="0.707107 -0.707107 0 0">
                  <inertial pos="0 0 -0.15" mass="2" diaginertia="0.2 0.2 0.2"/>
                  <joint name="robot0_joint5" pos="0 0 0" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.1" frictionloss="0.1" armature="1.0"/>
                  <geom name="robot0_link5_visual" class="robot0_visual" type="capsule" fromto="0 0 -0.24 0 0 -0.03" size="0.059"/>
                  <geom name="robot0_link5_visual_1" class="robot0_visual" type="capsule" fromto="0 0.03 0.01 0 0.09 0.01" size="0.055"/>
                  <geom name="robot0_link5_visual_2" class="robot0_visual" type="capsule" fromto="0 0.06 -0.17 0 0.08 -0.02" size="0.042"/>
                  <geom name="robot0_link5_collision" class="robot0_collision" type="capsule" fromto="0 0 -0.24 0 0 -0.03" size="0.059"/>
                  <geom name="robot0_link5_collision_1" class="robot0_collision" type="capsule" fromto="0 0.03 0.01 0 0.09 0.01" size="0.055"/>
                  <geom name="robot0_link5_collision_2" class="robot0_collision" type="capsule" fromto="0 0.06 -0.17 0 0.08 -0.02" size="0.042"/>

                  <body name="robot0_link6" pos="0 0 0" quat="0.707107 0.707107 0 0">
                    <inertial pos="0.06 0 0" mass="1.5" diaginertia="0.1 0.1 0.1"/>
                    <joint name="robot0_joint6" pos="0 0 0" axis="0 0 1" limited="true" range="-0.0175 3.7525" damping="0.01" frictionloss="0.1" armature="0.8333333333333334"/>
                    <geom name="robot0_link6_visual" class="robot0_visual" type="capsule" fromto="0 0 0 0.088 0 0" size="0.062"/>
                    <geom name="robot0_link6_visual_1" class="robot0_visual" type="capsule" fromto="0.088 -0.03 0 0.088 0.03 0" size="0.061"/>
                    <geom name="robot0_link6_collision" class="robot0_collision" type="capsule" fromto="0 0 0 0.088 0 0" size="0.062"/>
                    <geom name="robot0_link6_collision_1" class="robot0_collision" type="capsule" fromto="0.088 -0.03 0 0.088 0.03 0" size="0.061"/>

                    <body name="robot0_link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0">
                      <inertial pos="0 0 0.08" mass="0.5" diaginertia="0.05 0.05 0.05"/>
                      <joint name="robot0_joint7" pos="0 0 0" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.01" frictionloss="0.1" armature="0.7142857142857143"/>
                      <geom name="robot0_link7_visual" class="robot0_visual" type="capsule" fromto="0 0 0.06 0 0 0.1" size="0.055"/>
                      <geom name="robot0_link7_visual_1" class="robot0_visual" type="sphere" pos="0.04 0.04 0.08" size="0.043"/>
                      <geom name="robot0_link7_collision" class="robot0_collision" type="capsule" fromto="0 0 0.06 0 0 0.1" size="0.055"/>
                      <geom name="robot0_link7_collision_1" class="robot0_collision" type="sphere" pos="0.04 0.04 0.08" size="0.043"/>

                      <body name="robot0_right_hand" pos="0 0 0.1065" quat="0.924 0 0 -0.383">
                        <inertial pos="0 0 0" mass="0.5" diaginertia="0.05 0.05 0.05"/>
                        <camera mode="fixed" name="robot0_eye_in_hand" pos="0.05 0 0" quat="0 0.707108 0.707108 0" fovy="75"/>

                        <!-- Panda gripper (robosuite PandaGripper, prefix gripper0_right_) -->
                        <body name="gripper0_right_right_gripper" pos="0 0 0" quat="0.707107 0 0 -0.707107">
                          <site name="gripper0_right_ft_frame" pos="0 0 0" size="0.01 0.01 0.01" rgba="1 0 0 1" type="sphere" group="1"/>
                          <inertial pos="0 0 0.17" quat="0.707107 0.707107 0 0" mass="0.3" diaginertia="0.09 0.07 0.05"/>
                          <geom name="gripper0_right_hand_visual" class="robot0_visual" type="box" pos="0.0018 0 0.02005" size="0.1022 0.0316 0.04595"/>
                          <geom name="gripper0_right_hand_collision" class="robot0_collision" type="box" pos="0.0018 0 0.02005" size="0.1022 0.0316 0.04595" rgba="0 0 0.5 1"/>

                          <body name="gripper0_right_eef" pos="0 0 0.097" quat="1 0 0 0">
                            <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                            <site name="gripper0_right_grip_site" pos="0 0 0" size="0.01 0.01 0.01" rgba="1 0 0 0.5" type="sphere" group="1"/>
                            <site name="gripper0_right_ee_x" pos="0.1 0 0" size="0.005 .1" quat="0.707105  0 0.707108 0 " rgba="1 0 0 0" type="cylinder" group="1"/>
                            <site name="gripper0_right_ee_y" pos="0 0.1 0" size="0.005 .1" quat="0.707105 0.707108 0 0" rgba="0 1 0 0" type="cylinder" group="1"/>
                            <site name="gripper0_right_ee_z" pos="0 0 0.1" size="0.005 .1" quat="1 0 0 0" rgba="0 0 1 0" type="cylinder" group="1"/>
                            <site name="gripper0_right_grip_site_cylinder" pos="0 0 0" size="0.005 10" rgba="0 1 0 0.3" type="cylinder" group="1"/>
                          </body>

                          <body name="gripper0_right_leftfinger" pos="0 0 0.0524" quat="0.707107 0 0 0.707107">
                            <inertial pos="0 0 0.05" mass="0.1" diaginertia="0.01 0.01 0.005"/>
                            <joint name="gripper0_right_finger_joint1" pos="0 0 0" axis="0 1 0" type="slide" limited="true" range="0.0 0.04" damping="100" armature="1.0" frictionloss="1.0"/>
                            <geom name="gripper0_right_finger1_visual" class="robot0_visual" type="box" pos="0 0.01315 0.02695" size="0.0105 0.01325 0.02685" rgba="0.499 0.499 0.499 1"/>
                            <geom name="gripper0_right_finger1_collision" class="robot0_collision" type="box" pos="0 0.01315 0.02695" size="0.0105 0.01325 0.02685" condim="4" solref="0.02 1" friction="1 0.005 0.0001" rgba="0 0 0.5 1"/>
                            <body name="gripper0_right_finger_joint1_tip" pos="0 0.0085 0.056">
                              <inertial pos="0 0 0" quat="0 0 0 1" mass="0.01" diaginertia="0.01 0.01 0.01"/>
                              <geom name="gripper0_right_finger1_pad_collision" class="robot0_collision" type="box" size="0.008 0.004 0.008" pos="0 -0.005 -0.015" quat="0 0 0 1" solref="0.01 0.5" friction="2 0.05 0.0001" rgba="0 0 0.5 1"/>
                            </body>
                          </body>

                          <body name="gripper0_right_rightfinger" pos="0 0 0.0524" quat="0.707107 0 0 0.707107">
                            <inertial pos="0 0 0.05" mass="0.1" diaginertia="0.01 0.01 0.005"/>
                            <joint name="gripper0_right_finger_joint2" pos="0 0 0" axis="0 1 0" type="slide" limited="true" range="-0.04 0.0" damping="100" armature="1.0" frictionloss="1.0"/>
                            <geom name="gripper0_right_finger2_visual" class="robot0_visual" type="box" pos="0 -0.01315 0.02695" size="0.0105 0.01325 0.02685" rgba="0.499 0.499 0.499 1"/>
                            <geom name="gripper0_right_finger2_collision" class="robot0_collision" type="box" pos="0 -0.01315 0.02695" size="0.0105 0.01325 0.02685" condim="4" solref="0.02 1" friction="1 0.005 0.0001" rgba="0 0 0.5 1"/>
                            <body name="gripper0_right_finger_joint2_tip" pos="0 -0.0085 0.056">
                              <inertial pos="0 0 0" quat="0 0 0 1" mass="0.01" diaginertia="0.01 0.01 0.01"/>
                              <geom name="gripper0_right_finger2_pad_collision" class="robot0_collision" type="box" size="0.008 0.004 0.008" pos="0 0.005 -0.015" quat="0 0 0 1" solref="0.01 0.5" friction="2 0.05 0.0001" rgba="0 0 0.5 1"/>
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
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="robot0_torq_j1" joint="robot0_joint1" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j2" joint="robot0_joint2" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j3" joint="robot0_joint3" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j4" joint="robot0_joint4" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j5" joint="robot0_joint5" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j6" joint="robot0_joint6" ctrllimited="true" ctrlrange="-12.0 12.0" gear="1"/>
    <motor name="robot0_torq_j7" joint="robot0_joint7" ctrllimited="true" ctrlrange="-12.0 12.0" gear="1"/>
    <position name="gripper0_right_gripper_finger_joint1" joint="gripper0_right_finger_joint1" kp="1000" ctrllimited="true" ctrlrange="0.0 0.04" forcelimited="true" forcerange="-20 20"/>
    <position name="gripper0_right_gripper_finger_joint2" joint="gripper0_right_finger_joint2" kp="1000" ctrllimited="true" ctrlrange="-0.04 0.0" forcelimited="true" forcerange="-20 20"/>
  </actuator>

  <sensor>
    <force name="gripper0_right_force_ee" site="gripper0_right_ft_frame"/>
    <torque name="gripper0_right_torque_ee" site="gripper0_right_ft_frame"/>
  </sensor>

  <!-- robosuite init_qpos [0, pi/16, 0, -pi/2 - pi/3, 0, pi - 0.2, pi/4], gripper [0.020833, -0.020833];
       the gripper position actuators are commanded to hold the fingers there. -->
  <keyframe>
    <key name="home"
         qpos="0.0 0.19634954084936207 0.0 -2.617993877991494 0.0 2.941592653589793 0.7853981633974483 0.020833 -0.020833"
         ctrl="0 0 0 0 0 0 0 0.020833 -0.020833"/>
  </keyframe>
</mujoco>
