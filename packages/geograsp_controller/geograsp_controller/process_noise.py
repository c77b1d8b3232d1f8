"""The filters' process noise: white jerk, piecewise constant over a step (filterpy's model).

:func:`white_jerk` is filterpy's ``Q_discrete_white_noise(dim=3, dt, var, block_size)`` written
out: importing filterpy pulls in scipy.stats, about 2 s of every controller's start-up here, for
a 3x3 formula (the tests hold the two equal). Units: the state's (m or rad; per s, per s^2).
"""

from __future__ import annotations

import numpy as np


def white_jerk(dt: float, variance: float, axes: int = 1) -> np.ndarray:
    """Return the process noise of one axis (or ``axes`` on the diagonal) over a step of ``dt`` s.

    Per axis, for the state (position, velocity, acceleration) driven by a white jerk of
    ``variance`` held over the step: variance [[dt^4/4, dt^3/2, dt^2/2], [dt^3/2, dt^2, dt],
    [dt^2/2, dt, 1]]; ``axes`` such blocks on the diagonal, axis by axis (3 axes, 9x9).
    """
    block = variance * np.array(
        [
            [0.25 * dt**4, 0.5 * dt**3, 0.5 * dt**2],
            [0.5 * dt**3, dt**2, dt],
            [0.5 * dt**2, dt, 1.0],
        ]
    )
    return np.kron(np.eye(axes), block) if axes > 1 else block
