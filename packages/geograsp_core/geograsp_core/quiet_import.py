"""Import a compiled module whose initialisation prints a banner on the C standard output.

PyBullet's module initialisation writes ``pybullet build time: ...``, so every command and node
that imports it would print that line (even ``geograsp --help``). The banner is written while the
C standard output and error point at the null device; the C library's buffers are flushed before
they are restored, so nothing of it reaches the terminal or a pipe later. What Python prints
before and after is unaffected.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
import threading
from types import ModuleType

_LOCK = threading.Lock()
_LIBC = ctypes.CDLL(None)
_SILENCED_FDS = (1, 2)  # the C standard output and error


def import_quietly(name: str) -> ModuleType:
    """Import module ``name`` with the process's C-level standard output and error silenced.

    PyBullet writes its banner to whichever of fds 1 and 2 is open to a terminal or file, so both
    point at the null device during the import. A module already imported is returned as is.
    Import errors propagate unchanged (as exceptions; nothing of them is printed here).
    """
    module = sys.modules.get(name)
    if module is not None:
        return module
    with _LOCK:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
        _LIBC.fflush(None)
        saved = {fd: os.dup(fd) for fd in _SILENCED_FDS}
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            try:
                for fd in _SILENCED_FDS:
                    os.dup2(devnull, fd)
            finally:
                os.close(devnull)
            try:
                return importlib.import_module(name)
            finally:
                _LIBC.fflush(None)
                for fd, copy in saved.items():
                    os.dup2(copy, fd)
        finally:
            for copy in saved.values():
                os.close(copy)
