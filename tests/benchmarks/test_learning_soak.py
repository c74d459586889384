"""``benchmarks/learning_soak.py``: a soak killed mid-way leaves a dataset the next run loads."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from interpnav.io import load

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "learning_soak.py"


@pytest.mark.slow
def test_a_soak_killed_mid_way_leaves_a_dataset_the_next_run_starts_from(tmp_path: Path) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
    from _closed_loop import small_library_path

    library = tmp_path / "library"
    shutil.copytree(small_library_path(), library)
    n_library = len(load(library))
    out = tmp_path / "kill.json"
    subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--dataset",
            str(library),
            "--work",
            str(tmp_path / "work"),
            "--kill-after-s",
            "2",
            "--out",
            str(out),
        ],
        check=True,
        timeout=900,
    )
    result = json.loads(out.read_text())["kill_test"]
    assert result["loads"] and result["holds_completed_appends"]
    assert result["appended_before_kill"] > 0
    assert result["next_run_training_learned"] >= result["appended_before_kill"]
    # The grown copy is a dataset: the library, then what the killed soak learned.
    grown = load(tmp_path / "work" / "dataset")
    assert len(grown) == result["samples_after_kill"] >= n_library + result["appended_before_kill"]
    learned = grown.samples.source[n_library:]
    assert np.all(learned != "generated")
    # The library the copy was made from is untouched.
    assert len(load(library)) == n_library
