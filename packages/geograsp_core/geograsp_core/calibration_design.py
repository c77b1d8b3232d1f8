"""Experiment design for kinematic calibration (thesis 3.2.4): poses that make the parameters seen.

A pose set is good when every identifiable parameter moves the markers: the smallest singular
value of the scaled Jacobian (each parameter's column divided by its norm over the candidate pool,
thesis 3.63) measures how well the worst-seen combination is determined, and the condition number
how unevenly. :func:`plan_poses` chooses ``rows`` poses from a pool of candidates (the ones the
tracker sees) by a greedy D-optimal selection followed by exchanges that raise the smallest
singular value. Without ROS; units: rad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .kinematic_calibration import (
    CalibrationError,
    KinematicParameters,
    _estimated_columns,
    _LocalProblem,
)


@dataclass(frozen=True)
class Observability:
    """Singular values of a pose set's scaled Jacobian (estimated parameters only)."""

    smallest: float
    largest: float

    @property
    def condition_number(self) -> float:
        return self.largest / self.smallest if self.smallest > 0 else float("inf")


class _Pool:
    """Per-candidate Jacobian blocks (3, k) of the estimated parameters."""

    def __init__(self, nominal: KinematicParameters, C: np.ndarray) -> None:
        columns = _estimated_columns(nominal, C, 1e-7)
        problem = _LocalProblem(nominal, columns, C, np.zeros((len(C), 3)))
        J = problem.jacobian(problem.y0())
        self.blocks = J.reshape(len(C), 3, -1)
        scale = np.linalg.norm(J, axis=0) / np.sqrt(len(C))
        # per-pose scale, for the search
        self.scaled = self.blocks / np.where(scale > 0, scale, 1.0)

    def information(self, rows) -> np.ndarray:
        B = self.scaled[np.asarray(rows, dtype=int)]
        return np.einsum("mik,mil->kl", B, B)

    def observability(self, rows) -> Observability:
        """Singular values of the set's own scaled Jacobian (each column by its norm, 3.63)."""
        J = self.blocks[np.asarray(rows, dtype=int)].reshape(-1, self.blocks.shape[2])
        norms = np.linalg.norm(J, axis=0)
        s = np.linalg.svd(J / np.where(norms > 0, norms, 1.0), compute_uv=False)
        return Observability(float(s[-1]), float(s[0]))


def observability(nominal: KinematicParameters, C: np.ndarray) -> Observability:
    """Return the observability of the poses with raw readings ``C`` (m, 7) for ``nominal``."""
    C = np.atleast_2d(np.asarray(C, dtype=float))
    return _Pool(nominal, C).observability(np.arange(len(C)))


def plan_poses(
    nominal: KinematicParameters,
    candidates: np.ndarray,
    rows: int,
    seed: int = 0,
    exchange_passes: int = 3,
    exchange_tries: int = 40,
    progress: Callable[[str], None] | None = None,
) -> tuple[np.ndarray, Observability]:
    """Choose ``rows`` of the candidate readings (k, 7) that make every parameter observable.

    Returns (indices into ``candidates``, the chosen set's observability). Greedy D-optimal first
    (each step adds the candidate that most raises log det of the information matrix), then
    ``exchange_passes`` passes that swap each chosen pose for the best of ``exchange_tries``
    random candidates when that raises the smallest singular value. ``progress``, when given, is
    told each tenth of the greedy choice and the end of each exchange pass, in words.
    """
    say = progress or (lambda _text: None)
    candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
    if rows < 1 or rows > len(candidates):
        raise CalibrationError(f"cannot choose {rows} poses from {len(candidates)} candidates")
    pool = _Pool(nominal, candidates)
    k = pool.scaled.shape[2]
    rng = np.random.default_rng(seed)
    chosen: list[int] = []
    prior = 1e-6 * np.eye(k)  # a small prior, so that the first steps are defined
    free = np.ones(len(candidates), dtype=bool)
    for _ in range(rows):
        inverse = np.linalg.inv(prior + pool.information(chosen))
        # det(A + B^T B) / det(A) = det(I + B A^-1 B^T) for every candidate block B (3, k)
        G = np.einsum("mik,kl,mjl->mij", pool.scaled, inverse, pool.scaled)
        gain = np.linalg.det(np.eye(3) + G)
        gain[~free] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        free[best] = False
        if len(chosen) == rows or len(chosen) % max(1, rows // 10) == 0:
            say(f"greedy choice: {len(chosen)} of {rows} poses")
    score = pool.observability(chosen).smallest
    for done in range(1, exchange_passes + 1):
        improved = False
        for slot in range(rows):
            others = np.flatnonzero(free)
            if not len(others):
                break
            for c in rng.choice(others, min(exchange_tries, len(others)), replace=False):
                trial = chosen.copy()
                trial[slot] = int(c)
                value = pool.observability(trial).smallest
                if value > score:
                    free[chosen[slot]], free[c] = True, False
                    chosen, score, improved = trial, value, True
        say(
            f"exchange pass {done} of at most {exchange_passes}: smallest singular value"
            f" {score:.4g}" + ("" if improved else " (no swap helped: done)")
        )
        if not improved:
            break
    return np.array(chosen), pool.observability(chosen)
