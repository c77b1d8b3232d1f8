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
import yaml

from .arm_model import ArmModel
from .errors import GeograspError
from .numeric_csv import read_columns, write_columns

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
class KinematicParameters:
    """Everything the marker prediction depends on (the CALIB.yaml schema)."""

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
                for i in range(7)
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
            or len(joints) != 7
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

    def save(self, path: Path, report: dict | None = None) -> None:
        data = self.to_dict()
        if report is not None:
            data["report"] = report
        Path(path).write_text(yaml.safe_dump(data, sort_keys=False))

    @classmethod
    def load(cls, path: Path) -> "KinematicParameters":
        try:
            data = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise CalibrationError(f"{path}: cannot read: {exc}") from exc
        return cls.from_dict(data, str(path))

    # ---------------------------------------------------------------- model
    def base_transform(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = _rotation_rpy(*self.base_rpy)
        T[:3, 3] = self.base_xyz
        return T

    def _frames(self, C: np.ndarray):
        """Per row: world rotation and origin of frames 0..7, shape (m, 8, 3, 3) and (m, 8, 3)."""
        C = np.atleast_2d(np.asarray(C, dtype=float))
        m = len(C)
        R = np.empty((m, 8, 3, 3))
        o = np.empty((m, 8, 3))
        T0 = self.base_transform()
        R[:, 0] = T0[:3, :3]
        o[:, 0] = T0[:3, 3]
        theta = C * self.gain + self.offset
        for i in range(7):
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

    def marker_positions(self, C: np.ndarray) -> np.ndarray:
        """Predicted marker positions (m, 3) for raw joint readings C (m, 7)."""
        R, o = self._frames(C)
        return o[:, 7] + R[:, 7] @ self.tool

    def joint_angles(self, C: np.ndarray) -> np.ndarray:
        return np.atleast_2d(np.asarray(C, dtype=float)) * self.gain + self.offset

    def jacobian(self, C: np.ndarray) -> np.ndarray:
        """Screw-based Jacobian (3m, 44) of the stacked marker positions."""
        C = np.atleast_2d(np.asarray(C, dtype=float))
        R, o = self._frames(C)
        m = len(C)
        p = o[:, 7] + R[:, 7] @ self.tool
        J = np.zeros((m, 3, 44))
        J[:, :, 0:3] = np.eye(3)
        # base rotation: R = Rz(yaw) Ry(pitch) Rx(roll); axes in the OPTOTRAK frame
        roll, pitch, yaw = self.base_rpy
        z_w = np.array([0.0, 0.0, 1.0])
        y_w = _rotation_rpy(0.0, 0.0, yaw) @ np.array([0.0, 1.0, 0.0])
        x_w = _rotation_rpy(0.0, pitch, yaw) @ np.array([1.0, 0.0, 0.0])
        r0 = p - self.base_xyz
        J[:, :, 3] = np.cross(x_w, r0)
        J[:, :, 4] = np.cross(y_w, r0)
        J[:, :, 5] = np.cross(z_w, r0)
        for j in range(7):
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
        np.zeros(7),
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
@dataclass
class CalibrationReport:
    parameters: KinematicParameters
    rms_nominal: float  # m, training rows, nominal parameters as given
    rms_registered: float  # m, after the rigid registration of the base only
    rms_calibrated: float  # m
    holdout_rms_nominal: float  # m (NaN without a hold-out)
    holdout_rms_registered: float
    holdout_rms_calibrated: float
    rank: int  # identifiable parameter combinations
    free_parameters: int
    identifiable: list[str]  # parameters the data fix individually
    confounded: list[list[str]]  # per direction the data cannot see: the parameters it mixes
    #                                    (each such direction stays at the nominal values)
    iterations: int
    training_rows: int
    holdout_rows: int
    singular_values: list[float] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "rms_m": {
                "nominal": self.rms_nominal,
                "registered": self.rms_registered,
                "calibrated": self.rms_calibrated,
            },
            "holdout_rms_m": {
                "nominal": self.holdout_rms_nominal,
                "registered": self.holdout_rms_registered,
                "calibrated": self.holdout_rms_calibrated,
            },
            "rows": {"training": self.training_rows, "holdout": self.holdout_rows},
            "identifiable_rank": self.rank,
            "free_parameters": self.free_parameters,
            "not_individually_identifiable": self.unidentifiable,
            "unobservable_directions": self.confounded,
            "iterations": self.iterations,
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


def register_base(
    params: KinematicParameters, C: np.ndarray, M: np.ndarray
) -> KinematicParameters:
    """Return the base pose that best maps the predicted marker positions onto the measured.

    Kabsch.
    """
    local = KinematicParameters.from_vector(params.vector())
    local.base_xyz, local.base_rpy = np.zeros(3), np.zeros(3)
    P = local.marker_positions(C)
    pc, mc = P.mean(axis=0), M.mean(axis=0)
    H = (P - pc).T @ (M - mc)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    out = KinematicParameters.from_vector(params.vector())
    out.base_rpy = _rpy_from_rotation(R)
    out.base_xyz = mc - R @ pc
    return out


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
    """Rank of the scaled Jacobian on well-spread random configurations.

    Rank of the scaled Jacobian on well-spread random configurations (any joint angles: the rank is
    generic): what good data identifies.
    """
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-math.pi, math.pi, size=(rows, 7))
    C = (theta - nominal.offset) / nominal.gain
    J = nominal.jacobian(C)[:, free_parameter_mask()]
    norms = np.linalg.norm(J, axis=0)
    Js = J / np.where(norms > 0, norms, 1.0)
    s = np.linalg.svd(Js, compute_uv=False)
    return int(np.sum(s > rel_tol * s[0]))


def calibrate(
    C: np.ndarray,
    M: np.ndarray,
    nominal: KinematicParameters,
    holdout: float = 0.2,
    seed: int = 0,
    max_iterations: int = 100,
    rel_tol: float = 1e-7,
) -> CalibrationReport:
    """Calibrate from readings C (m, 7) and marker positions M (m, 3).

    ``holdout``: the fraction of rows kept out of the fit to measure the accuracy on unseen poses.
    """
    C = np.atleast_2d(np.asarray(C, dtype=float))
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if C.shape[1:] != (7,) or M.shape[1:] != (3,) or len(C) != len(M):
        raise CalibrationError(
            f"need (m, 7) readings and (m, 3) markers, got {C.shape} and {M.shape}"
        )
    if not (np.all(np.isfinite(C)) and np.all(np.isfinite(M))):
        raise CalibrationError("the data contain NaN or inf")
    if not 0.0 <= holdout < 1.0:
        raise CalibrationError(f"holdout must be in [0, 1), got {holdout}")
    mask = free_parameter_mask()
    names = [n for n, f in zip(KinematicParameters.names(), mask) if f]
    n_free = int(mask.sum())
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(C))
    n_hold = int(round(holdout * len(C)))
    hold, train = order[:n_hold], order[n_hold:]
    min_rows = reference_rank(nominal) // 3 + 2
    if len(train) < min_rows:
        raise CalibrationError(
            f"{len(train)} training rows (of {len(C)}, hold-out {holdout:g}) cannot fix the "
            f"parameters: need at least {min_rows} (3 equations per row)"
        )
    still = [
        k + 1 for k in range(7) if np.ptp(C[train, k]) * abs(nominal.gain[k]) < math.radians(1.0)
    ]
    if still:
        raise CalibrationError(
            f"degenerate poses: joint(s) {still} move less than 1 deg over the data, so their "
            "offsets and gains cannot be told from the other parameters"
        )
    Ct, Mt, Ch, Mh = C[train], M[train], C[hold], M[hold]

    def residual(p: KinematicParameters, Cx, Mx) -> np.ndarray:
        return (Mx - p.marker_positions(Cx)).ravel() if len(Cx) else np.zeros(0)

    registered = register_base(nominal, Ct, Mt)
    params = registered
    r = residual(params, Ct, Mt)
    cost = float(r @ r)
    mu = 1e-3
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        J = params.jacobian(Ct)[:, mask]
        norms = np.linalg.norm(J, axis=0)
        h = 1.0 / np.where(norms > 0, norms, 1.0)  # column scaling (3.63)
        U, s, Vt = np.linalg.svd(J * h, full_matrices=False)
        keep = s > rel_tol * s[0]
        improved = False
        for _ in range(20):
            filt = s[keep] / (s[keep] ** 2 + mu)
            step = h * (Vt[keep].T @ (filt * (U[:, keep].T @ r)))
            x = params.vector()
            x[mask] += step
            trial = KinematicParameters.from_vector(x)
            r_new = residual(trial, Ct, Mt)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                improved = True
                mu = max(mu / 3.0, 1e-12)
                break
            mu *= 4.0
        if not improved:
            break
        gain = (cost - cost_new) / max(cost, 1e-300)
        params, r, cost = trial, r_new, cost_new
        if gain < 1e-12:
            break
    J = params.jacobian(Ct)[:, mask]
    norms = np.linalg.norm(J, axis=0)
    rank, identifiable, groups, s = _identifiability(
        J / np.where(norms > 0, norms, 1.0), names, rel_tol
    )
    expected = reference_rank(nominal, rel_tol=rel_tol)
    if rank < expected:
        raise CalibrationError(
            f"degenerate poses: the data identify {rank} parameter combinations where "
            f"well-spread poses identify {expected}; spread the configurations"
        )
    return CalibrationReport(
        parameters=params,
        rms_nominal=_rms(residual(nominal, Ct, Mt)),
        rms_registered=_rms(residual(registered, Ct, Mt)),
        rms_calibrated=_rms(r),
        holdout_rms_nominal=_rms(residual(nominal, Ch, Mh)),
        holdout_rms_registered=_rms(residual(registered, Ch, Mh)),
        holdout_rms_calibrated=_rms(residual(params, Ch, Mh)),
        rank=rank,
        free_parameters=n_free,
        identifiable=identifiable,
        confounded=groups,
        iterations=iterations,
        training_rows=len(train),
        holdout_rows=len(hold),
        singular_values=[float(v) for v in s],
    )
