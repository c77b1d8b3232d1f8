"""Headless evaluation of the whole grasping task.

The cell's simulator, sensor and controller code stepped in one process without ROS transport
(:mod:`.trial`), randomized trial families (:mod:`.families`), the Monte Carlo campaign and its
report (:mod:`.campaign`, :mod:`.report`).
"""
