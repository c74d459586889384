"""What the benchmark scripts share: one thread per process, the machine, the result file.

Importing this module pins BLAS, OpenMP and numba to one thread each (their variables are read
when those libraries load), so a script imports it before numpy, in a block of its own::

    from __future__ import annotations

    import _common  # before numpy: one thread per library

    # isort: split
    import numpy as np

Run the scripts as ``python benchmarks/NAME.py``: their folder is then on ``sys.path``.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

#: The thread-count variables set to 1 on import.
THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)

for _variable in THREAD_VARIABLES:
    os.environ[_variable] = "1"

#: Where the scripts write their results.
RESULTS_DIR = Path(__file__).resolve().parent / "results"


def machine_info() -> dict[str, Any]:
    """Python, platform, CPU count and the load average now (1, 5, 15 min)."""
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
    }


def write_results(path: Path, results: dict[str, Any]) -> None:
    """Write ``results`` as indented JSON (with a final newline), making the folder, and say
    so (with the run's ``elapsed_s`` when it has one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=2) + "\n")
    elapsed = results.get("elapsed_s")
    print(f"\nwrote {path}" + (f" in {elapsed:.0f} s" if elapsed is not None else ""))


def parse_seeds(text: str) -> list[int]:
    """Seeds from the command line: ``LOW-HIGH`` (both included) or ``A,B,C``."""
    if "-" in text:
        low, high = (int(v) for v in text.split("-"))
        return list(range(low, high + 1))
    return [int(v) for v in text.split(",")]


def percentiles(values: list[float]) -> dict[str, float | int | None]:
    """p50, p95, p99, max and mean of latencies (ms), and how many there were (None for
    each statistic of no values)."""
    import numpy as np

    if not values:
        return {"p50": None, "p95": None, "p99": None, "max": None, "mean": None, "n": 0}
    array = np.asarray(values, dtype=np.float64)
    return {
        "p50": float(np.percentile(array, 50)),
        "p95": float(np.percentile(array, 95)),
        "p99": float(np.percentile(array, 99)),
        "max": float(array.max()),
        "mean": float(array.mean()),
        "n": int(array.size),
    }


def read_trials(directory: Path, needed: set[str], script: str) -> list[dict[str, str]]:
    """The rows of a bench output directory's ``trials.csv``, checked for the ``needed`` columns.

    Raises
    ------
    SystemExit
        Naming ``script`` and the file: no ``trials.csv`` there, or columns missing.
    """
    import csv

    path = directory / "trials.csv"
    if not path.is_file():
        raise SystemExit(f"{script}: {path}: no trials.csv (a bench output directory?)")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if rows and not needed <= set(rows[0]):
        missing = ", ".join(sorted(needed - set(rows[0])))
        raise SystemExit(f"{script}: {path}: missing column(s) {missing}")
    return rows


def source_state() -> dict[str, Any]:
    """The git commit of the checkout and the files under ``src/`` that differ from it."""
    root = Path(__file__).resolve().parent.parent

    def git(*arguments: str) -> str:
        try:
            done = subprocess.run(
                ["git", *arguments], cwd=root, capture_output=True, text=True, check=True
            )
        except (OSError, subprocess.CalledProcessError):
            return ""
        return done.stdout

    changed = git("status", "--porcelain", "--", "src")
    return {
        "commit": git("rev-parse", "HEAD").strip() or None,
        "src_changes": [line[3:] for line in changed.splitlines()],
    }
