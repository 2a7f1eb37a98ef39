"""The analysis scripts that TRAINING_LOG's tables come from, on hand-made eval reports whose
figures are computed by hand below."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
NAMES = ["joint_position", "fall"]


def write_report(folder: Path, episodes: list[dict], seed: int = 0, power: float = 10.0) -> Path:
    folder.mkdir(parents=True)
    summary = {
        "mean_joint_power_w": power,
        "violation_time": [{"name": n, "hard": n == "fall"} for n in NAMES],
    }
    (folder / "report.json").write_text(json.dumps({"seed": seed, "summary": summary, "episodes": episodes}))
    return folder


def episode(distance: float, error: float, rot: float = 10.0, terminated=False, length=100, steps=(0, 0)):
    return {
        "target_distance_m": distance,
        "position_error_m": error,
        "orientation_error_deg": rot,
        "terminated": terminated,
        "length": length,
        "violation_steps": list(steps),
    }


def compare(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPTS / "compare_reports.py"), *args], capture_output=True, text=True
    )


def test_compare_reports_by_hand(tmp_path):
    distances = [0.3, 0.8, 1.2, 1.4]
    base = write_report(tmp_path / "base", [episode(d, 1.0) for d in distances] + [episode(0.5, 9.0)])
    ours = write_report(
        tmp_path / "ours",
        [
            episode(0.3, 0.10, rot=20.0, steps=(10, 0)),
            episode(0.8, 0.30, rot=40.0),
            episode(1.2, 0.50, rot=60.0, terminated=True, length=50, steps=(0, 1)),
            episode(1.4, 0.70, rot=80.0, length=50, steps=(4, 0)),
        ],
        power=12.5,
    )
    r = compare(str(ours), "--base", str(base))
    assert r.returncode == 0, r.stderr
    # Errors 10, 30, 50, 70 cm: mean 40. Differences from the base's first four (100 cm each):
    # -90, -70, -50, -30, mean -60, sample std sqrt(2000/3) = 25.82, standard error 12.91.
    # Near (< 0.4 m): 10 cm; far (> 1 m): 50 and 70, mean 60. Orientation mean 50°. One of four
    # ended: 25 %. 300 steps in all: joint_position 14 of them (4.67 %), fall 1 (0.333 %).
    assert "4 episodes, position 40.0 cm (paired -60.0 ± 12.9)" in r.stdout
    assert "near / far 10 / 60 cm, orientation 50.0°, ended 25.0 %, power 12.5 W" in r.stdout
    assert "joint_position 4.67, fall 0.333" in r.stdout


def test_compare_reports_refuses_reports_that_do_not_pair(tmp_path):
    base = write_report(tmp_path / "base", [episode(0.3, 1.0)])
    other_seed = write_report(tmp_path / "seed1", [episode(0.3, 0.5)], seed=1)
    more = write_report(tmp_path / "more", [episode(0.3, 0.5), episode(0.4, 0.5)])
    moved = write_report(tmp_path / "moved", [episode(0.9, 0.5)])
    for folder, needle in [
        (other_seed, "does not pair"),
        (more, "does not pair"),
        (moved, "different targets"),
    ]:
        r = compare(str(folder), "--base", str(base))
        assert r.returncode != 0 and needle in r.stderr, r.stderr
    r = compare(str(tmp_path / "nowhere"), "--base", str(base))
    assert r.returncode != 0 and "no report.json" in r.stderr


def test_reach_trace_reads_the_ee_error_of_a_policy_without_it(tmp_path):
    import lunar_cat

    run = lunar_cat.train(preset="smoke", iterations=1, out=tmp_path / "run")
    r = subprocess.run(
        [sys.executable, str(SCRIPTS / "reach_trace.py"), str(run["policy"]), "--envs", "4"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    rows = [line.split("|") for line in r.stdout.splitlines() if line.strip()[:1].isdigit()]
    # The smoke task's 0.02 s step: marks at 0.02, 1, 2, 4, 6, 8 s and the last step.
    times = [float(row[0]) for row in rows]
    assert times[:6] == [0.02, 1.0, 2.0, 4.0, 6.0, 8.0] and len(times) == 7
    assert int(rows[0][1]) >= 1, "an episode runs after the first step"
    for row in rows:
        if int(row[1]) > 0:
            e_pos, e_rot = float(row[2]), float(row[3])
            assert 0 < e_pos < 3 and 0 <= e_rot <= 180
    assert "arm |q - q_default| at the end, rad: waist" in r.stdout
