"""The orientation error against the base's turn, from eval reports (TRAINING_LOG
sections 14 and 17): the mean |turn|, its correlation with the orientation error, and
both errors by |turn| and by the target's bearing from the spawn heading, with each band's
share of the mean position error (its episodes' errors summed over all the episodes), and
the targets behind (|bearing| ≥ 135°) over 0.6 m away by |turn| (TRAINING_LOG section 26).

    python3 scripts/orientation_by_turn.py REPORT_DIR [REPORT_DIR ...]
"""

import json
import math
import sys


def mean(xs):
    return sum(xs) / len(xs)


def table(report_dir: str) -> None:
    with open(f"{report_dir}/report.json") as f:
        episodes = json.load(f)["episodes"]
    turn = [abs(e["heading_change_deg"]) for e in episodes]
    rot = [e["orientation_error_deg"] for e in episodes]
    mt, mr = mean(turn), mean(rot)
    cov = mean([(a - mt) * (b - mr) for a, b in zip(turn, rot, strict=True)])
    corr = cov / math.sqrt(mean([(a - mt) ** 2 for a in turn]) * mean([(b - mr) ** 2 for b in rot]))
    total = sum(e["position_error_m"] for e in episodes)
    print(f"{report_dir}: mean |turn| {mt:.1f}°, orientation {mr:.1f}°, correlation {corr:.2f}")
    far_behind = [e for e in episodes if abs(e["target_bearing_deg"]) >= 135 and e["target_distance_m"] > 0.6]
    for key, label, bands, pool in [
        ("heading_change_deg", "|turn|", [(0, 15), (15, 45), (45, 90), (90, 181)], episodes),
        ("target_bearing_deg", "|bearing|", [(0, 45), (45, 135), (135, 181)], episodes),
        ("heading_change_deg", "behind over 0.6 m, |turn|", [(0, 45), (45, 135), (135, 181)], far_behind),
    ]:
        for lo, hi in bands:
            s = [e for e in pool if lo <= abs(e[key]) < hi]
            if s:
                print(
                    f"  {label} {lo}-{hi}°: {len(s)} episodes, "
                    f"|turn| {mean([abs(e['heading_change_deg']) for e in s]):.1f}°, "
                    f"orientation {mean([e['orientation_error_deg'] for e in s]):.1f}°, "
                    f"position {100 * mean([e['position_error_m'] for e in s]):.1f} cm, "
                    f"{100 * sum(e['position_error_m'] for e in s) / len(episodes):.1f} cm "
                    f"({100 * sum(e['position_error_m'] for e in s) / total:.0f} %) of the mean"
                )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for d in sys.argv[1:]:
        table(d)
