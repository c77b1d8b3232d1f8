#!/usr/bin/env python3
"""Write the generated parts of each node package's README: its topics and its parameter table.

    .venv/bin/python tools/package_docs.py [--check]

The parameters come from the node's ``PARAMS`` (name, default, unit, range, read-only, description: the
one place they are declared); the topics from the runner's graph description. Each README keeps its own
text; only the parts between ``<!-- generated: NAME -->`` and ``<!-- end: NAME -->`` are rewritten.
``--check`` writes nothing and exits 1 when a README is out of date (the test suite runs it).
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# package -> (node name in the graph, node module)
NODES = {
    "sarcos_sim": ("sarcos_sim", "sarcos_sim.sim_node"),
    "optotrak_bridge": ("optotrak_bridge", "optotrak_bridge.bridge_node"),
    "ir_proximity": ("ir_proximity", "ir_proximity.ir_node"),
    "geograsp_controller": ("geograsp_controller", "geograsp_controller.controller_node"),
    "geograsp_recorder": ("recorder", "geograsp_recorder.recorder_node"),
}


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'`"{value}"`' if value else '`""`'
    if isinstance(value, (list, tuple)):
        return "`[" + ", ".join(str(v) for v in value) + "]`"
    return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"


def parameter_table(module: str) -> str:
    params = importlib.import_module(module).PARAMS
    rows = ["| name | default | unit | range | runtime | description |", "|---|---|---|---|---|---|"]
    for p in params:
        if p.choices:
            span = "one of " + ", ".join(f"`{c}`" if c else "`\"\"`" for c in p.choices)
        elif p.min_value is not None or p.max_value is not None:
            lo = "" if p.min_value is None else f"{p.min_value:g}"
            hi = "" if p.max_value is None else f"{p.max_value:g}"
            span = f"{lo} .. {hi}"
        else:
            span = ""
        text = " ".join(p.description.split()).replace("|", "\\|")
        rows.append(f"| `{p.name}` | {_value(p.default)} | {p.unit} | {span} | "
                    f"{'read-only' if p.read_only else 'settable'} | {text} |")
    return "\n".join(rows)


def topic_list(node: str) -> str:
    from geograsp_bringup.runner import PUBLISHES, SUBSCRIBES

    pubs = ", ".join(f"`{t}`" for t in PUBLISHES.get(node, ())) or "none"
    subs = ", ".join(f"`{t}`" for t in SUBSCRIBES.get(node, ())) or "none"
    if node == "recorder":
        subs = "every topic of the graph"
    return f"- publishes: {pubs}\n- subscribes: {subs}"


def render(text: str, parts: dict[str, str], path: Path) -> str:
    for name, body in parts.items():
        pattern = re.compile(rf"(<!-- generated: {name} -->\n).*?(<!-- end: {name} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"{path}: no '<!-- generated: {name} -->' ... '<!-- end: {name} -->' section")
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 when a README is out of date; write nothing")
    args = parser.parse_args()
    stale = []
    for package, (node, module) in NODES.items():
        path = ROOT / "packages" / package / "README.md"
        text = path.read_text()
        new = render(text, {"topics": topic_list(node), "parameters": parameter_table(module)}, path)
        if new != text:
            stale.append(str(path.relative_to(ROOT)))
            if not args.check:
                path.write_text(new)
    if stale:
        print(("out of date: " if args.check else "rewrote: ") + ", ".join(stale))
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
