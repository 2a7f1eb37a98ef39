"""MuJoCo as an independent reference for lunar-sim's physics.

Loads the same URDF (assets/go2_wx250s.urdf) with MuJoCo's own importer, adds
a free joint to the root, and answers one request read as JSON from stdin:

- {"cmd": "fk", "configs": [{"base_pos": [3], "base_quat_wxyz": [4], "q": [18]}]}
  -> {"links": {name: [[x, y, z, qw, qx, qy, qz] per config]}}
- {"cmd": "stand", "gravity": g, "duration": s, "dt": s, "q_default": [18],
   "kp": [18], "kd": [18], "effort": [18], "armature": [18], "spawn_height": m}
  -> {"base_height": [per step], "foot_z": ...}

The Rust tests in crates/lunar-sim/tests/mujoco.rs drive it; it is a test tool,
not part of the package.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import mujoco
import numpy as np

URDF = Path(__file__).resolve().parents[2] / "assets" / "go2_wx250s.urdf"
JOINTS = [f"{leg}_{part}_joint" for leg in ("FL", "FR", "RL", "RR") for part in ("hip", "thigh", "calf")] + [
    "waist",
    "shoulder",
    "elbow",
    "forearm_roll",
    "wrist_angle",
    "wrist_rotate",
]


def build(floor: bool = False, gravity: float = 1.62, dt: float = 0.005) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(URDF))
    spec.body("base").add_freejoint()
    spec.option.gravity = [0.0, 0.0, -gravity]
    spec.option.timestep = dt
    if floor:
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1])
    return spec.compile()


def joint_addresses(m: mujoco.MjModel) -> tuple[list[int], list[int]]:
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in JOINTS]
    vadr = [m.jnt_dofadr[m.joint(n).id] for n in JOINTS]
    return qadr, vadr


def forward_kinematics(req: dict) -> dict:
    m = build()
    d = mujoco.MjData(m)
    qadr, _ = joint_addresses(m)
    names = [m.body(i).name for i in range(1, m.nbody)]
    out: dict[str, list[list[float]]] = {n: [] for n in names}
    for cfg in req["configs"]:
        d.qpos[:] = 0.0
        d.qpos[0:3] = cfg["base_pos"]
        d.qpos[3:7] = cfg["base_quat_wxyz"]
        for a, v in zip(qadr, cfg["q"], strict=True):
            d.qpos[a] = v
        mujoco.mj_kinematics(m, d)
        for i, n in enumerate(names, start=1):
            out[n].append([*d.xpos[i].tolist(), *d.xquat[i].tolist()])
    return {"links": out}


def stand(req: dict) -> dict:
    m = build(floor=True, gravity=req["gravity"], dt=req["dt"])
    # Contact: feet only (as in the Rust world, where only the feet touch while standing).
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE and m.geom_type[g] != mujoco.mjtGeom.mjGEOM_SPHERE:
            m.geom_contype[g] = 0
            m.geom_conaffinity[g] = 0
    d = mujoco.MjData(m)
    qadr, vadr = joint_addresses(m)
    for v, a in zip(vadr, req["armature"], strict=True):
        m.dof_armature[v] = a
    m.dof_damping[:] = 0.0
    q0 = np.array(req["q_default"])
    d.qpos[0:3] = [0.0, 0.0, req["spawn_height"]]
    d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    d.qpos[qadr] = q0
    kp, kd, effort = (np.array(req[k]) for k in ("kp", "kd", "effort"))
    heights = []
    for _ in range(round(req["duration"] / req["dt"])):
        tau = kp * (q0 - d.qpos[qadr]) - kd * d.qvel[vadr]
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[vadr] = np.clip(tau, -effort, effort)
        mujoco.mj_step(m, d)
        heights.append(float(d.qpos[2]))
    return {"base_height": heights}


def main() -> int:
    req = json.load(sys.stdin)
    handlers = {"fk": forward_kinematics, "stand": stand}
    if req.get("cmd") not in handlers:
        print(f"unknown cmd {req.get('cmd')!r}; expected one of {sorted(handlers)}", file=sys.stderr)
        return 2
    json.dump(handlers[req["cmd"]](req), sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
