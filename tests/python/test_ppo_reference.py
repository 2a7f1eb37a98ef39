"""Independent check of the hand-written PPO loss and gradients (crates/cat-rl) against JAX.

Test dependencies (CPU only, ~100 MB): ``pip install pytest numpy jax``
(tested with jax 0.10, numpy 2, pytest 8). No PyTorch needed.

The Rust example ``ppo_reference_dump`` writes a fixed minibatch, the actor-critic parameters
(named as in the policy file: ``actor.{2l}.weight`` ``[out, in]``, ``log_std``, ...) and the
Rust loss terms and gradients (f32, the training code path). This test re-implements the
actor-critic forward pass and the rsl_rl PPO loss in JAX (float64), differentiates it with
``jax.grad`` and compares.

Environment: ``PPO_REF_DUMP`` = use an existing dump instead of running cargo;
``PPO_REF_MANIFEST`` = Cargo.toml to build from (default: the repo root's).
"""

import json
import math
import os
import subprocess
from pathlib import Path

import jax  # noqa: E402  (a hard dependency: py/requirements-test.txt)
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def dump(tmp_path_factory):
    path = os.environ.get("PPO_REF_DUMP")
    if not path:
        path = str(tmp_path_factory.mktemp("ppo") / "dump.json")
        manifest = os.environ.get("PPO_REF_MANIFEST", str(REPO / "Cargo.toml"))
        subprocess.run(
            [
                "cargo",
                "run",
                "-q",
                "--manifest-path",
                manifest,
                "-p",
                "cat-rl",
                "--example",
                "ppo_reference_dump",
                "--",
                path,
            ],
            check=True,
            cwd=REPO,
        )
    with open(path) as f:
        return json.load(f)


def arrays(named):
    return {
        k: jnp.asarray(np.asarray(v["data"], dtype=np.float64).reshape(v["shape"])) for k, v in named.items()
    }


def mlp(params, prefix, n_layers, x):
    for layer in range(n_layers):
        x = x @ params[f"{prefix}.{2 * layer}.weight"].T + params[f"{prefix}.{2 * layer}.bias"]
        if layer + 1 < n_layers:
            x = jax.nn.elu(x)
    return x


def ppo_loss(params, b, cfg):
    """rsl_rl's PPO loss, written from its definition."""
    n_actor = len(cfg["actor_sizes"]) - 1
    n_critic = len(cfg["critic_sizes"]) - 1
    mu = mlp(params, "actor", n_actor, b["obs"])
    value = mlp(params, "critic", n_critic, b["obs"])[:, 0]
    log_std = params["log_std"]
    std = jnp.exp(log_std)
    logp = jnp.sum(-0.5 * ((b["actions"] - mu) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi), axis=-1)
    ratio = jnp.exp(logp - b["old_log_prob"])
    eps = cfg["clip_param"]
    adv = b["advantages"]
    surrogate = jnp.mean(jnp.maximum(-adv * ratio, -adv * jnp.clip(ratio, 1 - eps, 1 + eps)))
    ret = b["returns"]
    if cfg["use_clipped_value_loss"]:
        v_clipped = b["old_values"] + jnp.clip(value - b["old_values"], -eps, eps)
        value_loss = jnp.mean(jnp.maximum((value - ret) ** 2, (v_clipped - ret) ** 2))
    else:
        value_loss = jnp.mean((value - ret) ** 2)
    entropy = jnp.sum(0.5 + 0.5 * math.log(2 * math.pi) + log_std)
    loss = surrogate + cfg["value_loss_coef"] * value_loss - cfg["entropy_coef"] * entropy
    old_std = jnp.exp(b["old_log_std"])
    kl = jnp.mean(
        jnp.sum(jnp.log(std / old_std) + (old_std**2 + (b["old_mu"] - mu) ** 2) / (2 * std**2) - 0.5, axis=-1)
    )
    clip_frac = jnp.mean((jnp.abs(ratio - 1) > eps).astype(jnp.float64))
    return loss, dict(surrogate=surrogate, value=value_loss, entropy=entropy, kl=kl, clip_fraction=clip_frac)


def batch(d):
    b = d["batch"]
    rows = b["rows"]
    a = d["config"]["actor_sizes"][-1]
    out = {k: jnp.asarray(np.asarray(b[k], dtype=np.float64)) for k in b if k != "rows"}
    out["obs"] = out["obs"].reshape(rows, -1)
    out["actions"] = out["actions"].reshape(rows, a)
    out["old_mu"] = out["old_mu"].reshape(rows, a)
    return out


def test_loss_terms_match(dump):
    params, b, cfg = arrays(dump["params"]), batch(dump), dump["config"]
    loss, aux = ppo_loss(params, b, cfg)
    s = dump["stats"]
    assert s["loss"] == pytest.approx(float(loss), rel=1e-5, abs=1e-6)
    for k in ("surrogate", "value", "entropy", "kl"):
        assert s[k] == pytest.approx(float(aux[k]), rel=1e-4, abs=1e-6), k
    assert s["clip_fraction"] == pytest.approx(float(aux["clip_fraction"]))
    # The batch exercises both branches of the clipped surrogate.
    assert 0.0 < s["clip_fraction"] < 1.0


def test_gradients_match(dump):
    params, b, cfg = arrays(dump["params"]), batch(dump), dump["config"]
    grads = jax.grad(lambda p: ppo_loss(p, b, cfg)[0])(params)
    rust = arrays(dump["grads"])
    assert set(rust) == set(grads)
    scale = max(float(jnp.max(jnp.abs(g))) for g in grads.values())
    for name, g in grads.items():
        r = rust[name]
        assert r.shape == g.shape, name
        err = float(jnp.max(jnp.abs(r - g)))
        assert err <= 1e-5 * scale + 1e-7, f"{name}: max abs err {err:.3e} (scale {scale:.3e})"


def load_safetensors(path):
    """Reads a lunar_cat policy file with numpy only (the layout documented in docs/LEARNING.md)."""
    import struct

    raw = open(path, "rb").read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8 : 8 + n])
    meta = header.pop("__metadata__", {})
    dt = {"F32": "<f4", "F64": "<f8", "U8": "u1"}
    tensors = {}
    for k, v in header.items():
        b, e = v["data_offsets"]
        tensors[k] = np.frombuffer(raw[8 + n + b : 8 + n + e], dtype=dt[v["dtype"]]).reshape(v["shape"])
    return tensors, meta


def test_policy_file_reads_without_rust(dump):
    t, meta = load_safetensors(dump["policy_file"])
    assert meta["format"] == "lunar_cat.policy" and meta["format_version"] == "1"
    cfg = json.loads(meta["config"])
    nm = json.loads(meta["obs_norm"])
    for name, v in dump["params"].items():
        np.testing.assert_array_equal(t[name], np.asarray(v["data"], dtype=np.float32).reshape(v["shape"]))
    obs = np.asarray(dump["inference"]["raw_obs"], dtype=np.float64).reshape(-1, cfg["obs_dim"])
    x = np.clip(
        (obs - t["obs_norm.mean"]) / (np.sqrt(t["obs_norm.var"]) + nm["eps"]), -nm["clip"], nm["clip"]
    )
    n_layers = len(cfg["actor_hidden"]) + 1
    for layer in range(n_layers):
        x = x @ t[f"actor.{2 * layer}.weight"].T.astype(np.float64) + t[f"actor.{2 * layer}.bias"]
        if layer + 1 < n_layers:
            x = np.where(x > 0, x, np.expm1(x))
    rust = np.asarray(dump["inference"]["actions"]).reshape(x.shape)
    np.testing.assert_allclose(rust, x, rtol=1e-4, atol=1e-5)
