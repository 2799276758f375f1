<!--
  panda_cube: robosuite's Lift scene for MJX (Panda + Panda gripper, table, cube).

  Layout (robosuite 1.5.1 Lift with robots="Panda", metres, world frame):
    * floor      : plane at z = 0 (geom "floor").
    * table      : robosuite TableArena, table_full_size (0.8, 0.8, 0.05), table_offset (0, 0, 0.8):
                   collision box "table_collision" of half-size (0.4, 0.4, 0.025) centred at
                   (0, 0, 0.775); its top surface is at z = 0.8 (TABLE_HEIGHT). Legs are visual only.
    * robot      : robot0_base at (-0.56, 0, 0.912), identity orientation (Panda's table
                   base_xpos_offset -0.16 - 0.8 / 2 = -0.56; 0.912 is the top of robosuite's
                   RethinkMount, shown here as the visual cylinder "mount_visual").
                   The robot (bodies, joints, inertials, actuators, geoms, default classes) and
                   the <option> are copied verbatim from panda.xml between the "panda.xml:...:begin/end"
                   markers by `python -m mjx_ctrl.models.build_scenes` (run it after editing
                   panda.xml; tests/test_scenes.py fails while this file is out of date).
    * cube       : body "cube" with free joint "cube_joint" (qpos 9..15, dof 9..14), box geom
                   "cube_geom" of half-size 0.02 (robosuite: uniform in [0.020, 0.022]), density 1000
                   (robosuite's BoxObject default; mass 0.064 kg), resting at (0, 0, 0.82) (robosuite
                   samples x, y in [-0.03, 0.03] and a random yaw: left to the caller).
  qpos = [7 arm joints, 2 finger joints, cube pos (3), cube quat (w, x, y, z)]; keyframe "home":
  robosuite's init_qpos, gripper init_qpos, cube at rest (gripper servos holding the fingers).

  Options: panda.xml's <option> (copied, MJX budget) plus one override, impratio 1.
  models.robosuite_options(m, cone=True) restores robosuite's exact options, elliptic cone included.
    * timestep 0.002, Euler, Newton: robosuite's values.
    * density 0, viscosity 0 (robosuite: 1.2, 2e-5, air drag): off for MJX speed, as in panda.xml.
    * iterations 5, ls_iterations 4 (robosuite: 100 / 50), as in panda.xml. MJX's solver is a
      while loop that runs until every world of a batch has converged or hit the cap, so the cap
      sets the cost. Measured with the grasp script (docs/scenes.md): with 2 iterations the
      contact solve blows up (the cube is thrown off the table); 4 / 4 up to 10 / 10 keep it at
      rest (< 0.2 mm drift) and lift it without slip. tolerance 1e-6 (robosuite: 1e-8,
      never reached in float32, so every world ran to the cap): ~10 % faster, same trajectory.
    * impratio 1 (robosuite and panda.xml: 20). robosuite's 20 is meant for its elliptic cone.
      With the pyramidal cone and this small budget it makes the friction rows so stiff that the
      solve diverges once the friction is below 1 (measured: cube-table friction 0.15 or
      finger-cube friction 0.3 throw the cube off); with impratio 1 friction 0.05 to 1 all
      behave, and the grasp slips < 1 mm more.
    * cone pyramidal (robosuite: elliptic). Elliptic also works in MJX for this scene (it has
      contact pairs) but measured ~1.7-2.6x slower per step and slower to compile on CPU.
    * compiler inertiafromgeom="auto" (panda.xml: "false"): every robot body has an explicit
      <inertial>, so only the cube takes its mass and inertia from its geom.

  Collisions: explicit <pair>s only.
    The robot geoms keep panda.xml's contype=2 / conaffinity=1; every scene geom has
    contype=0 / conaffinity=0, so no geom pair passes MuJoCo's contype/conaffinity filter
    ((2&0)|(0&1) = 0, robot-robot (2&1)|(2&1) = 0): no automatic contacts at all, no arm
    self-collision, no arm-table contact. The <contact> section lists the only contacts:
      finger pads - cube    (2 pairs)  the grasp
      fingers     - cube    (2 pairs)  finger bodies (outside the pads, fingertips) on the cube
      cube        - table   (1 pair)
      cube        - floor   (1 pair)   a cube pushed off the table lands on the floor
      fingers     - table   (2 pairs)  the gripper cannot dig into the table
    (not modelled: arm links / hand vs table or cube, the two fingers vs each other.)
    All pairs are box-box (MJX: 4 contact points each) except cube-floor (plane-box, 4 points):
    32 contacts, all condim 3 (one MJX collision group per geom-type pair, 4 pyramidal rows each);
    nefc = 32 * 4 + 9 joint limits + 9 joint frictionloss = 146.
    Pair parameters are what MuJoCo's default mixing of robosuite's geom parameters gives
    (friction: max, solref / solimp: average with solmix 1):
      pad (friction 2 0.05 0.0001, solref 0.01 0.5) - cube (1 0.005 0.0001, solref 0.02 1):
          friction 2 2 0.05 0.0001 0.0001, solref 0.015 0.75
      finger (1 0.005 0.0001, solref 0.02 1) - cube, cube - table, cube - floor, finger - table:
          friction 1 1 0.005 0.0001 0.0001, solref 0.02 1
      solimp 0.9 0.95 0.001 0.5 2 everywhere, margin 0.
    condim: robosuite's finger-cube contacts are condim 4 (the finger geoms are condim 4, also in
    panda.xml); here every pair is condim 3, which merges all box-box pairs into one MJX collision
    group and drops the torsional rows; a box-box pair keeps up to 4 contact points over the pad
    face, which already resists the cube twisting in the grasp.
-->
<mujoco model="panda_cube">
  <compiler angle="radian" autolimits="true" inertiafromgeom="auto"/>

  <!-- panda.xml:option:begin -->
  <option timestep="0.002" integrator="Euler" gravity="0 0 -9.81" density="0"
          viscosity="0" impratio="20" cone="pyramidal" solver="Newton"
          iterations="5" tolerance="1e-06" ls_iterations="4"/>
  <!-- panda.xml:option:end -->
  <!-- the scene's own override (see the header): impratio 1, not robosuite's 20 -->
  <option impratio="1"/>

  <default>
    <!-- panda.xml:default:begin -->
    <default class="robot0_visual">
      <geom group="1" contype="0" conaffinity="0" density="0" rgba="0.9 0.9 0.9 1"/>
    </default>
    <default class="robot0_collision">
      <geom group="3" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            solref="0.02 1" rgba="0 0.5 0 1"/>
    </default>
    <!-- panda.xml:default:end -->
    <default class="scene_pair">
      <pair condim="3" friction="1 1 0.005 0.0001 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2" margin="0"/>
    </default>
  </default>

  <worldbody>
    <!-- table:begin (floor + robosuite TableArena; models.two_pandas / ur5e_scene reuse this block) -->
    <light name="light" pos="1.0 1.0 4.0" dir="-0.2 -0.2 -1" directional="true"/>
    <geom name="floor" type="plane" size="3 3 0.125" group="3" contype="0" conaffinity="0" condim="3"
          friction="1 0.005 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2" rgba="0.6 0.6 0.6 1"/>
    <body name="table" pos="0 0 0.775">
      <geom name="table_collision" type="box" size="0.4 0.4 0.025" group="3" contype="0" conaffinity="0"
            condim="3" friction="1 0.005 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2"/>
      <geom name="table_visual" type="box" size="0.4 0.4 0.025" group="1" contype="0" conaffinity="0" rgba="0.8 0.7 0.55 1"/>
      <site name="table_top" pos="0 0 0.025" size="0.001" rgba="0 0 0 0"/>
      <geom name="table_leg1_visual" type="cylinder" pos="0.3 0.3 -0.3875" size="0.025 0.3875" group="1" contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
      <geom name="table_leg2_visual" type="cylinder" pos="-0.3 0.3 -0.3875" size="0.025 0.3875" group="1" contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
      <geom name="table_leg3_visual" type="cylinder" pos="-0.3 -0.3 -0.3875" size="0.025 0.3875" group="1" contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
      <geom name="table_leg4_visual" type="cylinder" pos="0.3 -0.3 -0.3875" size="0.025 0.3875" group="1" contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1"/>
    </body>
    <!-- table:end -->
    <!-- robosuite's RethinkMount, visual only -->
    <geom name="mount_visual" type="cylinder" pos="-0.56 0 0.456" size="0.1 0.456" group="1" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>

    <!-- panda.xml:worldbody:begin (panda.xml's robot, verbatim apart from the base pos) -->
    <body name="robot0_base" pos="-0.56 0.0 0.912" quat="1 0 0 0">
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
    <!-- panda.xml:worldbody:end -->

    <!-- the cube (models.two_pandas(cube=True) copies it through MjSpec) -->
    <body name="cube" pos="0 0 0.82">
      <freejoint name="cube_joint"/>
      <geom name="cube_geom" type="box" size="0.02 0.02 0.02" density="1000" group="3" contype="0" conaffinity="0"
            condim="3" friction="1 0.005 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2" rgba="1 0 0 1"/>
      <site name="cube_site" pos="0 0 0" size="0.002" rgba="1 0 0 0"/>
    </body>
  </worldbody>

  <contact>
    <pair name="pad1_cube" class="scene_pair" geom1="gripper0_right_finger1_pad_collision" geom2="cube_geom"
          friction="2 2 0.05 0.0001 0.0001" solref="0.015 0.75"/>
    <pair name="pad2_cube" class="scene_pair" geom1="gripper0_right_finger2_pad_collision" geom2="cube_geom"
          friction="2 2 0.05 0.0001 0.0001" solref="0.015 0.75"/>
    <pair name="finger1_cube" class="scene_pair" geom1="gripper0_right_finger1_collision" geom2="cube_geom"/>
    <pair name="finger2_cube" class="scene_pair" geom1="gripper0_right_finger2_collision" geom2="cube_geom"/>
    <pair name="cube_table" class="scene_pair" geom1="cube_geom" geom2="table_collision"/>
    <pair name="cube_floor" class="scene_pair" geom1="floor" geom2="cube_geom"/>
    <pair name="finger1_table" class="scene_pair" geom1="gripper0_right_finger1_collision" geom2="table_collision"/>
    <pair name="finger2_table" class="scene_pair" geom1="gripper0_right_finger2_collision" geom2="table_collision"/>
  </contact>

  <actuator>
    <!-- panda.xml:actuator:begin -->
    <motor name="robot0_torq_j1" joint="robot0_joint1" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j2" joint="robot0_joint2" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j3" joint="robot0_joint3" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j4" joint="robot0_joint4" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j5" joint="robot0_joint5" ctrllimited="true" ctrlrange="-80.0 80.0" gear="1"/>
    <motor name="robot0_torq_j6" joint="robot0_joint6" ctrllimited="true" ctrlrange="-12.0 12.0" gear="1"/>
    <motor name="robot0_torq_j7" joint="robot0_joint7" ctrllimited="true" ctrlrange="-12.0 12.0" gear="1"/>
    <position name="gripper0_right_gripper_finger_joint1" joint="gripper0_right_finger_joint1" kp="1000" ctrllimited="true" ctrlrange="0.0 0.04" forcelimited="true" forcerange="-20 20"/>
    <position name="gripper0_right_gripper_finger_joint2" joint="gripper0_right_finger_joint2" kp="1000" ctrllimited="true" ctrlrange="-0.04 0.0" forcelimited="true" forcerange="-20 20"/>
    <!-- panda.xml:actuator:end -->
  </actuator>

  <sensor>
    <!-- panda.xml:sensor:begin -->
    <force name="gripper0_right_force_ee" site="gripper0_right_ft_frame"/>
    <torque name="gripper0_right_torque_ee" site="gripper0_right_ft_frame"/>
    <!-- panda.xml:sensor:end -->
  </sensor>

  <!-- robosuite init_qpos, gripper init_qpos, cube at rest on the table (identity orientation);
       the gripper position actuators hold the fingers where they are. -->
  <keyframe>
    <key name="home"
         qpos="0.0 0.19634954084936207 0.0 -2.617993877991494 0.0 2.941592653589793 0.7853981633974483 0.020833 -0.020833 0 0 0.82 1 0 0 0"
         ctrl="0 0 0 0 0 0 0 0.020833 -0.020833"/>
  </keyframe>
</mujoco>
