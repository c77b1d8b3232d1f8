"""A process holding several geograsp nodes (ROS 2 composition, as rclpy has it).

    python -m geograsp_bringup.container NODE_JSON [NODE_JSON ...]

Each NODE_JSON is ``{"name": ..., "factory": "package.module:Class", "arguments": [...]}``: the
node class and its own ROS arguments (``--ros-args --params-file ... -p name:=value -r from:=to``,
as a node process gets them on its command line). The nodes are built in the order given and share
one process, one context (one DDS participant) and one executor; each keeps its name, parameters,
topics, lockstep registration and work-loop thread (:func:`geograsp_ros.node_runtime.run_nodes`).
The runner starts every node process this way: a container per group for ``run.py --compose``,
a container of one node for ``--no-compose``.

A SIGINT or SIGTERM while the process is still importing its nodes' modules (Ctrl-C before the
graph is up) ends it with exit status 128 + the signal's number and no traceback; from then on
the nodes take either as a clean stop.
"""

from __future__ import annotations

import signal
import sys


def _stopped_while_starting(signum, _frame) -> None:
    raise SystemExit(128 + signum)


signal.signal(signal.SIGINT, _stopped_while_starting)
signal.signal(signal.SIGTERM, _stopped_while_starting)

import importlib  # noqa: E402  (after the handler: a Ctrl-C during the imports is quiet)
import json  # noqa: E402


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
    from geograsp_ros.node_runtime import end_process

    end_process(main())
