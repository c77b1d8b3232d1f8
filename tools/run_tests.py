#!/usr/bin/env python3
"""Run the whole test suite: set up .venv if needed, then pytest inside it.

    python3 tools/run_tests.py [pytest arguments]

Exit status is pytest's, except that "no tests collected" (pytest's 5) counts as a failure (1).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

import setup_env  # noqa: E402  (standard library only)


def main(argv: list[str]) -> int:
    try:
        took = setup_env.setup(quiet=True)
    except setup_env.SetupError as exc:
        print(f"run_tests: environment set-up failed: {exc}", file=sys.stderr)
        return 2
    print(f"[run_tests] environment ready ({took:.1f} s); running pytest", flush=True)
    code = subprocess.call([str(setup_env.VENV_PYTHON), "-m", "pytest", *argv], cwd=ROOT)
    if code == 5:
        print("[run_tests] pytest collected no tests: failing", file=sys.stderr)
        return 1
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
