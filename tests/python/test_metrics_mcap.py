"""The training metrics MCAP file, read back with an independent reader (the `mcap`
package): its schema, channel, message count and fields.

Uses the debug `train` binary that `cargo test` builds (scripts/test.sh runs cargo test
first); set LUNAR_CAT_TRAIN to use another one.
"""

import json
import os
import subprocess
from pathlib import Path

from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]
TRAIN = Path(os.environ.get("LUNAR_CAT_TRAIN", REPO / "target" / "debug" / "train"))


def test_metrics_mcap_has_one_json_message_per_iteration(tmp_path):
    out = tmp_path / "run"
    subprocess.run(
        [str(TRAIN), "--preset", "smoke", "--iterations", "3", "--out", str(out), "--quiet"],
        check=True,
        capture_output=True,
    )
    with open(out / "metrics-0.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = list(summary.channels.values())
        assert [c.topic for c in channels] == ["/train/metrics"]
        assert channels[0].message_encoding == "json"
        schema = summary.schemas[channels[0].schema_id]
        assert schema.name == "lunar_cat.TrainMetrics" and schema.encoding == "jsonschema"
        assert summary.statistics.message_count == 3
        messages = [json.loads(m.data) for _, _, m in reader.iter_messages()]
    assert [m["iteration"] for m in messages] == [0, 1, 2]
    for key in ("learning_rate", "action_std", "value_loss", "violation_rate_fall", "mean_p_joint_torque"):
        assert key in messages[-1], key
    csv = (out / "metrics.csv").read_text().splitlines()
    assert len(csv) == 4 and csv[0].startswith("iteration,")
