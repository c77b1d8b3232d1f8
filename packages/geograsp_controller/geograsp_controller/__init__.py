"""geograsp_controller."""
