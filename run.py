#!/usr/bin/env python3
"""Run the geograsp node graph: the simulated cell, the sensors, the controller and the recorder.

    ./run.py [--scenario FILE] [--duration S] [--record DIR | --no-record] [--report FILE.json]
             [--domain-id N] [--only NODE,...] [--real-time-factor F]

Runs with the system python3: sets up ``.venv`` when needed (tools/setup_env.py) and re-executes
itself inside it. Every node is its own process, its output prefixed with its name. The runner
waits until the graph is connected, runs for the duration, then stops every node with SIGINT
(SIGTERM, then SIGKILL, if a node does not stop). Ctrl-C and SIGTERM stop the run the same way. A
node that dies stops the run: the runner names it and exits 2.

Exit status: 0 the grasp succeeded (or, when --only leaves the controller out, the run completed;
or the run was stopped by Ctrl-C/SIGTERM and every node stopped cleanly), 1 the run finished but
the grasp failed or did not happen, 2 error (bad option or scenario, a node failed or died), 130
interrupted before the graph came up.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV_PYTHON = ROOT / ".venv" / "bin" / "python"


def _in_venv() -> bool:
    return Path(sys.prefix).resolve() == (ROOT / ".venv").resolve()


def _bootstrap() -> None:
    """Set up .venv if needed and re-execute this script with its interpreter."""
    if _in_venv():
        return
    sys.path.insert(0, str(ROOT / "tools"))
    import setup_env  # noqa: E402  (standard library only)

    try:
        setup_env.setup(quiet=True)
    except setup_env.SetupError as exc:
        print(f"run.py: environment set-up failed: {exc}", file=sys.stderr)
        sys.exit(2)
    os.execv(str(VENV_PYTHON), [str(VENV_PYTHON), str(Path(__file__).resolve()), *sys.argv[1:]])


if __name__ == "__main__":
    _bootstrap()
    from geograsp_bringup.runner import main  # noqa: E402

    sys.exit(main(sys.argv[1:], root=ROOT))
