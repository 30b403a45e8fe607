<!--
  NAO H25 V5 for MuJoCo and MJX, built from primitive geoms.

  No freely redistributable NAO model exists (Aldebaran's meshes are CC BY-NC-ND), so this one is
  built from published numbers: link offsets, masses, centres of mass, joint axes, limits and motor
  data from the public Aldebaran documentation and the BSD nao_description URDF. Masses and centres
  of mass are the documented ones; inertias are documented for the torso and thighs and estimated
  as solid boxes of the link's size elsewhere. Geoms are for looks only: inertia never comes from
  them (inertiafromgeom="false").

  Joint names, axes and signs are NAO's, so an angle read off a real NAO means the same thing here:
  pitch about +y (negative HipPitch swings the leg forward, positive KneePitch bends the knee,
  negative AnklePitch lifts the toes, positive ShoulderPitch lowers an arm held forward), roll about
  +x, yaw about +z; HipYawPitch about (0, 0.707, -0.707) on the left and (0, 0.707, 0.707) on the
  right. At zero all joints give NAO's zero pose (legs straight, arms held forward).

  L/RHipYawPitch are one motor on NAO. Here RHipYawPitch follows LHipYawPitch through a joint
  equality and only LHipYawPitch has an actuator.

  Contacts: only the two sole boxes collide, and only with the floor (contype 1 against
  conaffinity 1). Every candidate pair costs MJX time each step whether or not it touches, and a
  fall is caught by the torso-height and tilt check before any other part reaches the floor, at
  which point the rollout freezes. Feet do not collide with each other.

  Welded joints (this is the default model; `nao_v2.xml` is the same robot with all 24 hinges).
  The CPG drives 12 joints (hip roll and pitch, knee, ankle pitch and roll, shoulder pitch, each
  side) and the servo of LHipYawPitch holds the hip yaw-pitch pair at 0. The other ten joints are
  never moved by any CPG output: their servos only hold them at the stand pose. They are welded
  here at their stand angles, each child body rotated by that angle about the joint's axis, so
  every link keeps its mass, centre of mass and inertia where the stand pose puts it (total
  mass unchanged, tests/test_model.py):
    HeadYaw 0, HeadPitch 0              the head: no CPG output, held still while walking
    LShoulderRoll 0.2, RShoulderRoll -0.2
    LElbowYaw -1.2, RElbowYaw 1.2
    LElbowRoll -0.4, RElbowRoll 0.4
    LWristYaw 0, RWristYaw 0            the arms below the shoulder: only ShoulderPitch swings
  Why: ten degrees of freedom (nv 30 to 20, nu 23 to 13) cost MuJoCo and MJX time every physics
  step for joints whose servos (kp 5-18 N m/rad, against arm inertias of 1e-5 to 1e-4 kg m2)
  keep them within 26-50 mrad (1.5-2.9 deg) of their targets while the README walkers walk on
  nao_v2.xml. What welding changes in the walks is measured
  against nao_v2.xml in the README ("The welded model").
-->
<mujoco model="nao_h25_v5">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <!--
    Physics options, each chosen by measurement (`python experiments/model_choices.py` reruns the
    comparison; tests/test_fidelity.py holds the result; the README has the figures).
    timestep 2 ms: five physics steps per 10 ms control step. At 5 ms no contact stiff enough to
      keep the soles from sinking (6.6-10 mm while walking) and creeping (about 30 mm/s below the
      friction cone) stayed stable, and explicit damping (below) needs h < 1.1 x the servos'
      mechanical time constant (1.75 ms on the ankle roll: at 2.5 ms its first step overshoots
      NAO's top speed by 34 %, at 2 ms by 8 %).
    Euler with explicit joint damping (eulerdamp disabled): the implicit integrators fold the
      servos' large back-EMF damping into the velocity update after the constraint solve, so the
      solver mispredicts how a damped leg moves and loaded soles drifted 4-7 mm/s below the cone;
      explicit damping keeps constraints and integration consistent. Euler also costs MJX less
      than implicitfast (no second factorisation).
    elliptic cone, impratio 5: the true friction cone (a pyramid's diagonal holds only mu/sqrt(2),
      and soles slid there at 0.71-0.8 mu Fz) with friction rows five times stiffer than the
      normal, which is what stops creep. (With implicit damping at 5 ms it blew up within 25 steps.)
    Newton, 4 iterations, 8 line-search iterations: converges in 1-3 while walking; small fixed
      counts keep MJX's unrolled loops short.
  -->
  <option timestep="0.002" integrator="Euler" solver="Newton" iterations="4"
          ls_iterations="8" cone="elliptic" impratio="5">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <!--
      Servos, one default class per motor and reduction; every number below follows from the
      SERVOS table in mjxcpg/constants.py (NAO's motor data; tests check the two agree):
        forcerange = hold torque = gear efficiency 0.7 x reduction x motor stall torque
        damping    = hold torque / no-load speed at the joint (the motor's back-EMF), so the
                     unloaded top speed is NAO's and |tau + damping*omega| <= hold torque is
                     the DC motor's torque-speed line
        kp         = hold torque / 0.1 rad (the drive saturates at a 0.1 rad error)
        armature   = rotor inertia x reduction^2
      class    motor      reduction  no-load speed  hold torque
      leg201   RE-max 24     201.30   4.162 rad/s    8.384 N m
      leg130   RE-max 24     130.85   6.402 rad/s    5.450 N m
      arm150   RE-max 17     150.27   8.293 rad/s    1.588 N m
      arm173   RE-max 17     173.22   7.194 rad/s    1.831 N m
      wrist    RE-max 17      50.61  24.623 rad/s    0.535 N m
    -->
    <joint limited="true"/>
    <position inheritrange="0"/>
    <default class="leg201">
      <joint damping="2.0146" armature="0.003525"/>
      <position kp="83.841" forcerange="-8.3841 8.3841"/>
    </default>
    <default class="leg130">
      <joint damping="0.85122" armature="0.00149"/>
      <position kp="54.499" forcerange="-5.4499 5.4499"/>
    </default>
    <default class="arm150">
      <joint damping="0.19153" armature="0.0004516"/>
      <position kp="15.884" forcerange="-1.5884 1.5884"/>
    </default>
    <!--
      RHipYawPitch has no motor: NAO's one hip yaw-pitch motor drives both joints, and the joint
      equality below makes the right one follow the left. The motor's back-EMF and rotor inertia
      sit once, on LHipYawPitch; giving the follower its own would halve the pair's top speed.
    -->
    <default class="follower">
      <joint damping="0" armature="0"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.95 1"/>
    </default>
    <default class="sole">
      <!--
        16 x 8 cm sole; friction 1.0 against the floor (rubber sole on carpet, roughly).
        solref 4 ms (twice the timestep, the stiffest MuJoCo keeps stable) and solimp 0.95-0.99:
        a hard contact that sinks under 1 mm standing and under 2 mm while walking. The floor
        carries the same values, so the pair's mix is these.
        condim 3 (no torsional friction) and no no-slip post-solver, kept by measurement
        (`python experiments/make_docs.py contact`): with condim 4 (torsional 0.005 or 0.02 m)
        18 of BO's 28 distinct walkers still walk, against 15 with the solver merely converged,
        so torsional friction is a variant of the floor panel, not the default; the no-slip
        solver tips the in-place sway over only while Newton's line search stops at 8 steps
        (converged, the sway stands), and converged it leaves the stance slide as it was
        (14.9 vs 15.0 mm/s): 72-84 % of that slide is at the friction cone, Coulomb sliding.
      -->
      <geom contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="3"
            solref="0.004 1" solimp="0.95 0.99 0.001"
            rgba="0.2 0.2 0.8 0.5"/>
    </default>
  </default>

  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light pos="0 -1 2" dir="0 0.5 -1" directional="true"/>
    <geom name="floor" type="plane" size="5 5 0.05" material="grid" contype="0" conaffinity="1"
          condim="3" friction="1.0 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <!-- follows the robot's centre of mass from the front left, for renders of a walk -->
    <camera name="track" mode="trackcom" pos="0.7 -0.8 0.4" xyaxes="0.776 0.631 0 -0.108 0.134 0.985"/>
    <body name="torso" pos="0 0 0.33">
      <freejoint name="root"/>
      <inertial pos="-0.00413 0 0.04342" mass="1.04956" diaginertia="0.00308 0.00288 0.00159"/>
      <geom class="visual" type="box" size="0.045 0.06 0.075" pos="-0.005 0 0.045"/>
      <geom class="visual" type="box" size="0.04 0.07 0.02" pos="-0.005 0 -0.055" rgba="0.3 0.3 0.3 1"/>
      <site name="imu" pos="-0.008 0.006 0.029" size="0.005"/>
      <body name="neck" pos="0 0 0.1265">
        <inertial pos="0 0 -0.02742" mass="0.07842" diaginertia="2.94075e-05 2.94075e-05 1.1763e-05"/>
        <!-- HeadYaw welded at 0 rad (the stand pose) -->
        <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.005" size="0.015" rgba="0.3 0.3 0.3 1"/>
        <body name="head" pos="0 0 0">
          <inertial pos="-0.00112 0 0.05258" mass="0.60533" diaginertia="0.0015789 0.00145279 0.0015789"/>
          <!-- HeadPitch welded at 0 rad (the stand pose) -->
          <geom class="visual" type="sphere" size="0.062" pos="0 0 0.055"/>
          <geom class="visual" type="box" size="0.01 0.04 0.012" pos="0.058 0 0.06" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
      <body name="l_pelvis" pos="0 0.05 -0.085">
        <inertial pos="-0.00781 -0.01114 0.02661" mass="0.06981" diaginertia="2.61787e-05 3.54868e-05 1.97795e-05"/>
        <joint name="LHipYawPitch" class="leg201" axis="0 0.707107 -0.707107" range="-1.14529 0.740718"/>
        <body name="l_hip" pos="0 0 0">
          <inertial pos="-0.01549 0.00029 -0.00515" mass="0.14053" diaginertia="5.85542e-05 8.66602e-05 8.66602e-05"/>
          <joint name="LHipRoll" class="leg201" axis="1 0 0" range="-0.379435 0.79046"/>
          <geom class="visual" type="sphere" size="0.03" rgba="0.3 0.3 0.3 1"/>
          <body name="l_thigh" pos="0 0 0">
            <inertial pos="0.00138 0.00221 -0.05373" mass="0.38968" diaginertia="0.00051 0.000465 0.000301"/>
            <joint name="LHipPitch" class="leg130" axis="0 1 0" range="-1.53589 0.48398"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.01 0 0 -0.09" size="0.032"/>
            <body name="l_tibia" pos="0 0 -0.1">
              <inertial pos="0.00453 0.00225 -0.04936" mass="0.30142" diaginertia="0.000341609 0.000341609 0.000180852"/>
              <joint name="LKneePitch" class="leg130" axis="0 1 0" range="-0.0923279 2.11255"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.09" size="0.028"/>
              <body name="l_ankle" pos="0 0 -0.1029">
                <inertial pos="0.00045 0.00029 0.00685" mass="0.13416" diaginertia="4.5838e-05 5.59e-05 4.5838e-05"/>
                <joint name="LAnklePitch" class="leg130" axis="0 1 0" range="-1.18944 0.922581"/>
                <geom class="visual" type="sphere" size="0.022" rgba="0.3 0.3 0.3 1"/>
                <body name="l_foot" pos="0 0 0">
                  <inertial pos="0.02542 0.0033 -0.03239" mass="0.17184" diaginertia="0.00011456 0.000389504 0.00045824"/>
                  <joint name="LAnkleRoll" class="leg201" axis="1 0 0" range="-0.397761 0.768992"/>
                  <geom name="l_sole" class="sole" type="box" size="0.08 0.04 0.01" pos="0.025 0 -0.03519"/>
                  <geom class="visual" type="box" size="0.07 0.035 0.012" pos="0.02 0 -0.018" rgba="0.85 0.85 0.85 1"/>
                  <site name="l_sole" pos="0.025 0 -0.04519" size="0.005"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_pelvis" pos="0 -0.05 -0.085">
        <inertial pos="-0.00781 0.01114 0.02661" mass="0.06981" diaginertia="2.61787e-05 3.54868e-05 1.97795e-05"/>
        <joint name="RHipYawPitch" class="follower" axis="0 0.707107 0.707107" range="-1.14529 0.740718"/>
        <body name="r_hip" pos="0 0 0">
          <inertial pos="-0.01549 -0.00029 -0.00515" mass="0.14053" diaginertia="5.85542e-05 8.66602e-05 8.66602e-05"/>
          <joint name="RHipRoll" class="leg201" axis="1 0 0" range="-0.79046 0.379435"/>
          <geom class="visual" type="sphere" size="0.03" rgba="0.3 0.3 0.3 1"/>
          <body name="r_thigh" pos="0 0 0">
            <inertial pos="0.00138 -0.00221 -0.05373" mass="0.38968" diaginertia="0.00051 0.000465 0.000301"/>
            <joint name="RHipPitch" class="leg130" axis="0 1 0" range="-1.53589 0.48398"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.01 0 0 -0.09" size="0.032"/>
            <body name="r_tibia" pos="0 0 -0.1">
              <inertial pos="0.00453 -0.00225 -0.04936" mass="0.30142" diaginertia="0.000341609 0.000341609 0.000180852"/>
              <joint name="RKneePitch" class="leg130" axis="0 1 0" range="-0.0923279 2.11255"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.09" size="0.028"/>
              <body name="r_ankle" pos="0 0 -0.1029">
                <inertial pos="0.00045 -0.00029 0.00685" mass="0.13416" diaginertia="4.5838e-05 5.59e-05 4.5838e-05"/>
                <joint name="RAnklePitch" class="leg130" axis="0 1 0" range="-1.1863 0.932006"/>
                <geom class="visual" type="sphere" size="0.022" rgba="0.3 0.3 0.3 1"/>
                <body name="r_foot" pos="0 0 0">
                  <inertial pos="0.02542 -0.0033 -0.03239" mass="0.17184" diaginertia="0.00011456 0.000389504 0.00045824"/>
                  <joint name="RAnkleRoll" class="leg201" axis="1 0 0" range="-0.768992 0.397761"/>
                  <geom name="r_sole" class="sole" type="box" size="0.08 0.04 0.01" pos="0.025 0 -0.03519"/>
                  <geom class="visual" type="box" size="0.07 0.035 0.012" pos="0.02 0 -0.018" rgba="0.85 0.85 0.85 1"/>
                  <site name="r_sole" pos="0.025 0 -0.04519" size="0.005"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="l_shoulder" pos="0 0.098 0.1">
        <inertial pos="-0.00165 -0.02663 0.00014" mass="0.09304" diaginertia="3.17887e-05 2.48107e-05 3.17887e-05"/>
        <joint name="LShoulderPitch" class="arm150" axis="0 1 0" range="-2.08567 2.08567"/>
        <geom class="visual" type="sphere" size="0.028" rgba="0.3 0.3 0.3 1"/>
        <body name="l_bicep" pos="0 0 0" axisangle="0 0 1 0.2">
          <inertial pos="0.02455 0.00563 0.0033" mass="0.15777" diaginertia="6.57375e-05 0.000164344 0.000164344"/>
          <!-- LShoulderRoll welded at 0.2 rad (the stand pose) -->
          <geom class="visual" type="capsule" fromto="0.02 0 0 0.09 0 0" size="0.025"/>
          <body name="l_elbow" pos="0.105 0.015 0" axisangle="1 0 0 -1.2">
            <inertial pos="-0.02744 0 -0.00014" mass="0.06483" diaginertia="9.7245e-06 1.83685e-05 1.83685e-05"/>
            <!-- LElbowYaw welded at -1.2 rad (the stand pose) -->
            <geom class="visual" type="sphere" size="0.022" rgba="0.3 0.3 0.3 1"/>
            <body name="l_forearm" pos="0 0 0" axisangle="0 0 1 -0.4">
              <inertial pos="0.02556 0.00281 0.00076" mass="0.07761" diaginertia="2.0696e-05 3.3631e-05 3.3631e-05"/>
              <!-- LElbowRoll welded at -0.4 rad (the stand pose) -->
              <geom class="visual" type="capsule" fromto="0 0 0 0.05 0 0" size="0.022"/>
              <body name="l_hand" pos="0.05595 0 0">
                <inertial pos="0.03434 -0.00088 0.00308" mass="0.18533" diaginertia="6.33211e-05 0.000123553 0.000137453"/>
                <!-- LWristYaw welded at 0 rad (the stand pose) -->
                <geom class="visual" type="capsule" fromto="0.01 0 0 0.06 0 0.01" size="0.02"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_shoulder" pos="0 -0.098 0.1">
        <inertial pos="-0.00165 0.02663 0.00014" mass="0.09304" diaginertia="3.17887e-05 2.48107e-05 3.17887e-05"/>
        <joint name="RShoulderPitch" class="arm150" axis="0 1 0" range="-2.08567 2.08567"/>
        <geom class="visual" type="sphere" size="0.028" rgba="0.3 0.3 0.3 1"/>
        <body name="r_bicep" pos="0 0 0" axisangle="0 0 1 -0.2">
          <inertial pos="0.02455 -0.00563 0.0033" mass="0.15777" diaginertia="6.57375e-05 0.000164344 0.000164344"/>
          <!-- RShoulderRoll welded at -0.2 rad (the stand pose) -->
          <geom class="visual" type="capsule" fromto="0.02 0 0 0.09 0 0" size="0.025"/>
          <body name="r_elbow" pos="0.105 -0.015 0" axisangle="1 0 0 1.2">
            <inertial pos="-0.02744 0 -0.00014" mass="0.06483" diaginertia="9.7245e-06 1.83685e-05 1.83685e-05"/>
            <!-- RElbowYaw welded at 1.2 rad (the stand pose) -->
            <geom class="visual" type="sphere" size="0.022" rgba="0.3 0.3 0.3 1"/>
            <body name="r_forearm" pos="0 0 0" axisangle="0 0 1 0.4">
              <inertial pos="0.02556 -0.00281 0.00076" mass="0.07761" diaginertia="2.0696e-05 3.3631e-05 3.3631e-05"/>
              <!-- RElbowRoll welded at 0.4 rad (the stand pose) -->
              <geom class="visual" type="capsule" fromto="0 0 0 0.05 0 0" size="0.022"/>
              <body name="r_hand" pos="0.05595 0 0">
                <inertial pos="0.03434 0.00088 0.00308" mass="0.18533" diaginertia="6.33211e-05 0.000123553 0.000137453"/>
                <!-- RWristYaw welded at 0 rad (the stand pose) -->
                <geom class="visual" type="capsule" fromto="0.01 0 0 0.06 0 0.01" size="0.02"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- one motor drives both hip yaw-pitch joints on NAO -->
    <joint joint1="RHipYawPitch" joint2="LHipYawPitch" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <position name="LHipYawPitch" joint="LHipYawPitch" class="leg201"/>
    <position name="LHipRoll" joint="LHipRoll" class="leg201"/>
    <position name="LHipPitch" joint="LHipPitch" class="leg130"/>
    <position name="LKneePitch" joint="LKneePitch" class="leg130"/>
    <position name="LAnklePitch" joint="LAnklePitch" class="leg130"/>
    <position name="LAnkleRoll" joint="LAnkleRoll" class="leg201"/>
    <position name="RHipRoll" joint="RHipRoll" class="leg201"/>
    <position name="RHipPitch" joint="RHipPitch" class="leg130"/>
    <position name="RKneePitch" joint="RKneePitch" class="leg130"/>
    <position name="RAnklePitch" joint="RAnklePitch" class="leg130"/>
    <position name="RAnkleRoll" joint="RAnkleRoll" class="leg201"/>
    <position name="LShoulderPitch" joint="LShoulderPitch" class="arm150"/>
    <position name="RShoulderPitch" joint="RShoulderPitch" class="arm150"/>
  </actuator>
  <keyframe>
    <!-- standing pose the CPG starts from: knees bent 0.5 rad, soles flat, arms down -->
    <key name="stand" qpos="0 0 0.326782 1 0 0 0 0 0 -0.25 0.5 -0.25 0 0 0 -0.25 0.5 -0.25 0 1.45 1.45"
         ctrl="0 0 -0.25 0.5 -0.25 0 0 -0.25 0.5 -0.25 0 1.45 1.45"/>
  </keyframe>
</mujoco>
