# Parameters of the geograsp_controller node (declared in geograsp_controller/controller_node.py).
geograsp_controller:
  ros__parameters:
    control_rate: 250.0           # Hz (the thesis ran 100 Hz; the grasp cycle computes in about 1 ms, see README)
    desired_pose_rate: 125.0      # Hz (every second control cycle)
    diagnostics_rate: 10.0        # Hz
    status_rate: 2.0              # Hz (plus one message per transition)
    home_speed_fraction: 0.3
    home_acceleration_fraction: 1.0   # of each joint's acceleration limit, for home moves (jerk-limited: Ruckig)
    quintic_max_tangential_swing: 0.005   # m; the quintic takes the cubic's tangential rows beyond it (0: thesis quintic)
    steady_jerk_sigma: 2.0        # m/s^3; the steady Kalman filter, reported while its model fits (jerk_sigma: the fast one, 5)
    cubic_speed_fraction: 1.5     # the cubic starts on predicted paths needing up to this fraction of the joint speed limits
    orientation_lead: 0.15        # m of approach left when the hand has turned to face the surface (0: at contact, thesis)
    weave_window: 0.3             # s of OPTOTRAK samples in the weave fit, whose acceleration is reported while it fits (0: off)
    close_lead: 0.0               # s before the predicted contact the hand closes (0: at the contact)
    catch_close_lead: 0.04        # s ahead it closes instead when the arm cannot match the object in time (a catch)
    finger_closing_speed: 10.0    # rad/s of the fingers closing at the contact (a catch: their rated speed)
    closing_follow_time: 0.05     # s the hand moves on with the object while the fingers close, then brakes
    weave_min_acceleration_sigmas: 4.0  # a weave fit's sinusoid counts only above this many sigmas of the smooth filter's acceleration
