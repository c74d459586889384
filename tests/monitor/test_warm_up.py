"""fit() leaves every compiled kernel of a decision loaded, so the first decision is not slow."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from interpnav.monitor.compiled import cart_enabled

# A fresh interpreter: in this one, other tests have long since called every kernel.
_PROGRAM = """
import json
import numpy as np
from interpnav.monitor import InterferenceMonitor
from interpnav.monitor import _ball_kernels, _kernels
from interpnav.types import SampleBatch
rng = np.random.default_rng(0)
attributes = rng.normal(size=(400, 8))
attributes[:, 6] = rng.choice([0.2, 0.6, 1.0], size=400)
attributes[:, 7] = rng.choice([-1.0, 0.0, 1.0], size=400)
samples = SampleBatch.from_attributes(attributes, attributes[:, 0] > 0)
kernels = [_ball_kernels.query_ball, _ball_kernels.query_full_ball, _ball_kernels.query_knn,
           _kernels.fit_local_tree, _kernels.grow_weighted, _kernels.repeated_sum]
before = [len(k.signatures) for k in kernels]
InterferenceMonitor(random_state=0).fit(samples)
print(json.dumps({"before": before, "after": [len(k.signatures) for k in kernels]}))
"""


@pytest.mark.skipif(not cart_enabled(), reason="compiled kernels unavailable here")
def test_fit_loads_every_kernel_a_decision_calls() -> None:
    done = subprocess.run(
        [sys.executable, "-c", _PROGRAM], capture_output=True, text=True, check=True, timeout=300
    )
    loaded = json.loads(done.stdout.strip().splitlines()[-1])
    assert loaded["before"] == [0, 0, 0, 0, 0, 0]
    assert all(n >= 1 for n in loaded["after"])
