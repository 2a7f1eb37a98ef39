"""Which joints leave their soft range under a policy, and how often an integrated arm target
(`arm_rate_scale` or `arm_twist_scale`) sits on its clamp, `arm_target_margin` inside that
range. Runs the policy's own task with the observation noise off, so that the observed joint
angles are the true ones; the soft range is the URDF's range scaled about its middle by
`constraints.soft_joint_range`, as the joint-position constraint has it.

    python3 scripts/joint_position_probe.py POLICY [--envs 64] [--steps 500] [--seed 5]
"""

import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import lunar_cat
import numpy as np
from joint_limit_probe import probe_args  # scripts/ is on the path when run
from lunar_cat.onnx_export import JOINT_NAMES

URDF = Path(__file__).resolve().parent.parent / "assets" / "go2_wx250s.urdf"


def soft_ranges(factor: float) -> tuple[np.ndarray, np.ndarray]:
    joints = {j.get("name"): j for j in ET.parse(URDF).getroot().iter("joint")}
    lo, hi = [], []
    for name in JOINT_NAMES:
        limit = joints[name].find("limit")
        a, b = float(limit.get("lower")), float(limit.get("upper"))
        mid, half = (a + b) / 2, (b - a) / 2 * factor
        lo.append(mid - half)
        hi.append(mid + half)
    return np.array(lo), np.array(hi)


def main() -> None:
    a = probe_args(__doc__, envs=64, seed=5)
    pol = lunar_cat.Policy.load(a.policy)
    task = tomllib.loads(pol.task_config)
    quiet = pol.task_config.replace("[noise]\nenabled = true", "[noise]\nenabled = false")
    if quiet == pol.task_config and task["noise"]["enabled"]:
        raise SystemExit(f"{a.policy}: could not switch the observation noise off in its task")
    lo, hi = soft_ranges(task["constraints"]["soft_joint_range"])
    margin = task.get("arm_target_margin", 0.0)
    integrated = task.get("arm_rate_scale", 0.0) > 0 or any(
        s > 0 for s in task.get("arm_twist_scale", [0.0, 0.0])
    )
    q0 = np.array(task["world"]["robot"]["default_q"])
    layout = lunar_cat.OBS_LAYOUT
    q_at, prev_at = slice(*layout["joint_position_offset"]), slice(*layout["previous_action"])
    env = lunar_cat.VecEnv(num_envs=a.envs, config=quiet, seed=a.seed)
    obs, _ = env.reset(seed=a.seed)
    outside, at_clamp = np.zeros(18), np.zeros(18)
    for _ in range(a.steps):
        obs, _, _, _, _ = env.step(pol.act(obs))
        q = obs[:, q_at] + q0
        outside += ((q < lo) | (q > hi)).sum(0)
        # An integrated arm observes its target's offset from the default pose.
        target = obs[:, prev_at] + q0
        at_clamp += ((target <= lo + margin + 1e-4) | (target >= hi - margin - 1e-4)).sum(0)
    n = a.envs * a.steps
    print(f"{a.policy}: {a.envs} envs x {a.steps} steps, observation noise off")
    for j, name in enumerate(JOINT_NAMES):
        clamp = f"  target on its clamp {100 * at_clamp[j] / n:6.2f} %" if integrated and j >= 12 else ""
        print(f"{name:16s} outside the soft range {100 * outside[j] / n:6.3f} %{clamp}")


if __name__ == "__main__":
    main()
