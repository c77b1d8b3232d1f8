"""geograsp_core: the algorithms every part of geograsp shares, with no ROS.

The arm model and its configuration, kinematics (forward, Jacobian, the analytic IK) and dynamics,
transforms, grasp surfaces, object motions and scenarios, the lockstep schedule and the step clock,
input checks, kinematic and gravity calibration, and :mod:`geograsp_core.errors`.
"""
