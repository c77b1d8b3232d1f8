#!/usr/bin/env python3
"""Run the geograsp node graph: the simulated cell, the sensors, the controller and the recorder.

    ./run.py [--scenario FILE] [--duration S] [--record DIR | --no-record] [--report FILE.json]
             [--domain-id N] [--only NODE,...] [--real-time-factor F]

Runs with the system python3: sets up ``.venv`` when needed (tools/setup_env.py) and re-executes
itself inside it. The nodes run composed in two processes (the cell; the controller with the
recorder), or one process per node with --no-compose; each node's output is prefixed with its
name. The runner waits until the graph is connected, runs for the duration, then stops every node
with SIGINT (SIGTERM, then SIGKILL, if a node does not stop). Ctrl-C and SIGTERM stop the run the
same way. A node that dies stops the run: the runner names it and exits 2.

Exit status: 0 the grasp succeeded (or, when --only leaves the controller out, the run completed;
or the run was stopped by Ctrl-C/SIGTERM and every node stopped cleanly), 1 the run finished but
the grasp failed or did not happen, 2 error (bad option or scenario, a node failed or died), 130
interrupted before the graph came up.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent


if __name__ == "__main__":
    try:
        sys.path.insert(0, str(ROOT / "tools"))
        import setup_env  # noqa: E402  (standard library only)

        setup_env.run_inside_venv(__file__, "run.py")
        # a Ctrl-C while the runner's modules load is taken once it can stop cleanly (raised in
        # the middle of a compiled module's import it would surface as that module's error)
        early: list[int] = []
        signal.signal(signal.SIGINT, lambda signum, _frame: early.append(signum))
        from geograsp_bringup.runner import main  # noqa: E402

        code = main(sys.argv[1:], root=ROOT, early_signals=early)
    except KeyboardInterrupt:  # Ctrl-C before the runner took over its signals: no node yet
        print("[run.py] interrupted before any node was started (exit 130)", file=sys.stderr)
        code = 130
    sys.exit(code)
