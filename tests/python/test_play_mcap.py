"""The `play` replay file, read back with an independent MCAP reader (the `mcap`
package): channels, schemas, message counts and contents.

Uses the debug `train` and `play` binaries that `cargo test` builds (scripts/test.sh
runs cargo test first); set LUNAR_CAT_BIN to use another folder.
"""

import json
import os
import subprocess
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("LUNAR_CAT_BIN", REPO / "target" / "debug"))

CHANNELS = {
    "/tf": "foxglove.FrameTransform",
    "/scene/robot": "foxglove.SceneUpdate",
    "/scene/terrain": "foxglove.SceneUpdate",
    "/scene/target": "foxglove.SceneUpdate",
    "/step": "lunar_cat.Step",
}


def read(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        messages = [(c.topic, m.log_time, json.loads(m.data)) for _, c, m in reader.iter_messages()]
    return summary, topics, messages


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    subprocess.run(
        [str(BIN / "train"), "--preset", "smoke", "--iterations", "1", "--out", str(out), "--quiet"],
        check=True,
        capture_output=True,
    )
    return out / "checkpoint.safetensors"


def test_policy_replay_has_every_channel_and_count(policy_file, tmp_path):
    out = tmp_path / "episode.mcap"
    subprocess.run(
        [str(BIN / "play"), "--checkpoint", str(policy_file), "--out", str(out), "--seed", "3"],
        check=True,
        capture_output=True,
    )
    summary, topics, messages = read(out)
    assert {t: s.name for t, s in topics.items()} == CHANNELS
    assert all(s.encoding == "jsonschema" and json.loads(s.data)["type"] == "object" for s in topics.values())
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}
    counts = Counter(t for t, _, _ in messages)
    steps = counts["/step"]
    assert steps >= 1
    robot = next(m for t, _, m in messages if t == "/scene/robot")
    links = [e["id"] for e in robot["entities"]]
    assert len(links) > 10 and all(e["frame_locked"] for e in robot["entities"])
    primitives = sum(len(e["cubes"]) + len(e["spheres"]) + len(e["cylinders"]) for e in robot["entities"])
    assert primitives >= len(links)
    # One transform per link at the start and after every step; one target update likewise.
    assert counts["/tf"] == (steps + 1) * len(links)
    assert counts["/scene/target"] == steps + 1
    assert counts["/scene/robot"] == counts["/scene/terrain"] == 1
    assert summary.statistics.message_count == sum(counts.values())
    tf_children = {m["child_frame_id"] for t, _, m in messages if t == "/tf"}
    assert tf_children == set(links)
    step_msgs = [m for t, _, m in messages if t == "/step"]
    last = step_msgs[-1]
    assert last["terminated"] or last["truncated"]
    assert not any(m["terminated"] or m["truncated"] for m in step_msgs[:-1])
    assert set(last["violations"]) >= {"joint_torque", "foot_impact", "min_height"}
    assert len(last["joint_torque"]) == 18 and len(last["action"]) == 18
    # A checkpoint stores CaT's running maxima, so δ is known and in [0, 1].
    assert all(m["delta"] is not None and 0.0 <= m["delta"] <= 1.0 for m in step_msgs)
    # The reward is the sum of its terms.
    assert abs(last["reward"] - sum(last["reward_terms"].values())) < 1e-4
    # Sim-time stamps: the policy step of the smoke preset is 20 ms.
    times = [lt for t, lt, _ in messages if t == "/step"]
    assert times[0] == 20_000_000 and times[1] - times[0] == 20_000_000
    terrain = next(m for t, _, m in messages if t == "/scene/terrain")
    tri = terrain["entities"][0]["triangles"][0]
    assert len(tri["points"]) % 3 == 0 and len(tri["points"]) == len(tri["colors"]) > 1000


def test_replay_without_a_checkpoint_counts_episodes(tmp_path):
    out = tmp_path / "random.mcap"
    subprocess.run(
        [str(BIN / "play"), "--actions", "random", "--episodes", "2", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    _, topics, messages = read(out)
    assert set(topics) == set(CHANNELS)
    steps = [m for t, _, m in messages if t == "/step"]
    assert sum(m["terminated"] or m["truncated"] for m in steps) == 2
    assert all(m["delta"] is None for m in steps)
    assert {m["episode"] for m in steps} == {0, 1}
    # The links touching the terrain are robot links other than the feet, and a step
    # that names one violates body_contact (its force is the largest over the substeps).
    robot = next(m for t, _, m in messages if t == "/scene/robot")
    links = {e["id"] for e in robot["entities"]}
    touching = [m for m in steps if m["body_contact_force_n"]]
    for m in touching:
        assert set(m["body_contact_force_n"]) <= links
        assert all(f > 0.0 for f in m["body_contact_force_n"].values())
        assert m["violations"]["body_contact"] > 0.0


def test_play_reports_bad_input(tmp_path):
    bad = subprocess.run(
        [str(BIN / "play"), "--actions", "policy", "--out", str(tmp_path / "x.mcap")],
        capture_output=True,
        text=True,
    )
    assert bad.returncode != 0 and "needs --checkpoint" in bad.stderr
    assert not (tmp_path / "x.mcap").exists()
