"""Means of columns of a training run's metrics.csv over windows of iterations.

    python3 scripts/window_means.py METRICS.csv [--window N] COLUMN...

Prints one row per window of N rows (default 100): the window's first iteration, then the
mean of each column over the rows where it has a finite value (empty and NaN cells are
skipped: iterations in which no episode ended leave the episode columns empty or NaN). Why: single
iterations are noisy, and TRAINING_LOG compares runs by such windows (section 32). No
third-party packages, so that it runs before any install.
"""

import argparse
import csv
import math
import sys


def window_means(rows: list[dict], columns: list[str], window: int) -> list[tuple]:
    out = []
    for start in range(0, len(rows), window):
        chunk = rows[start : start + window]
        means = []
        for c in columns:
            values = [float(r[c]) for r in chunk if r[c] != ""]
            values = [x for x in values if math.isfinite(x)]
            means.append(sum(values) / len(values) if values else math.nan)
        out.append((chunk[0]["iteration"], *means))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("metrics")
    ap.add_argument("columns", nargs="+")
    ap.add_argument("--window", type=int, default=100)
    a = ap.parse_args()
    if a.window < 1:
        sys.exit("--window must be at least 1")
    with open(a.metrics, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in a.columns if c not in (reader.fieldnames or [])]
        if missing:
            sys.exit(f"{a.metrics}: no column {', '.join(missing)}")
        rows = list(reader)
    print("from", *a.columns, sep="\t")
    for row in window_means(rows, a.columns, a.window):
        print(row[0], *(f"{x:.5g}" for x in row[1:]), sep="\t")


if __name__ == "__main__":
    main()
