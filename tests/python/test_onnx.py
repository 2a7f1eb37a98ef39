"""ONNX export (`lunar_cat export-onnx`): the exported graph run in onnxruntime against an
independent numpy forward pass written here from the safetensors tensors, and against the Rust
policy (`lunar_cat.Policy`); the JSON contract against the task config stored in the file and
the Rust sources; the command line end to end, and its errors.

Trains a smoke policy with the debug `train` binary that `cargo test` builds (scripts/test.sh
runs cargo test first); set LUNAR_CAT_TRAIN to use another one. Uses the installed `lunar_cat`
package if there is one, else the Python sources in py/python/lunar_cat (the Rust comparison and
the `python -m lunar_cat.cli` run then skip: they need the built extension).
"""

import hashlib
import importlib
import json
import os
import re
import struct
import subprocess
import sys
import tomllib
import types
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest

REPO = Path(__file__).resolve().parents[2]
TRAIN = Path(os.environ.get("LUNAR_CAT_TRAIN", REPO / "target" / "debug" / "train"))
SOURCES = REPO / "py" / "python" / "lunar_cat"
TOL = 1e-5

try:
    import lunar_cat

    PACKAGE = True
except ModuleNotFoundError as e:
    if e.name != "lunar_cat":
        raise
    PACKAGE = False
NEEDS_PACKAGE = pytest.mark.skipif(
    not PACKAGE, reason="the lunar_cat package is not installed (pip install ./py builds it)"
)


def _modules():
    """(onnx_export, cli) from the installed package, or else from the sources (as a package
    of their own, without the extension-loading __init__)."""
    if PACKAGE:
        return importlib.import_module("lunar_cat.onnx_export"), importlib.import_module("lunar_cat.cli")
    pkg = types.ModuleType("lunar_cat_sources")
    pkg.__path__ = [str(SOURCES)]
    sys.modules.setdefault("lunar_cat_sources", pkg)
    return (
        importlib.import_module("lunar_cat_sources.onnx_export"),
        importlib.import_module("lunar_cat_sources.cli"),
    )


onnx_export, cli = _modules()


# ---- an independent safetensors reader/writer and forward pass ----


def read_st(path):
    raw = Path(path).read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    meta = header.pop("__metadata__", {})
    dt = {"F32": "<f4", "F64": "<f8", "U8": "u1"}
    tensors = {
        k: np.frombuffer(raw[8 + n + v["data_offsets"][0] : 8 + n + v["data_offsets"][1]], dt[v["dtype"]])
        .reshape(v["shape"])
        .copy()
        for k, v in header.items()
    }
    return tensors, meta


def write_st(path, tensors, meta):
    names = sorted(tensors)
    header, off, blobs = {"__metadata__": meta}, 0, []
    for k in names:
        t = tensors[k]
        b = t.astype(t.dtype.newbyteorder("<")).tobytes()
        header[k] = {"dtype": {"f": f"F{8 * t.itemsize}", "u": "U8"}[t.dtype.kind], "shape": list(t.shape)}
        header[k]["data_offsets"] = [off, off + len(b)]
        off += len(b)
        blobs.append(b)
    h = json.dumps(header).encode()
    h += b" " * (-len(h) % 8)
    Path(path).write_bytes(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def normalize32(tensors, meta, obs):
    """RunningNorm::normalize in float32: clip((x - mean32) * (1 / (f32(sqrt(var)) + eps)))."""
    norm = json.loads(meta["obs_norm"])
    mean = tensors["obs_norm.mean"].astype(np.float32)
    inv = np.float32(1) / (np.sqrt(tensors["obs_norm.var"]).astype(np.float32) + np.float32(norm["eps"]))
    c = np.float32(norm["clip"])
    return np.clip((obs.astype(np.float32) - mean) * inv, -c, c)


def actor64(tensors, meta, x):
    """The actor MLP in float64 from the stored float32 weights: Linear, ELU, …, Linear."""
    n_layers = len(json.loads(meta["config"])["actor_hidden"]) + 1
    h = x.astype(np.float64)
    for i in range(n_layers):
        h = h @ tensors[f"actor.{2 * i}.weight"].astype(np.float64).T + tensors[f"actor.{2 * i}.bias"]
        if i < n_layers - 1:
            h = np.where(h > 0, h, np.expm1(h))
    return h


def reference_action(path, obs):
    tensors, meta = read_st(path)
    return actor64(tensors, meta, normalize32(tensors, meta, obs))


def joint_targets_ref(meta, action):
    task = tomllib.loads(meta["task_config"])
    scale = np.array([task["action_scale_legs"]] * 12 + [task["action_scale_arm"]] * 6)
    q0 = np.array(task["world"]["robot"]["default_q"])
    c = task["action_clip"]
    return q0 + scale * np.clip(action, -c, c)


def observations(path, rows=64, seed=0):
    """Raw observations of realistic scale: normal around the normaliser's mean with its std
    (at least 0.05), a quarter of the rows at 8x the spread so that the normaliser's clip acts."""
    tensors, _ = read_st(path)
    rng = np.random.default_rng(seed)
    std = np.maximum(np.sqrt(tensors["obs_norm.var"]), 0.05)
    z = rng.standard_normal((rows, std.size))
    z[: rows // 4] *= 8.0
    return (tensors["obs_norm.mean"] + std * z).astype(np.float32)


def run_onnx(path, obs):
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    action, targets = sess.run(["action", "joint_targets"], {"obs": obs})
    return action, targets


# ---- fixtures ----


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("onnx") / "run"
    r = subprocess.run(
        [str(TRAIN), "--preset", "smoke", "--iterations", "2", "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, f"{TRAIN} failed:\n{r.stderr}"
    _, meta = read_st(out / "policy.safetensors")
    assert "task_config" in meta and "obs_layout" in meta, (
        f"{TRAIN} predates the task_config metadata: rebuild it"
    )
    return out


@pytest.fixture(scope="module")
def exported(run_dir):
    """The checkpoint exported through the library function: (onnx path, contract path, contract)."""
    (run_dir / "export").mkdir()
    return onnx_export.export_onnx(run_dir / "checkpoint.safetensors", run_dir / "export" / "actor.onnx")


# ---- the graph ----


def test_onnx_model_is_valid_with_dynamic_batch(run_dir, exported):
    onnx_path, _, _ = exported
    model = onnx.load(str(onnx_path))
    onnx.checker.check_model(model, full_check=True)
    (inp,) = model.graph.input
    assert inp.name == "obs" and inp.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    dims = inp.type.tensor_type.shape.dim
    assert dims[0].dim_param == "batch" and dims[1].dim_value == 261
    assert [o.name for o in model.graph.output] == ["action", "joint_targets"]
    ops = [n.op_type for n in model.graph.node]
    assert ops == ["Sub", "Mul", "Clip", "Gemm", "Elu", "Gemm", "Elu", "Gemm", "Clip", "Mul", "Add"]
    props = {p.key: p.value for p in model.metadata_props}
    ckpt = run_dir / "checkpoint.safetensors"
    assert props["lunar_cat.source_file"] == "checkpoint.safetensors"
    assert props["lunar_cat.source_sha256"] == hashlib.sha256(ckpt.read_bytes()).hexdigest()


def test_onnx_matches_numpy_forward(run_dir, exported):
    onnx_path, _, _ = exported
    ckpt = run_dir / "checkpoint.safetensors"
    obs = observations(ckpt, rows=64)
    action, targets = run_onnx(onnx_path, obs)
    ref = reference_action(ckpt, obs)
    assert action.shape == (64, 18) and action.dtype == np.float32
    np.testing.assert_allclose(action, ref, rtol=TOL, atol=TOL)
    _, meta = read_st(ckpt)
    np.testing.assert_allclose(
        targets, joint_targets_ref(meta, action.astype(np.float64)), rtol=TOL, atol=TOL
    )
    # Not a vacuous match: actions vary across observations, and the clip of the normaliser
    # changes the answer for the wide rows (so it had to be reproduced).
    assert ref.std(axis=0).min() > 1e-3
    tensors, meta = read_st(ckpt)
    no_clip = {**json.loads(meta["obs_norm"]), "clip": 1e30}
    unclipped = normalize32(tensors, {**meta, "obs_norm": json.dumps(no_clip)}, obs)
    assert np.abs(actor64(tensors, meta, unclipped) - ref)[:16].max() > 1e-2
    # Batch rows are independent: one row alone gives the same answer.
    one, _ = run_onnx(onnx_path, obs[5:6])
    np.testing.assert_allclose(one[0], action[5], rtol=TOL, atol=TOL)


def test_policy_file_and_checkpoint_export_the_same_actor(run_dir, exported, tmp_path):
    onnx_path, _, contract = exported
    pol_onnx, _, pol_contract = onnx_export.export_onnx(run_dir / "policy.safetensors", tmp_path / "pol.onnx")
    obs = observations(run_dir / "policy.safetensors", rows=8, seed=1)
    np.testing.assert_array_equal(run_onnx(pol_onnx, obs)[0], run_onnx(onnx_path, obs)[0])
    assert contract["source"]["kind"] == "checkpoint" and contract["source"]["iteration"] == 2
    assert pol_contract["source"]["kind"] == "policy" and "iteration" not in pol_contract["source"]


def test_joint_targets_clip_large_actions(run_dir, tmp_path):
    """A policy whose output bias drives some joints beyond ±action_clip: the joint targets use
    the clipped action, the action output does not clip."""
    tensors, meta = read_st(run_dir / "policy.safetensors")
    last = f"actor.{2 * len(json.loads(meta['config'])['actor_hidden'])}.bias"
    bias = tensors[last].copy()
    bias[[0, 7, 13]] += np.array([50.0, -50.0, 50.0], dtype=np.float32)
    tensors[last] = bias
    src = tmp_path / "big.safetensors"
    write_st(src, tensors, meta)
    onnx_path, _, contract = onnx_export.export_onnx(src, tmp_path / "big.onnx")
    obs = observations(src, rows=16, seed=2)
    action, targets = run_onnx(onnx_path, obs)
    np.testing.assert_allclose(action, reference_action(src, obs), rtol=TOL, atol=TOL)
    c = contract["action"]["clip"]
    assert np.abs(action[:, [0, 7, 13]]).min() > c
    np.testing.assert_allclose(
        targets, joint_targets_ref(meta, action.astype(np.float64)), rtol=TOL, atol=TOL
    )
    q0, s = np.array(contract["action"]["default_q"]), np.array(contract["action"]["scale"])
    np.testing.assert_allclose(targets[:, 0], q0[0] + s[0] * c, atol=TOL)
    np.testing.assert_allclose(targets[:, 7], q0[7] - s[7] * c, atol=TOL)
    np.testing.assert_allclose(targets[:, 13], q0[13] + s[13] * c, atol=TOL)


@NEEDS_PACKAGE
def test_onnx_matches_rust_policy_batched(run_dir, exported):
    onnx_path, _, contract = exported
    for name in ("checkpoint.safetensors", "policy.safetensors"):
        policy = lunar_cat.Policy.load(str(run_dir / name))
        obs = observations(run_dir / name, rows=32, seed=3)
        rust = np.asarray(policy.act(obs))
        action, _ = run_onnx(onnx_path, obs)
        assert rust.shape == (32, 18)
        np.testing.assert_allclose(action, rust, rtol=TOL, atol=TOL)
        assert policy.dt == pytest.approx(contract["rates"]["policy_dt"], rel=1e-6)


@NEEDS_PACKAGE
@pytest.mark.parametrize("rows", [1, 2, 4, 5])
def test_onnx_matches_rust_policy_small_batches(run_dir, exported, rows):
    """Deployment runs one observation at a time: the Rust policy's small-batch path (a few
    rows take dot products instead of the packed gemm) must give the same actions."""
    onnx_path, _, _ = exported
    policy = lunar_cat.Policy.load(str(run_dir / "checkpoint.safetensors"))
    obs = observations(run_dir / "checkpoint.safetensors", rows=rows, seed=6)
    action, _ = run_onnx(onnx_path, obs)
    np.testing.assert_allclose(np.asarray(policy.act(obs)), action, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(np.asarray(policy.act(obs[0])), action[0], rtol=TOL, atol=TOL)


# ---- the contract ----


def rust_joint_names():
    text = (REPO / "crates" / "lunar-sim" / "src" / "config.rs").read_text()
    body = re.search(r"pub const JOINT_NAMES: \[&str; NUM_JOINTS\] = \[(.*?)\];", text, re.S).group(1)
    return re.findall(r'"([^"]+)"', body)


def rust_obs_layout():
    text = (REPO / "crates" / "lunar-sim" / "src" / "task" / "mod.rs").read_text()
    body = re.search(r"pub const OBS_LAYOUT: .*? = \[(.*?)\];", text, re.S).group(1)
    return [[n, int(a), int(b)] for n, a, b in re.findall(r'\("(\w+)", (\d+)\.\.(\d+)\)', body)]


def test_contract_matches_task_config(run_dir, exported):
    onnx_path, contract_path, contract = exported
    ckpt = run_dir / "checkpoint.safetensors"
    assert contract_path == onnx_path.with_suffix(".json")
    assert json.loads(contract_path.read_text()) == contract
    tensors, meta = read_st(ckpt)
    task = tomllib.loads(meta["task_config"])
    robot = task["world"]["robot"]

    assert contract["format"] == "lunar_cat.onnx_contract" and contract["format_version"] == 1
    assert contract["source"]["file"] == "checkpoint.safetensors"
    assert contract["source"]["sha256"] == hashlib.sha256(ckpt.read_bytes()).hexdigest()
    assert contract["onnx"]["file"] == "actor.onnx"
    assert contract["onnx"]["sha256"] == hashlib.sha256(onnx_path.read_bytes()).hexdigest()
    assert contract["onnx"]["opset"] == 17

    rates = contract["rates"]
    assert rates["physics_dt"] == task["world"]["dt"] == 0.005
    assert rates["decimation"] == task["decimation"] == 4  # the smoke preset
    assert rates["policy_hz"] == pytest.approx(50.0, rel=1e-12)
    assert rates["policy_dt"] == pytest.approx(0.02, rel=1e-12)

    act = contract["action"]
    names = rust_joint_names()
    assert len(names) == 18 and act["joint_names"] == names
    assert act["scale"] == [task["action_scale_legs"]] * 12 + [task["action_scale_arm"]] * 6
    assert act["scale_legs"] == 0.25 and act["scale_arm"] == 0.5
    assert act["clip"] == task["action_clip"]
    np.testing.assert_array_equal(np.float32(act["default_q"]), np.float32(robot["default_q"]))
    assert act["default_q"][:3] == pytest.approx([0.1, 0.8, -1.5])

    obs = contract["observation"]
    layout = [[g["name"], g["start"], g["end"]] for g in obs["layout"]]
    assert layout == json.loads(meta["obs_layout"]) == rust_obs_layout()
    assert all(g["description"] for g in obs["layout"])
    norm, stored = obs["normalization"], json.loads(meta["obs_norm"])
    assert norm["clip"] == stored["clip"] and norm["eps"] == pytest.approx(stored["eps"], rel=1e-7)
    np.testing.assert_array_equal(np.float32(norm["mean"]), tensors["obs_norm.mean"].astype(np.float32))
    np.testing.assert_array_equal(
        np.float32(norm["std"]), np.sqrt(tensors["obs_norm.var"]).astype(np.float32)
    )
    np.testing.assert_allclose(
        norm["scale"], 1.0 / (np.sqrt(tensors["obs_norm.var"]) + stored["eps"]), rtol=1e-6
    )
    assert norm["count"] == tensors["obs_norm.count"][0] > 0

    net = contract["network"]
    for k, v in json.loads(meta["config"]).items():
        assert net[k] == v, k
    assert net["actor_layers"] == [[261, 64], [64, 64], [64, 18]]
    np.testing.assert_array_equal(np.float32(net["log_std"]), tensors["log_std"])

    assert contract["robot"]["pd_legs"] == {"kp": robot["legs"]["kp"], "kd": robot["legs"]["kd"]}
    assert contract["robot"]["pd_arm"] == {"kp": robot["arm"]["kp"], "kd": robot["arm"]["kd"]}
    assert contract["robot"]["effort_limit"] == robot["effort_limit"]
    assert contract["robot"]["gravity_m_s2"] == 1.62
    assert tomllib.loads(contract["task_config_toml"]) == task


def test_contract_normalisation_reproduces_the_graph(run_dir, exported):
    """A deployer using only the contract's numbers gets the ONNX model's actions."""
    onnx_path, _, contract = exported
    obs = observations(run_dir / "checkpoint.safetensors", rows=16, seed=4)
    norm = contract["observation"]["normalization"]
    x = np.clip((obs - np.float32(norm["mean"])) * np.float32(norm["scale"]), -norm["clip"], norm["clip"])
    tensors, meta = read_st(run_dir / "checkpoint.safetensors")
    np.testing.assert_allclose(run_onnx(onnx_path, obs)[0], actor64(tensors, meta, x), rtol=TOL, atol=TOL)


# ---- the command line ----


def test_cli_main_exports_with_opset(run_dir, tmp_path, capsys):
    out = tmp_path / "cli" / "net.onnx"
    out.parent.mkdir()
    assert cli.main(["export-onnx", str(run_dir / "policy.safetensors"), str(out), "--opset", "13"]) == 0
    assert "net.onnx" in capsys.readouterr().out
    contract = json.loads((tmp_path / "cli" / "net.json").read_text())
    assert contract["onnx"]["opset"] == 13 and onnx.load(str(out)).opset_import[0].version == 13
    obs = observations(run_dir / "policy.safetensors", rows=4, seed=5)
    np.testing.assert_allclose(
        run_onnx(out, obs)[0], reference_action(run_dir / "policy.safetensors", obs), rtol=TOL, atol=TOL
    )


@NEEDS_PACKAGE
def test_cli_module_end_to_end(run_dir, tmp_path):
    out = tmp_path / "m.onnx"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "lunar_cat.cli",
            "export-onnx",
            str(run_dir / "checkpoint.safetensors"),
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.is_file() and (tmp_path / "m.json").is_file()
    bad = subprocess.run(
        [sys.executable, "-m", "lunar_cat.cli", "export-onnx", str(tmp_path / "none.safetensors"), str(out)],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 1 and "no policy file" in bad.stderr


def test_ee_error_policy_exports_267_wide(tmp_path, capsys):
    presets = tmp_path / "presets.toml"
    presets.write_text('[smoke_ee]\nextends = "smoke"\n[smoke_ee.task]\nobserve_ee_error = true\n')
    run = tmp_path / "run"
    r = subprocess.run(
        [str(TRAIN), "--config", str(presets), "--preset", "smoke_ee", "--iterations", "1"]
        + ["--out", str(run), "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    ckpt = run / "checkpoint.safetensors"
    onnx_path, _, contract = onnx_export.export_onnx(ckpt, tmp_path / "ee.onnx")
    assert contract["observation"]["dim"] == 267
    names = [e["name"] for e in contract["observation"]["layout"]]
    assert names[-2:] == ["ee_position_error", "ee_rotation_error"]
    assert contract["observation"]["layout"][-1]["end"] == 267
    obs = observations(ckpt, rows=16)
    assert obs.shape == (16, 267)
    action, _ = run_onnx(onnx_path, obs)
    np.testing.assert_allclose(action, reference_action(ckpt, obs), rtol=TOL, atol=TOL)
    # The same network with a task_config that observes 261 values is refused.
    tensors, meta = read_st(ckpt)
    plain = tmp_path / "plain.safetensors"
    task = meta["task_config"].replace("observe_ee_error = true", "observe_ee_error = false")
    assert task != meta["task_config"]
    write_st(plain, tensors, {**meta, "task_config": task})
    _fails(capsys, plain, tmp_path / "plain.onnx", "reads 267 observations", "has 261")


def _fails(capsys, src, out, *needles):
    assert cli.main(["export-onnx", str(src), str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("lunar_cat export-onnx: error: "), err
    for n in needles:
        assert n in err, err
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_cli_errors(run_dir, tmp_path, capsys):
    out = tmp_path / "x.onnx"
    _fails(capsys, tmp_path / "missing.safetensors", out, "no policy file", "missing.safetensors")
    # Not a safetensors file at all.
    _fails(capsys, run_dir / "metrics.csv", out, "metrics.csv", "not a safetensors file")
    tensors, meta = read_st(run_dir / "policy.safetensors")
    # A safetensors file of another kind.
    other = tmp_path / "other.safetensors"
    write_st(other, {"w": np.zeros((2, 3), np.float32)}, {"format": "pt"})
    _fails(capsys, other, out, "not an exportable lunar_cat policy", "'pt'")
    # A lunar_cat policy without the task metadata (e.g. written by the bare trainer).
    bare = tmp_path / "bare.safetensors"
    write_st(bare, tensors, {k: v for k, v in meta.items() if k != "task_config"})
    _fails(capsys, bare, out, "task_config")
    # A policy of another shape.
    wrong = tmp_path / "wrong.safetensors"
    cfg = json.loads(meta["config"])
    write_st(wrong, tensors, {**meta, "config": json.dumps({**cfg, "action_dim": 12})})
    _fails(capsys, wrong, out, "261 observations to 12 actions", "needs one of 261, 264, 267, 270 to 18")
    # A policy whose arm actions are joint speeds: its targets are integrated outside the net.
    rate = tmp_path / "rate.safetensors"
    task = meta["task_config"].replace("arm_rate_scale = 0.0", "arm_rate_scale = 1.0")
    assert task != meta["task_config"]
    write_st(rate, tensors, {**meta, "task_config": task})
    _fails(capsys, rate, out, "arm_rate_scale", "joint speeds")
    # A policy whose arm actions are the EE's velocity: mapped to joints outside the net.
    twist = tmp_path / "twist.safetensors"
    task = meta["task_config"].replace("arm_twist_scale = [0.0, 0.0]", "arm_twist_scale = [0.2, 0.5]")
    assert task != meta["task_config"]
    write_st(twist, tensors, {**meta, "task_config": task})
    _fails(capsys, twist, out, "arm_twist_scale", "EE's velocity")
    # A policy averaged with its mirror image: two passes of the net, which the graph is not.
    averaged = tmp_path / "averaged.safetensors"
    write_st(averaged, tensors, {**meta, "format_version": "2", "mirror_averaged_from": "p.safetensors"})
    _fails(capsys, averaged, out, "averaged with its mirror image", "export p.safetensors instead")
    # A truncated file.
    cut = tmp_path / "cut.safetensors"
    cut.write_bytes((run_dir / "policy.safetensors").read_bytes()[:-100])
    _fails(capsys, cut, out, "not a safetensors file")
    # Bad opset: argparse accepts it, the exporter refuses it.
    assert cli.main(["export-onnx", str(run_dir / "policy.safetensors"), str(out), "--opset", "5"]) == 1
    assert "opset 5" in capsys.readouterr().err
    with pytest.raises(onnx_export.PolicyFileError, match="is not an exportable lunar_cat policy"):
        onnx_export.export_onnx(other, out)
    with pytest.raises(FileNotFoundError, match="no policy file"):
        onnx_export.export_onnx(tmp_path / "missing.safetensors", out)
