"""The quiet import: a module's C-level banner is dropped, and output after it is kept."""

from __future__ import annotations

import subprocess
import sys
import textwrap

BANNER_MODULE = textwrap.dedent(
    """
    import ctypes
    import os

    libc = ctypes.CDLL(None)
    libc.printf(b"banner on C stdout\\n")
    os.write(2, b"banner on fd 2\\n")
    VALUE = 42
    """
)

IMPORTER = textwrap.dedent(
    """
    import ctypes
    import sys

    from geograsp_core.quiet_import import import_quietly

    print("before", flush=True)
    module = import_quietly("banner_module")
    assert import_quietly("banner_module") is module
    print("after", module.VALUE, flush=True)
    print("to stderr", file=sys.stderr, flush=True)
    libc = ctypes.CDLL(None)
    libc.printf(b"C after\\n")
    libc.fflush(None)
    """
)


def test_a_banner_printed_while_importing_is_dropped_and_later_output_kept(tmp_path):
    """A banner printed while importing is dropped and later output kept.

    Pass: importing a module that prints on the C stdout and on fd 2 shows neither line, to a pipe
    or to a file; Python's and C's output before and after the import arrive in order.
    """
    (tmp_path / "banner_module.py").write_text(BANNER_MODULE)
    command = [sys.executable, "-c", IMPORTER]
    piped = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert piped.returncode == 0, piped.stderr
    assert piped.stdout == "before\nafter 42\nC after\n"
    assert piped.stderr == "to stderr\n"
    out, err = tmp_path / "out.txt", tmp_path / "err.txt"
    with out.open("w") as out_file, err.open("w") as err_file:
        subprocess.run(
            command, cwd=tmp_path, stdout=out_file, stderr=err_file, timeout=60, check=True
        )
    assert out.read_text() == "before\nafter 42\nC after\n"
    assert err.read_text() == "to stderr\n"
