"""``geograsp plot BAG --out DIR``: the figures people look at after a run.

- ``grasp_z.png``: object (simulator truth), desired grasp point and actual grasp point (forward
  kinematics of the recorded joint states) over time in z (thesis Fig 3.10);
- ``grasp_xy.png``: the same in x and y (Fig 3.11);
- ``joints.png``: each joint angle against its limits;
- ``ir.png``: the fingertip IR voltages;
- ``estimator_error.png``: |Kalman estimate - truth| of the object position;
- ``cycle_times.png``: control-cycle compute (median and maximum per diagnostics message) against
  the period.
Times are seconds from the first message. Progress is printed while the file is read.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geograsp_core.arm_model import N_JOINTS, load_arm_model
from geograsp_core.kinematics import fk

from geograsp_ros import topics

from .bag_tools import (
    READ_ERRORS,
    BagError,
    default_names,
    graph_namespace,
    mcap_path,
    unreadable,
)

# the series read, by their names in the default namespace (a namespaced recording's are mapped)
TRUTH, DESIRED, JOINTS, IR, DIAGNOSTICS, STATUS = TOPICS = default_names(
    topics.OBJECT_TRUTH,
    topics.DESIRED_POSE,
    topics.JOINT_STATES,
    topics.IR_PROXIMITY,
    topics.DIAGNOSTICS,
    topics.GRASP_STATUS,
)


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def read_series(bag: Path | str, progress=None) -> dict[str, list]:
    path = mcap_path(bag)
    try:
        return _read_series(path, progress)
    except READ_ERRORS as exc:
        raise unreadable(path, exc) from exc


def _read_series(path: Path, progress) -> dict[str, list]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    series: dict[str, list] = {t: [] for t in TOPICS}
    namespace = graph_namespace(path)
    recorded = [namespace + t for t in TOPICS]
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        stats = reader.get_summary().statistics if reader.get_summary() else None
        total = (
            sum(
                stats.channel_message_counts.get(c.id, 0)
                for c in reader.get_summary().channels.values()
                if c.topic in recorded
            )
            if stats
            else 0
        )
        done, next_report = 0, 0.1
        for _schema, channel, _message, msg in reader.iter_decoded_messages(topics=recorded):
            series[channel.topic[len(namespace):]].append(msg)
            done += 1
            if progress and total and done / total >= next_report:
                progress(f"read {done}/{total} messages ({100 * done / total:.0f} %)")
                next_report += 0.1
    return series


def plot(bag: Path | str, out_dir: Path | str, progress=None) -> list[Path]:
    """Write the recording's PNGs into ``out_dir``; return their paths.

    The grasp in z and in x/y (thesis Figs 3.10, 3.11), the joints and their limits, the
    fingertip IR voltages, the estimator's error against the truth and the control cycle's
    compute time. ``progress``: called with a line per file written. BagError when the recording
    is too short.
    """
    import matplotlib

    matplotlib.use("Agg")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = read_series(bag, progress)
    short = [t for t in (JOINTS, TRUTH) if len(data[t]) < 2]
    if short:
        raise BagError(
            f"{bag}: too short to plot: {', '.join(short)} hold fewer than 2 messages (a"
            " recording cut short at its start?)"
        )
    arm = load_arm_model()
    series = _Series.of(data, arm)
    figures = _Figures(out, series.t_contact, progress)
    _plot_grasp(figures, series)
    _plot_joints(figures, series, arm)
    _plot_ir(figures, data[IR], series.t0)
    _plot_estimator(figures, data[DIAGNOSTICS], series)
    _plot_cycles(figures, data[DIAGNOSTICS], series.t0)
    return figures.written


@dataclass
class _Series:
    """The recording's time series, s from the simulator's first state; positions m."""

    t0: float  # the stamp of the simulator's first state
    tt: np.ndarray  # the object's truth: times
    obj: np.ndarray  # ... and positions (n x 3)
    td: np.ndarray  # the desired grasp point: times
    desired: np.ndarray  # ... and positions
    tj: np.ndarray  # joint states (every fifth): times
    q: np.ndarray  # ... joint angles (n x 7, rad)
    actual: np.ndarray  # ... and the grasp point they put the hand at
    t_contact: float | None  # when the status first reported a contact

    @classmethod
    def of(cls, data: dict, arm) -> _Series:
        # time zero: the simulator's first state (messages stamped before it, if any, come from
        # an older run)
        firsts = [_t(data[topic][0].header.stamp) for topic in (TRUTH, JOINTS) if data[topic]]
        t0 = min(firsts) if firsts else 0.0
        truth = data[TRUTH]
        tt = np.array([_t(m.header.stamp) - t0 for m in truth])
        obj = np.array([[m.position.x, m.position.y, m.position.z] for m in truth]).reshape(-1, 3)
        des = data[DESIRED]
        td = np.array([_t(m.header.stamp) - t0 for m in des])
        desired = np.array(
            [[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in des]
        ).reshape(-1, 3)
        js = data[JOINTS][::5]
        tj = np.array([_t(m.header.stamp) - t0 for m in js])
        q = np.array(
            [[m.position[list(m.name).index(n)] for n in arm.joint_names] for m in js]
        ).reshape(-1, N_JOINTS)
        actual = np.array([(fk(qi, arm) @ arm.hand.grasp_point)[:3, 3] for qi in q]).reshape(-1, 3)
        contact = [m for m in data[STATUS] if np.isfinite(m.contact_time)]
        # contact_time counts from the task's start; the status stamp at the first report is near
        # the contact
        t_contact = _t(contact[0].header.stamp) - t0 if contact else None
        return cls(t0, tt, obj, td, desired, tj, q, actual, t_contact)


class _Figures:
    """Saves the figures into ``out`` and marks the contact on their time axes."""

    def __init__(self, out: Path, t_contact: float | None, progress) -> None:
        self.out, self.t_contact, self.progress = out, t_contact, progress
        self.written: list[Path] = []

    def save(self, fig, name: str) -> None:
        import matplotlib.pyplot as plt

        fig.tight_layout()
        path = self.out / name
        fig.savefig(path, dpi=100)
        plt.close(fig)
        self.written.append(path)
        if self.progress:
            self.progress(f"wrote {path}")

    def mark_contact(self, ax) -> None:
        if self.t_contact is not None:
            ax.axvline(self.t_contact, color="grey", lw=0.6, ls=":", label="hand closes (status)")


def _plot_grasp(figures: _Figures, s: _Series) -> None:
    """grasp_z.png and grasp_xy.png: the object, the desired and the actual grasp point."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(s.tt, s.obj[:, 2], "k--", label="object (truth)")
    ax.plot(s.td, s.desired[:, 2], "C0", label="desired grasp point")
    ax.plot(s.tj, s.actual[:, 2], "C1", label="actual grasp point")
    figures.mark_contact(ax)
    ax.set(xlabel="t (s)", ylabel="z (m)", title="dynamic grasp in z (thesis Fig 3.10)")
    ax.legend()
    figures.save(fig, "grasp_z.png")

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, (ax, label) in enumerate(zip(axes, "xy")):
        ax.plot(s.tt, s.obj[:, k], "k--", label="object (truth)")
        ax.plot(s.td, s.desired[:, k], "C0", label="desired")
        ax.plot(s.tj, s.actual[:, k], "C1", label="actual")
        figures.mark_contact(ax)
        ax.set(ylabel=f"{label} (m)")
    axes[0].set_title("dynamic grasp in x and y (thesis Fig 3.11)")
    axes[0].legend()
    axes[1].set_xlabel("t (s)")
    figures.save(fig, "grasp_xy.png")


def _plot_joints(figures: _Figures, s: _Series, arm) -> None:
    """joints.png: each joint's angle and its limits."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(N_JOINTS, 1, figsize=(8, 11), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(s.tj, np.degrees(s.q[:, i]), "C0")
        for limit in (arm.lower[i], arm.upper[i]):
            ax.axhline(np.degrees(limit), color="C3", lw=0.8)
        ax.set_ylabel(f"q{i + 1} (deg)")
    axes[0].set_title("joint angles and their limits")
    axes[-1].set_xlabel("t (s)")
    figures.save(fig, "joints.png")


def _plot_ir(figures: _Figures, ir: list, t0: float) -> None:
    """ir.png: the fingertip IR voltages."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    if ir:
        ids = list(ir[0].sensor_ids)
        ti = np.array([_t(s.stamp) - t0 for m in ir for s in m.samples])
        v = np.array([list(s.voltage) for m in ir for s in m.samples])
        for k, sid in enumerate(ids):
            ax.plot(ti, v[:, k], label=sid)
        ax.legend()
    ax.set(xlabel="t (s)", ylabel="V", title="fingertip IR voltages")
    figures.save(fig, "ir.png")


def _plot_estimator(figures: _Figures, diagnostics: list, s: _Series) -> None:
    """estimator_error.png: the estimate's distance from the truth."""
    import matplotlib.pyplot as plt

    diag = [m for m in diagnostics if m.estimator_valid]
    fig, ax = plt.subplots(figsize=(8, 4))
    if diag and len(s.tt):
        te = np.array([_t(m.header.stamp) - s.t0 for m in diag])
        est = np.array(
            [[m.object_position.x, m.object_position.y, m.object_position.z] for m in diag]
        )
        ref = np.array([np.interp(te, s.tt, s.obj[:, k]) for k in range(3)]).T
        ax.semilogy(te, np.linalg.norm(est - ref, axis=1) * 1e3 + 1e-3, "C0")
    ax.set(xlabel="t (s)", ylabel="mm", title="estimator position error |estimate - truth|")
    figures.save(fig, "estimator_error.png")


def _plot_cycles(figures: _Figures, cycles: list, t0: float) -> None:
    """cycle_times.png: the control cycle's compute time against its period."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    if cycles:
        tc = np.array([_t(m.header.stamp) - t0 for m in cycles])
        ax.plot(tc, [m.cycle_time_median * 1e3 for m in cycles], "C0", label="median per message")
        ax.plot(tc, [m.cycle_time_max * 1e3 for m in cycles], "C1", label="max per message")
        ax.axhline(cycles[-1].period * 1e3, color="C3", lw=0.8, label="period")
        ax.legend()
    ax.set(xlabel="t (s)", ylabel="ms", title="control-cycle compute time")
    figures.save(fig, "cycle_times.png")


def main_progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
