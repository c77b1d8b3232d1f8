"""geograsp_ros: what every geograsp node shares (rclpy).

The node runtime (work loop, polled inputs, traffic statistics), declared parameters, QoS profiles,
stamps, topic names, the lockstep registration and the simulator's ground-truth frames, ROS domain
leases.
"""
