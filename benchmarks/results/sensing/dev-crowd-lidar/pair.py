"""Pair the diagnosis rows by seed: which trials each row keeps clear that another does not.

Usage, beside the bench output directories of this folder::

    python pair.py BASE ROW [ROW ...]

For each ``ROW``: its interference-free share, BASE's on the same seeds, and the seeds only
one of the two keeps clear (the discordant trials a McNemar test counts).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path


def clear_by_seed(row: str) -> dict[int, bool]:
    """Each trial's interference-free outcome in ``row/trials.csv``, by seed."""
    with (Path(row) / "trials.csv").open(newline="") as handle:
        return {int(t["seed"]): t["interference_free"] == "true" for t in csv.DictReader(handle)}


def main(argv: list[str]) -> int:
    """Print the pairing of every row against the first one; 2 on bad arguments."""
    if len(argv) < 2:
        print("usage: python pair.py BASE ROW [ROW ...]", file=sys.stderr)
        return 2
    base_name, *rows = argv
    base = clear_by_seed(base_name)
    for name in rows:
        row = clear_by_seed(name)
        seeds = sorted(set(base) & set(row))
        only_row = [s for s in seeds if row[s] and not base[s]]
        only_base = [s for s in seeds if base[s] and not row[s]]
        share_row = sum(row[s] for s in seeds) / len(seeds)
        share_base = sum(base[s] for s in seeds) / len(seeds)
        print(
            f"{name:12s} {share_row:.2f} vs {base_name} {share_base:.2f}: "
            f"only {name} {len(only_row)} {only_row}, only {base_name} {len(only_base)} {only_base}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
