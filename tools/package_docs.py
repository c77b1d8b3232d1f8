#!/usr/bin/env python3
"""Write the generated parts of the node packages' READMEs and the graph's topic table.

    .venv/bin/python tools/package_docs.py [--check]

The parameters come from the node's ``PARAMS`` (name, default, unit, range, read-only, description:
the one place they are declared); the topics from the node's own code: the ``topics.NAME`` its
publishers and subscriptions are created with (and the lockstep registration, for a participant).
Each README keeps its own text; only the parts between ``<!-- generated: NAME -->`` and ``<!-- end:
NAME -->`` are rewritten. ``--check`` writes nothing and exits 1 when a README is out of date (the
test suite runs it).
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.util
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# package -> its nodes: (node name in the graph, node module). The first node's sections are
# "topics" and "parameters", another's "<node> topics" and "<node> parameters".
NODES = {
    "sarcos_sim": [("sarcos_sim", "sarcos_sim.sim_node")],
    "optotrak_bridge": [("optotrak_bridge", "optotrak_bridge.bridge_node")],
    "ir_proximity": [("ir_proximity", "ir_proximity.ir_node")],
    "geograsp_controller": [("geograsp_controller", "geograsp_controller.controller_node")],
    "geograsp_recorder": [
        ("recorder", "geograsp_recorder.recorder_node"),
        ("live_view", "geograsp_recorder.live_node"),
    ],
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
    rows = [
        "| name | default | unit | range | runtime | description |",
        "|---|---|---|---|---|---|",
    ]
    for p in params:
        if p.choices:
            span = "one of " + ", ".join(f"`{c}`" if c else '`""`' for c in p.choices)
        elif p.min_value is not None or p.max_value is not None:
            lo = "" if p.min_value is None else f"{p.min_value:g}"
            hi = "" if p.max_value is None else f"{p.max_value:g}"
            span = f"{lo} .. {hi}"
        else:
            span = ""
        text = " ".join(p.description.split()).replace("|", "\\|")
        rows.append(
            f"| `{p.name}` | {_value(p.default)} | {p.unit} | {span} | "
            f"{'read-only' if p.read_only else 'settable'} | {text} |"
        )
    return "\n".join(rows)


def _definitions(module: str) -> tuple[ast.Module, dict[str, str]]:
    """``module``'s syntax tree and the names it imports from first-party modules.

    Name -> module.
    """
    tree = ast.parse(Path(importlib.util.find_spec(module).origin).read_text())
    package = module.rpartition(".")[0]
    imported = {}
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.ImportFrom)
            and node.module is not None
            or isinstance(node, ast.ImportFrom)
            and node.level
        ):
            source = ("." * node.level + (node.module or "")) if node.level else node.module
            source = importlib.util.resolve_name(source, package) if node.level else source
            if source.split(".")[0].startswith(
                ("geograsp", "sarcos_sim", "optotrak_bridge", "ir_proximity")
            ):
                imported.update({alias.asname or alias.name: source for alias in node.names})
    return tree, imported


def _scan(
    body: ast.AST,
    imported: dict[str, str],
    published: list[str],
    subscribed: list[str],
    depth: int,
) -> None:
    """Add the topics ``body`` creates publishers and subscriptions with.

    Follow calls of first-party functions and classes (a node's ``GroundTruthReader``, its lockstep
    registration) ``depth`` levels.
    """
    from geograsp_ros import topics

    calls = sorted(
        (n for n in ast.walk(body) if isinstance(n, ast.Call)),
        key=lambda n: (n.lineno, n.col_offset),
    )
    for call in calls:
        func = call.func
        if isinstance(func, ast.Name) and func.id in imported and depth > 0:
            tree, inner = _definitions(imported[func.id])
            for node in tree.body:
                if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == func.id:
                    _scan(node, inner, published, subscribed, depth - 1)
            continue
        if not isinstance(func, ast.Attribute):
            continue
        if func.attr == "create_publisher":
            into = published
        elif func.attr == "create_subscription" or (
            func.attr == "add" and ast.unparse(func.value).endswith("inputs")
        ):
            into = subscribed
        else:
            continue
        name = call.args[1] if len(call.args) > 1 else None
        if (
            isinstance(name, ast.Attribute)
            and isinstance(name.value, ast.Name)
            and name.value.id == "topics"
        ):
            topic = "/" + getattr(topics, name.attr).lstrip("/")
            if topic not in into:
                into.append(topic)


def declared_topics(module: str) -> tuple[list[str], list[str]]:
    """Return the topic names ``module`` publishes and subscribes, in the default namespace.

    As (published, subscribed): the names its publishers (``create_publisher``) and subscriptions
    (``create_subscription``, ``inputs.add``) are created with, in the order of its code, through
    the first-party helpers it calls and its classes' first-party bases. Topics named at run time
    (the recorder's, the simulator's answer topics) are not listed.
    """
    tree, imported = _definitions(module)
    published, subscribed = [], []
    _scan(tree, imported, published, subscribed, depth=2)
    for node in ast.walk(tree):  # and what its classes' first-party bases create (SensorNode)
        if not isinstance(node, ast.ClassDef):
            continue
        for base in node.bases:
            if isinstance(base, ast.Name) and base.id in imported:
                base_tree, base_imported = _definitions(imported[base.id])
                for inner in base_tree.body:
                    if isinstance(inner, ast.ClassDef) and inner.name == base.id:
                        _scan(inner, base_imported, published, subscribed, depth=2)
    return published, subscribed


def topic_list(node: str, module: str) -> str:
    published, subscribed = declared_topics(module)
    pubs = ", ".join(f"`{t}`" for t in published) or "none"
    subs = ", ".join(f"`{t}`" for t in subscribed) or "none"
    if node == "recorder":
        subs = "every topic of the graph"
    elif node == "live_view":
        subs += ", and each topic of the graph while a Foxglove client watches it"
    elif node == "sarcos_sim":
        subs += ", and the answer topics of the lockstep participants"
    return f"- publishes: {pubs}\n- subscribes: {subs}"


def graph_table() -> str:
    """Return the graph's topic table: each topic the nodes declare, who publishes and reads it.

    The recorder records every topic and is not listed as a reader; the live view reads what a
    Foxglove client watches.
    """
    publishers: dict[str, list[str]] = {}
    readers: dict[str, list[str]] = {}
    for nodes in NODES.values():
        for node, module in nodes:
            published, subscribed = declared_topics(module)
            for topic in published:
                publishers.setdefault(topic, []).append(node)
            for topic in subscribed:
                if node not in ("recorder", "live_view"):
                    readers.setdefault(topic, []).append(node)
    rows = ["| topic | published by | read by |", "|---|---|---|"]
    for topic in sorted(set(publishers) | set(readers)):
        pubs = ", ".join(publishers.get(topic, [])) or "outside the graph"
        subs = ", ".join(readers.get(topic, [])) or "-"
        rows.append(f"| `{topic}` | {pubs} | {subs} |")
    return "\n".join(rows)


def render(text: str, parts: dict[str, str], path: Path) -> str:
    for name, body in parts.items():
        pattern = re.compile(rf"(<!-- generated: {name} -->\n).*?(<!-- end: {name} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(
                f"{path}: no '<!-- generated: {name} -->' ... '<!-- end: {name} -->' section"
            )
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    return text


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check", action="store_true", help="exit 1 when a README is out of date; write nothing"
    )
    args = parser.parse_args()
    stale = []
    for package, nodes in NODES.items():
        path = ROOT / "packages" / package / "README.md"
        text = path.read_text()
        parts = {}
        for k, (node, module) in enumerate(nodes):
            prefix = "" if k == 0 else f"{node} "
            parts[prefix + "topics"] = topic_list(node, module)
            parts[prefix + "parameters"] = parameter_table(module)
        new = render(text, parts, path)
        if new != text:
            stale.append(str(path.relative_to(ROOT)))
            if not args.check:
                path.write_text(new)
    path = ROOT / "docs" / "architecture.md"
    text = path.read_text()
    new = render(text, {"graph topics": graph_table()}, path)
    if new != text:
        stale.append(str(path.relative_to(ROOT)))
        if not args.check:
            path.write_text(new)
    if stale:
        print(("out of date: " if args.check else "rewrote: ") + ", ".join(stale))
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
