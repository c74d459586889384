"""``dt-rh`` on the paper's library decides as it did before it could ask counterfactual ones.

The fixture was written by ``_dt_rh_fingerprint.py`` from the planner before issue 18's change;
every command, option, clearance, prediction and attribute row must come out the same, to the
last bit (floats are compared through their ``repr``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _dt_rh_fingerprint import FIXTURE, fingerprint


def test_paper_library_decisions_are_unchanged() -> None:
    expected = json.loads(FIXTURE.read_text())
    got = fingerprint()
    assert sorted(got) == sorted(expected)
    for name in expected:
        for k, (want, have) in enumerate(zip(expected[name], got[name], strict=True)):
            assert have == want, f"{name}, decision {k}: dt-rh on the paper library changed"
