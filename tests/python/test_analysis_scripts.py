"""The analysis scripts that TRAINING_LOG's tables come from, on hand-made eval reports whose
figures are computed by hand below."""

import json
import struct
import subprocess
import sys
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
NAMES = ["joint_position", "fall"]


def write_report(folder: Path, episodes: list[dict], seed: int = 0, power: float = 10.0) -> Path:
    """A report.json with the fields the scripts read; policy steps of 0.02 s."""
    folder.mkdir(parents=True)
    summary = {
        "mean_joint_power_w": power,
        "violation_time": [{"name": n, "hard": n == "fall"} for n in NAMES],
    }
    report = {"seed": seed, "policy_dt_s": 0.02, "summary": summary, "episodes": episodes}
    (folder / "report.json").write_text(json.dumps(report))
    return folder


def episode(
    distance: float, error: float, rot: float = 10.0, terminated=False, length=100, steps=(0, 0), bearing=0.0
):
    return {
        "target_distance_m": distance,
        "target_bearing_deg": bearing,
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
    base = write_report(
        tmp_path / "base", [episode(d, 1.0, rot=30.0) for d in distances] + [episode(0.5, 9.0)]
    )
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
    # Orientation against the base's 30° each: -10, 10, 30, 50, mean 20, sample std
    # sqrt(2000/3) = 25.82, standard error 12.91.
    assert "4 episodes, position 40.0 cm (paired -60.0 ± 12.9)" in r.stdout
    assert "near / far 10 / 60 cm, orientation 50.0° (paired +20.0 ± 12.9), ended 25.0 %" in r.stdout
    assert "ended 25.0 %, power 12.5 W" in r.stdout
    assert "joint_position 4.67, fall 0.333" in r.stdout


def test_compare_reports_shares_and_the_targets_behind_by_hand(tmp_path):
    distances = [0.3, 0.8, 1.0, 1.2]
    base = write_report(tmp_path / "base", [episode(d, 0.5) for d in distances])
    ours = write_report(
        tmp_path / "ours",
        [
            episode(0.3, 0.03, rot=5.0),
            episode(0.8, 0.035, rot=20.0, bearing=-134.0),
            episode(1.0, 0.20, bearing=150.0),
            episode(1.2, 0.50, bearing=-170.0),
        ],
    )
    r = compare(str(ours), "--base", str(base))
    assert r.returncode == 0, r.stderr
    # Sorted errors 3, 3.5, 20, 50 cm: median (3.5 + 20) / 2 = 11.75, printed 11.8 (or 11.7 by the
    # float's rounding: 0.035 + 0.2 is not exact). Within 4 cm: two of four; and 8.1°: one. Over
    # 0.9 m: 20 and 50, mean 35. Behind (|bearing| ≥ 135°, so not −134°): 20 and 50, mean 35 cm,
    # 70 of the 76.5 cm summed (92 %); against the base's 50 each, −30 and 0: mean −15, sample std
    # 21.21, standard error 15.0.
    assert "median 11." in r.stdout
    assert "within 4 cm 50 %, within 4 cm and 8.1° 25 %, over 0.9 m 35.0 cm (n 2)" in r.stdout
    assert "behind 35.0 cm (n 2, 92 % of the error, paired -15.0 ± 15.0)" in r.stdout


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
    # The episodes that left their target, and those of them that turned the arm over: counts
    # out of those that ran to the end, the second a subset of the first.
    counts = {}
    for line in r.stdout.splitlines():
        name, _, rest = line.partition(": ")
        if name in ("left their target", "turned the arm over"):
            n, of = rest.split(" that ran")[0].split(" of ")
            counts[name] = (int(n), int(of))
    assert set(counts) == {"left their target", "turned the arm over"}, r.stdout
    (left, ran), (turned, ran_too) = counts["left their target"], counts["turned the arm over"]
    assert ran == ran_too <= 4 and turned <= left <= ran
    # --list: one line per episode that left its target, the same episodes.
    listed = subprocess.run(
        [sys.executable, str(SCRIPTS / "reach_trace.py"), str(run["policy"]), "--envs", "4", "--list"],
        capture_output=True,
        text=True,
    )
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    header = lines.index(next(line for line in lines if line.startswith("episode | closest")))
    episodes = [line for line in lines[header + 1 :] if line[:1].isdigit()]
    assert len(episodes) == left and all(len(line.split("|")) in (5, 6) for line in episodes)


def test_reach_trace_left_and_turned_by_hand():
    sys.path.insert(0, str(SCRIPTS))
    import numpy as np
    from reach_trace import left_and_turned

    # Five episodes: left with the wrist turned over; left with one wrist joint short of 1 rad;
    # never within 4 cm; ended within 6 cm; ended early (not running) though it left.
    running = np.array([True, True, True, True, False])
    closest = np.array([0.01, 0.02, 0.05, 0.01, 0.01])
    final = np.array([0.20, 0.08, 0.30, 0.05, 0.40])
    turn = np.zeros((5, 6))
    turn[0, 3:] = [1.5, 1.2, 2.0]
    turn[1, 3:] = [1.5, 0.9, 2.0]
    turn[[2, 3, 4], 3:] = 2.0
    left, turned = left_and_turned(running, closest, final, turn)
    assert left.tolist() == [True, True, False, False, False]
    assert turned.tolist() == [True, False, False, False, False]


def test_reach_trace_angle_between_by_hand():
    sys.path.insert(0, str(SCRIPTS))
    import numpy as np
    from reach_trace import angle_between

    # Gravity seen from a level base, from one tilted 10° (and scaled: only directions
    # count), upside down, and a zero row.
    level = np.array([[0.0, 0.0, -1.0]] * 4)
    t = np.radians(10.0)
    other = np.array([[0, 0, -1], [2 * np.sin(t), 0, -2 * np.cos(t)], [0, 0, 1], [0, 0, 0]])
    assert np.allclose(np.degrees(angle_between(level, other)), [0.0, 10.0, 180.0, 0.0], atol=1e-6)


def test_reach_trace_base_moved_by_hand():
    sys.path.insert(0, str(SCRIPTS))
    import numpy as np
    from reach_trace import base_moved

    # Five bases: still; travelled 6 cm; turned 6° the other way; tilted 6°; and one just
    # short of every threshold (4.9 cm, 4.9°, 4.9°).
    travel = np.array([0.0, 0.06, 0.0, 0.0, 0.049])
    turn = np.radians([0.0, 0.0, -6.0, 0.0, 4.9])
    tilt = np.array([0.0, 0.0, 0.0, 6.0, 4.9])
    travelled, turned, tilted = base_moved(travel, turn, tilt)
    assert travelled.tolist() == [False, True, False, False, False]
    assert turned.tolist() == [False, False, True, False, False]
    assert tilted.tolist() == [False, False, False, True, False]


def write_safetensors(path: Path, tensors: dict, metadata: dict) -> Path:
    """A safetensors file from {name: (dtype, shape, values)}."""
    header, body = {"__metadata__": metadata}, b""
    for name, (dtype, shape, values) in tensors.items():
        raw = struct.pack(f"<{len(values)}{'f' if dtype == 'F32' else 'd'}", *values)
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [len(body), len(body) + len(raw)]}
        body += raw
    text = json.dumps(header).encode()
    path.write_bytes(struct.pack("<Q", len(text)) + text + body)
    return path


def read_safetensors(path: Path) -> tuple[dict, dict]:
    data = path.read_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    out = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        start, end = t["data_offsets"]
        code, size = ("f", 4) if t["dtype"] == "F32" else ("d", 8)
        raw = data[8 + n + start : 8 + n + end]
        out[name] = list(struct.unpack(f"<{len(raw) // size}{code}", raw))
    return header["__metadata__"], out


def test_average_policies_by_hand(tmp_path):
    meta = {"config": "net", "obs_layout": "layout", "obs_norm": "{}", "task_config": "task"}

    def snapshot(name, w, count):
        return write_safetensors(
            tmp_path / name,
            {
                "actor.0.weight": ("F32", [2], w),
                "log_std": ("F32", [1], [w[0] - 1.0]),
                "obs_norm.mean": ("F64", [2], [w[1], 0.0]),
                "obs_norm.count": ("F64", [1], [count]),
                "optim.adam_m": ("F32", [2], [count, 9.0]),
            },
            {**meta, "checkpoint": name},
        )

    a = snapshot("a", [1.0, 2.0], 10.0)
    b = snapshot("b", [3.0, 5.0], 20.0)
    c = snapshot("c", [2.0, -1.0], 30.0)
    out = tmp_path / "avg.safetensors"
    run = [sys.executable, str(SCRIPTS / "average_policies.py"), str(out), str(a), str(b), str(c)]
    r = subprocess.run(run, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    metadata, tensors = read_safetensors(out)
    # (1 + 3 + 2)/3 = 2, (2 + 5 − 1)/3 = 2; log-std (0 + 2 + 1)/3 = 1; the count is the last's;
    # the optimiser's moments are dropped; the metadata is the last's, naming its inputs.
    assert tensors["actor.0.weight"] == [2.0, 2.0]
    assert tensors["log_std"] == [1.0]
    assert tensors["obs_norm.mean"] == [2.0, 0.0]
    assert tensors["obs_norm.count"] == [30.0]
    assert "optim.adam_m" not in tensors
    assert metadata["checkpoint"] == "c" and json.loads(metadata["averaged_from"]) == [str(a), str(b), str(c)]
    # --resumable keeps the last snapshot's other tensors as they are, and averages the same.
    resumable = tmp_path / "avg-resumable.safetensors"
    r = subprocess.run(run[:2] + ["--resumable", str(resumable)] + run[3:], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    _, kept = read_safetensors(resumable)
    assert kept["optim.adam_m"] == [30.0, 9.0]
    assert {k: v for k, v in kept.items() if k != "optim.adam_m"} == tensors
    # A snapshot of another network is refused, and nothing is written.
    other = write_safetensors(tmp_path / "d", {"actor.0.weight": ("F32", [3], [1.0, 2.0, 3.0])}, meta)
    out2 = tmp_path / "avg2.safetensors"
    r = subprocess.run(run[:2] + [str(out2), str(a), str(other)], capture_output=True, text=True)
    assert r.returncode != 0 and "differ" in r.stderr and not out2.exists()


def test_average_policies_keeps_the_mirror_of_mirror_averaged_policies(tmp_path):
    meta = {"config": "net", "obs_layout": "layout", "obs_norm": "{}", "task_config": "task"}
    meta["format_version"] = "2"

    def snapshot(name, w, sign):
        return write_safetensors(
            tmp_path / name,
            {
                "actor.0.weight": ("F32", [2], w),
                "mirror.action.source": ("F32", [2], [1.0, 0.0]),
                "mirror.action.sign": ("F32", [2], sign),
            },
            meta,
        )

    a = snapshot("a", [1.0, 2.0], [1.0, 1.0])
    b = snapshot("b", [3.0, 4.0], [1.0, 1.0])
    out = tmp_path / "avg.safetensors"
    r = subprocess.run(
        [sys.executable, str(SCRIPTS / "average_policies.py"), str(out), str(a), str(b)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    metadata, tensors = read_safetensors(out)
    assert tensors["actor.0.weight"] == [2.0, 3.0]
    assert tensors["mirror.action.source"] == [1.0, 0.0] and tensors["mirror.action.sign"] == [1.0, 1.0]
    assert metadata["format_version"] == "2"
    # Policies averaged with different mirrors are refused.
    c = snapshot("c", [3.0, 4.0], [-1.0, -1.0])
    out2 = tmp_path / "avg2.safetensors"
    r = subprocess.run(
        [sys.executable, str(SCRIPTS / "average_policies.py"), str(out2), str(a), str(c)],
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0 and "mirror.action.sign differs" in r.stderr and not out2.exists()


def test_average_policies_state_from_makes_a_policy_resumable(tmp_path):
    meta = {"config": "net", "obs_layout": "layout", "obs_norm": "{}", "format_version": "2"}
    policy = write_safetensors(
        tmp_path / "policy",
        {
            "actor.0.weight": ("F32", [2], [1.0, 2.0]),
            "obs_norm.count": ("F64", [1], [7.0]),
            "mirror.action.sign": ("F32", [2], [1.0, -1.0]),
            "cat.running_max": ("F32", [1], [9.0]),
        },
        {**meta, "task_config": "new"},
    )
    info = {"iteration": 10, "total_env_steps": 30, "adam_step": 5}
    state = write_safetensors(
        tmp_path / "state",
        {
            "actor.0.weight": ("F32", [2], [8.0, 9.0]),
            "obs_norm.count": ("F64", [1], [3.0]),
            "optim.adam_m": ("F32", [2], [0.5, 0.25]),
            "cat.running_max": ("F32", [1], [4.0]),
        },
        {**meta, "task_config": "old", "checkpoint": json.dumps(info), "train_config": "t"},
    )
    out = tmp_path / "resumable"
    script = [sys.executable, str(SCRIPTS / "average_policies.py")]
    run = script + ["--state-from", str(state), "--iteration", "20", str(out), str(policy)]
    r = subprocess.run(run, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    metadata, tensors = read_safetensors(out)
    # The policy's weights, count and mirror; the state's optimiser and CaT maxima (even where
    # the policy has its own: they go with the state's constraint list).
    assert tensors == {
        "actor.0.weight": [1.0, 2.0],
        "obs_norm.count": [7.0],
        "mirror.action.sign": [1.0, -1.0],
        "optim.adam_m": [0.5, 0.25],
        "cat.running_max": [4.0],
    }
    # The policy's task, the state's training metadata at iteration 20: 3 samples an iteration.
    assert metadata["task_config"] == "new" and metadata["train_config"] == "t"
    assert json.loads(metadata["checkpoint"]) == {"iteration": 20, "total_env_steps": 60, "adam_step": 5}
    # A state of another network, or a policy file as the state, is refused; nothing is written.
    other = write_safetensors(tmp_path / "other", {}, {**meta, "config": "wider", "checkpoint": "{}"})
    plain = write_safetensors(tmp_path / "plain", {}, meta)
    for bad, why in ((other, "config differs"), (plain, "not a training checkpoint")):
        out2 = tmp_path / "refused"
        refused = script + ["--state-from", str(bad), str(out2), str(policy)]
        r = subprocess.run(refused, capture_output=True, text=True)
        assert r.returncode != 0 and why in r.stderr and not out2.exists(), r.stderr
    not_a_number = script + ["--iteration", "x", "--state-from", str(state), str(out), str(policy)]
    r = subprocess.run(not_a_number, capture_output=True, text=True)
    assert r.returncode != 0 and "whole number" in r.stderr


def orientation_by_turn(tmp_path, rows) -> subprocess.CompletedProcess:
    """orientation_by_turn.py on a report of `(bearing °, turn °, episode)` rows."""
    episodes = []
    for bearing, turn, e in rows:
        e.update(target_bearing_deg=bearing, heading_change_deg=turn)
        episodes.append(e)
    report = write_report(tmp_path / "r", episodes)
    r = subprocess.run(
        [sys.executable, str(SCRIPTS / "orientation_by_turn.py"), str(report)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    return r


def test_orientation_by_turn_bands_and_shares_by_hand(tmp_path):
    # (bearing °, turn °, distance m, position error m, orientation error °)
    rows = [
        (10, 5, 0.5, 0.04, 10),
        (-100, 60, 0.7, 0.08, 30),
        (170, -20, 0.9, 0.24, 90),
        (-150, 160, 1.0, 0.12, 70),
    ]
    r = orientation_by_turn(
        tmp_path,
        [(bearing, turn, episode(distance, error, rot=rot)) for bearing, turn, distance, error, rot in rows],
    )
    # The errors sum to 0.48 m over 4 episodes (12 cm). Behind (|bearing| ≥ 135°): the third and
    # fourth, |turn| (20 + 160) / 2 = 90°, (90 + 70) / 2 = 80°, (24 + 12) / 2 = 18 cm; their
    # share of the mean is 0.36 m / 4 = 9 cm, 75 % of 12. Ahead: 4 cm, 1 cm of the mean, 8 %.
    assert (
        "|bearing| 0-45°: 1 episodes, |turn| 5.0°, orientation 10.0°, position 4.0 cm, 1.0 cm (8 %)"
        in r.stdout
    )
    assert (
        "|bearing| 45-135°: 1 episodes, |turn| 60.0°, orientation 30.0°, position 8.0 cm, 2.0 cm (17 %)"
        in r.stdout
    )
    assert (
        "|bearing| 135-181°: 2 episodes, |turn| 90.0°, orientation 80.0°, position 18.0 cm, 9.0 cm (75 %)"
        in r.stdout
    )
    # Both behind targets are over 0.6 m away: one turned 20°, one 160°.
    assert (
        "behind over 0.6 m, |turn| 0-45°: 1 episodes, |turn| 20.0°, orientation 90.0°, position 24.0 cm"
        in r.stdout
    )
    assert "behind over 0.6 m, |turn| 135-181°: 1 episodes, |turn| 160.0°, orientation 70.0°" in r.stdout
    assert "behind over 0.6 m, |turn| 45-135°" not in r.stdout


def test_orientation_by_turn_error_shares_by_hand(tmp_path):
    # (bearing °, turn °, position error m, orientation error °, ended early)
    rows = [
        (10, 5, 0.02, 4, False),
        (100, 60, 0.08, 30, False),
        (170, 20, 0.24, 90, False),
        (-150, 100, 0.30, 60, True),
        (0, 0, 0.01, 12, False),
    ]
    r = orientation_by_turn(
        tmp_path,
        [
            (bearing, turn, episode(0.5, error, rot=rot, terminated=ended))
            for bearing, turn, error, rot, ended in rows
        ],
    )
    # Shares of the mean are sums over all 5 episodes: the ended one's 30 cm is 6 cm of it.
    assert (
        "ended early: 1 episodes (20.0 %), own mean 30.0 cm 60.0°, share of the mean 6.00 cm 12.00°"
        in r.stdout
    )
    # Ran to the end behind (|bearing| > 90°): the second and third, 0.32 m / 5 = 6.4 cm.
    assert (
        "ran to the end, |bearing| > 90°: 2 episodes (40.0 %), own mean 16.0 cm 60.0°, "
        "share of the mean 6.40 cm 24.00°" in r.stdout
    )
    assert (
        "ran to the end, |bearing| <= 90°: 2 episodes (40.0 %), own mean 1.5 cm 8.0°, "
        "share of the mean 0.60 cm 3.20°" in r.stdout
    )
    # The ended episode counts among those 20 cm or more off.
    assert (
        "position error >= 20 cm: 2 episodes (40.0 %), own mean 27.0 cm 75.0°, "
        "share of the mean 10.80 cm 30.00°" in r.stdout
    )
    # Under 2.5 cm: 4° and 12°, median 8°, one of the two over 8.1°.
    assert "under 2.5 cm: orientation median 8.0°, 50 % over 8.1°" in r.stdout
    # The one ended episode ran 100 steps of 0.02 s: it ended 2.0 s in, counted in 2-3 s.
    assert "ended early, in each second of the episode: 0-1 s 0, 1-2 s 0, 2-3 s 1" in r.stdout
    # Straight behind and ran to the end: only the third (the fourth ended).
    assert "behind, ran to the end, |turn| 0-30°: 1 episodes, position 24.0 cm, orientation 90.0°" in r.stdout
    assert "behind, ran to the end, |turn| 90-120°" not in r.stdout


def test_window_means_by_hand(tmp_path):
    metrics = tmp_path / "metrics.csv"
    # Windows of 2 from iteration 10: (0.1 + 0.3)/2 and 0.5; the empty and NaN cells are skipped.
    metrics.write_text("iteration,rate,err\n10,0.1,\n11,0.3,2.0\n12,0.5,NaN\n")
    run = subprocess.run(
        [sys.executable, str(SCRIPTS / "window_means.py"), str(metrics), "rate", "err", "--window", "2"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines() == ["from\trate\terr", "10\t0.2\t2", "12\t0.5\tnan"]
    script = str(SCRIPTS / "window_means.py")
    bad = subprocess.run([sys.executable, script, str(metrics), "nope"], capture_output=True, text=True)
    assert bad.returncode != 0 and "no column nope" in bad.stderr
