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


def _restated(docstring: str) -> float:
    """Return how closely a docstring's next sentence repeats its summary (1: word for word)."""
    import difflib
    import re

    parts = docstring.split("\n\n")
    if len(parts) < 2:
        return 0.0

    def words(text: str) -> list[str]:
        return re.sub(r"[^a-z0-9 ]", "", text.lower()).split()

    summary = words(parts[0])
    following = words(re.split(r"(?<=[.!?])\s", " ".join(parts[1].split()))[0])
    if not summary or not following:
        return 0.0
    return difflib.SequenceMatcher(None, summary, following[: len(summary) + 3]).ratio()


def test_no_docstring_restates_its_summary_as_its_next_sentence():
    """No docstring restates its summary as its next sentence.

    Pass: in every module, class and function of packages/, the sentence after the summary line
    shares less than 72 % of its words, in order, with the summary (a detail, not the summary
    again); a docstring that repeats it word for word scores 1.
    """
    import ast

    repeated = "Return the readings of the sensor.\n\nThe readings of the sensor, oldest first."
    assert _restated(repeated) >= 0.72  # the check itself catches one
    found = []
    for path in sorted((REPO / "packages").rglob("*.py")):
        if {"build", "install"} & set(path.relative_to(REPO).parts):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                doc = ast.get_docstring(node)
                if doc and _restated(doc) >= 0.72:
                    where = f"{path.relative_to(REPO)}:{getattr(node, 'lineno', 1)}"
                    found.append(f"{where} {doc.splitlines()[0]}")
    assert not found, "\n".join(found)
