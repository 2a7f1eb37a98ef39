"""One line per eval report, paired with a base report on the same episodes (the TRAINING_LOG
tables): the mean position error, its paired difference from the base with the standard
error, the mean error for near (< 0.4 m) and far (> 1 m) targets, the mean orientation error
and its paired difference, the share of episodes ended by a hard constraint, the mean joint
power, then the share of the time each constraint is violated (over all steps of all
episodes), and last the median, the shares within 4 cm and within 4 cm and 8.1°, the mean
over targets beyond 0.9 m, and the targets behind the spawn heading (|bearing| ≥ 135°):
their mean, their share of the summed error, and their paired difference from the base
(TRAINING_LOG section 26).

    python3 scripts/compare_reports.py REPORT_DIR [REPORT_DIR ...] [--base REPORT_DIR]

The base defaults to the committed policy, `models/lunar-cpu/eval`. Both reports must come
from `eval` with the same seed, so that episode i has the same spawn and target in each; the
base may hold more episodes (its first n are used).
"""

import argparse
import json
import math
from pathlib import Path

DEFAULT_BASE = Path(__file__).resolve().parent.parent / "models" / "lunar-cpu" / "eval"


def load(report_dir: str) -> dict:
    path = Path(report_dir) / "report.json"
    if not path.is_file():
        raise SystemExit(f"compare_reports: no report.json in {report_dir}")
    with open(path) as f:
        return json.load(f)


def mean(xs: list[float]) -> float:
    return sum(xs) / len(xs) if xs else float("nan")


def paired_difference(ours: list[float], base: list[float]) -> tuple[float, float]:
    """Mean of ours − base over the pairs, and its standard error."""
    d = [a - b for a, b in zip(ours, base, strict=True)]
    m = mean(d)
    if len(d) < 2:
        return m, float("nan")
    var = sum((x - m) ** 2 for x in d) / (len(d) - 1)
    return m, math.sqrt(var / len(d))


def summary_line(report: dict, base: dict, name: str) -> str:
    episodes = report["episodes"]
    n = len(episodes)
    if len(base["episodes"]) < n or report["seed"] != base["seed"]:
        raise SystemExit(
            f"compare_reports: {name} ({n} episodes, seed {report['seed']}) does not pair with the "
            f"base ({len(base['episodes'])} episodes, seed {base['seed']})"
        )
    paired = base["episodes"][:n]
    for a, b in zip(episodes, paired, strict=True):
        if abs(a["target_distance_m"] - b["target_distance_m"]) > 1e-4:
            raise SystemExit(f"compare_reports: {name} and the base have different targets")
    pos = [e["position_error_m"] for e in episodes]
    diff, se = paired_difference(pos, [e["position_error_m"] for e in paired])
    near = mean([e["position_error_m"] for e in episodes if e["target_distance_m"] < 0.4])
    far = mean([e["position_error_m"] for e in episodes if e["target_distance_m"] > 1.0])
    rot = [e["orientation_error_deg"] for e in episodes]
    rot_diff, rot_se = paired_difference(rot, [e["orientation_error_deg"] for e in paired])
    ended = 100 * mean([float(e["terminated"]) for e in episodes])
    power = report["summary"]["mean_joint_power_w"]  # the report's own (time-weighted) figure
    steps = sum(e["length"] for e in episodes)
    names = [c["name"] for c in report["summary"]["violation_time"]]
    time = [100 * sum(e["violation_steps"][i] for e in episodes) / steps for i in range(len(names))]
    return (
        f"{name}: {n} episodes, position {100 * mean(pos):.1f} cm (paired {100 * diff:+.1f} ± "
        f"{100 * se:.1f}), near / far {100 * near:.0f} / {100 * far:.0f} cm, orientation "
        f"{mean(rot):.1f}° (paired {rot_diff:+.1f} ± {rot_se:.1f}), ended {ended:.1f} %, "
        f"power {power:.1f} W\n    time violated, %: "
        + ", ".join(f"{k} {v:.3g}" for k, v in zip(names, time, strict=True))
        + "\n    "
        + shares_line(episodes, paired)
    )


def shares_line(episodes: list[dict], paired: list[dict]) -> str:
    """The median, the shares within stage 1's 4 cm (and 8.1°), the targets over 0.9 m, and
    those behind the spawn heading (|bearing| ≥ 135°) paired with the base's same episodes."""
    pos = sorted(e["position_error_m"] for e in episodes)
    n = len(pos)
    median = pos[n // 2] if n % 2 else (pos[n // 2 - 1] + pos[n // 2]) / 2
    within = 100 * mean([float(e["position_error_m"] <= 0.04) for e in episodes])
    stage1 = 100 * mean(
        [float(e["position_error_m"] <= 0.04 and e["orientation_error_deg"] <= 8.1) for e in episodes]
    )
    over = [e["position_error_m"] for e in episodes if e["target_distance_m"] > 0.9]
    behind = [i for i, e in enumerate(episodes) if abs(e["target_bearing_deg"]) >= 135]
    ours = [episodes[i]["position_error_m"] for i in behind]
    diff, se = paired_difference(ours, [paired[i]["position_error_m"] for i in behind])
    return (
        f"median {100 * median:.1f} cm, within 4 cm {within:.0f} %, within 4 cm and 8.1° {stage1:.0f} %, "
        f"over 0.9 m {100 * mean(over):.1f} cm (n {len(over)}), behind {100 * mean(ours):.1f} cm "
        f"(n {len(ours)}, {100 * sum(ours) / sum(pos):.0f} % of the error, "
        f"paired {100 * diff:+.1f} ± {100 * se:.1f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("reports", nargs="+", help="eval output folders (with report.json)")
    parser.add_argument("--base", default=str(DEFAULT_BASE), help="the report to pair with")
    args = parser.parse_args()
    base = load(args.base)
    for r in args.reports:
        print(summary_line(load(r), base, r))


if __name__ == "__main__":
    main()
