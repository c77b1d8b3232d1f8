"""Static checks of the whole tree, as ament lints a package: flake8 with pep257 docstrings."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _flake8(*paths: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "flake8", *paths],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_flake8_and_pep257_are_clean():
    """Pass: flake8 reports nothing for the whole tree.

    That is pyflakes (no unused imports, undefined names or redefinitions), pycodestyle at 99
    columns and pep257 docstrings, with ament's ignore list (.flake8).
    """
    result = _flake8(".")
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_lint_configuration_catches_what_ament_would(tmp_path):
    """Pass: with .flake8, a 100-column line and a summary without a period are reported."""
    bad = tmp_path / "bad.py"
    bad.write_text(
        "def f():\n"
        '    """Summary without a period"""\n'
        f"    return {'1' * 89}\n"
    )
    result = _flake8("--config", str(REPO / ".flake8"), str(bad))
    assert result.returncode == 1
    assert "E501" in result.stdout and "D400" in result.stdout, result.stdout


def test_test_files_import_at_the_top():
    """Test files import at the top.

    Pass: no test file silences pycodestyle's import-position check (E402): tests import at their
    top.
    """
    needle = "noqa: " + "E402"  # spelled in two parts, so that this file does not match itself
    offenders = [
        str(path.relative_to(REPO))
        for path in [*REPO.glob("test/*.py"), *REPO.glob("packages/*/test/*.py")]
        if needle in path.read_text()
    ]
    assert not offenders, offenders
