"""geograsp_testing: integration tests over topics (isolated ROS domains, probes, node processes).

Installed, it is a pytest plugin (:mod:`geograsp_testing.plugin`) with the fixtures ``domain``,
``probe`` and ``graph``.
"""
