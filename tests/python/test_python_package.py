"""The Python package `lunar_cat` (py/): VecEnv shapes, dtypes and info; errors; determinism;
VecEnv.step against a plain Rust stepping loop (`_lunar_cat.rust_rollout`); the GIL released
during a step; Policy.act against a numpy forward pass of the safetensors file; train and
evaluate end to end on the smoke preset.

Needs the built package: `pip install ./py` (scripts/test.sh installs it into .venv).
"""

import _thread
import json
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import lunar_cat
import numpy as np
import pytest
from lunar_cat import _lunar_cat

N = 4
# Constraint columns: SPEC §5's 11, then two of ours (calf_clearance, stance_foot_force_std).
NUM_CONSTRAINTS = 13
# Short episodes so that auto-resets happen within a few dozen steps (0.4 s / 0.02 s = 20 steps).
SHORT = "decimation = 4\nepisode_length = 0.4\n"


def random_actions(rng, shape, scale=0.5):
    return (scale * rng.standard_normal(shape)).astype(np.float32)


# ----------------------------------------------------------------------------- VecEnv


def test_reset_and_step_shapes_dtypes_and_info():
    env = lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=0)
    assert (env.num_envs, env.obs_dim, env.action_dim) == (N, 261, 18)
    assert env.dt == pytest.approx(0.02)
    assert env.episode_steps == 20
    assert len(env.constraint_names) == NUM_CONSTRAINTS and env.constraint_names[0] == "joint_position"
    assert env.constraint_names[-2:] == ["calf_clearance", "stance_foot_force_std"]
    assert len(env.hard_constraints) == NUM_CONSTRAINTS and sum(env.hard_constraints) == 5
    assert env.obs_layout["projected_gravity"] == (0, 3)
    assert env.obs_layout["target_orientation_wxyz"] == (257, 261)
    assert sum(e - s for s, e in env.obs_layout.values()) == 261

    obs, info = env.reset(seed=0)
    assert obs.shape == (N, 261) and obs.dtype == np.float32 and info == {}
    assert np.isfinite(obs).all()

    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(25):
        obs, reward, terminated, truncated, info = env.step(random_actions(rng, (N, 18)))
        assert obs.shape == (N, 261) and obs.dtype == np.float32
        assert reward.shape == (N,) and reward.dtype == np.float32 and (reward >= 0).all()
        assert terminated.shape == (N,) and terminated.dtype == np.bool_
        assert truncated.shape == (N,) and truncated.dtype == np.bool_
        assert not (terminated & truncated).any()
        v = info["violations"]
        assert v.shape == (N, NUM_CONSTRAINTS) and v.dtype == np.float32 and (v >= 0).all()
        done = terminated | truncated
        assert ("episode" in info) == bool(done.any())
        if done.any():
            ended += int(done.sum())
            ep, mask = info["episode"], info["_episode"]
            np.testing.assert_array_equal(mask, done)
            np.testing.assert_array_equal(ep["terminated"], terminated)
            np.testing.assert_array_equal(ep["truncated"], truncated)
            assert (ep["l"][truncated] == 20).all() and (ep["l"][mask] <= 20).all()
            assert (ep["l"][mask] >= 1).all() and (ep["l"][~mask] == 0).all()
            for k in ("r", "final_position_error", "final_orientation_error", "target_distance"):
                assert ep[k].shape == (N,) and ep[k].dtype == np.float32
            assert (ep["final_position_error"][mask] > 0).all()
            assert (ep["final_orientation_error"][mask] <= np.pi).all()
            assert (ep["target_distance"][mask] <= 1.2 + 1e-5).all()
            terms = sum(ep[f"reward_{name}"] for name in env.reward_terms)
            np.testing.assert_allclose(ep["r"], terms, rtol=1e-5)
            assert ep["violation_steps"].shape == (N, NUM_CONSTRAINTS)
            assert (ep["violation_steps"] <= ep["l"][:, None]).all()
    assert ended >= N, "every env reaches the 20-step time limit within 25 steps"


def test_observe_ee_error_appends_six_values_after_the_spec_layout():
    quiet = SHORT + "observe_ee_error = true\n[noise]\nenabled = false\n"
    env = lunar_cat.VecEnv(config=quiet, num_envs=N, seed=0)
    plain = lunar_cat.VecEnv(config=SHORT + "[noise]\nenabled = false\n", num_envs=N, seed=0)
    assert (env.obs_dim, plain.obs_dim, lunar_cat.OBS_DIM) == (267, 261, 261)
    assert env.obs_layout["ee_position_error"] == (261, 264)
    assert env.obs_layout["ee_rotation_error"] == (264, 267)
    assert "ee_position_error" not in plain.obs_layout and "ee_position_error" not in lunar_cat.OBS_LAYOUT
    obs, _ = env.reset()
    ref, _ = plain.reset()
    assert obs.shape == (N, 267)
    np.testing.assert_array_equal(obs[:, :261], ref)
    # At reset the arm is at its default pose and the target up to 1.2 m away: a real error.
    assert (np.linalg.norm(obs[:, 261:264], axis=1) > 0.01).all()
    assert (np.linalg.norm(obs[:, 264:267], axis=1) <= np.pi + 1e-5).all()
    obs, *_ = env.step(np.zeros((N, 18), np.float32))
    assert obs.shape == (N, 267) and "obs_dim=267" in repr(env)


def test_bad_inputs_raise_value_error():
    env = lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=0)
    good = np.zeros((N, 18), np.float32)
    bad = {
        "shape (N-1, 18)": np.zeros((N - 1, 18), np.float32),
        "shape (N, 17)": np.zeros((N, 17), np.float32),
        "shape (N*18,)": np.zeros(N * 18, np.float32),
        "float64": np.zeros((N, 18)),
        "int32": np.zeros((N, 18), np.int32),
        "list": good.tolist(),
    }
    for a in bad.values():
        with pytest.raises(ValueError, match="actions"):
            env.step(a)
    for value in (np.nan, np.inf, -np.inf):
        a = good.copy()
        a[2, 5] = value
        with pytest.raises(ValueError, match=r"non-finite.*row 2, column 5"):
            env.step(a)
    # A failed step changes nothing: the env still steps normally afterwards.
    obs, *_ = env.step(good)
    assert obs.shape == (N, 261)
    # Non-contiguous float32 views are fine (they are copied).
    wide = np.zeros((N, 36), np.float32)
    env.step(wide[:, ::2])

    with pytest.raises(ValueError, match="unknown field `bogus`"):
        lunar_cat.VecEnv(config="bogus = 1\n")
    with pytest.raises(ValueError, match="decimation"):
        lunar_cat.VecEnv(config="decimation = 0\n")
    with pytest.raises(ValueError, match="unknown preset 'moonwalk'"):
        lunar_cat.VecEnv(preset="moonwalk")
    with pytest.raises(ValueError, match="not both"):
        lunar_cat.VecEnv(config=SHORT, preset="smoke")
    with pytest.raises(ValueError, match="num_envs"):
        lunar_cat.VecEnv(num_envs=0)
    with pytest.raises(ValueError, match="seed"):
        lunar_cat.VecEnv(seed=-1)
    with pytest.raises(FileNotFoundError):
        lunar_cat.VecEnv(config="no_such_task.toml")
    with pytest.raises(FileNotFoundError):
        lunar_cat.Policy.load("no_such_policy.safetensors")


def test_config_file_and_preset_give_their_task(tmp_path):
    path = tmp_path / "task.toml"
    path.write_text(SHORT)
    for cfg in (path, str(path)):
        env = lunar_cat.VecEnv(config=cfg, num_envs=1)
        assert env.episode_steps == 20
    smoke = lunar_cat.VecEnv(preset="smoke", num_envs=1)
    assert smoke.dt == pytest.approx(0.02)  # the smoke preset's decimation 4
    assert lunar_cat.VecEnv(num_envs=1).dt == pytest.approx(0.01)  # the default task: decimation 2
    # task_config round-trips.
    again = lunar_cat.VecEnv(config=smoke.task_config, num_envs=1)
    assert again.task_config == smoke.task_config
    assert set(lunar_cat.preset_names()) >= {"cpu", "paper", "smoke"}


def rollout(env, actions):
    obs0, _ = env.reset()
    out = [env.step(a) for a in actions]
    return obs0, [np.stack([o[k] for o in out]) for k in range(4)]


def test_same_seed_same_sequence_other_seed_differs():
    rng = np.random.default_rng(1)
    actions = random_actions(rng, (12, N, 18))
    a = rollout(lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=7), actions)
    b = rollout(lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=7), actions)
    c = rollout(lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=8), actions)
    np.testing.assert_array_equal(a[0], b[0])
    for x, y in zip(a[1], b[1], strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[1][0], c[1][0])
    # Env i uses stream seed + i: env 1 of seed 7 is env 0 of seed 8.
    np.testing.assert_array_equal(a[0][1], c[0][0])


def test_reset_seed_semantics():
    env = lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=3)
    first, _ = env.reset()
    np.testing.assert_array_equal(first, lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=9).reset(seed=3)[0])
    env.step(np.zeros((N, 18), np.float32))
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(again, first)
    fresh_episodes, _ = env.reset()  # continues the streams: new targets
    assert not np.array_equal(fresh_episodes, first)


def test_python_stepping_matches_the_rust_loop_bit_for_bit():
    rng = np.random.default_rng(2)
    actions = random_actions(rng, (30, N, 18), scale=1.0)
    r_obs0, r_obs, r_rew, r_term, r_trunc, r_viol = _lunar_cat.rust_rollout(actions, config=SHORT, seed=5)
    assert r_obs.shape == (30, N, 261) and r_viol.shape == (30, N, NUM_CONSTRAINTS)
    assert (r_term | r_trunc).sum() >= N, "episodes end (and auto-reset) within the 30 steps"

    env = lunar_cat.VecEnv(config=SHORT, num_envs=N, seed=5)
    obs0, _ = env.reset()
    np.testing.assert_array_equal(obs0, r_obs0)
    for t in range(30):
        obs, rew, term, trunc, info = env.step(actions[t])
        np.testing.assert_array_equal(obs, r_obs[t])
        np.testing.assert_array_equal(rew, r_rew[t])
        np.testing.assert_array_equal(term, r_term[t])
        np.testing.assert_array_equal(trunc, r_trunc[t])
        np.testing.assert_array_equal(info["violations"], r_viol[t])


def test_step_releases_the_gil():
    # One long call: 32 envs x 100 physics steps. A thread that wakes every millisecond can
    # only record times inside the call if the call released the GIL.
    env = lunar_cat.VecEnv(config="decimation = 100\n", num_envs=32, seed=0)
    env.reset()
    actions = np.zeros((32, 18), np.float32)
    stamps, stop = [], threading.Event()

    def ticker():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    th = threading.Thread(target=ticker)
    th.start()
    time.sleep(0.02)
    t0 = time.perf_counter()
    env.step(actions)
    t1 = time.perf_counter()
    stop.set()
    th.join()
    assert t1 - t0 > 0.1, f"the step took only {t1 - t0:.3f} s; make it longer"
    inside = [s for s in stamps if t0 + 0.02 < s < t1 - 0.02]
    assert len(inside) >= 10, f"{len(inside)} ticks during a {t1 - t0:.2f} s step"


# ----------------------------------------------------------------------------- policy, train, eval


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke") / "run"
    result = lunar_cat.train(preset="smoke", out=out, seed=4)
    return result


def read_safetensors(path):
    """The policy file with numpy alone (format: crates/policy/src/io.rs)."""
    raw = open(path, "rb").read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    data = raw[8 + n :]
    meta = header.pop("__metadata__")
    dtypes = {"F32": "<f4", "F64": "<f8", "U8": "u1"}
    tensors = {}
    for name, t in header.items():
        begin, end = t["data_offsets"]
        tensors[name] = np.frombuffer(data[begin:end], dtype=dtypes[t["dtype"]]).reshape(t["shape"])
    return tensors, meta


def numpy_policy(path, obs):
    """clip((x - mean) / (sqrt(var) + eps), +-clip) in float32 as RunningNorm does, then the
    actor: Linear layers actor.0, actor.2, ... with ELU between them, in float64."""
    t, meta = read_safetensors(path)
    norm = json.loads(meta["obs_norm"])
    mean = t["obs_norm.mean"].astype(np.float32)
    inv_std = np.float32(1.0) / (np.sqrt(t["obs_norm.var"]).astype(np.float32) + np.float32(norm["eps"]))
    x = np.clip((obs - mean) * inv_std, -norm["clip"], norm["clip"]).astype(np.float64)
    layers = sorted(int(k.split(".")[1]) for k in t if k.startswith("actor.") and k.endswith(".weight"))
    assert layers == list(range(0, 2 * len(layers), 2))
    for i, layer in enumerate(layers):
        x = x @ t[f"actor.{layer}.weight"].astype(np.float64).T + t[f"actor.{layer}.bias"]
        if i + 1 < len(layers):
            x = np.where(x > 0, x, np.expm1(x))
    return x


def test_train_returns_metrics_and_writes_the_run(smoke_run):
    r = smoke_run
    assert r["iteration"] == 2 and isinstance(r["iteration"], int)
    assert r["total_env_steps"] == 3 * 16 * 16
    for k in ("mean_reward", "action_std", "value_loss", "violation_rate_foot_impact", "seconds"):
        assert np.isfinite(r[k]), k
    for f in ("policy.safetensors", "checkpoint.safetensors", "metrics.csv", "metrics-0.mcap", "run.toml"):
        assert (r["out"] / f).exists(), f
    assert r["policy"] == r["out"] / "policy.safetensors"
    with pytest.raises(ValueError, match="--resume"):
        lunar_cat.train(preset="smoke", out=r["out"])
    with pytest.raises(ValueError, match="unknown preset"):
        lunar_cat.train(preset="moonwalk", out=r["out"] / "x")


def test_ctrl_c_stops_training_with_a_checkpoint_and_resume_continues(tmp_path):
    out = tmp_path / "interrupted"
    # A shell without job control starts background jobs with SIGINT ignored, and then
    # interrupt_main does nothing (why this test failed when the suite ran under `nohup ... &`).
    # Ctrl-C at a terminal reaches Python's default handler, so the test installs it.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            lunar_cat.train(preset="smoke", iterations=200, out=out)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert (out / "checkpoint.safetensors").exists() and (out / "policy.safetensors").exists()
    done = len((out / "metrics.csv").read_text().splitlines()) - 1
    assert 1 <= done < 200
    resumed = lunar_cat.train(preset="smoke", iterations=done + 1, out=out, resume=True)
    assert resumed["iteration"] == done


def test_policy_act_matches_numpy_forward(smoke_run):
    path = smoke_run["policy"]
    policy = lunar_cat.Policy.load(path)
    assert (policy.obs_dim, policy.action_dim) == (261, 18)
    env = lunar_cat.VecEnv(config=policy.task_config, num_envs=8, seed=11)
    assert env.dt == policy.dt == pytest.approx(0.02)
    obs, _ = env.reset()
    rng = np.random.default_rng(3)
    # Real observations, and wide random ones that exercise the normaliser's clip.
    batch = np.concatenate([obs, (5 * rng.standard_normal((8, 261))).astype(np.float32)])
    ref = numpy_policy(path, batch)
    actions = policy.act(batch)
    assert actions.shape == (16, 18) and actions.dtype == np.float32
    np.testing.assert_allclose(actions, ref, atol=1e-5, rtol=0)
    for i in range(batch.shape[0]):  # one observation at a time
        single = policy.act(batch[i])
        assert single.shape == (18,)
        np.testing.assert_allclose(single, ref[i], atol=1e-5, rtol=0)
    # Batches larger than max_batch run in chunks; the checkpoint holds the same actor.
    chunked = lunar_cat.Policy.load(smoke_run["checkpoint"], max_batch=5)
    np.testing.assert_allclose(chunked.act(batch), ref, atol=1e-5, rtol=0)
    assert policy.act(np.zeros((0, 261), np.float32)).shape == (0, 18)

    with pytest.raises(ValueError, match="shape"):
        policy.act(np.zeros((4, 260), np.float32))
    with pytest.raises(ValueError, match="float32"):
        policy.act(batch.astype(np.float64))
    bad = batch.copy()
    bad[3, 100] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        policy.act(bad)
    not_a_policy = smoke_run["out"] / "run.toml"
    with pytest.raises(ValueError):
        lunar_cat.Policy.load(not_a_policy)


def test_mirror_average_runs_the_policy_with_its_mirror_image(smoke_run, tmp_path):
    out = lunar_cat.mirror_average(smoke_run["policy"], tmp_path / "sym.safetensors")
    assert out == tmp_path / "sym.safetensors"
    policy = lunar_cat.Policy.load(out)
    assert policy.mirror_averaged and not lunar_cat.Policy.load(smoke_run["policy"]).mirror_averaged
    t, meta = read_safetensors(out)
    assert meta["format_version"] == "2" and meta["task_config"] == policy.task_config
    src, sign = t["mirror.observation.source"].astype(int), t["mirror.observation.sign"]
    asrc, asign = t["mirror.action.source"].astype(int), t["mirror.action.sign"]
    # A few entries by hand: gravity (x, y, z) -> (x, -y, z); the front legs swap, the hip
    # abduction negating; the arm's waist (joint 12) negates in place.
    np.testing.assert_array_equal(src[:3], [0, 1, 2])
    np.testing.assert_array_equal(sign[:3], [1, -1, 1])
    np.testing.assert_array_equal(asrc[:6], [3, 4, 5, 0, 1, 2])
    np.testing.assert_array_equal(asign[:6], [-1, 1, 1, -1, 1, 1])
    assert (asrc[12], asign[12]) == (12, -1)

    env = lunar_cat.VecEnv(config=policy.task_config, num_envs=8, seed=5)
    obs, _ = env.reset()
    direct = numpy_policy(smoke_run["policy"], obs)
    reflected = numpy_policy(smoke_run["policy"], (obs[:, src] * sign).astype(np.float32))
    ref = 0.5 * (direct + reflected[:, asrc] * asign)
    np.testing.assert_allclose(policy.act(obs), ref, atol=1e-5, rtol=0)
    # Symmetric by construction: the reflected states get the reflected actions.
    mirrored = policy.act((obs[:, src] * sign).astype(np.float32))
    np.testing.assert_allclose(mirrored, policy.act(obs)[:, asrc] * asign, atol=1e-5, rtol=0)

    with pytest.raises(ValueError, match="already averaged"):
        lunar_cat.mirror_average(out, tmp_path / "twice.safetensors")
    with pytest.raises(FileNotFoundError):
        lunar_cat.mirror_average(tmp_path / "none.safetensors", tmp_path / "x.safetensors")


def test_evaluate_returns_the_report(smoke_run, tmp_path):
    report = lunar_cat.evaluate(smoke_run["policy"], num_envs=4, seed=0, out=tmp_path / "eval")
    for k in ("checkpoint", "num_envs", "seed", "summary", "terrain", "gravity_m_s2", "episodes"):
        assert k in report, k
    assert report["num_envs"] == 4
    on_disk = json.loads((tmp_path / "eval" / "report.json").read_text())
    assert on_disk["summary"] == report["summary"]
    with pytest.raises(FileNotFoundError):
        lunar_cat.evaluate(tmp_path / "missing.safetensors", num_envs=4)
    with pytest.raises(ValueError, match="num_envs"):
        lunar_cat.evaluate(smoke_run["policy"], num_envs=0)


def test_set_reward_sigmas_rewrites_only_the_kernel_widths_and_a_resume_uses_them(smoke_run, tmp_path):
    script = Path(__file__).resolve().parents[2] / "scripts" / "set_reward_sigmas.py"
    run = tmp_path / "run"
    shutil.copytree(smoke_run["out"], run)
    src = run / "checkpoint.safetensors"
    before, meta_before = read_safetensors(src)
    edited = tmp_path / "edited.safetensors"
    subprocess.run([sys.executable, str(script), str(src), str(edited), "--sigma-rot", "0.77"], check=True)
    after, meta_after = read_safetensors(edited)
    assert meta_after == meta_before and after.keys() == before.keys()
    expected = before["env.curriculum"].copy()
    expected[1] = np.float32(0.77)  # [σ_pos, σ_rot, radius, average e², average angle, count]
    np.testing.assert_array_equal(after["env.curriculum"], expected)
    for name in before:
        if name != "env.curriculum":
            np.testing.assert_array_equal(after[name], before[name])
    # A resumed run takes σ from the checkpoint, so the new width is the one it logs.
    shutil.copy(edited, src)
    done = smoke_run["iteration"] + 1
    lunar_cat.train(preset="smoke", iterations=done + 1, out=run, resume=True)
    last = (run / "metrics.csv").read_text().splitlines()
    row = dict(zip(last[0].split(","), last[-1].split(","), strict=True))
    assert float(row["sigma_rot"]) == pytest.approx(0.77)
    assert float(row["sigma_pos"]) == pytest.approx(float(before["env.curriculum"][0]))
    # A stripped policy has no curriculum state: a clear error, no file written.
    bad = subprocess.run(
        [
            sys.executable,
            str(script),
            str(smoke_run["policy"]),
            str(tmp_path / "x.safetensors"),
            "--sigma-pos=0.1",
        ],
        capture_output=True,
        text=True,
    )
    assert bad.returncode != 0 and "env.curriculum" in bad.stderr
    assert not (tmp_path / "x.safetensors").exists()


def test_set_task_config_sets_top_level_keys_that_the_loader_then_uses(smoke_run, tmp_path):
    script = Path(__file__).resolve().parents[2] / "scripts" / "set_task_config.py"
    src = smoke_run["policy"]
    before, meta_before = read_safetensors(src)
    edited = tmp_path / "edited.safetensors"
    run = [sys.executable, str(script), str(src), str(edited)]
    # One key replaced (the smoke task's is 10 s, SPEC §6), one added at the top level.
    assert "episode_length = 10.0" in meta_before["task_config"].split("\n")
    assignments = ["episode_length = 2.5", "arm_goal_speed_share = 0.3"]
    r = subprocess.run([*run, *assignments], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    after, meta_after = read_safetensors(edited)
    for name in before:
        np.testing.assert_array_equal(after[name], before[name])
    assert {k: v for k, v in meta_after.items() if k != "task_config"} == {
        k: v for k, v in meta_before.items() if k != "task_config"
    }
    task = meta_after["task_config"].split("\n")
    assert "episode_length = 2.5" in task and "episode_length = 10.0" not in task
    first_table = min(i for i, line in enumerate(task) if line.startswith("["))
    assert task.index("arm_goal_speed_share = 0.3") < first_table
    # The loader runs the copy under its task: episodes of 2.5 s.
    report = lunar_cat.evaluate(edited, num_envs=2, seed=0)
    assert report["episode_length_s"] == pytest.approx(2.5)
    assert report["summary"]["mean_episode_length_s"] <= 2.5 + 1e-6
    # A value the task refuses is an error when the copy is loaded, naming the key.
    bad = tmp_path / "bad.safetensors"
    subprocess.run([*run[:3], str(bad), "arm_goal_speed_share = 0.9"], check=True)
    with pytest.raises(ValueError, match="arm_goal_speed_share"):
        lunar_cat.evaluate(bad, num_envs=2)
    # A key of a table, by its dotted name: replaced in that table and nowhere else.
    tabled = tmp_path / "tabled.safetensors"
    r = subprocess.run(
        [*run[:3], str(tabled), "reward.stance_rotation_tolerance = 0.07", "noise.gravity = 0.0"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    task_before = tomllib.loads(meta_before["task_config"])
    task_after = tomllib.loads(read_safetensors(tabled)[1]["task_config"])
    assert task_after["reward"]["stance_rotation_tolerance"] == 0.07
    assert task_after["noise"]["gravity"] == 0.0
    task_before["reward"]["stance_rotation_tolerance"] = 0.07
    task_before["noise"]["gravity"] = 0.0
    assert task_after == task_before
    # A table, a table the task does not have, or a broken line is refused, and nothing
    # is written.
    for assignment in [
        "reward = { pose_weight = 1.0 }",
        "reward.sigma_schedule = { enabled = false }",
        "no_such_table.pose_weight = 1.0",
        "episode_length = ",
    ]:
        out = tmp_path / "x.safetensors"
        r = subprocess.run([*run[:3], str(out), assignment], capture_output=True, text=True)
        assert r.returncode != 0 and not out.exists(), assignment
