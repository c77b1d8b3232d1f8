# The simulator's exact state at every physics step since the previous frame (/sim/ground_truth), for the
# simulated sensors (OPTOTRAK bridge, IR node). One frame per lockstep barrier step.

# header.stamp: simulated time of the newest step (samples[-1].stamp), the barrier step the frame
# belongs to; header.frame_id: the frame of the object poses ("base").
std_msgs/Header header

# Steps, oldest first, consecutive.
GroundTruthSample[] samples
