"""Every type code shared by the builder, the model compiler and the kernels, in one place
(as Newton's enums module). The kernels read these as compile-time constants.

Joints (Model.jtype): the base segment has none; a child segment's joint is revolute (about
its axis) or prismatic (along it).
Actuators (Model.act_type), one per actuated joint (kernels/actuators.py):
  ACT_VELOCITY   velocity motor: target rate = scale * u, torque cap
  ACT_POSITION   PD(+I) position servo: target angle from u, torque cap
  ACT_SERVO_VEL  velocity-controlled position servo (LPZRobots' OneAxisServoVel)
  ACT_MOTOR      force motor: torque = target - damp * qd (target = center + u * halfwidth),
                 damper implicit, torque cap (MuJoCo's motor and general actuators, taichi_so.mjcf.load)
Sensor kinds (Model.sensor_kind; also the reward channel's, kernels/sensors.py):
  SENSOR_JOINT_ANGLE        scale * (q - center)
  SENSOR_JOINT_RATE         scale * qd
  SENSOR_BODY_ANGVEL        scale * (omega . R axis), axis in the body frame
  SENSOR_BODY_LINVEL        scale * (v_com . R axis), axis in the body frame
  SENSOR_BODY_LINVEL_WORLD  scale * (v_com . axis), axis in the world frame
  SENSOR_MAP                scale * x_i of a map world (the autistic vehicle)
Visual shapes (Model.shapes, drawn by taichi_so/render.py and the HTML viewer; no physics):
  SHAPE_SPHERE   centre a, radius r
  SHAPE_CAPSULE  segment a-b, radius r
  SHAPE_BOX      centre a, half edge lengths b along the segment's axes
Pair roles of the mirror-pair basis of the learning rules (kernels/learning.py): a channel is
single (its own mirror image), or the first (u_a = x_a + s x_b) or second (u_b = x_a - s x_b)
of a mirror pair.
"""

JOINT_NONE, JOINT_REVOLUTE, JOINT_PRISMATIC = 0, 1, 2
JOINT_KINDS = {"revolute": JOINT_REVOLUTE, "prismatic": JOINT_PRISMATIC}

ACT_NONE, ACT_VELOCITY, ACT_POSITION, ACT_SERVO_VEL, ACT_MOTOR = 0, 1, 2, 3, 4

(SENSOR_JOINT_ANGLE, SENSOR_JOINT_RATE, SENSOR_BODY_ANGVEL, SENSOR_BODY_LINVEL, SENSOR_BODY_LINVEL_WORLD,
 SENSOR_MAP) = range(6)
SENSOR_KINDS = {"joint_angle": SENSOR_JOINT_ANGLE, "joint_rate": SENSOR_JOINT_RATE,
                "body_angvel": SENSOR_BODY_ANGVEL, "body_linvel": SENSOR_BODY_LINVEL,
                "body_linvel_world": SENSOR_BODY_LINVEL_WORLD}     # the kinds a body may declare

SHAPE_SPHERE, SHAPE_CAPSULE, SHAPE_BOX = 0, 1, 2
SHAPE_NAMES = {SHAPE_SPHERE: "sphere", SHAPE_CAPSULE: "capsule", SHAPE_BOX: "box"}

PAIR_SINGLE, PAIR_A, PAIR_B = 0, 1, 2
