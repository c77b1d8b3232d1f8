# Health of the simulated cell (/sim/status).

# header.stamp: simulated time of this report.
std_msgs/Header header

# Simulated time since start, in seconds.
float64 sim_time

# Achieved real-time factor over the last report interval (simulated s / wall s) and the target: in real
# time the pace kept; in lockstep a cap (0: as fast as the participants answer).
float64 real_time_factor
float64 target_real_time_factor

# Physics steps that finished after their wall-clock deadline, since start (real time only).
uint64 overruns

# True while the command watchdog holds the arm (no valid command for watchdog_timeout).
bool watchdog_holding

# Seconds after which the watchdog holds the arm when no valid command arrives.
float64 watchdog_timeout

# Joint commands accepted and rejected since start, and the reason for the last rejection.
uint64 commands_accepted
uint64 commands_rejected
string last_rejection

# True while the hand is closed (commanded CLOSE).
bool hand_closed

# E-stop (topic /estop, std_msgs/Bool, latched: true engages, false resets): while engaged the arm brakes
# within its acceleration limits and holds, and joint commands are ignored (counted here).
bool estop_engaged
uint64 commands_ignored_estop

# Lockstep (see /sim/lockstep): true when the simulator waits for its participants at each step.
bool lockstep

# Physics steps done since the start.
uint64 step

# While the simulator waits at a step: the participants it still waits for, and for how long it has
# waited (s of wall time). Empty and 0 while it steps.
string[] waiting_for
float64 waiting_time
