"""The Sarcos Dextrous Arm model loaded from ``config/sarcos_arm.yaml`` (the one source of truth).

Units: metres, radians, kilograms, seconds. Frames: DH frames 0 (base) to 7 (thesis 3.1.1);
hand frames are given in DH frame 7.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .config_paths import arm_config_path
from .errors import ConfigError
from .transforms import make_transform, rpy_to_matrix

N_JOINTS = 7
DEFAULT_SENSOR_GAIN = (
    math.pi / 100000.0
)  # rad/count: the joint angle sensors of joints 1-5 (thesis 3.2.4)


@dataclass(frozen=True)
class LinkInertia:
    """Rigid-body parameters of one link, in its DH frame: kg, m, kg m^2.

    Principal, about the COM.
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class IrSensorMount:
    """An IR sensor frame on a finger pad, in DH frame 7; the sensor axis is the frame's +z."""

    sensor_id: str
    transform: np.ndarray


@dataclass(frozen=True)
class HandModel:
    palm_mass: float
    finger_mass: float
    palm: np.ndarray  # 4x4, frame 7 -> palm
    grasp_point: np.ndarray  # 4x4, frame 7 -> grasp point (ball centre when grasped)
    finger_radius: float
    finger_length: float
    ir_sensors: tuple[IrSensorMount, ...]
    finger_joint_names: tuple[str, ...] = ("finger_joint_1", "finger_joint_2", "finger_joint_3")
    finger_close_angle: float = 1.2  # rad: a finger's joint angle when closed (its upper limit)
    finger_effort: float = 5.0  # N m: each finger motor's rating
    finger_max_velocity: float = 20.0  # rad/s: each finger motor's speed limit

    def finger_targets(self, closed: bool) -> tuple[float, ...]:
        """Return the finger joint positions (rad) of an open or a closed hand."""
        return tuple(self.finger_close_angle if closed else 0.0 for _ in self.finger_joint_names)

    @property
    def mass(self) -> float:
        return self.palm_mass + 3 * self.finger_mass

    @property
    def finger_span(self) -> float:
        """Length of each finger from its joint to its tip (m): reaches past the grasp point."""
        return self.finger_length + (self.grasp_point[2, 3] - self.palm[2, 3]) - 0.02

    def finger_base(self, k: int) -> np.ndarray:
        """Position in frame 7 of finger k's joint.

        K = 0, 1, 2 at 0, 120, 240 deg about the palm axis.
        """
        angle = 2.0 * math.pi * k / 3.0
        return self.palm[:3, 3] + np.array(
            [self.finger_radius * math.cos(angle), self.finger_radius * math.sin(angle), 0.01]
        )

    def mass_points(self) -> list[tuple[float, np.ndarray]]:
        """(mass kg, centre of mass in frame 7) of the palm and each open finger."""
        points = [(self.palm_mass, self.palm[:3, 3].copy())]
        for k in range(3):
            points.append(
                (
                    self.finger_mass,
                    self.finger_base(k) + np.array([0.0, 0.0, self.finger_span / 2]),
                )
            )
        return points


@dataclass(frozen=True, eq=False)
class ArmModel:
    joint_names: tuple[str, ...]
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_effort: np.ndarray
    home: np.ndarray
    links: tuple[LinkInertia, ...]
    hand: HandModel
    sensor_gain: np.ndarray = field(default_factory=lambda: np.full(N_JOINTS, DEFAULT_SENSOR_GAIN))
    # rad/count: each joint's angle sensor (``joint_sensors.gain``, thesis 3.2.4)
    source: Path = field(default=Path())

    @functools.cached_property
    def dh_floats(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(d, a) as plain floats for the fast kinematics path."""
        return tuple(float(v) for v in self.d), tuple(float(v) for v in self.a)

    @functools.cached_property
    def limits_floats(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(lower, upper) joint limits as plain floats for the fast kinematics path."""
        return tuple(float(v) for v in self.lower), tuple(float(v) for v in self.upper)

    @functools.cached_property
    def dh_array(self) -> np.ndarray:
        """The DH table as the compiled kernels take it.

        (4, 7) rows d, a, cos(alpha), sin(alpha): the DH table as the compiled kernels take it.
        """
        return np.ascontiguousarray(
            np.vstack((self.d, self.a, np.cos(self.alpha), np.sin(self.alpha))), dtype=float
        )

    @functools.cached_property
    def ik_array(self) -> np.ndarray:
        """Return (s3, s5, d1): upper arm and forearm lengths and the shoulder height (m).

        In the order the IK kernels take them.
        """
        return np.array([float(self.d[2]), float(self.d[4]), float(self.d[0])])

    @functools.cached_property
    def ik_model(self) -> np.ndarray:
        """The arm as the compiled IK search takes it, in one array (45,).

        (s3, s5, d1) (:attr:`ik_array`), the DH table (:attr:`dh_array`, row-major), the lower and
        the upper joint limits (rad).
        """
        return np.ascontiguousarray(
            np.concatenate((self.ik_array, self.dh_array.ravel(), self.lower, self.upper)),
            dtype=float,
        )

    @functools.cached_property
    def cos_alpha(self) -> tuple[float, ...]:
        return tuple(math.cos(a) for a in self.alpha)

    @functools.cached_property
    def sin_alpha(self) -> tuple[float, ...]:
        return tuple(math.sin(a) for a in self.alpha)

    @property
    def upper_arm_length(self) -> float:
        """Shoulder to elbow, s_3 (m)."""
        return float(self.d[2])

    @property
    def forearm_length(self) -> float:
        """Elbow to wrist, s_5 (m)."""
        return float(self.d[4])

    @property
    def shoulder(self) -> np.ndarray:
        """The shoulder's centre (m, base frame): where the upper arm turns about."""
        return np.array([0.0, 0.0, float(self.d[0])])

    @property
    def reach(self) -> float:
        """The farthest the wrist gets from the shoulder (m): upper arm plus forearm."""
        return self.upper_arm_length + self.forearm_length

    def within_limits(self, q, margin: float = 0.0) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower + margin) and np.all(q <= self.upper - margin))


def _vector(raw, name: str, length: int) -> np.ndarray:
    try:
        values = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name}: expected {length} numbers, got {raw!r}") from exc
    if values.shape != (length,):
        raise ConfigError(f"{name}: expected {length} numbers, got {values.shape} values")
    if not np.all(np.isfinite(values)):
        raise ConfigError(f"{name}: values must be finite, got {values.tolist()}")
    return values


def _pose(raw, name: str) -> np.ndarray:
    if not isinstance(raw, dict):
        raise ConfigError(f"{name}: expected {{xyz: [x, y, z], rpy: [r, p, y]}}, got {raw!r}")
    xyz = _vector(raw.get("xyz", [0, 0, 0]), f"{name}.xyz", 3)
    rpy = _vector(raw.get("rpy", [0, 0, 0]), f"{name}.rpy", 3)
    return make_transform(rpy_to_matrix(*rpy), xyz)


def parse_arm_model(data: dict, source: Path = Path()) -> ArmModel:
    """Build and validate an :class:`ArmModel` from the parsed YAML mapping."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: top level must be a mapping")
    try:
        names = tuple(str(n) for n in data["joint_names"])
        dh, limits, hand = data["dh"], data["limits"], data["hand"]
        links_raw = data["links"]
        home_deg = data["home_deg"]
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{source}: missing section {exc}") from exc
    if len(names) != N_JOINTS or len(set(names)) != N_JOINTS:
        raise ConfigError(f"{source}: joint_names must be {N_JOINTS} distinct names, got {names}")
    lower = np.radians(_vector(limits["lower_deg"], "limits.lower_deg", N_JOINTS))
    upper = np.radians(_vector(limits["upper_deg"], "limits.upper_deg", N_JOINTS))
    if np.any(lower >= upper):
        raise ConfigError(f"{source}: every lower limit must be below its upper limit")
    positive = {}
    for key in ("max_velocity", "max_acceleration", "max_effort"):
        positive[key] = _vector(limits[key], f"limits.{key}", N_JOINTS)
        if np.any(positive[key] <= 0):
            raise ConfigError(f"{source}: limits.{key} must be positive")
    home = np.radians(_vector(home_deg, "home_deg", N_JOINTS))
    if np.any(home < lower) or np.any(home > upper):
        raise ConfigError(f"{source}: home_deg is outside the joint limits")
    if len(links_raw) != N_JOINTS:
        raise ConfigError(f"{source}: links must have {N_JOINTS} entries")
    links = _links(links_raw, source)
    hand_model = _hand(hand, source)
    return ArmModel(
        joint_names=names,
        d=_vector(dh["d"], "dh.d", N_JOINTS),
        a=_vector(dh["a"], "dh.a", N_JOINTS),
        alpha=np.radians(_vector(dh["alpha_deg"], "dh.alpha_deg", N_JOINTS)),
        lower=lower,
        upper=upper,
        max_velocity=positive["max_velocity"],
        max_acceleration=positive["max_acceleration"],
        max_effort=positive["max_effort"],
        home=home,
        links=links,
        hand=hand_model,
        sensor_gain=_sensor_gain(data.get("joint_sensors", {}), source),
        source=source,
    )


def _links(links_raw, source: Path) -> tuple[LinkInertia, ...]:
    """Return the links' masses (kg), centres of mass (m) and principal inertias (kg m^2)."""
    links = []
    for i, link in enumerate(links_raw):
        mass = float(link["mass"])
        if not (math.isfinite(mass) and mass > 0):
            raise ConfigError(f"{source}: links[{i}].mass must be positive")
        inertia = _vector(link["inertia"], f"links[{i}].inertia", 3)
        if np.any(inertia <= 0):
            raise ConfigError(f"{source}: links[{i}].inertia must be positive")
        links.append(LinkInertia(mass, _vector(link["com"], f"links[{i}].com", 3), inertia))
    return tuple(links)


def _hand(hand: dict, source: Path) -> HandModel:
    """Return the hand's model: palm, grasp point, fingers and IR sensors; ConfigError if unfit."""
    sensors = tuple(
        IrSensorMount(str(s["id"]), _pose(s, f"hand.ir_sensors[{i}]"))
        for i, s in enumerate(hand["ir_sensors"])
    )
    hand_model = HandModel(
        palm_mass=float(hand["palm_mass"]),
        finger_mass=float(hand["finger_mass"]),
        palm=_pose(hand["palm"], "hand.palm"),
        grasp_point=_pose(hand["grasp_point"], "hand.grasp_point"),
        finger_radius=float(hand["finger_radius"]),
        finger_length=float(hand["finger_length"]),
        ir_sensors=sensors,
        finger_joint_names=tuple(
            str(n) for n in hand.get("finger_joints", HandModel.finger_joint_names)
        ),
        finger_close_angle=float(hand.get("finger_close_angle", HandModel.finger_close_angle)),
        finger_effort=float(hand.get("finger_effort", HandModel.finger_effort)),
        finger_max_velocity=float(
            hand.get("finger_max_velocity", HandModel.finger_max_velocity)
        ),
    )
    if (
        len(hand_model.finger_joint_names) != 3
        or not (0 < hand_model.finger_close_angle < math.pi)
        or not hand_model.finger_effort > 0
        or not 0 < hand_model.finger_max_velocity < math.inf
    ):
        raise ConfigError(
            f"{source}: hand: three finger_joints, a finger_close_angle within (0, pi) rad, a "
            "positive finger_effort and a positive, finite finger_max_velocity are needed"
        )
    return hand_model


def _sensor_gain(section, source: Path) -> np.ndarray:
    """``joint_sensors.gain`` (rad/count, one per joint; default :data:`DEFAULT_SENSOR_GAIN`)."""
    if not isinstance(section, dict):
        raise ConfigError(f"{source}: joint_sensors must be a mapping")
    if "gain" not in section:
        return np.full(N_JOINTS, DEFAULT_SENSOR_GAIN)
    gain = _vector(section["gain"], "joint_sensors.gain", N_JOINTS)
    if not np.all(gain > 0):
        raise ConfigError(f"{source}: joint_sensors.gain must be positive")
    return gain


def load_arm_model(path: Path | str | None = None) -> ArmModel:
    """Load the arm model (default: ``config/sarcos_arm.yaml``, loaded once).

    Raises :class:`ConfigError`.
    """
    if path is None:
        return _default_model()
    return _load_cached(Path(path).resolve())


@functools.lru_cache(maxsize=1)
def _default_model() -> ArmModel:
    return _load_cached(arm_config_path().resolve())


@functools.lru_cache(maxsize=8)
def _load_cached(path: Path) -> ArmModel:
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read arm model {path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"arm model {path} is not valid YAML: {exc}") from exc
    return parse_arm_model(data, path)
