# A participant's answer for one lockstep step when it has no data message to answer with (the recorder).

# header.stamp: simulated time of the step answered for (everything up to it is done).
std_msgs/Header header

# The answering node (fully qualified name).
string participant
