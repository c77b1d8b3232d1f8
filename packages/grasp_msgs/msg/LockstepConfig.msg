# How the simulator runs time (/sim/lockstep, latched, published once when it starts stepping).

# header.stamp: simulated start (0).
std_msgs/Header header

# True: lockstep (the simulator waits for every participant at each step it is due). False: real time
# (the simulator free-runs on the wall clock; nobody is waited for).
bool lockstep

# Physics step, in nanoseconds of simulated time.
uint64 step_period_ns

# The participants the simulator waits for (in lockstep), as they registered.
LockstepParticipant[] participants

# The seed of every random draw of the run (noise per seed, node and step).
uint64 seed

# The last step the simulation runs to (its duration); 0: until it is stopped. Nothing is due after it.
uint64 last_step
