"""Identification of the arm's gravity parameters from static joint torques (thesis 3.4).

The static torques are linear in the mass parameters: tau = K(q) Phi (3.72) with Phi = [m_1, m_1
c_1, ..., m_7, m_7 c_7] (kg, kg m; c_i the centre of mass in DH frame i; the hand lumped into link
7), K from :func:`geograsp_core.dynamics.gravity_regressor`. Stacking rows of many static poses
gives tau = K Phi; least squares (thesis: (K^T K)^-1 K^T tau) needs K^T K invertible, which it
never is for a real arm: link 1's mass moves nothing about the vertical joint 1, a link's first
moment along its joint axis is invisible, and masses further out are seen only in combination. So
the solve is done on the identifiable subspace: the SVD of the stacked K gives its rank, the update
from the prior (the configured model) is the minimum-norm one, and the identifiable combinations
(base parameters) are reported by a column-pivoted QR: each independent column's parameter plus the
multiples of the dependent ones it absorbs. Units: kg, m, N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .arm_model import N_JOINTS, ArmModel
from .dynamics import GRAVITY, MASS_PARAMETERS, gravity_regressor, mass_parameter_vector
from .errors import GeograspError
from .numeric_csv import read_columns, write_columns
from .yaml_model import YamlModel

TORQUE_COLUMNS = [f"q{i}" for i in range(1, 8)] + [f"tau{i}" for i in range(1, 8)]
PARAMETER_NAMES = [
    name for i in range(1, 8) for name in (f"m{i}", f"m{i}cx{i}", f"m{i}cy{i}", f"m{i}cz{i}")
]


class GravityIdentificationError(GeograspError):
    """Torque data or a parameter file that cannot be used (the message says why)."""


def read_torques(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(Q (m, 7) rad, TAU (m, 7) N m) from TORQUES.csv (header q1..q7, tau1..tau7)."""
    arr = read_columns(path, TORQUE_COLUMNS, GravityIdentificationError)
    return arr[:, :N_JOINTS], arr[:, N_JOINTS:]


def write_torques(path: Path, Q: np.ndarray, TAU: np.ndarray) -> None:
    formats = ["{:.9f}"] * N_JOINTS + ["{:.6f}"] * N_JOINTS
    write_columns(path, TORQUE_COLUMNS, np.hstack([Q, TAU]), formats)


@dataclass
class GravityModel(YamlModel):
    """The GRAVITY.yaml schema: gravity in the base frame and per link.

    Mass, first moment in frame i.
    """

    file_error = GravityIdentificationError
    file_kind = "gravity model"

    gravity: np.ndarray  # (3,) m/s^2
    phi: np.ndarray  # (28,) [m_i, m_i c_i]

    def to_dict(self) -> dict:
        return {
            "gravity": [float(v) for v in self.gravity],
            "links": [
                {
                    "mass": float(self.phi[4 * i]),
                    "first_moment": [float(v) for v in self.phi[4 * i + 1:4 * i + 4]],
                }
                for i in range(N_JOINTS)
            ],
        }

    @classmethod
    def from_dict(cls, data, where: str = "gravity model") -> "GravityModel":
        """Return the model of a GRAVITY.yaml's contents; ``where`` names it in errors."""
        try:
            gravity = np.array(data["gravity"], dtype=float).reshape(3)
            links = data["links"]
            if len(links) != N_JOINTS:
                raise ValueError(f"links must have {N_JOINTS} entries")
            phi = np.concatenate(
                [
                    [float(link["mass"])] + [float(v) for v in link["first_moment"]]
                    for link in links
                ]
            )
            if phi.shape != (MASS_PARAMETERS,):
                raise ValueError("each first_moment needs 3 values")
        except (KeyError, TypeError, ValueError) as exc:
            raise GravityIdentificationError(
                f"{where}: not a GRAVITY.yaml (gravity: [3], links: {N_JOINTS} x "
                f"{{mass, first_moment: [3]}}): {exc}"
            ) from exc
        if not (np.all(np.isfinite(gravity)) and np.all(np.isfinite(phi))):
            raise GravityIdentificationError(f"{where}: NaN or inf")
        return cls(gravity, phi)

    def torques(self, q, arm: ArmModel) -> np.ndarray:
        """Return the static gravity torques at q, in N m, with these parameters."""
        return gravity_regressor(q, arm, self.gravity) @ self.phi


@dataclass
class GravityReport:
    model: GravityModel
    rank: int
    combinations: list[str]  # the identifiable base-parameter combinations, with their values
    residual_rms_prior: float  # N m, configured model
    residual_rms: float  # N m, identified
    holdout_rms_prior: float
    holdout_rms: float
    rows: int

    def to_dict(self) -> dict:
        return {
            "rank": self.rank,
            "parameters": MASS_PARAMETERS,
            "residual_rms_Nm": {"prior": self.residual_rms_prior, "identified": self.residual_rms},
            "holdout_rms_Nm": {"prior": self.holdout_rms_prior, "identified": self.holdout_rms},
            "rows": self.rows,
            "identifiable_combinations": self.combinations,
        }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else math.nan


def identify_gravity(
    Q: np.ndarray,
    TAU: np.ndarray,
    arm: ArmModel,
    gravity=GRAVITY,
    prior: np.ndarray | None = None,
    holdout: float = 0.2,
    seed: int = 0,
    rel_tol: float = 1e-8,
) -> GravityReport:
    """Identify Phi from static poses Q (m, 7) and holding torques TAU (m, 7)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    TAU = np.atleast_2d(np.asarray(TAU, dtype=float))
    if Q.shape[1:] != (N_JOINTS,) or TAU.shape != Q.shape:
        raise GravityIdentificationError(
            f"need (m, 7) positions and torques, got {Q.shape} and {TAU.shape}"
        )
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(TAU))):
        raise GravityIdentificationError("the data contain NaN or inf")
    if not 0.0 <= holdout < 1.0:
        raise GravityIdentificationError(f"holdout must be in [0, 1), got {holdout}")
    prior = mass_parameter_vector(arm) if prior is None else np.asarray(prior, dtype=float)
    order = np.random.default_rng(seed).permutation(len(Q))
    n_hold = int(round(holdout * len(Q)))
    hold, train = order[:n_hold], order[n_hold:]

    def stack(idx):
        if len(idx) == 0:
            return np.zeros((0, MASS_PARAMETERS)), np.zeros(0)
        return (np.vstack([gravity_regressor(Q[i], arm, gravity) for i in idx]), TAU[idx].ravel())

    K, tau = stack(train)
    Kh, tauh = stack(hold)
    # the rank a well-spread data set reaches: compare, to catch degenerate poses
    ref_rng = np.random.default_rng(1)
    K_ref = np.vstack(
        [gravity_regressor(ref_rng.uniform(arm.lower, arm.upper), arm, gravity) for _ in range(40)]
    )
    s_ref = np.linalg.svd(K_ref, compute_uv=False)
    expected = int(np.sum(s_ref > rel_tol * s_ref[0]))
    if K.shape[0] < expected:
        raise GravityIdentificationError(
            f"{len(train)} training poses give {K.shape[0]} equations for {expected} "
            f"identifiable combinations: need at least {math.ceil(expected / N_JOINTS) + 1} poses"
        )
    U, s, Vt = np.linalg.svd(K, full_matrices=False)
    rank = int(np.sum(s > rel_tol * s[0]))
    if rank < expected:
        raise GravityIdentificationError(
            f"degenerate poses: the data identify {rank} combinations where well-spread "
            f"poses identify {expected}; vary the joints more"
        )
    r = tau - K @ prior
    delta = Vt[:rank].T @ ((U[:, :rank].T @ r) / s[:rank])
    phi = prior + delta
    # base parameters: column-pivoted QR picks independent columns; the rest are absorbed into them
    from scipy.linalg import qr  # here: scipy.linalg is half a second of the simulator's start

    _, R, piv = qr(K, mode="economic", pivoting=True)
    indep, dep = piv[:rank], piv[rank:]
    beta = np.linalg.solve(R[:rank, :rank], R[:rank, rank:]) if len(dep) else np.zeros((rank, 0))
    combinations = []
    for k, j in enumerate(indep):
        terms = [PARAMETER_NAMES[j]]
        value = phi[j]
        for i, jd in enumerate(dep):
            if abs(beta[k, i]) > 1e-9:
                terms.append(f"{beta[k, i]:+.4g} {PARAMETER_NAMES[jd]}")
                value += beta[k, i] * phi[jd]
        combinations.append(f"{' '.join(terms)} = {value:.5g}")
    return GravityReport(
        GravityModel(np.asarray(gravity, dtype=float), phi),
        rank,
        combinations,
        _rms(r),
        _rms(tau - K @ phi),
        _rms(tauh - Kh @ prior),
        _rms(tauh - Kh @ phi),
        len(Q),
    )
