"""The user documentation.

Short README, generated package references up to date, no work-log residue.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
USER_DOCS = [
    REPO / "README.md",
    *sorted((REPO / "docs").rglob("*.md")),
    *sorted((REPO / "packages").glob("*/README.md")),
]


def test_readme_is_at_most_250_lines():
    """Pass: the README has at most 250 lines (the reference lives in docs/)."""
    assert len((REPO / "README.md").read_text().splitlines()) <= 250


def test_package_readmes_list_the_declared_parameters():
    """Package readmes list the declared parameters.

    Pass: every node package's README has the topics and parameter table that tools/package_docs.py
    generates from the node's declarations, and docs/architecture.md the graph's table of who
    publishes and reads each topic (run it without --check to update them).
    """
    result = subprocess.run(
        [sys.executable, str(REPO / "tools" / "package_docs.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_every_package_has_a_readme():
    """Pass: each package folder under packages/ has a README.md."""
    missing = [
        p.name
        for p in (REPO / "packages").iterdir()
        if p.is_dir() and not (p / "README.md").is_file()
    ]
    assert not missing, missing


def test_user_docs_hold_no_issue_numbers_or_commit_hashes():
    """User docs hold no issue numbers or commit hashes.

    Pass: no user document names an issue (#12), a commit hash or a work session, and none links
    outside the repository by a relative path.
    """
    wrong = []
    for path in USER_DOCS:
        for number, line in enumerate(path.read_text().splitlines(), 1):
            for pattern in (
                r"(?<![\w&/])#\d{1,3}\b",
                r"\b(?:commit|before|after|on) [0-9a-f]{7,40}\b",
                r"\b[Ss]ession \d+\b",
                r"\]\(\.\./\.\./\.\./",
                r"\.\./shared",
            ):
                if re.search(pattern, line):
                    wrong.append(f"{path.relative_to(REPO)}:{number}: {line.strip()[:100]}")
    assert not wrong, "\n".join(wrong)


def test_user_docs_link_to_files_that_exist():
    """User docs link to files that exist.

    Pass: every relative link and image in the user docs names a file or folder that exists,
    relative to the document that holds it (as markdown viewers resolve it).
    """
    broken = []
    for path in USER_DOCS:
        for number, line in enumerate(path.read_text().splitlines(), 1):
            for match in re.finditer(r"\]\(([^)\s]+)\)", line):
                target = match.group(1)
                if re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                    continue  # a URL or a section of the same page
                if not (path.parent / target.split("#")[0]).exists():
                    broken.append(f"{path.relative_to(REPO)}:{number}: {target}")
    assert not broken, "\n".join(broken)


def test_the_testing_pages_example_runs_in_a_folder_of_its_own(tmp_path):
    """The testing page's example runs in a folder of its own.

    Pass: the first Python block of docs/testing.md, written to a folder outside the clone, passes
    flake8 and pep257 under the project's rules and passes when run there with the clone's Python
    (`.venv/bin/python -m pytest my_tests/`): its fixtures come from the installed plugin, not
    from this repository's conftest.
    """
    page = (REPO / "docs" / "testing.md").read_text()
    example = re.search(r"```python\n(.*?)```", page, re.S).group(1)
    assert "assert " in example  # an example that asserts what it claims
    folder = tmp_path / "my_tests"
    folder.mkdir()
    (folder / "test_example.py").write_text(example)
    lint = subprocess.run(
        [sys.executable, "-m", "flake8", "--config", str(REPO / ".flake8"), str(folder)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert lint.returncode == 0, lint.stdout + lint.stderr
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "my_tests/"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0 and "1 passed" in run.stdout, run.stdout[-3000:] + run.stderr


def test_the_readmes_command_table_names_every_geograsp_command():
    """The README's command table names every geograsp command.

    Pass: each subcommand of `geograsp` (the CLI's own parser) appears as `geograsp NAME` in a
    row of README.md's table of commands, and `plan`'s row says it takes an object trajectory
    (CSV), as the command does.
    """
    import argparse
    import re

    from geograsp_bringup.cli import build_parser

    parser = build_parser()
    commands = next(
        a for a in parser._actions if isinstance(a, argparse._SubParsersAction)
    ).choices
    text = (REPO / "README.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| `geograsp ")]
    named = {m for row in rows for m in re.findall(r"geograsp (\w[\w-]*)", row.split("|")[1])}
    assert set(commands) <= named, f"missing from the README's table: {set(commands) - named}"
    plan = next(row for row in rows if row.startswith("| `geograsp plan`"))
    assert "trajectory" in plan and "CSV" in plan, plan


def _newcomer():
    import importlib.util

    spec = importlib.util.spec_from_file_location("newcomer", REPO / "tools" / "newcomer.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["newcomer"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_newcomer_walk_finds_the_docs_commands_and_flags_what_nobody_should_meet():
    """The newcomer walk finds the docs' commands and flags what nobody should meet.

    Pass: tools/newcomer.py reads README.md first and finds its demo, a recording tool run on the
    demo's recording, the plan example of docs/controller.md as printed and every calibrate
    subcommand's --help; its check passes a clean exit and flags a traceback, an empty error
    message (both forms the docs' readers met) and an exit status the docs do not give; it puts
    back only the files a step names (the plan example's figure and CSV), not others.
    """
    newcomer = _newcomer()
    steps = newcomer.all_steps()
    assert steps[0].page == "README.md"
    commands = [s.command for s in steps]
    assert "./run.py" in commands and "geograsp inspect BAG" in commands
    plan = "geograsp plan --object docs/examples/thrown_ball.csv"
    assert any(c.startswith(plan) for c in commands)
    for sub in ("collect", "kinematics", "collect-torques", "gravity", "ir", "albedo"):
        assert f"./geograsp calibrate {sub} --help" in commands
    assert len(commands) == len(set(commands))
    assert newcomer.problems("wrote out.csv\n", 0) == []
    assert newcomer.problems("Traceback (most recent call last):\n  File ...", 1)
    assert newcomer.problems("geograsp inspect: error: x.mcap: cannot read ()\n", 2)
    assert newcomer.problems("torn record: EndOfFile: \n", 0)
    assert newcomer.problems("", 3) == ["exit status 3, which the docs do not give"]
    named = newcomer.named_paths(steps)
    assert {"docs/figures/plan_example.png", "desired.csv", "clip.gif"} <= named
    assert "docs/testing.md" not in named and "README.md" not in named
