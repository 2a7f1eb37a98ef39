"""lunar-sim's physics step against MuJoCo's, on the same robot, in one run.

Both simulate the Go2 + WX250s of assets/go2_wx250s.urdf standing under PD at
dt = 5 ms in lunar gravity on flat ground, with only the feet colliding:

- lunar-sim: `target/release/bench-physics --preset flat` (Rapier multibody, explicit
  PD, heightfield ground);
- MuJoCo: the URDF through MuJoCo's importer, PD as position actuators
  (kp, kv = kd, force range = torque limit), a ground plane, default solver;
  one world stepped with mj_step, and 256 worlds with mujoco.rollout on 2 threads.

Run (after `cargo build --release --bin bench-physics`):
    .venv/bin/python benches/compare_mujoco.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
from mujoco_reference import JOINTS, URDF  # noqa: E402

GRAVITY, DT = 1.62, 0.005


def robot_config() -> dict:
    """PD gains, limits and pose of the Rust defaults (printed by the bench binary)."""
    out = subprocess.run(
        [str(ROOT / "target/release/bench-physics"), "--print-robot"],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def build(cfg: dict) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(URDF))
    spec.body("base").add_freejoint()
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.timestep = DT
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1])
    for j, name in enumerate(JOINTS):
        a = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gainprm[0] = cfg["kp"][j]
        a.biasprm[:3] = [0.0, -cfg["kp"][j], -cfg["kd"][j]]
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.forcelimited = True
        a.forcerange = [-cfg["effort"][j], cfg["effort"][j]]
    m = spec.compile()
    for g in range(m.ngeom):
        if m.geom_type[g] not in (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_SPHERE):
            m.geom_contype[g] = 0
            m.geom_conaffinity[g] = 0
    for j, name in enumerate(JOINTS):
        m.dof_armature[m.jnt_dofadr[m.joint(name).id]] = cfg["armature"][j]
    return m


def standing_data(m: mujoco.MjModel, cfg: dict) -> mujoco.MjData:
    d = mujoco.MjData(m)
    d.qpos[2] = cfg["spawn_height"]
    d.qpos[3] = 1.0
    for j, name in enumerate(JOINTS):
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = cfg["default_q"][j]
    d.ctrl[:] = cfg["default_q"]
    for _ in range(200):  # settle onto the ground
        mujoco.mj_step(m, d)
    return d


def main() -> int:
    rust = json.loads(
        subprocess.run(
            [str(ROOT / "target/release/bench-physics"), "--preset", "flat", "--worlds", "256"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    cfg = robot_config()
    m = build(cfg)
    d = standing_data(m, cfg)
    n = 3000
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    mj_single_us = (time.perf_counter() - start) / n * 1e6

    worlds, steps = 256, 200
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    initial = np.tile(state, (worlds, 1))
    control = np.tile(np.array(cfg["default_q"]), (worlds, steps, 1))
    datas = [mujoco.MjData(m) for _ in range(2)]
    with rollout.Rollout(nthread=2) as r:
        r.rollout(m, datas, initial, control)  # warm-up
        start = time.perf_counter()
        r.rollout(m, datas, initial, control)
        mj_pool = worlds * steps / (time.perf_counter() - start)

    rows = [
        ("one world, us/step", rust["single_world_us_per_step"], mj_single_us),
        ("256 worlds, 2 threads, steps/s", rust["pool_steps_per_s"], mj_pool),
    ]
    print(f"{'measure':34} {'lunar-sim':>12} {'MuJoCo':>12} {'lunar-sim / MuJoCo':>20}")
    for name, ours, theirs in rows:
        print(f"{name:34} {ours:12.1f} {theirs:12.1f} {ours / theirs:20.3f}")
    print(f"allocations per lunar-sim world step (all inside Rapier): {rust['allocations_per_step']:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
