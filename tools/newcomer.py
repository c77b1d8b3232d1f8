#!/usr/bin/env python3
"""Follow README.md and docs/ as a newcomer does, on this clone; fail on what nobody should meet.

The pages are read in the order README.md links them (then any page it does not link). From each:

- every example typed at a prompt (a ``$ `` line in a code block, with its continuation lines) is
  run as printed, from the clone's root;
- every command a page shows as a synopsis (a code-block line that starts with ``./run.py`` or
  ``geograsp``) or names inline (`` `geograsp NAME ...` ``) gets ``--help``, the newcomer's first
  step with a command; a recording tool named inline on ``BAG`` is run on the demo's recording.

``geograsp`` is run as ``./geograsp`` (the docs say so). An example that names a recording of the
docs' own day (``recordings/geograsp_...``, or ``BAG``) is given the newest recording the demo made
instead. Each command is done once, where the pages meet it first.
A server (``geograsp view``, ``--live``) is stopped with SIGINT after a few seconds.

A step fails on a Python traceback, an error message with nothing after its colon (``error:``,
``cannot read ()``), or an exit status the docs do not give (0, 1, 2 and 130). The files the
examples name and change in the clone (a figure, a CSV, a clip) are put back as they were.
Exit status: 0 every step passed, 1 a step failed, 2 bad usage.

Usage: ``python3 tools/newcomer.py [--timeout S] [--list]``
"""

from __future__ import annotations

import argparse
import re
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCUMENTED_EXIT = {0, 1, 2, 130}
SERVE_SECONDS = 8.0  # a server is stopped (SIGINT) after this long
SERVERS = (re.compile(r"^\./geograsp view\b"), re.compile(r"--live\b"))
EMPTY_ERRORS = (
    re.compile(r"(?im)\berror:[ \t]*$"),  # "error:" and nothing after it
    re.compile(r"\(\)"),  # "cannot read ()": an exception without a message
    re.compile(r"(?m)\b\w*(Error|Exception|EndOfFile):[ \t]*$"),  # "EndOfFile: ", no words
)
TRACEBACK = "Traceback (most recent call last)"


@dataclass(frozen=True)
class Step:
    """One thing a newcomer does: a page, and the command line as typed."""

    page: str
    command: str
    kind: str  # "example" (run as printed) or "help" (the command's --help)


def page_order(root: Path = ROOT) -> list[Path]:
    """README.md, then the docs pages in the order README.md links them, then the others."""
    readme = root / "README.md"
    linked = re.findall(r"\]\((docs/[\w./-]+\.md)\)", readme.read_text())
    pages = [readme]
    for name in linked:
        page = root / name
        if page.is_file() and page not in pages:
            pages.append(page)
    pages += [p for p in sorted((root / "docs").glob("*.md")) if p not in pages]
    return pages


def _help_of(words: list[str]) -> str | None:
    """``COMMAND [SUBCOMMAND...] --help`` for a command line's leading words (no options)."""
    if not words:
        return None
    if words[0] == "./run.py":
        return "./run.py --help"
    lead = ["./geograsp"]
    for word in words[1:3]:  # a command and at most one subcommand (calibrate collect)
        if not re.fullmatch(r"[a-z][a-z-]*", word):
            break
        lead.append(word)
    return " ".join(lead + ["--help"])


def steps_of(page: Path, root: Path = ROOT) -> list[Step]:
    """Return the steps of one page, in the page's order."""
    text = page.read_text()
    name = str(page.relative_to(root))
    found: list[tuple[int, Step]] = []
    for match in re.finditer(r"^ *```[\w-]*\n(.*?)^ *```", text, re.S | re.M):
        lines = match.group(1).splitlines()
        i = 0
        while i < len(lines):
            line = lines[i].strip()
            if line.startswith("$ "):
                command = line[2:]
                while command.endswith("\\") and i + 1 < len(lines):
                    i += 1
                    command = command[:-1].rstrip() + " " + lines[i].strip()
                found.append((match.start(), Step(name, command, "example")))
            elif re.match(r"(\./run\.py|geograsp)( |$)", line):
                help_line = _help_of(line.split())
                if help_line:
                    found.append((match.start(), Step(name, help_line, "help")))
            i += 1
    for match in re.finditer(r"`((?:\./)?geograsp [a-z][a-z-]*(?: [a-z][a-z-]*)?)([^`]*)`", text):
        if re.fullmatch(r" BAG( --out clip\.gif)?", match.group(2)):
            # a recording tool on "BAG": the newcomer points it at the demo's recording
            found.append((match.start(), Step(name, match.group(0).strip("`"), "example")))
        help_line = _help_of(match.group(1).split())
        if help_line:
            found.append((match.start(), Step(name, help_line, "help")))
    return [step for _, step in sorted(found, key=lambda item: item[0])]


def all_steps(root: Path = ROOT) -> list[Step]:
    """Every page's steps in reading order, each command once (where it is met first)."""
    steps, seen = [], set()
    for page in page_order(root):
        for step in steps_of(page, root):
            if step.command not in seen:
                seen.add(step.command)
                steps.append(step)
    return steps


def prepared(command: str, root: Path = ROOT) -> str:
    """Return the command as the newcomer types it here: ``./geograsp``, today's recording."""
    if command.startswith("geograsp "):
        command = "./" + command
    made = sorted((root / "recordings").glob("geograsp_*"), key=lambda p: p.stat().st_mtime)
    if made:
        newest = f"recordings/{made[-1].name}"
        command = re.sub(r"recordings/geograsp_\w+", newest, command)
        command = re.sub(r"\bBAG\b", newest, command)
    return command


def problems(output: str, code: int | None) -> list[str]:
    """List what a newcomer should never meet in a command's output and exit status."""
    found = []
    if TRACEBACK in output:
        found.append("a Python traceback")
    for pattern in EMPTY_ERRORS:
        hit = pattern.search(output)
        if hit:
            line = output[: hit.end()].splitlines()[-1] if output[: hit.end()] else ""
            found.append(f"an empty error message: {line.strip()!r}")
    if code is None:
        found.append("did not finish")
    elif code not in DOCUMENTED_EXIT:
        found.append(f"exit status {code}, which the docs do not give")
    return found


def run_step(step: Step, timeout: float, root: Path = ROOT) -> tuple[int | None, str, float]:
    """Run one step from the clone's root: (exit status or None, output, wall s)."""
    command = prepared(step.command, root)
    server = any(p.search(command) for p in SERVERS) and "--help" not in command
    start = time.monotonic()
    proc = subprocess.Popen(
        shlex.split(command),
        cwd=root,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    try:
        output, _ = proc.communicate(timeout=SERVE_SECONDS if server else timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            output, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            output, _ = proc.communicate()
            return None, output, time.monotonic() - start
        if not server:
            return None, output, time.monotonic() - start
    return proc.returncode, output, time.monotonic() - start


def _git_state(root: Path) -> set[str]:
    out = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return set(out.splitlines())


def named_paths(steps: list[Step]) -> set[str]:
    """Return the relative file paths the steps' commands name (their inputs and outputs)."""
    names = set()
    for step in steps:
        for word in shlex.split(step.command):
            for part in word.split("="):
                if re.fullmatch(r"[\w./-]+\.[a-z]{2,4}", part) and not part.startswith("/"):
                    names.add(part)
    return names


def _restore(root: Path, before: set[str], named: set[str]) -> list[str]:
    """Undo what the examples did to the files they name; return the paths put back.

    Only a file a step names is touched (an output such as ``desired.csv`` or the plan's figure):
    a file somebody edits meanwhile stays as it is.
    """
    undone = []
    for line in sorted(_git_state(root) - before):
        status, path = line[:2], line[3:]
        if path not in named:
            continue
        if status == "??":
            (root / path).unlink(missing_ok=True)
        else:
            subprocess.run(["git", "checkout", "--", path], cwd=root, check=True)
        undone.append(path)
    return undone


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=600.0, help="per step, s (default 600)")
    parser.add_argument("--list", action="store_true", help="print the steps, run nothing")
    args = parser.parse_args(argv)
    if not args.timeout > 0:
        parser.error(f"--timeout must be positive, got {args.timeout}")
    steps = all_steps()
    if args.list:
        for step in steps:
            print(f"{step.page:28s} {step.kind:8s} {step.command}")
        return 0
    before = _git_state(ROOT)
    failed = 0
    try:
        for number, step in enumerate(steps, 1):
            code, output, wall = run_step(step, args.timeout)
            found = problems(output, code)
            failed += bool(found)
            verdict = "ok" if not found else "FAILED: " + "; ".join(found)
            print(
                f"[{number}/{len(steps)}] {step.page}: {prepared(step.command)}"
                f" -> exit {code}, {wall:.1f} s: {verdict}",
                flush=True,
            )
            if found:
                print("    " + "\n    ".join(output.strip().splitlines()[-15:]), flush=True)
    finally:
        undone = _restore(ROOT, before, named_paths(steps))
        if undone:
            print(f"restored the clone: {', '.join(undone)}")
    print(f"{len(steps) - failed} of {len(steps)} steps passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
