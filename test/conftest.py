"""Fixtures of the integration tests over topics.

``domain``, ``probe``, ``graph``, ``scenario`` and ``scenario_file`` come from the geograsp_testing
pytest plugin; this adds the scenarios' folder.
"""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "config" / "scenarios"


@pytest.fixture
def scenario_dir():
    return SCENARIOS
