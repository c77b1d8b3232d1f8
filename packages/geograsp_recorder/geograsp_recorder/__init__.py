"""geograsp_recorder: the recorder node (every topic to MCAP) and the bag tools."""
