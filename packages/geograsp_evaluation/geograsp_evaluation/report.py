"""Summaries of a campaign.

``summary.json`` (numbers for scripts), ``report.md`` (tables) and PNGs.

Per controller and family: trials, successes, success rate with its 95 % Wilson interval; contact
position, velocity and acceleration errors (median, p95, successful and failed trials with a
contact alike); compute per control cycle; peak joint velocity and torque as fractions of their
limits; safety violations (setpoints outside the joint limits or non-finite: must be zero); failure
causes.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from .sensing import DEFAULT_SENSING, spec_label


def wilson_interval(successes: int, trials: int) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (scipy's binomial test)."""
    if trials == 0:
        return (math.nan, math.nan)
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return (float(ci.low), float(ci.high))


def failure_cause(result: dict) -> str:
    """Return a short, countable reason for a trial that did not succeed."""
    outcome = result.get("result")
    text = result.get("failure") or ""
    if outcome == "ERROR":
        return "error: " + text.split("(")[0]
    if outcome == "PENDING":
        # "timed out in STATE after T s (reason: details)": the state and the reason's head
        if not text.startswith("timed out in "):
            return "timed out"
        state = text[len("timed out in "):].split(" after")[0]
        reason = text.split("(", 1)[1] if "(" in text else ""
        head = reason.split(":")[0].split(" (")[0].rstrip(")").strip()
        return f"timed out in {state} ({head})" if head else f"timed out in {state}"
    head = text.split(":")[0].strip()
    if head == "END":
        return "object lost before home" if "lost" in text else "END: " + text[5:45]
    return head or outcome or "unknown"


def _stats(values: list[float]) -> tuple[float | None, float | None]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)])
    if v.size == 0:
        return None, None
    return float(np.median(v)), float(np.percentile(v, 95))


def summarize(records: list[dict]) -> dict:
    """Return {controller: {family: {...}}} over the finished trials."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for rec in records:
        groups.setdefault((rec["spec"]["controller"], spec_label(rec["spec"])), []).append(
            rec["result"]
        )
    out: dict = {}
    for (controller, family), results in sorted(groups.items()):
        n = len(results)
        k = sum(r["result"] == "SUCCESS" for r in results)
        lo, hi = wilson_interval(k, n)
        entry = {
            "trials": n,
            "successes": k,
            "success_rate": k / n if n else None,
            "ci95": [lo, hi],
        }
        for key, name in (
            ("position_error", "position_error"),
            ("velocity_error", "velocity_error"),
            ("acceleration_error", "acceleration_error"),
        ):
            med, p95 = _stats([r.get(key) for r in results])
            unit = {"position_error": "m", "velocity_error": "m_s", "acceleration_error": "m_s2"}[
                name
            ]
            entry[f"{name}_median_{unit}"] = med
            entry[f"{name}_p95_{unit}"] = p95
        for key, unit in (
            ("orientation_error", "rad"),
            ("angular_velocity_error", "rad_s"),
            ("touch_position_error", "m"),
            ("touch_velocity_error", "m_s"),
            ("touch_orientation_error", "rad"),
            ("touch_angular_velocity_error", "rad_s"),
        ):
            values = [r.get(key) for r in results]
            if any(v is not None and math.isfinite(v) for v in values):
                med, p95 = _stats(values)
                entry[f"{key}_median_{unit}"] = med
                entry[f"{key}_p95_{unit}"] = p95
        judged = [r["lifted_and_held"] for r in results if r.get("lifted_and_held") is not None]
        if judged:  # the benchmarks' criterion: lifted 7 cm, still held 2 s later
            lo_p, hi_p = wilson_interval(sum(judged), len(judged))
            entry["peer_successes"] = int(sum(judged))
            entry["peer_success_rate"] = sum(judged) / len(judged)
            entry["peer_ci95"] = [lo_p, hi_p]
        entry["cycle_time_p50_s"] = _stats([r.get("cycle_time_p50") for r in results])[0]
        entry["cycle_time_p99_s"] = _stats([r.get("cycle_time_p99") for r in results])[1]
        peaks_v = [r.get("peak_joint_velocity_ratio") or 0.0 for r in results]
        peaks_t = [r.get("peak_torque_ratio") or 0.0 for r in results]
        entry["peak_joint_velocity_ratio_max"] = float(max(peaks_v)) if peaks_v else None
        entry["peak_torque_ratio_max"] = float(max(peaks_t)) if peaks_t else None
        # a safety finding, not a violation of the setpoints: the measured joint speed (the
        # servo's overshoot included) above its limit
        entry["joint_speed_excursions"] = int(sum(v > 1.0 for v in peaks_v))
        entry["safety_violations"] = int(
            sum(
                (r.get("limit_violations") or 0) + (r.get("nonfinite_setpoints") or 0)
                for r in results
            )
        )
        entry["controller_used"] = dict(
            Counter(r.get("controller_used") or "none" for r in results)
        )
        entry["failure_causes"] = dict(
            Counter(failure_cause(r) for r in results if r["result"] != "SUCCESS")
        )
        out.setdefault(controller, {})[family] = entry
    return out


def _pct(entry: dict) -> str:
    lo, hi = entry["ci95"]
    return f"{100 * entry['success_rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def _mm(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e3:.1f}"


def _deg(entry: dict, key: str) -> str:
    med, p95 = entry.get(f"{key}_median_rad"), entry.get(f"{key}_p95_rad")
    if med is None:
        return "-"
    return f"{math.degrees(med):.2f} / {math.degrees(p95):.2f}"


def _rate(entry: dict, key: str) -> str:
    med, p95 = entry.get(f"{key}_median_rad_s"), entry.get(f"{key}_p95_rad_s")
    return "-" if med is None else f"{med:.3f} / {p95:.3f}"


def _family_table(
    title: str,
    summary: dict,
    controllers: list[str],
    families: list[str],
    key: str,
    cell,
    note: str = "",
) -> list[str]:
    """Return a report section: a controller x family table of ``cell(entry)``.

    Only the families where some controller's entry has ``key``; "-" where one has not. No
    section when no family has it.
    """
    shown = [f for f in families if any(key in summary[c].get(f, {}) for c in controllers)]
    if not shown:
        return []
    lines = ["", f"## {title}", ""] + ([note, ""] if note else [])
    lines += ["| controller | " + " | ".join(shown) + " |", "|---" * (len(shown) + 1) + "|"]
    for c in controllers:
        cells = [
            cell(summary[c][f]) if key in summary[c].get(f, {}) else "-" for f in shown
        ]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def _touch_cell(e: dict) -> str:
    """Return the first touch's position and velocity, and its ratio to the contact's velocity."""
    touch, contact = e["touch_velocity_error_median_m_s"], e["velocity_error_median_m_s"]
    ratio = (
        f" ({touch / contact:.1f}x)"
        if touch is not None and contact is not None and contact > 0
        else ""
    )
    return (
        f"{_mm(e.get('touch_position_error_median_m'))} /"
        f" {_mm(e.get('touch_position_error_p95_m'))};"
        f" {_mm(touch)} / {_mm(e.get('touch_velocity_error_p95_m_s'))}{ratio}"
    )


def write_report(out_dir: Path, records: list[dict], meta: dict) -> dict:
    """Write summary.json, report.md and the PNGs into ``out_dir``; returns the summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(records)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    controllers = list(summary)
    families = sorted(
        {f for c in summary.values() for f in c},
        key=lambda f: meta.get("families", [f]).index(f) if f in meta.get("families", []) else 99,
    )
    lines = _report_head(meta, len(records))
    lines += _outcome_tables(summary, controllers, families)
    lines += _bodies_table(summary, controllers, families)
    lines += _safety_table(summary, controllers, families)
    lines += _graph_table(meta.get("through_graph"))
    lines += [
        "",
        "![success rates](success_rates.png)",
        "",
        "![position errors](position_errors.png)",
        "",
    ]
    (out_dir / "report.md").write_text("\n".join(lines))
    _plots(out_dir, summary, records, controllers, families)
    return summary


def _report_head(meta: dict, trials: int) -> list[str]:
    """Return the report's title, its campaign line, and the changed parameters and sensing."""
    lines = [
        "# Monte Carlo evaluation",
        "",
        (
            f"{meta.get('trials_done', trials)} trials ({meta.get('trials_per_cell', '?')}"
            f" per controller and family{', interrupted' if meta.get('interrupted') else ''}),"
            f" seed {meta.get('seed')}, {meta.get('jobs')} jobs ({meta.get('backend')}),"
            f" {meta.get('wall_time', 0):.0f} s wall, {meta.get('trials_per_second', 0):.2f}"
            " trials/s."
        ),
        "",
    ]
    if meta.get("task_params"):
        lines += [
            "Task parameters changed from their defaults: "
            + ", ".join(f"`{k} = {v}`" for k, v in meta["task_params"].items())
            + ".",
            "",
        ]
    sensing = meta.get("sensing") or {}
    if len(sensing) > 1 or any(name != DEFAULT_SENSING for name in sensing):
        lines += [
            "Sensing conditions, each on the same trials (a family under one is reported as"
            " FAMILY@CONDITION; plain FAMILY is the default, "
            f"`{DEFAULT_SENSING}`): "
            + "; ".join(f"`{name}`: {text}" for name, text in sensing.items())
            + ".",
            "",
        ]
    return lines


def _outcome_tables(summary: dict, controllers: list, families: list) -> list[str]:
    """Return the per-family tables: success, the peers' criterion, contact and first touch."""
    lines = _family_table(
        "Success rate (95 % Wilson interval)", summary, controllers, families, "trials", _pct
    )
    lines += _family_table(
        "The benchmarks' criterion: lifted 7 cm and still held 2 s later (95 % Wilson interval)",
        summary,
        controllers,
        families,
        "peer_successes",
        lambda e: _pct({**e, "success_rate": e["peer_success_rate"], "ci95": e["peer_ci95"]}),
    )
    lines += _family_table(
        "Contact errors: position mm (median / p95), velocity mm/s (median / p95)",
        summary,
        controllers,
        families,
        "trials",
        lambda e: (
            f"{_mm(e['position_error_median_m'])} / {_mm(e['position_error_p95_m'])}; "
            f"{_mm(e['velocity_error_median_m_s'])} / {_mm(e['velocity_error_p95_m_s'])}"
        ),
    )
    lines += _family_table(
        "The fingers' first touch: position mm, velocity mm/s (median / p95)",
        summary,
        controllers,
        families,
        "touch_velocity_error_median_m_s",
        _touch_cell,
        note=(
            "The hand against the true object as a finger first touches it (the simulator's"
            " truth), beside the task's contact above (the estimate, as the grasp point crosses"
            " the surface); x: the touch's median velocity over the contact's."
        ),
    )
    return lines


def _bodies_table(summary: dict, controllers: list, families: list) -> list[str]:
    """Return the turning bodies' orientation table (none without a body family)."""
    bodies = [
        f
        for f in families
        if any("orientation_error_median_rad" in summary[c].get(f, {}) for c in controllers)
    ]
    if not bodies:
        return []
    lines = [
        "",
        "## Turning bodies: orientation and angular velocity (median / p95)",
        "",
        "At the task's contact (the estimate) and at the fingers' first touch (the simulator's"
        " truth): orientation deg; angular velocity rad/s.",
        "",
        "| controller | family | contact deg | contact rad/s | touch mm | touch deg |"
        " touch rad/s |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, f, e in _cells(summary, controllers, bodies):
        lines.append(
            f"| {c} | {f} | {_deg(e, 'orientation_error')} |"
            f" {_rate(e, 'angular_velocity_error')} |"
            f" {_mm(e.get('touch_position_error_median_m'))} /"
            f" {_mm(e.get('touch_position_error_p95_m'))} |"
            f" {_deg(e, 'touch_orientation_error')} |"
            f" {_rate(e, 'touch_angular_velocity_error')} |"
        )
    return lines


def _cells(summary: dict, controllers: list, families: list):
    """Yield (controller, family, summary entry) for every pair that has trials, in order."""
    for c in controllers:
        for f in families:
            e = summary[c].get(f)
            if e is not None:
                yield c, f, e


def _safety_table(summary: dict, controllers: list, families: list) -> list[str]:
    """Return the compute, peaks and safety table: cycle times, peak ratios, causes."""
    lines = [
        "",
        "## Compute, peaks and safety",
        "",
        (
            "| controller | family | cycle p50 us | cycle p99 us | peak qd / limit | trials qd >"
            " limit | peak tau / limit | safety violations | driven by | failure causes |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, f, e in _cells(summary, controllers, families):
        causes = ", ".join(
            f"{k} x{v}" for k, v in sorted(e["failure_causes"].items(), key=lambda kv: -kv[1])
        )
        used = ", ".join(
            f"{k} x{v}" for k, v in sorted(e["controller_used"].items(), key=lambda kv: -kv[1])
        )
        p50 = "-" if e["cycle_time_p50_s"] is None else f"{e['cycle_time_p50_s'] * 1e6:.0f}"
        p99 = "-" if e["cycle_time_p99_s"] is None else f"{e['cycle_time_p99_s'] * 1e6:.0f}"
        lines.append(
            f"| {c} | {f} | {p50} | {p99} | {e['peak_joint_velocity_ratio_max']:.2f} |"
            f" {e.get('joint_speed_excursions', 0)} | {e['peak_torque_ratio_max']:.2f} |"
            f" {e['safety_violations']} | {used} | {causes or '-'} |"
        )
    return lines


def _graph_table(graph: dict | None) -> list[str]:
    """Return the through-the-graph comparison (none without ``--through-graph`` runs)."""
    if not graph or not graph.get("runs"):
        return []
    runs = graph["runs"]
    same = sum(r["agree"] for r in runs)
    lines = [
        "",
        "## Through the node graph (lockstep, the trials' seeds and conditions)",
        "",
        (
            f"{same} of {len(runs)} trials identical in the graph (transitions at the same"
            " simulated times, contact errors equal to 1e-9)."
        ),
        "",
        "| family | controller | seed | in-process | graph | difference |",
        "|---|---|---|---|---|---|",
    ]
    for r in runs:
        lines.append(
            f"| {r['family']} | {r['controller']} | {r['seed']} | {r['in_process']} |"
            f" {r['graph']} | " + ("; ".join(r.get("differences", [])) or "none") + " |"
        )
    return lines


def _plots(
    out_dir: Path, summary: dict, records: list[dict], controllers: list[str], families: list[str]
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(families)), 4.2))
    width = 0.8 / max(1, len(controllers))
    x = np.arange(len(families))
    for i, c in enumerate(controllers):
        rates = [summary[c][f]["success_rate"] if f in summary[c] else np.nan for f in families]
        lo = [
            summary[c][f]["success_rate"] - summary[c][f]["ci95"][0] if f in summary[c] else 0
            for f in families
        ]
        hi = [
            summary[c][f]["ci95"][1] - summary[c][f]["success_rate"] if f in summary[c] else 0
            for f in families
        ]
        ax.bar(
            x + (i - (len(controllers) - 1) / 2) * width,
            rates,
            width,
            yerr=[lo, hi],
            capsize=2,
            label=c,
        )
    ax.set_xticks(x, families)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (95 % Wilson)")
    ax.legend(fontsize=7, ncol=min(5, len(controllers)), loc="lower left")
    fig.tight_layout()
    fig.savefig(out_dir / "success_rates.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(families)), 4.2))
    data, labels, positions = [], [], []
    for j, f in enumerate(families):
        for i, c in enumerate(controllers):
            v = [
                r["result"]["position_error"] * 1e3
                for r in records
                if spec_label(r["spec"]) == f
                and r["spec"]["controller"] == c
                and r["result"].get("position_error") is not None
            ]
            data.append(v if v else [np.nan])
            positions.append(j + (i - (len(controllers) - 1) / 2) * width)
            labels.append(c)
    ax.boxplot(data, positions=positions, widths=width * 0.8, showfliers=True)
    ax.set_xticks(x, families)
    ax.set_ylabel("contact position error (mm)")
    ax.set_title("per family, controllers left to right: " + ", ".join(controllers), fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "position_errors.png", dpi=110)
    plt.close(fig)
