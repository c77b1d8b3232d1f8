"""geograsp_bringup: the runner behind run.py, the launch layer and the CLI."""
