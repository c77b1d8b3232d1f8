"""The run's report (``--report FILE.json``) and its one-line summary.

Built from what the runner saw (its processes' exit statistics, the graph watch) once the graph
has stopped.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .graph_watch import GraphWatch
    from .supervisor import Runner


def final_result(runner, watch) -> str:
    """Return the task's result: the controller's own at its exit, else the last status seen.

    The controller's last /grasp/status can still be on its way when a run is stopped right after
    the task ended (a SIGTERM then reported PENDING for a grasp that succeeded); the node's exit
    statistics carry the result it ended with.
    """
    for proc in runner.procs:
        stats = proc.stats_by_node.get("geograsp_controller") or {}
        if stats.get("result"):
            return stats["result"]
    return watch.task.result_name()


# what the report keeps of each node's GEOGRASP_STATS line (those it has)
NODE_FIGURES = (
    "wall_s",
    "cpu_s",
    "cpu_percent",
    "rates_hz",
    "published",
    "received",
    "latency_ms",
    "frame_to_command_ms",
    "frame_age_at_cycle_ms",
    "cycle_ms",
    "cycles",
    "overruns",
    "ir_fused",
    "late_inputs",
    "steps",
    "sim_time_s",
    "waited_s",
    "cpu_by_phase_s",
    "touch",
    "controller",
    "controller_used",
    "result",
)


def node_figures(runner: Runner) -> tuple[dict[str, dict], dict[str, int]]:
    """Return each node's figures (:data:`NODE_FIGURES`) and the messages published per topic.

    A composed node also names its process, whose CPU and wall its figures are.
    """
    topic_counts: dict[str, int] = {}
    node_stats = {}
    for proc in runner.procs:
        for name, stats in proc.stats_by_node.items():
            node_stats[name] = {k: stats[k] for k in NODE_FIGURES if k in stats}
            if len(proc.node_names) > 1:
                node_stats[name]["process"] = proc.name  # its CPU and wall are the process's
            for topic, n in stats.get("published", {}).items():
                topic_counts[topic] = topic_counts.get(topic, 0) + n
    return node_stats, topic_counts


def build_report(
    runner: Runner,
    watch: GraphWatch,
    scenario,
    domain_id: int,
    codes: dict,
    started: float,
    ran_for: float,
    mode: str,
    seed: int,
) -> dict:
    """Return the run's report (``run.py --report``): outcome, contact, nodes, times, recording."""
    node_stats, topic_counts = node_figures(runner)
    task = watch.task
    contact = task.contact()
    mcap_path = None
    for proc in runner.procs:
        recorder = proc.stats_by_node.get("recorder") or {}
        if recorder.get("file"):
            mcap_path = recorder["file"]
    sim_stats = node_stats.get("sarcos_sim", {})
    sim_time = sim_stats.get("sim_time_s")
    result = final_result(runner, watch)
    return {
        "scenario": scenario.name,
        "scenario_file": str(scenario.path),
        "time_mode": mode,
        "seed": seed,
        # the controller the node ran (a --param may name another than the scenario's), and
        # what drove its grasp (the quintic may have taken the cubic's rows or fallen back to it)
        "controller": node_stats.get("geograsp_controller", {}).get(
            "controller", scenario.controller
        ),
        "controller_used": node_stats.get("geograsp_controller", {}).get("controller_used"),
        "ros_domain_id": domain_id,
        "success": result == "SUCCESS",
        "result": result,
        "contact_time_s": contact["contact_time"],
        "position_error_m": contact["position_error"],
        "velocity_error_mps": contact["velocity_error"],
        "acceleration_error_mps2": contact["acceleration_error"],
        "orientation_error_rad": contact["orientation_error"],
        "angular_velocity_error_radps": contact["angular_velocity_error"],
        # the simulator's ground truth as a finger first touched the object
        "touch": sim_stats.get("touch"),
        "states": task.states(),
        "transitions": task.transitions(),
        "reason": task.last().reason if task.last() is not None else None,
        "topic_counts": dict(sorted(topic_counts.items())),
        "nodes": node_stats,
        "exit_codes": codes,
        "failure": runner.failure,
        "stalled": runner.stalled,
        "restarts": dict(runner.respawned),
        "sim_time_s": sim_time,
        "running_wall_time_s": round(ran_for, 3),
        "real_time_factor": round(sim_time / ran_for, 3) if sim_time and ran_for > 0 else None,
        "wall_time_s": round(time.monotonic() - started, 3),
        "mcap": mcap_path,
    }


def process_cpu(report: dict) -> dict[str, dict]:
    """Return each process's figures (wall_s, cpu_s, cpu_percent) from a run report's nodes.

    A composed node reports its whole process's CPU: its process is counted once, by its name.
    """
    out: dict[str, dict] = {}
    for name, stats in report["nodes"].items():
        out.setdefault(stats.get("process", name), stats)
    return out


def summary_line(report: dict) -> str:
    cpu = ", ".join(f"{n} {s['cpu_percent']:.0f}%" for n, s in process_cpu(report).items())
    states = " -> ".join(report["states"]) or "none"
    why = (
        f" ({report['reason']})" if report.get("reason") and report["result"] != "SUCCESS" else ""
    )
    speed = (
        f"{report['real_time_factor']:.2f}x real time"
        if report.get("real_time_factor")
        else "speed n/a"
    )
    return (
        f"result {report['result']}{why}; states {states}{_contact_summary(report)};"
        f" {report['time_mode']}, seed {report['seed']}, {speed}"
        f" ({report['running_wall_time_s']:.1f} s wall); CPU per node: {cpu or 'n/a'}; messages:"
        f" {sum(report['topic_counts'].values())}"
    )


def _contact_summary(report: dict) -> str:
    """Return "; contact ..." (the task's estimate) and "; first touch ..." (the truth), or ""."""

    def mismatch(label, mm, mmps, deg, radps) -> str:
        text = f"; {label} {mm:.1f} mm, {mmps:.0f} mm/s"
        return text + (f", {deg:.2f} deg, {radps:.3f} rad/s" if deg is not None else "")

    text = ""
    if report.get("position_error_m") is not None:
        angle = report.get("orientation_error_rad")
        text += mismatch(
            "contact",
            report["position_error_m"] * 1e3,
            report["velocity_error_mps"] * 1e3,
            None if angle is None else math.degrees(angle),
            report.get("angular_velocity_error_radps"),
        )
    touch = report.get("touch")
    if touch:
        text += mismatch(
            "first touch (truth)",
            touch["position_error_mm"],
            touch["velocity_error_mmps"],
            touch.get("orientation_error_deg"),
            touch.get("angular_velocity_error_radps"),
        )
    return text
