"""Open-loop kinematic calibration of the arm from marker positions (thesis 3.2), without ROS.

Model: the marker on the hand, seen in the OPTOTRAK frame, is p = T_base A_1 ... A_7 tool with
T_base = Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll), A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) and
theta_i = gain_i c_i + offset_i from the raw joint readings c_i (encoder counts for joints 1-5 with
the known K = pi/100000 rad/count; RVDT readings for joints 6-7 with unknown gains). Units: m, rad.

Method (3.2.2-3.2.4): a rigid registration of the base frame first (Kabsch, on the nominal arm's
marker positions), so that iterations start near the answer even when the base is far from its
nominal pose (the thesis's warning); then iterative linearised least squares with the screw-based
Jacobian (3.58-3.61, 3.65, 3.66): d p / d offset_j = z_{j-1} x (p - o_{j-1}), d p / d d_j =
z_{j-1}, d p / d a_j = x_j, d p / d alpha_j = x_j x (p - o_j), d p / d gain_j = c_j z_{j-1} x (p -
o_{j-1}), the base by its three rotation axes and translation, the tool by R_07; column scaling
(3.63); Levenberg-Marquardt damping; and a truncated SVD, so parameter combinations the data cannot
identify (joint 1's offset with the base yaw, d_1 with the base height, the last joint's parameters
with the tool, ...) stay at their nominal values and are reported instead of drifting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import rotations
from .arm_model import N_JOINTS, ArmModel
from .errors import GeograspError
from .numeric_csv import read_columns, write_columns
from .yaml_model import YamlModel

MEASUREMENT_COLUMNS = [f"c{i}" for i in range(1, 8)] + ["mx", "my", "mz"]


class CalibrationError(GeograspError):
    """Data or parameters that cannot give a calibration (the message says why)."""


def _rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _rpy_from_rotation(R: np.ndarray) -> np.ndarray:
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    return np.array([math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])])


@dataclass
class KinematicParameters(YamlModel):
    """Everything the marker prediction depends on (the CALIB.yaml schema)."""

    file_error = CalibrationError
    file_kind = "calibration"

    base_xyz: np.ndarray  # m, robot base origin in the OPTOTRAK frame
    base_rpy: np.ndarray  # rad
    gain: np.ndarray  # (7,) rad/count
    offset: np.ndarray  # (7,) rad
    d: np.ndarray  # (7,) m
    a: np.ndarray  # (7,) m
    alpha: np.ndarray  # (7,) rad
    tool: np.ndarray  # (3,) m, marker position in frame 7

    GROUPS = ("base_xyz", "base_rpy", "gain", "offset", "d", "a", "alpha", "tool")

    # ---------------------------------------------------------------- vector form
    def vector(self) -> np.ndarray:
        return np.concatenate([np.asarray(getattr(self, g), dtype=float) for g in self.GROUPS])

    @classmethod
    def from_vector(cls, x: np.ndarray) -> "KinematicParameters":
        x = np.asarray(x, dtype=float)
        return cls(
            x[0:3].copy(),
            x[3:6].copy(),
            x[6:13].copy(),
            x[13:20].copy(),
            x[20:27].copy(),
            x[27:34].copy(),
            x[34:41].copy(),
            x[41:44].copy(),
        )

    @staticmethod
    def names() -> list[str]:
        out = [f"base.{k}" for k in ("x", "y", "z")] + [
            f"base.{k}" for k in ("roll", "pitch", "yaw")
        ]
        for group in ("gain", "offset", "d", "a", "alpha"):
            out += [f"joint{i}.{group}" for i in range(1, 8)]
        return out + [f"tool.{k}" for k in ("x", "y", "z")]

    # ---------------------------------------------------------------- YAML
    def to_dict(self) -> dict:
        return {
            "base": {
                "xyz": [float(v) for v in self.base_xyz],
                "rpy": [float(v) for v in self.base_rpy],
            },
            "joints": [
                {
                    "gain": float(self.gain[i]),
                    "offset": float(self.offset[i]),
                    "d": float(self.d[i]),
                    "a": float(self.a[i]),
                    "alpha": float(self.alpha[i]),
                }
                for i in range(N_JOINTS)
            ],
            "tool": {"xyz": [float(v) for v in self.tool]},
        }

    @classmethod
    def from_dict(cls, data, where: str = "calibration") -> "KinematicParameters":
        def vec(value, name, n):
            try:
                out = np.array(value, dtype=float).reshape(n)
            except (TypeError, ValueError) as exc:
                raise CalibrationError(
                    f"{where}: {name} must be {n} numbers, got {value!r}"
                ) from exc
            if not np.all(np.isfinite(out)):
                raise CalibrationError(f"{where}: {name} must be finite, got {value!r}")
            return out

        if not isinstance(data, dict):
            raise CalibrationError(f"{where}: expected a mapping with base, joints and tool")
        try:
            base, joints, tool = data["base"], data["joints"], data["tool"]
        except KeyError as exc:
            raise CalibrationError(f"{where}: missing key {exc}") from exc
        if (
            not isinstance(joints, list)
            or len(joints) != N_JOINTS
            or not all(isinstance(j, dict) for j in joints)
        ):
            raise CalibrationError(
                f"{where}: joints must be a list of 7 mappings {{gain, offset, d, a, alpha}}"
            )
        cols = {}
        for key in ("gain", "offset", "d", "a", "alpha"):
            try:
                cols[key] = vec([j[key] for j in joints], f"joints[].{key}", 7)
            except KeyError as exc:
                raise CalibrationError(f"{where}: a joint lacks {exc}") from exc
        if not isinstance(base, dict) or not isinstance(tool, dict):
            raise CalibrationError(f"{where}: base and tool must be mappings")
        return cls(
            vec(base.get("xyz"), "base.xyz", 3),
            vec(base.get("rpy"), "base.rpy", 3),
            cols["gain"],
            cols["offset"],
            cols["d"],
            cols["a"],
            cols["alpha"],
            vec(tool.get("xyz"), "tool.xyz", 3),
        )

    # ---------------------------------------------------------------- model
    def base_transform(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = _rotation_rpy(*self.base_rpy)
        T[:3, 3] = self.base_xyz
        return T

    def _frames(self, C: np.ndarray, base: tuple[np.ndarray, np.ndarray] | None = None):
        """Per row: world rotation and origin of frames 0..7, shape (m, 8, 3, 3) and (m, 8, 3).

        ``base``: (R, t) of the base in the OPTOTRAK frame instead of ``base_rpy``/``base_xyz``.
        """
        C = np.atleast_2d(np.asarray(C, dtype=float))
        m = len(C)
        R = np.empty((m, 8, 3, 3))
        o = np.empty((m, 8, 3))
        if base is None:
            T0 = self.base_transform()
            base = (T0[:3, :3], T0[:3, 3])
        R[:, 0] = base[0]
        o[:, 0] = base[1]
        theta = C * self.gain + self.offset
        for i in range(N_JOINTS):
            ct, st = np.cos(theta[:, i]), np.sin(theta[:, i])
            ca, sa = math.cos(self.alpha[i]), math.sin(self.alpha[i])
            A = np.zeros((m, 3, 3))
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2] = ct, -st * ca, st * sa
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = st, ct * ca, -ct * sa
            A[:, 2, 1], A[:, 2, 2] = sa, ca
            p = np.stack([self.a[i] * ct, self.a[i] * st, np.full(m, self.d[i])], axis=1)
            R[:, i + 1] = R[:, i] @ A
            o[:, i + 1] = o[:, i] + np.einsum("mij,mj->mi", R[:, i], p)
        return R, o

    def marker_positions(self, C: np.ndarray, base=None) -> np.ndarray:
        """Predict marker positions (m, 3) for raw joint readings C (m, 7).

        ``base``: (R, t) of the base instead of the stored pose (see :meth:`_frames`).
        """
        R, o = self._frames(C, base)
        return o[:, 7] + R[:, 7] @ self.tool

    def joint_angles(self, C: np.ndarray) -> np.ndarray:
        return np.atleast_2d(np.asarray(C, dtype=float)) * self.gain + self.offset

    def jacobian(self, C: np.ndarray, base=None) -> np.ndarray:
        """Screw-based Jacobian (3m, 44) of the stacked marker positions.

        With ``base`` (R, t) the frames use that base pose; columns 3-5 stay those of ``base_rpy``.
        """
        C = np.atleast_2d(np.asarray(C, dtype=float))
        R, o = self._frames(C, base)
        m = len(C)
        p = o[:, 7] + R[:, 7] @ self.tool
        J = np.zeros((m, 3, 44))
        J[:, :, 0:3] = np.eye(3)
        # base rotation: R = Rz(yaw) Ry(pitch) Rx(roll); axes in the OPTOTRAK frame
        roll, pitch, yaw = self.base_rpy
        z_w = np.array([0.0, 0.0, 1.0])
        y_w = _rotation_rpy(0.0, 0.0, yaw) @ np.array([0.0, 1.0, 0.0])
        x_w = _rotation_rpy(0.0, pitch, yaw) @ np.array([1.0, 0.0, 0.0])
        r0 = p - o[:, 0]
        J[:, :, 3] = np.cross(x_w, r0)
        J[:, :, 4] = np.cross(y_w, r0)
        J[:, :, 5] = np.cross(z_w, r0)
        for j in range(N_JOINTS):
            z_prev = R[:, j, :, 2]
            x_j = R[:, j + 1, :, 0]
            screw = np.cross(z_prev, p - o[:, j])
            J[:, :, 6 + j] = screw * C[:, j:j + 1]  # gain (3.65)
            J[:, :, 13 + j] = screw  # offset (3.66, 3.59)
            J[:, :, 20 + j] = z_prev  # d (3.60)
            J[:, :, 27 + j] = x_j  # a (3.60)
            J[:, :, 34 + j] = np.cross(x_j, p - o[:, j + 1])  # alpha (3.59)
        J[:, :, 41:44] = R[:, 7]
        return J.reshape(3 * m, 44)


def nominal_parameters(arm: ArmModel, tool=(0.0, 0.0, 0.0)) -> KinematicParameters:
    """Return the thesis DH table, identity base, zero offsets and the configured sensor gains."""
    gains = arm.sensor_gain.copy()
    return KinematicParameters(
        np.zeros(3),
        np.zeros(3),
        gains,
        np.zeros(N_JOINTS),
        arm.d.copy(),
        arm.a.copy(),
        arm.alpha.copy(),
        np.asarray(tool, dtype=float),
    )


def free_parameter_mask() -> np.ndarray:
    """Return True for the parameters calibration estimates.

    All but the known encoder gains of joints 1-5.
    """
    mask = np.ones(44, dtype=bool)
    mask[6:11] = False
    return mask


# -------------------------------------------------------------------- files
def read_measurements(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(C (m, 7) raw joint readings, M (m, 3) marker positions in m) from MEAS.csv."""
    arr = read_columns(path, MEASUREMENT_COLUMNS, CalibrationError)
    return arr[:, :7], arr[:, 7:]


def write_measurements(path: Path, C: np.ndarray, M: np.ndarray) -> None:
    write_columns(path, MEASUREMENT_COLUMNS, np.hstack([C, M]), ["{}"] * 7 + ["{:.7f}"] * 3)


# -------------------------------------------------------------------- calibration
MARKER_NOISE = 1e-4  # m per axis: the OPTOTRAK's noise, the default noise of the fit's data


def noise_floor(marker_noise: float) -> float:
    """Return the marker RMS (m, 3D distance) that noise of ``marker_noise`` m per axis gives."""
    return math.sqrt(3.0) * marker_noise


@dataclass
class CalibrationReport:
    parameters: KinematicParameters
    rms_nominal: float  # m, training rows, nominal parameters as given
    rms_registered: float  # m, after registering the base and the marker only
    rms_calibrated: float  # m, every training row
    holdout_rms_nominal: float  # m (NaN without a hold-out)
    holdout_rms_registered: float
    holdout_rms_calibrated: float
    rank: int  # identifiable parameter combinations
    free_parameters: int
    identifiable: list[str]  # parameters the data fix individually
    confounded: list[list[str]]  # per direction the data cannot see: the parameters it mixes
    #                                    (each such direction stays at the nominal values)
    iterations: int  # Jacobian evaluations, over every stage and start
    training_rows: int
    holdout_rows: int
    singular_values: list[float] = field(default_factory=list)
    marker_noise: float = MARKER_NOISE  # m per axis the fit assumed
    converged: bool = True  # inlier RMS within ``converged_factor`` noise floors
    converged_factor: float = 3.0
    rms_inliers: float = math.nan  # m, training rows that are not outliers
    holdout_rms_inliers: float = math.nan
    sigma_estimate: float = math.nan  # m per axis, robust (MAD) estimate from the residuals
    outlier_rows: list[int] = field(default_factory=list)  # rows of the data, down-weighted
    outlier_residuals: list[float] = field(default_factory=list)  # m, their residual distances
    starts: int = 1  # starts of the multi-start fit that were run
    condition_number: float = math.nan  # scaled Jacobian of the estimated parameters
    time_s: float = 0.0

    @property
    def noise_floor(self) -> float:
        return noise_floor(self.marker_noise)

    def to_dict(self) -> dict:
        return {
            "converged": self.converged,
            "rms_m": {
                "nominal": self.rms_nominal,
                "registered": self.rms_registered,
                "calibrated": self.rms_calibrated,
                "calibrated_inliers": self.rms_inliers,
            },
            "holdout_rms_m": {
                "nominal": self.holdout_rms_nominal,
                "registered": self.holdout_rms_registered,
                "calibrated": self.holdout_rms_calibrated,
                "calibrated_inliers": self.holdout_rms_inliers,
            },
            "noise": {
                "marker_noise_m": self.marker_noise,
                "noise_floor_rms_m": self.noise_floor,
                "converged_below_rms_m": self.converged_factor * self.noise_floor,
                "sigma_estimate_m": self.sigma_estimate,
            },
            "outliers": [
                {"row": int(r), "residual_m": float(e)}
                for r, e in zip(self.outlier_rows, self.outlier_residuals)
            ],
            "rows": {"training": self.training_rows, "holdout": self.holdout_rows},
            "identifiable_rank": self.rank,
            "free_parameters": self.free_parameters,
            "not_individually_identifiable": self.unidentifiable,
            "unobservable_directions": self.confounded,
            "condition_number": self.condition_number,
            "iterations": self.iterations,
            "starts": self.starts,
            "time_s": self.time_s,
        }

    @property
    def unidentifiable(self) -> list[str]:
        names = [n for n, f in zip(KinematicParameters.names(), free_parameter_mask()) if f]
        return [n for n in names if n not in self.identifiable]


def _rms(residual: np.ndarray) -> float:
    return (
        float(np.sqrt(np.mean(np.sum(residual.reshape(-1, 3) ** 2, axis=1))))
        if residual.size
        else math.nan
    )


def _kabsch(P: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (R, t) minimising sum |R P_i + t - M_i|^2 (a proper rotation)."""
    pc, mc = P.mean(axis=0), M.mean(axis=0)
    U, _, Vt = np.linalg.svd((P - pc).T @ (M - mc))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, mc - R @ pc


def register_base(
    params: KinematicParameters, C: np.ndarray, M: np.ndarray
) -> KinematicParameters:
    """Return ``params`` with the base pose that maps its markers best onto the measured ones.

    Kabsch, on every row.
    """
    R, t = _kabsch(params.marker_positions(C, base=(np.eye(3), np.zeros(3))), M)
    out = KinematicParameters.from_vector(params.vector())
    out.base_rpy = _rpy_from_rotation(R)
    out.base_xyz = t
    return out


def register_base_and_tool(
    params: KinematicParameters,
    C: np.ndarray,
    M: np.ndarray,
    iterations: int = 100,
    tolerance: float = 1e-10,
) -> KinematicParameters:
    """Return ``params`` with the base pose and the marker position fitted, the joints kept.

    Alternates the two closed forms: the base by Kabsch for the current marker position, then
    the marker position (frame 7) by linear least squares for the current base, until the marker
    moves less than ``tolerance`` m. It needs no guess of the base, and a marker far from the
    nominal one only costs iterations: the start of every fit.
    """
    out = KinematicParameters.from_vector(params.vector())
    for _ in range(iterations):
        out = register_base(out, C, M)
        R, o = out._frames(C)
        tool, *_ = np.linalg.lstsq(R[:, 7].reshape(-1, 3), (M - o[:, 7]).ravel(), rcond=None)
        moved = float(np.linalg.norm(tool - out.tool))
        out.tool = tool
        if moved < tolerance:
            break
    return register_base(out, C, M)


def _identifiability(Js: np.ndarray, names: list[str], rel_tol: float):
    _, s, Vt = np.linalg.svd(Js, full_matrices=False)
    rank = int(np.sum(s > rel_tol * s[0]))
    null = Vt[rank:]
    identifiable, groups = [], []
    in_row_space = np.sum(Vt[:rank] ** 2, axis=0)
    for j, name in enumerate(names):
        if in_row_space[j] > 0.99:
            identifiable.append(name)
    for v in null:
        members = [names[j] for j in np.argsort(-np.abs(v)) if abs(v[j]) > 0.15]
        groups.append(members)
    return rank, identifiable, groups, s


def reference_rank(
    nominal: KinematicParameters, rows: int = 60, seed: int = 0, rel_tol: float = 1e-7
) -> int:
    """Return the rank of the scaled Jacobian on well-spread random configurations.

    Any joint angles will do: the rank is generic. It is what good data identifies.
    """
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-math.pi, math.pi, size=(rows, 7))
    C = (theta - nominal.offset) / nominal.gain
    J = nominal.jacobian(C)[:, free_parameter_mask()]
    norms = np.linalg.norm(J, axis=0)
    Js = J / np.where(norms > 0, norms, 1.0)
    s = np.linalg.svd(Js, compute_uv=False)
    return int(np.sum(s > rel_tol * s[0]))


# Preferred order of the estimated parameters (indices into KinematicParameters.vector()): where
# the data see only a combination, the earlier one is estimated and the later one kept at its
# start value (joint 1's offset and d_1 are the base's, the last joint's offset and lengths the
# marker's).
_PREFERENCE = (
    [41, 42, 43, 11, 12]
    + [13 + j for j in range(1, 7)]
    + [20 + j for j in range(1, 7)]
    + [27 + j for j in range(N_JOINTS)]
    + [34 + j for j in range(N_JOINTS)]
    + [13, 20]
)


class _LocalProblem:
    """Marker residuals over the base (a local rotation vector and translation) and ``columns``.

    The base is R = R0 exp(w), t = t0 + R0 v about the start's base (R0, t0): no Euler-angle
    singularity, whatever the tracker's orientation relative to the robot.
    """

    def __init__(self, start: KinematicParameters, columns: list[int], C, M) -> None:
        T0 = start.base_transform()
        self.R0, self.t0 = T0[:3, :3], T0[:3, 3]
        self.start, self.columns, self.C, self.M = start, columns, C, M

    def y0(self) -> np.ndarray:
        return np.concatenate([np.zeros(6), self.start.vector()[self.columns]])

    def _base(self, y):
        return self.R0 @ rotations.exp(y[:3]), self.t0 + self.R0 @ y[3:6]

    def parameters(self, y) -> KinematicParameters:
        x = self.start.vector()
        x[self.columns] = y[6:]
        out = KinematicParameters.from_vector(x)
        R, t = self._base(y)
        out.base_rpy, out.base_xyz = _rpy_from_rotation(R), t
        return out

    def _joints(self, y) -> KinematicParameters:
        x = self.start.vector()
        x[self.columns] = y[6:]
        return KinematicParameters.from_vector(x)

    def residual(self, y) -> np.ndarray:
        return (self.M - self._joints(y).marker_positions(self.C, base=self._base(y))).ravel()

    def jacobian(self, y) -> np.ndarray:
        p = self._joints(y)
        R, t = self._base(y)
        J44 = p.jacobian(self.C, base=(R, t))
        m = len(self.C)
        P = p.marker_positions(self.C, base=(R, t))
        local = (P - t) @ R  # marker positions in the base frame (rows)
        Jr = rotations.right_jacobian(y[:3])
        Jw = -np.einsum("ij,mjk,kl->mil", R, np.array([rotations.skew(v) for v in local]), Jr)
        J = np.empty((m, 3, 6 + len(self.columns)))
        J[:, :, :3] = Jw
        J[:, :, 3:6] = self.R0
        J[:, :, 6:] = J44.reshape(m, 3, 44)[:, :, self.columns]
        return -J.reshape(3 * m, -1)


def _estimated_columns(start: KinematicParameters, C, rel_tol: float) -> list[int]:
    """Return the parameters the data identify, in :data:`_PREFERENCE` order, each independent.

    Greedy: a column of the scaled Jacobian joins when it adds a direction the base and the
    columns already chosen do not span (relative norm of its remainder above ``rel_tol``).
    """
    candidates = list(_PREFERENCE)
    problem = _LocalProblem(start, candidates, C, np.zeros((len(C), 3)))
    J = problem.jacobian(problem.y0())  # the base's 6 local columns, then the candidates'
    Q, _ = np.linalg.qr(J[:, :6] / np.linalg.norm(J[:, :6], axis=0))
    columns = []
    for k, j in enumerate(candidates):
        c = J[:, 6 + k]
        norm = np.linalg.norm(c)
        if norm == 0.0:
            continue
        c = c / norm
        rest = c - Q @ (Q.T @ c)
        rest -= Q @ (Q.T @ rest)  # re-orthogonalise
        size = float(np.linalg.norm(rest))
        if size > rel_tol:
            columns.append(j)
            Q = np.column_stack([Q, rest / size])
    return columns


def _robust_sigma(residual: np.ndarray, parameters: int = 0) -> float:
    """Return the MAD estimate of the per-axis noise (m) of stacked residuals.

    ``parameters``: how many the fit estimated; the residuals' spread is corrected for them.
    """
    n = residual.size
    dof = math.sqrt(n / (n - parameters)) if n > parameters else 1.0
    return float(1.4826 * np.median(np.abs(residual - np.median(residual))) * dof)


def _fit_from(
    start: KinematicParameters,
    Ct: np.ndarray,
    Mt: np.ndarray,
    marker_noise: float,
    rel_tol: float,
    max_evaluations: int,
):
    """Fit one start: base and marker registration, then two robust least-squares stages.

    Returns (parameters, registered, sigma, Jacobian evaluations). Stage 1 (soft L1, scale
    1 mm) brings the fit from the registration into the noise; stage 2 (Huber, scale 1.345
    sigma of the robust noise estimate) is the final fit, where a glitched reading weighs
    like a few good ones instead of pulling the arm towards it.
    """
    from scipy.optimize import least_squares

    registered = register_base_and_tool(start, Ct, Mt)
    params, evaluations = registered, 0
    sigma = marker_noise
    for loss in ("soft_l1", "huber"):
        scale = max(1e-3, 10.0 * marker_noise) if loss == "soft_l1" else 1.345 * sigma
        problem = _LocalProblem(params, _estimated_columns(params, Ct, rel_tol), Ct, Mt)
        result = least_squares(
            problem.residual,
            problem.y0(),
            jac=problem.jacobian,
            method="trf",
            x_scale="jac",
            loss=loss,
            f_scale=scale,
            max_nfev=max_evaluations,
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-12,
        )
        params = problem.parameters(result.x)
        evaluations += int(result.njev or 0)
        sigma = max(_robust_sigma(problem.residual(result.x), len(result.x)), 0.25 * marker_noise)
    return params, registered, sigma, evaluations


def _perturbed_start(
    nominal: KinematicParameters, rng: np.random.Generator, offset: float, gain: float, tool: float
) -> KinematicParameters:
    """Return ``nominal`` with random joint offsets, RVDT gains and marker position."""
    out = KinematicParameters.from_vector(nominal.vector())
    out.offset = nominal.offset + rng.uniform(-offset, offset, 7)
    out.gain = nominal.gain.copy()
    out.gain[5:] *= 1.0 + rng.uniform(-gain, gain, 2)
    direction = rng.normal(size=3)
    out.tool = nominal.tool + direction / np.linalg.norm(direction) * tool * rng.uniform() ** (
        1 / 3
    )
    return out


def _checked_data(C, M, holdout: float, marker_noise: float, max_starts: int):
    """Return the readings C (m, 7) and markers M (m, 3) as arrays; CalibrationError if unfit."""
    C = np.atleast_2d(np.asarray(C, dtype=float))
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if C.shape[1:] != (N_JOINTS,) or M.shape[1:] != (3,) or len(C) != len(M):
        raise CalibrationError(
            f"need (m, 7) readings and (m, 3) markers, got {C.shape} and {M.shape}"
        )
    if not (np.all(np.isfinite(C)) and np.all(np.isfinite(M))):
        raise CalibrationError("the data contain NaN or inf")
    if not 0.0 <= holdout < 1.0:
        raise CalibrationError(f"holdout must be in [0, 1), got {holdout}")
    if not (math.isfinite(marker_noise) and marker_noise > 0):
        raise CalibrationError(f"marker_noise must be a positive number of m, got {marker_noise}")
    if max_starts < 1:
        raise CalibrationError(f"max_starts must be at least 1, got {max_starts}")
    return C, M


def _split(C, nominal, holdout: float, rng, mask, names, rel_tol: float):
    """Return the training and hold-out rows (sorted indices), drawn by ``rng``.

    CalibrationError when the training poses cannot fix the parameters: too few rows, a joint
    that hardly moves, or fewer identified combinations than well-spread poses give.
    """
    order = rng.permutation(len(C))
    n_hold = int(round(holdout * len(C)))
    hold, train = np.sort(order[:n_hold]), np.sort(order[n_hold:])
    min_rows = reference_rank(nominal) // 3 + 2
    if len(train) < min_rows:
        raise CalibrationError(
            f"{len(train)} training rows (of {len(C)}, hold-out {holdout:g}) cannot fix the "
            f"parameters: need at least {min_rows} (3 equations per row)"
        )
    still = [
        k + 1
        for k in range(N_JOINTS)
        if np.ptp(C[train, k]) * abs(nominal.gain[k]) < math.radians(1.0)
    ]
    if still:
        raise CalibrationError(
            f"degenerate poses: joint(s) {still} move less than 1 deg over the data, so their "
            "offsets and gains cannot be told from the other parameters"
        )
    expected = reference_rank(nominal, rel_tol=rel_tol)
    J = nominal.jacobian(C[train])[:, mask]
    norms = np.linalg.norm(J, axis=0)
    rank, *_ = _identifiability(J / np.where(norms > 0, norms, 1.0), names, rel_tol)
    if rank < expected:
        raise CalibrationError(
            f"degenerate poses: the data identify {rank} parameter combinations where "
            f"well-spread poses identify {expected}; spread the configurations"
        )
    return train, hold


def _residual(p: KinematicParameters, Cx, Mx) -> np.ndarray:
    """Return the markers' residuals (m, n x 3) of parameters ``p`` on readings ``Cx``."""
    return (Mx - p.marker_positions(Cx)).reshape(-1, 3) if len(Cx) else np.zeros((0, 3))


def _inlier_rms(p: KinematicParameters, Cx, Mx, sigma: float, outlier_sigmas: float):
    """Return the RMS (m) of the inlier rows and the inlier mask (within outlier_sigmas sigma)."""
    r = _residual(p, Cx, Mx)
    inlier = np.max(np.abs(r), axis=1) <= outlier_sigmas * sigma
    return _rms(r[inlier]), inlier


@dataclass
class _MultiStartFit:
    """The best of a multi-start fit: its inlier RMS (m), parameters and sigma (m)."""

    score: float
    params: KinematicParameters
    sigma: float
    registered_first: KinematicParameters  # the first start's registration (base frame only)
    starts: int
    evaluations: int


def _multi_start(
    nominal,
    Ct,
    Mt,
    rng,
    threshold: float,
    max_starts: int,
    *,
    outlier_sigmas: float,
    marker_noise: float,
    rel_tol: float,
    max_evaluations: int,
) -> _MultiStartFit:
    """Fit from the nominal, then from perturbed starts, until one's inlier RMS <= threshold.

    Perturbed starts: joint offsets within 5 deg, RVDT gains within 10 % and the marker within
    0.15 m of the nominal, drawn by ``rng``. Returns the best fit.
    """
    best = None
    evaluations = 0
    registered_first = None
    for k in range(max_starts):
        start = (
            nominal
            if k == 0
            else _perturbed_start(nominal, rng, math.radians(5.0), 0.10, 0.15)
        )
        params, registered, sigma, used = _fit_from(
            start, Ct, Mt, marker_noise, rel_tol, max_evaluations
        )
        evaluations += used
        if registered_first is None:
            registered_first = registered
        score, _ = _inlier_rms(params, Ct, Mt, max(sigma, marker_noise), outlier_sigmas)
        if best is None or score < best[0]:
            best = (score, params, sigma)
        if score <= threshold:
            break
    return _MultiStartFit(*best, registered_first, k + 1, evaluations)


def _identifiability_at(params, Ct, Mt, mask, names, rel_tol: float):
    """Return what the training poses identify at ``params``.

    (rank, identifiable names, confounded groups, singular values of the free parameters'
    normalised Jacobian, condition number of the estimated columns').
    """
    J = params.jacobian(Ct)[:, mask]
    norms = np.linalg.norm(J, axis=0)
    rank, identifiable, groups, s = _identifiability(
        J / np.where(norms > 0, norms, 1.0), names, rel_tol
    )
    local = _LocalProblem(params, _estimated_columns(params, Ct, rel_tol), Ct, Mt)
    Je = local.jacobian(local.y0())
    se = np.linalg.svd(Je / np.linalg.norm(Je, axis=0), compute_uv=False)
    return rank, identifiable, groups, s, float(se[0] / se[-1])


def calibrate(
    C: np.ndarray,
    M: np.ndarray,
    nominal: KinematicParameters,
    holdout: float = 0.2,
    seed: int = 0,
    marker_noise: float = MARKER_NOISE,
    max_starts: int = 8,
    converged_factor: float = 3.0,
    outlier_sigmas: float = 5.0,
    max_evaluations: int = 300,
    rel_tol: float = 1e-7,
) -> CalibrationReport:
    """Calibrate from readings C (m, 7) and marker positions M (m, 3).

    ``holdout``: the fraction of rows kept out of the fit to measure the accuracy on unseen poses.
    ``marker_noise``: the tracker's noise (m per axis); the fit has converged when the RMS of its
    inlier rows is within ``converged_factor`` noise floors (sqrt(3) ``marker_noise``).
    ``max_starts``: starts of the multi-start fit: the nominal first, then starts with joint
    offsets within 5 deg, RVDT gains within 10 % and the marker within 0.15 m of the nominal,
    tried until one converges. A row with a coordinate beyond ``outlier_sigmas`` robust sigmas
    is an outlier: reported, and down-weighted by the Huber loss.
    """
    import time as _time

    began = _time.perf_counter()
    C, M = _checked_data(C, M, holdout, marker_noise, max_starts)
    mask = free_parameter_mask()
    names = [n for n, f in zip(KinematicParameters.names(), mask) if f]
    rng = np.random.default_rng(seed)
    train, hold = _split(C, nominal, holdout, rng, mask, names, rel_tol)
    Ct, Mt, Ch, Mh = C[train], M[train], C[hold], M[hold]
    threshold = converged_factor * noise_floor(marker_noise)
    fit = _multi_start(
        nominal, Ct, Mt, rng, threshold, max_starts, outlier_sigmas=outlier_sigmas,
        marker_noise=marker_noise, rel_tol=rel_tol, max_evaluations=max_evaluations,
    )
    score, params, sigma = fit.score, fit.params, fit.sigma
    registered_first, starts, evaluations = fit.registered_first, fit.starts, fit.evaluations
    _, inlier = _inlier_rms(params, Ct, Mt, max(sigma, marker_noise), outlier_sigmas)
    r_train = _residual(params, Ct, Mt)
    r_hold = _residual(params, Ch, Mh)
    hold_inlier = np.max(np.abs(r_hold), axis=1) <= outlier_sigmas * max(sigma, marker_noise)
    outliers = sorted(
        [(int(train[i]), float(np.linalg.norm(r_train[i]))) for i in np.flatnonzero(~inlier)]
        + [(int(hold[i]), float(np.linalg.norm(r_hold[i]))) for i in np.flatnonzero(~hold_inlier)]
    )
    rank, identifiable, groups, s, condition = _identifiability_at(
        params, Ct, Mt, mask, names, rel_tol
    )
    return CalibrationReport(
        parameters=params,
        rms_nominal=_rms(_residual(nominal, Ct, Mt)),
        rms_registered=_rms(_residual(registered_first, Ct, Mt)),
        rms_calibrated=_rms(r_train),
        holdout_rms_nominal=_rms(_residual(nominal, Ch, Mh)),
        holdout_rms_registered=_rms(_residual(registered_first, Ch, Mh)),
        holdout_rms_calibrated=_rms(r_hold),
        rank=rank,
        free_parameters=int(mask.sum()),
        identifiable=identifiable,
        confounded=groups,
        iterations=evaluations,
        training_rows=len(train),
        holdout_rows=len(hold),
        singular_values=[float(v) for v in s],
        marker_noise=marker_noise,
        converged=bool(score <= threshold),
        converged_factor=converged_factor,
        rms_inliers=score,
        holdout_rms_inliers=_rms(r_hold[hold_inlier]),
        sigma_estimate=sigma,
        outlier_rows=[r for r, _ in outliers],
        outlier_residuals=[e for _, e in outliers],
        starts=starts,
        condition_number=condition,
        time_s=_time.perf_counter() - began,
    )
