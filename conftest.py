"""Suite-wide test settings.

Property tests (hypothesis) draw the same examples on every run, so that a run of the suite is
reproducible and no run fails on a draw the previous one did not make (the "ci" profile, the
default). ``HYPOTHESIS_PROFILE=explore`` draws new examples each run, ten times as many, to look
for failures the fixed draw does not meet.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, max_examples=1000, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
