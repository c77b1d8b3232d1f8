"""The benchmark scripts keep up with the code they measure."""

from __future__ import annotations

import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_trial_profiler_finds_every_function_it_times():
    """The trial profiler finds every function it times.

    Pass: bench/profile_trial.py wraps every function its parts name (a function moved or renamed
    by a refactoring fails here, not on the next person who profiles), and unwrapping restores
    each one.
    """
    profile = _load("profile_trial")
    undo = profile._install(profile.PartClock())
    try:
        wrapped = {(id(owner), attr) for owner, attr, _ in undo}
        assert len(wrapped) >= sum(len(names) for names in profile.PARTS.values())
    finally:
        for owner, attr, original in reversed(undo):
            setattr(owner, attr, original)
    for owner, attr, original in undo:
        assert getattr(owner, attr) is original
