"""``geograsp evaluate``: the Monte Carlo campaign.

Registered through the ``geograsp.commands`` entry point.

geograsp evaluate --trials N --families LIST --controllers LIST --out DIR [--jobs J] [--seed S]
                  [--backend process|dask|serial] [--scheduler ADDRESS] [--through-graph K]
                  [--task-param NAME=VALUE ...] [--sensing LIST]
geograsp evaluate --replay DIR/trials/FAMILY/CONTROLLER/trial-SEED.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from pathlib import Path

import yaml

from geograsp_core.errors import CliError

from .families import (
    ALL_FAMILIES,
    BENCHMARK_FAMILIES,
    CONTROLLERS,
    FAMILIES,
    TrialSpec,
    sample_trial,
    scenario_trial,
    trial_seed,
)
from .sensing import DEFAULT_SENSING, SENSING, spec_label

FAMILY_GROUPS = {"thesis": FAMILIES, "benchmarks": BENCHMARK_FAMILIES, "all": ALL_FAMILIES}


def _names(text: str, allowed: tuple[str, ...], option: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in allowed]
    if not names or bad:
        raise CliError(
            f"{option}: unknown {', '.join(bad) or '(empty)'}; choose from {', '.join(allowed)}"
        )
    return names


def _family_names(text: str) -> list[str]:
    """Return the families ``--families`` names (names, or the groups thesis, benchmarks, all)."""
    names: list[str] = []
    for name in (n.strip() for n in text.split(",") if n.strip()):
        for family in FAMILY_GROUPS.get(name, (name,)):
            if family not in names:
                names.append(family)
    bad = [n for n in names if n not in ALL_FAMILIES]
    if not names or bad:
        raise CliError(
            f"--families: unknown {', '.join(bad) or '(empty)'}; choose from"
            f" {', '.join(FAMILY_GROUPS)} or {', '.join(ALL_FAMILIES)}"
        )
    return names


def _user_scenarios(paths: list[str], template: str | None) -> dict[str, dict]:
    """Return {family name: scenario mapping} of ``--scenarios`` (validated, as files hold them).

    Each path is a scenario file, or a folder: of scenario files, or, with ``template`` (a
    scenario file), of trajectory CSVs, each replayed as the template's object motion. A family
    is named by its file's stem. Raises CliError naming the file (and the row of a bad CSV).
    """
    import yaml

    from geograsp_core.errors import ScenarioError
    from geograsp_core.scenario import parse_scenario

    def read(path: Path) -> dict:
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise CliError(f"--scenarios: cannot read {path}: {exc}") from exc
        if not isinstance(data, dict):
            raise CliError(f"--scenarios: {path} is not a scenario (a YAML mapping)")
        return data

    files: list[tuple[Path, dict]] = []
    base = read(Path(template)) if template else None
    for text in paths:
        path = Path(text)
        if path.is_dir():
            pattern = "*.csv" if base is not None else "*.yaml"
            found = sorted(path.glob(pattern))
            if not found:
                raise CliError(
                    f"--scenarios: {path} holds no {pattern} files"
                    + ("" if base is not None else " (a folder of CSVs needs --template)")
                )
        elif path.is_file():
            found = [path]
        else:
            raise CliError(f"--scenarios: {path} does not exist")
        for file in found:
            if file.suffix == ".csv":
                if base is None:
                    raise CliError(f"--scenarios: {file} is a CSV: give --template SCENARIO.yaml")
                mapping = {**base, "name": file.stem}
                motion = {"kind": "csv", "file": str(file.resolve())}
                mapping["object"] = {**base.get("object", {}), "motion": motion}
            else:
                mapping = read(file)
                mapping.setdefault("name", file.stem)
                _absolute_csv(mapping, file)
            files.append((file, mapping))
    out: dict[str, dict] = {}
    for file, mapping in files:
        try:
            parse_scenario(mapping, file)  # every check now: bad input stops before any trial
        except ScenarioError as exc:
            raise CliError(f"--scenarios: {exc}") from exc
        name, k = str(mapping["name"]), 2
        while name in out:
            name, k = f"{mapping['name']}-{k}", k + 1
        out[name] = {**mapping, "name": name}
    return out


def _absolute_csv(mapping: dict, file: Path) -> None:
    """Make a csv motion's file absolute (it is relative to the scenario file that names it)."""
    motion = (mapping.get("object") or {}).get("motion")
    if isinstance(motion, dict) and motion.get("kind") == "csv" and motion.get("file"):
        motion["file"] = str((file.parent / str(motion["file"])).resolve())


def trial_path(out: Path, spec: dict) -> Path:
    return out / "trials" / spec_label(spec) / spec["controller"] / f"trial-{spec['seed']}.json"


def cmd_evaluate(args: argparse.Namespace) -> int:
    if args.replay:
        return _replay(Path(args.replay))
    if args.trials is None or args.out is None:
        raise CliError("--trials and --out are required (or --replay FILE)")
    if args.trials < 1 or args.jobs < 1:
        raise CliError("--trials and --jobs must be positive")
    controllers = _names(args.controllers, CONTROLLERS, "--controllers")
    sensings = _names(args.sensing, tuple(SENSING), "--sensing")
    from .campaign import run_campaign
    from .report import write_report

    task_params = _task_params(args.task_param, args.through_graph)
    families, specs = _campaign_specs(args, controllers, sensings, task_params)
    labels = list(dict.fromkeys(spec.label for spec in specs))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    def save(record: dict) -> None:
        _save_trial(out, record)

    _interrupt_on_signals()
    print(
        f"{len(specs)} trials: {args.trials} x {len(families)} families x {len(controllers)}"
        f" controllers"
        + (f" x {len(sensings)} sensing conditions" if len(sensings) > 1 else "")
        + f", {args.jobs} jobs ({args.backend}); trials in {out / 'trials'}",
        flush=True,
    )
    try:
        run = run_campaign(
            specs,
            args.jobs,
            args.backend,
            progress=not args.no_progress,
            on_result=save,
            scheduler=args.scheduler,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    meta = _campaign_meta(args, run, labels, controllers, sensings, task_params)
    if args.through_graph:
        meta["through_graph"] = _through_graph(run.records, args.through_graph, task_params)
    summary = write_report(out, run.records, meta)
    (out / "meta.json").write_text(json.dumps(meta, indent=2))
    _print_summary(run, len(specs), summary, out)
    return 130 if run.interrupted else 0


def _campaign_specs(args, controllers, sensings, task_params) -> tuple[list[str], list]:
    """Return the campaign's families and its trials' specs, from ``geograsp evaluate``'s args.

    The families named (or the user's scenarios), each trial under every sensing condition, the
    ``--task-param`` values set on every trial.
    """
    from geograsp_core.arm_model import load_arm_model

    home = load_arm_model().home
    if args.scenarios:
        user = _user_scenarios(args.scenarios, args.template)
        families = list(user)
        specs = [
            scenario_trial(name, mapping, c, trial_seed(args.seed, name, i), home)
            for i in range(args.trials)
            for name, mapping in user.items()
            for c in controllers
        ]
    else:
        if args.template:
            raise CliError("--template goes with --scenarios FOLDER (of trajectory CSVs)")
        families = _family_names(args.families)
        specs = [
            sample_trial(f, c, trial_seed(args.seed, f, i), home)
            for i in range(args.trials)
            for f in families
            for c in controllers
        ]
    specs = [dataclasses.replace(spec, sensing=s) for s in sensings for spec in specs]
    if task_params:
        given = {name for name, _ in task_params}
        for spec in specs:
            kept = [p for p in spec.config.get("task_params", []) if p[0] not in given]
            spec.config["task_params"] = kept + [list(pair) for pair in task_params]
    return families, specs


def _save_trial(out: Path, record: dict) -> None:
    """Write one finished trial's file under ``out/trials``, whole or not at all."""
    path = trial_path(out, record["spec"])
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".json.partial")
    partial.write_text(json.dumps(record, indent=1))
    partial.replace(path)


def _campaign_meta(args, run, labels, controllers, sensings, task_params) -> dict:
    """Return meta.json: how the campaign ran (seed, jobs, families, conditions, speed)."""
    return {
        "seed": args.seed,
        "jobs": args.jobs,
        "backend": args.backend,
        "families": labels,
        "controllers": controllers,
        "sensing": {name: SENSING[name].description for name in sensings},
        "trials_per_cell": args.trials,
        "trials_done": len(run.records),
        "interrupted": run.interrupted,
        "wall_time": run.wall_time,
        "trials_per_second": run.trials_per_second,
        "task_params": dict(task_params),
    }


def _print_summary(run, n_specs: int, summary: dict, out: Path) -> None:
    """Print how many trials ran how fast, each controller's success per family, the files."""
    print(
        f"{len(run.records)} of {n_specs} trials in {run.wall_time:.1f} s"
        f" ({run.trials_per_second:.2f} trials/s)"
        + ("; interrupted: the report covers the finished trials" if run.interrupted else "")
    )
    for c in summary:
        cells = ", ".join(f"{f} {100 * e['success_rate']:.0f} %" for f, e in summary[c].items())
        print(f"  {c}: {cells}")
    print(f"wrote {out / 'report.md'}, {out / 'summary.json'}")


def _task_params(texts: list[str], through_graph: int) -> list[tuple[str, float]]:
    """NAME=VALUE pairs of --task-param, checked against TaskConfig.

    And, for --through-graph, against the controller node's parameters, which the graph runs set.
    """
    from .trial import task_config

    pairs = []
    for text in texts:
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise CliError(f"--task-param {text!r}: expected NAME=VALUE")
        pairs.append((name.strip(), value.strip()))
    try:
        config = task_config("geometric-quintic", pairs)
    except ValueError as exc:
        raise CliError(f"--task-param: {exc}") from exc
    if through_graph and pairs:
        from geograsp_controller.grasp_task import TaskConfig
        from geograsp_core.config_fields import parameter_fields

        node = {name for name, _, _ in parameter_fields(TaskConfig)}  # the node declares these
        missing = [name for name, _ in pairs if name not in node]
        if missing:
            raise CliError(
                f"--through-graph: {', '.join(missing)} not a parameter of the controller node, so"
                " the graph cannot run these trials as changed"
            )
    return [(name, getattr(config, name)) for name, _ in pairs]


def _interrupt_on_signals() -> None:
    """Ctrl-C and SIGTERM stop the campaign the same way.

    The finished trials are kept and reported. (Set explicitly: a shell starts background jobs with
    SIGINT ignored.)
    """
    import signal

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)


def _replay(path: Path) -> int:
    from .campaign import run_spec

    try:
        record = json.loads(path.read_text())
        spec = record["spec"]
        TrialSpec.from_dict(spec)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CliError(f"{path}: not a trial file: {exc}") from exc
    again = run_spec(spec)["result"]
    before = record.get("result", {})
    same = all(
        before.get(k) == again.get(k)
        for k in ("result", "position_error", "velocity_error", "transitions")
    )
    print(
        f"{spec['family']} {spec['controller']} seed {spec['seed']}: {again['result']}"
        + (
            f" ({again.get('failure')})"
            if again["result"] != "SUCCESS"
            else (
                f", contact {again['position_error'] * 1e3:.2f} mm,"
                f" {again['velocity_error'] * 1e3:.1f} mm/s"
            )
        )
    )
    for t, a, b, why in again.get("transitions", []):
        print(f"  t = {t:6.3f} s  {a} -> {b}: {why}")
    if before:
        print(
            "replay identical to the stored result"
            if same
            else "replay DIFFERS from the stored result"
        )
    return 0 if same or not before else 1


def _through_graph(records: list[dict], k: int, task_params=()) -> dict:
    """Run some finished trials through the node graph and demand the same trial.

    Run k of the finished trials through the node graph (run.py, lockstep) with the trial's seed
    and conditions as node parameters, and demand the same trial: the same transitions at the same
    simulated times and contact errors equal to 1e-9. Each difference is reported.
    """
    chosen = records[:: max(1, len(records) // k)][:k]
    rows = []
    if chosen:
        print(
            f"running {len(chosen)} of the trials through the node graph (run.py, lockstep; each"
            " takes about as long as a demo run) ...",
            file=sys.stderr,
            flush=True,
        )
    with tempfile.TemporaryDirectory(prefix="geograsp_eval_") as tmp:
        for number, rec in enumerate(chosen, 1):
            spec = rec["spec"]
            label = spec_label(spec)
            print(
                f"  through the graph ({number} of {len(chosen)}): {label}"
                f" {spec['controller']} seed {spec['seed']} ...",
                file=sys.stderr,
                flush=True,
            )
            graph = _graph_trial(spec, Path(tmp))
            differences = _differences(rec["result"], graph)
            rows.append(
                {
                    "family": label,
                    "controller": spec["controller"],
                    "seed": spec["seed"],
                    "in_process": rec["result"]["result"],
                    "graph": graph.get("result"),
                    "agree": not differences,
                    "differences": differences,
                    "graph_real_time_factor": graph.get("real_time_factor"),
                }
            )
            print(
                f"  through the graph: {label} {spec['controller']} {spec['seed']}:"
                f" in-process {rec['result']['result']}, graph {graph.get('result')}: "
                + ("identical" if not differences else "DIFFERENT: " + "; ".join(differences)),
                file=sys.stderr,
                flush=True,
            )
    return {"runs": rows, "agreement": sum(r["agree"] for r in rows) / len(rows) if rows else None}


def _graph_trial(spec: dict, tmp: Path) -> dict:
    """Run the trial ``spec`` through the node graph; return run.py's report of it.

    Its scenario written into ``tmp``, its seed and conditions as node parameters; a run that
    wrote no report gives ``{"result": "exit N"}``.
    """
    from geograsp_bringup.launch import run_runner

    from .trial import graph_parameters

    _, config = TrialSpec.from_dict(spec).build()
    scenario = dict(spec["scenario"], controller=spec["controller"])
    path = tmp / f"{spec['family']}-{spec['seed']}.yaml"
    path.write_text(yaml.safe_dump(scenario))
    report = tmp / "report.json"
    report.unlink(missing_ok=True)
    params = [
        arg
        for node, values in graph_parameters(config).items()
        for name, value in values.items()
        for arg in ("--param", f"{node}:{name}={_param_text(value)}")
    ]
    if config.duration is not None:
        params += ["--duration", str(config.duration)]
    run = run_runner(
        [
            "--scenario",
            str(path),
            "--seed",
            str(spec["seed"]),
            "--no-record",
            "--quiet",
            "--report",
            str(report),
            *params,
        ],
        timeout=600,
    )
    if report.exists():
        return json.loads(report.read_text())
    return {"result": f"exit {run.returncode}"}


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(repr(float(v)) for v in value) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def _differences(trial: dict, graph: dict, tolerance: float = 1e-9) -> list[str]:
    """Return what differs between an in-process trial and the same trial's run report.

    The contact errors must agree to ``tolerance``, absolute or relative (BLAS kernels may round
    the last bits of a large value differently in another process).
    """
    out = []
    if trial.get("result") != graph.get("result"):
        out.append(f"result {trial.get('result')} against {graph.get('result')}")
    ours = [tuple(t) for t in trial.get("transitions", [])]
    theirs = [tuple(t) for t in graph.get("transitions", [])]
    if ours != theirs:
        first = next(
            (i for i, (a, b) in enumerate(zip(ours, theirs)) if a != b),
            min(len(ours), len(theirs)),
        )
        mine = ours[first] if first < len(ours) else "none"
        other = theirs[first] if first < len(theirs) else "none"
        out.append(f"transition {first + 1}: {mine} against {other}")
    for key, report_key in (
        ("position_error", "position_error_m"),
        ("velocity_error", "velocity_error_mps"),
        ("acceleration_error", "acceleration_error_mps2"),
    ):
        a, b = trial.get(key), graph.get(report_key)
        if (a is None) != (b is None) or (
            a is not None and not math.isclose(a, b, rel_tol=tolerance, abs_tol=tolerance)
        ):
            out.append(f"{key} {a} against {b}")
    return out


def register_evaluate(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate", help="Monte Carlo evaluation of the controllers on the whole task"
    )
    p.add_argument("--trials", type=int, help="trials per family and controller")
    p.add_argument(
        "--families",
        default="thesis",
        help=(
            "comma-separated family names or groups: thesis (the default: "
            f"{','.join(FAMILIES)}), benchmarks (DGBench's and Columbia's protocols: "
            f"{','.join(BENCHMARK_FAMILIES)}), all"
        ),
    )
    p.add_argument(
        "--scenarios",
        nargs="+",
        metavar="PATH",
        help=(
            "your own scenarios instead of the families: scenario files, folders of them, or with"
            " --template a folder of trajectory CSVs (t,x,y,z[,qx,qy,qz,qw]); each is a family"
            " named by its file, run --trials times per controller (sensor noise and start pose"
            " drawn per trial)"
        ),
    )
    p.add_argument(
        "--template",
        metavar="SCENARIO.yaml",
        help="the scenario each CSV of --scenarios FOLDER replays its trajectory in",
    )
    p.add_argument(
        "--controllers", default=",".join(CONTROLLERS), help="comma-separated (default all)"
    )
    p.add_argument(
        "--sensing",
        default=DEFAULT_SENSING,
        help=(
            "comma-separated sensing conditions, each run on the same trials and reported apart"
            " (as FAMILY@CONDITION): "
            + "; ".join(f"{c.name}: {c.description}" for c in SENSING.values())
            + f" (default {DEFAULT_SENSING})"
        ),
    )
    p.add_argument("--out", metavar="DIR")
    p.add_argument("--jobs", type=int, default=2, help="parallel trials (default 2: both cores)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--backend",
        default="process",
        choices=("process", "dask", "serial"),
        help="process: local processes; dask: a Dask cluster (local, or --scheduler)",
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument(
        "--through-graph",
        type=int,
        default=0,
        metavar="K",
        help=(
            "also run K finished trials through the node graph (lockstep, the trial's seed and "
            "conditions) and demand the same trial; differences are reported"
        ),
    )
    p.add_argument(
        "--task-param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=(
            "change a task parameter (a TaskConfig field, e.g. close_lead=0.03) in every trial; "
            "repeatable; recorded in meta.json and in each trial file"
        ),
    )
    p.add_argument("--replay", metavar="TRIAL.json", help="run one stored trial again and compare")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_evaluate)
