# Object-centre estimates from consecutive OPTOTRAK samples (oldest first), published with
# the OptotrakFrame they were computed from (same sequence number).

# header.stamp: time of the newest sample; header.frame_id: measurement frame ("base").
std_msgs/Header header

# Publisher's message counter, +1 per message; equals the OptotrakFrame.sequence it comes from.
uint64 sequence

# Estimates, oldest first.
ObjectPoseSample[] samples
