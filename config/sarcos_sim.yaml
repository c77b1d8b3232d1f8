# Parameters of the sarcos_sim node (declared with descriptions and ranges in sarcos_sim/sim_node.py).
sarcos_sim:
  ros__parameters:
    physics_rate: 1000.0          # Hz, physics and joint servo
    joint_state_rate: 500.0       # Hz, /joint_states (1000 holds without the recorder; README, CPU budget)
    truth_rate: 250.0             # Hz, /sim/object_truth (the sensor nodes carry it forward to their 1 kHz samples)
    clock_rate: 100.0             # Hz, /clock
    status_rate: 10.0             # Hz, /sim/status
    real_time_factor: 0.0         # 0: use the scenario's real_time_factor
    watchdog_timeout: 0.1         # s without a valid command before the arm is held
    jump_tolerance: 0.05          # rad beyond v_max * watchdog_timeout a command may be from the state
    finger_force: 4.0             # N per finger
