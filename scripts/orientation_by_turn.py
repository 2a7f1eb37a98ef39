"""The orientation error against the base's turn, from eval reports (TRAINING_LOG
sections 14 and 17): the mean |turn|, its correlation with the orientation error, and
both errors by |turn| and by the target's bearing from the spawn heading, with each band's
share of the mean position error (its episodes' errors summed over all the episodes), and
the targets behind (|bearing| ≥ 135°) over 0.6 m away by |turn| (TRAINING_LOG section 26).
Then where the mean's error is (TRAINING_LOG section 35): the episodes ended early, those
that ran to the end with the target behind (|bearing| > 90°) or ahead, those 20 cm or more
off and those under 2.5 cm, each with its own mean errors and its share of both means (its
episodes' errors summed over all the episodes); the orientation's median among those under
2.5 cm and the share of them over stage 1's 8.1°; and the targets straight behind
(|bearing| ≥ 135°) that ran to the end, by |turn|; and how many episodes ended in each
second.

    python3 scripts/orientation_by_turn.py REPORT_DIR [REPORT_DIR ...]
"""

import json
import math
import statistics
import sys


def mean(xs):
    return sum(xs) / len(xs)


def table(report_dir: str, episodes: list[dict]) -> None:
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


def error_shares(episodes: list[dict], policy_dt: float) -> None:
    n = len(episodes)

    def line(label, s):
        pos = sum(e["position_error_m"] for e in s)
        rot = sum(e["orientation_error_deg"] for e in s)
        print(
            f"  {label}: {len(s)} episodes ({100 * len(s) / n:.1f} %), "
            f"own mean {100 * pos / len(s):.1f} cm {rot / len(s):.1f}°, "
            f"share of the mean {100 * pos / n:.2f} cm {rot / n:.2f}°"
        )

    # Seconds at which they ended; each second's count holds those ending from its start
    # (the 1e-6 keeps a float32 step's rounding from moving 50 × 0.02 s below 1 s).
    ended = [e for e in episodes if e["terminated"]]
    if ended:
        at = [e["length"] * policy_dt + 1e-6 for e in ended]
        seconds = [sum(int(t) == k for t in at) for k in range(int(max(at)) + 1)]
        print(
            "  ended early, in each second of the episode: "
            + ", ".join(f"{k}-{k + 1} s {c}" for k, c in enumerate(seconds))
        )
    ran = [e for e in episodes if not e["terminated"]]
    close = [e for e in episodes if e["position_error_m"] < 0.025]
    for label, s in [
        ("ended early", ended),
        ("ran to the end, |bearing| > 90°", [e for e in ran if abs(e["target_bearing_deg"]) > 90]),
        ("ran to the end, |bearing| <= 90°", [e for e in ran if abs(e["target_bearing_deg"]) <= 90]),
        ("position error >= 20 cm", [e for e in episodes if e["position_error_m"] >= 0.2]),
        ("position error < 2.5 cm", close),
    ]:
        if s:
            line(label, s)
    if close:
        rot = [e["orientation_error_deg"] for e in close]
        print(
            f"  under 2.5 cm: orientation median {statistics.median(rot):.1f}°, "
            f"{100 * sum(r > 8.1 for r in rot) / len(rot):.0f} % over 8.1°"
        )
    behind = [e for e in ran if abs(e["target_bearing_deg"]) >= 135]
    for lo, hi in [(0, 30), (30, 60), (60, 90), (90, 120), (120, 181)]:
        s = [e for e in behind if lo <= abs(e["heading_change_deg"]) < hi]
        if s:
            print(
                f"  behind, ran to the end, |turn| {lo}-{hi}°: {len(s)} episodes, "
                f"position {100 * mean([e['position_error_m'] for e in s]):.1f} cm, "
                f"orientation {mean([e['orientation_error_deg'] for e in s]):.1f}°"
            )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for d in sys.argv[1:]:
        with open(f"{d}/report.json") as f:
            report = json.load(f)
        table(d, report["episodes"])
        error_shares(report["episodes"], report["policy_dt_s"])
