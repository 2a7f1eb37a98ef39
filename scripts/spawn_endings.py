"""How a report's episodes fared by how close their spawn put a link other than a foot
to the terrain (TRAINING_LOG section 45): reads the CSV that `spawn_probe` prints for the
report's envs and seed, and prints per clearance band the spawns, how many of their
episodes ended early and how many within the first second (50 policy steps); with a
second report of the same episodes (a different spawn), the spawns the two differ on and
how those episodes fared in each.

    cargo run --release --example spawn_probe -- CHECKPOINT 4096 0 0 > drawn.csv
    python3 scripts/spawn_endings.py drawn.csv REPORT_DIR [OTHER_REPORT_DIR]
"""

import csv
import json
import sys

BANDS = [0.0, 0.01, 0.02, 0.025, 0.03, 0.05]
FIRST_SECOND_STEPS = 50


def episodes(report_dir: str) -> list[dict]:
    with open(f"{report_dir}/report.json") as f:
        return json.load(f)["episodes"]


def fate(e: dict) -> str:
    if not e["terminated"]:
        return f"ran to the end, {100 * e['position_error_m']:.1f} cm {e['orientation_error_deg']:.1f} deg"
    return f"ended at step {e['length']}"


def main() -> None:
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        rows = list(csv.DictReader(f))
    clearance = [float(r["clearance_m"]) for r in rows]
    eps = episodes(sys.argv[2])
    if len(eps) != len(rows):
        sys.exit(f"{len(rows)} spawns against {len(eps)} episodes: not the same envs")
    for band in BANDS:
        chosen = [i for i, c in enumerate(clearance) if c < band]
        ended = [i for i in chosen if eps[i]["terminated"]]
        early = [i for i in ended if eps[i]["length"] < FIRST_SECOND_STEPS]
        print(
            f"clearance < {100 * band:.1f} cm: {len(chosen)} spawns, {len(ended)} ended, "
            f"{len(early)} within the first second"
        )
    everywhere = sum(e["terminated"] and e["length"] < FIRST_SECOND_STEPS for e in eps)
    print(f"all {len(eps)}: {sum(e['terminated'] for e in eps)} ended, {everywhere} in the first second")
    if len(sys.argv) == 4:
        other = episodes(sys.argv[3])
        if len(other) != len(eps):
            sys.exit(f"{len(eps)} episodes against {len(other)}: not the same envs")
        differ = [i for i in range(len(eps)) if eps[i] != other[i]]
        print(f"{len(differ)} episodes differ between the reports:")
        for i in differ:
            print(f"  env {i}, {100 * clearance[i]:.2f} cm: {fate(eps[i])} | {fate(other[i])}")
        ended = [sum(e[i]["terminated"] for i in differ) for e in (eps, other)]
        print(f"  ended: {ended[0]} | {ended[1]}")


if __name__ == "__main__":
    main()
