"""Static check of the whole tree: no unused imports, undefined names or redefinitions (pyflakes)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_pyflakes_is_clean():
    """Pass: pyflakes reports nothing for packages/, run.py, tools/, test/ and bench/."""
    targets = [str(REPO / p) for p in ("packages", "run.py", "tools", "test", "bench")]
    result = subprocess.run([sys.executable, "-m", "pyflakes", *targets], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_test_files_import_at_the_top():
    """Pass: no test file silences pycodestyle's import-position check (E402): tests import at their top."""
    needle = "noqa: " + "E402"          # spelled in two parts, so that this file does not match itself
    offenders = [str(path.relative_to(REPO)) for path in [*REPO.glob("test/*.py"), *REPO.glob("packages/*/test/*.py")]
                 if needle in path.read_text()]
    assert not offenders, offenders
