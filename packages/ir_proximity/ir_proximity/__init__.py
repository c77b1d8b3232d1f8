"""ir_proximity."""
