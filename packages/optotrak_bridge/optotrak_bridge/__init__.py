"""optotrak_bridge."""
