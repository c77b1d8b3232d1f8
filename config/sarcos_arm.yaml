# The Sarcos Dextrous Arm: the one source of truth for kinematics, limits, dynamics and the hand.
# The URDF, forward/inverse kinematics, the Jacobian and the gravity model are all derived from this file.
# Thesis 3.1.1 (DH table) and its joint-limit table; NOTES.md section 2 for the errata.
#
# DH convention (thesis 3.1): A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), theta_i = q_i.
# Frame 0 is the robot base ("base"), z up. Shoulder = origin of frame 1, elbow = origin of frame 3,
# wrist = origin of frame 5 (= origin of frame 7).

joint_names: [sarcos_joint_1, sarcos_joint_2, sarcos_joint_3, sarcos_joint_4, sarcos_joint_5, sarcos_joint_6, sarcos_joint_7]

dh:
  d: [0.1628, 0.0, 0.3467, 0.0, 0.32004, 0.0, 0.0]          # m
  a: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]                    # m
  alpha_deg: [90.0, -90.0, 90.0, -90.0, 90.0, -90.0, 0.0]   # deg

limits:
  lower_deg: [-45.0, -135.0, -180.0, -90.0, 0.0, 0.0, 45.0]
  upper_deg: [135.0, 45.0, 0.0, 90.0, 180.0, 180.0, 135.0]
  max_velocity: [2.5, 2.5, 3.0, 3.0, 4.0, 4.0, 4.0]          # rad/s
  # rad/s^2: about what each joint's torque limit gives it alone in the workspace (max_effort / M_ii over
  # poses within 0.6 rad of home: 38-51, 38-51, 91-138, 98-108, 450+ rad/s^2), the wrist held well below
  max_acceleration: [40.0, 40.0, 80.0, 80.0, 200.0, 200.0, 200.0]
  max_effort: [120.0, 120.0, 60.0, 60.0, 20.0, 20.0, 10.0]   # N m

# Joint sensors (thesis 3.2.4): theta_i = gain_i * c_i + offset_i. Joints 1-5: optical encoders, K = pi/100000
# rad/count; joints 6-7: RVDTs whose gains calibration identifies (nominal value here). Nominal offsets are 0.
joint_sensors:
  gain: [3.141592653589793e-05, 3.141592653589793e-05, 3.141592653589793e-05, 3.141592653589793e-05,
         3.141592653589793e-05, 5.0e-05, 5.0e-05]      # rad/count
  calibrated_gain: [false, false, false, false, false, true, true]

# Rest pose ("home", thesis 3.3), deg: hand up (z7 vertical) with the grasp point near (0.55, 0.15, 0.30) m,
# elbow out to the side (psi about -90 deg), every joint at least 25 deg from its limits.
home_deg: [45.0, -92.0, -89.0, -62.0, 91.0, 92.0, 92.0]

# Link i is rigidly attached to DH frame i (i = 1..7). Mass in kg, centre of mass in m in frame i,
# inertia about the centre of mass in kg m^2 (principal moments along frame i's axes): plausible values
# for a hydraulic arm of this size (thesis Fig 3.2), cylinders along each link.
links:
  - {mass: 4.0, com: [0.0, 0.0, 0.0],     inertia: [0.020, 0.020, 0.010]}
  - {mass: 3.0, com: [0.0, 0.0, 0.08],     inertia: [0.030, 0.030, 0.006]}
  - {mass: 3.5, com: [0.0, 0.0, -0.10],   inertia: [0.040, 0.040, 0.006]}
  - {mass: 2.5, com: [0.0, 0.0, 0.08],    inertia: [0.025, 0.025, 0.004]}
  - {mass: 2.0, com: [0.0, 0.0, -0.10],   inertia: [0.020, 0.020, 0.003]}
  - {mass: 1.0, com: [0.0, 0.0, 0.0],     inertia: [0.002, 0.002, 0.002]}
  - {mass: 0.6, com: [0.0, 0.0, 0.05],    inertia: [0.002, 0.002, 0.001]}

# Three-fingered hand on frame 7 (positions in m, rpy in rad, R = Rz(yaw) Ry(pitch) Rx(roll), in frame 7).
hand:
  palm_mass: 0.96                   # kg
  finger_mass: 0.08                 # kg, each of the three fingers
  palm: {xyz: [0.0, 0.0, 0.08], rpy: [0.0, 0.0, 0.0]}
  # The grasp point: where the ball centre sits when the fingers close (thesis p_h^7).
  grasp_point: {xyz: [0.0, 0.0, 0.16], rpy: [0.0, 0.0, 0.0]}
  # Finger i sits at angle 120 deg * i about the palm axis, at this radius from it.
  finger_radius: 0.075              # m
  finger_length: 0.10               # m
  finger_joints: [finger_joint_1, finger_joint_2, finger_joint_3]
  finger_close_angle: 1.2           # rad: a finger's joint angle when closed (its upper limit)
  finger_effort: 5.0                # N m: each finger motor's rating (the URDF effort limit)
  finger_max_velocity: 20.0         # rad/s: each finger motor's speed limit (the URDF velocity limit)
  # IR sensor on each finger pad, facing the grasp point; its axis is +z of its frame.
  ir_sensors:
    - {id: finger1_pad, xyz: [0.065, 0.0, 0.16],     rpy: [0.0, -1.5707963267948966, 0.0]}
    - {id: finger2_pad, xyz: [-0.0325, 0.056292, 0.16], rpy: [0.0, -1.5707963267948966, 2.0943951023931953]}
    - {id: finger3_pad, xyz: [-0.0325, -0.056292, 0.16], rpy: [0.0, -1.5707963267948966, -2.0943951023931953]}
