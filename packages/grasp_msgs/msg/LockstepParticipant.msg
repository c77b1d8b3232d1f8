# A node that takes part in the simulation's lockstep. Each such node publishes one, latched, on
# /lockstep/participants before the simulation starts; the simulator advances past a step only once
# every participant due at that step has answered for it.

# Fully qualified node name, as the simulator names it when it waits for it.
string name

# The topics of its answers (resolved names): a message on one of them whose header.stamp is the time of
# step k answers for step k. Usually one: the controller answers with its joint command.
string[] answer_topics

# Their types, e.g. "trajectory_msgs/msg/JointTrajectory" (message types that start with a std_msgs/Header).
string[] answer_types

# Due every period_ns of simulated time (at the steps whose time is a multiple of it); 0: at every
# ground-truth frame the simulator publishes (a follower: the sensors, the recorder).
uint64 period_ns

# Its answer for a step may trail the simulation by up to this much simulated time (the recorder's
# backpressure window, a command's actuation delay); 0: the simulator waits for it at the step itself.
uint64 max_lag_ns

# Topics it reads and publishes (resolved names): the graph as the node declares it.
string[] inputs
string[] outputs

# A follower that reads /sim/ground_truth: the shortest simulated time from a step's state to the delivery
# of anything the node derives from it (a sensor's latency). The simulator then sends the frame a barrier
# step k is answered with at step k - lead (in whole steps, at most the gap between barriers), so the node
# works while the physics runs on to k. 0: at k itself.
uint64 lead_ns

# Topics on which it waits, at each step it answers, for the message stamped with that step, whenever
# some participant publishes them (the controller: the sensors' frames). Its answer for a step then
# implies the answers of the participants that answer on those topics at that step.
string[] waits_for
