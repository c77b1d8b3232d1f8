"""A process holding several geograsp nodes (ROS 2 composition, as rclpy has it).

    python -m geograsp_bringup.container NODE_JSON [NODE_JSON ...]

Each NODE_JSON is ``{"name": ..., "factory": "package.module:Class", "arguments": [...]}``: the
node class and its own ROS arguments (``--ros-args --params-file ... -p name:=value -r from:=to``,
as a node process gets them on its command line). The nodes are built in the order given and share
one process, one context (one DDS participant) and one executor; each keeps its name, parameters,
topics, lockstep registration and work-loop thread (:func:`geograsp_ros.node_runtime.run_nodes`).
The runner starts containers for ``run.py --compose``.
"""

from __future__ import annotations

import importlib
import json
import sys


def node_maker(spec: dict):
    """Return a function that builds the node of one NODE_JSON with its own arguments."""
    module, _, name = spec["factory"].partition(":")
    cls = getattr(importlib.import_module(module), name)
    arguments = list(spec.get("arguments", []))

    def make():
        return cls(cli_args=arguments, use_global_arguments=False)

    return make


def main(argv: list[str] | None = None) -> int:
    from geograsp_ros.node_runtime import run_nodes

    specs = [json.loads(text) for text in (sys.argv[1:] if argv is None else argv)]
    if not specs:
        print(
            "usage: python -m geograsp_bringup.container NODE_JSON [NODE_JSON ...]",
            file=sys.stderr,
        )
        return 2
    return run_nodes([node_maker(spec) for spec in specs], args=[])


if __name__ == "__main__":
    raise SystemExit(main())
