# Parameters of the sarcos_sim node (declared with descriptions and ranges in sarcos_sim/sim_node.py).
sarcos_sim:
  ros__parameters:
    physics_rate: 1000.0          # Hz, physics and joint servo
    joint_state_rate: 250.0       # Hz, /joint_states (at least at every barrier step: the controller acts on it)
    truth_rate: 100.0             # Hz, /sim/object_truth (the pose at every step is in /sim/ground_truth)
    clock_rate: 100.0             # Hz of simulated time, /clock
    status_rate: 10.0             # Hz of simulated time, /sim/status (and every second of waiting)
    actuation_delay: 0.0          # s from a command's step to the step it applies at (lockstep)
    watchdog_timeout: 0.1         # s without a valid command before the arm is held
    jump_tolerance: 0.05          # rad beyond v_max * watchdog_timeout a command may be from the state
    finger_force: 4.0             # N per finger
