"""geograsp_recorder: the recorder node (every topic to MCAP, in rosbag2's layout) and the bag tools."""
