"""Which joints break their speed and torque limits under a policy, and how much its actions
jump from step to step. Runs the policy's own task (observation noise off, so that the
observed joint speeds are the true ones) and prints one row per joint.

The env reports only the worst joint of each constraint, so the torque per joint here is the
PD law of SPEC §2 evaluated from the observation after each policy step,
tau = clip(kp·(q_default + scale·a − q) − kd·q̇, ±effort): an estimate that ignores the
action delay. The last line gives the env's own violation time per constraint for comparison.

    python3 scripts/joint_limit_probe.py POLICY [--envs 32] [--steps 500] [--seed 123]
"""

import argparse
import tomllib

import lunar_cat
import numpy as np
from lunar_cat.onnx_export import JOINT_NAMES


def probe_args(doc: str, envs: int, seed: int) -> argparse.Namespace:
    """The command line of the probes: a policy file, and how many envs, steps and which seed."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("policy")
    ap.add_argument("--envs", type=int, default=envs)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=seed)
    return ap.parse_args()


def main() -> None:
    a = probe_args(__doc__, envs=32, seed=123)
    pol = lunar_cat.Policy.load(a.policy)
    task = tomllib.loads(pol.task_config)
    if task["noise"]["enabled"]:
        quiet = pol.task_config.replace("[noise]\nenabled = true", "[noise]\nenabled = false")
        if quiet == pol.task_config:
            raise SystemExit(f"{a.policy}: could not switch the observation noise off in its task")
    else:
        quiet = pol.task_config
    env = lunar_cat.VecEnv(num_envs=a.envs, config=quiet, seed=a.seed)
    robot = task["world"]["robot"]
    effort = np.array(robot["effort_limit"])
    nominal = effort * task["constraints"]["nominal_torque"]
    speed = np.array(robot["velocity_limit"])
    q0 = np.array(robot["default_q"])
    legs, arm = robot["legs"], robot["arm"]
    kp = np.array([legs["kp"]] * 12 + [arm["kp"]] * 6)
    kd = np.array([legs["kd"]] * 12 + [arm["kd"]] * 6)
    scale = np.array([task["action_scale_legs"]] * 12 + [task["action_scale_arm"]] * 6)
    clip = task["action_clip"]
    layout = lunar_cat.OBS_LAYOUT
    q_at, qd_at = slice(*layout["joint_position_offset"]), slice(*layout["joint_velocity"])
    over_tau, over_speed = np.zeros(18), np.zeros(18)
    mean_abs, mean_jump = np.zeros(18), np.zeros(18)
    env_viol = np.zeros(len(lunar_cat.CONSTRAINT_NAMES))
    obs, _ = env.reset(seed=a.seed)
    prev = None
    for _ in range(a.steps):
        act = np.clip(pol.act(obs), -clip, clip)
        obs, _, _, _, info = env.step(act)
        q, qd = obs[:, q_at] + q0, obs[:, qd_at]
        tau = np.clip(kp * (q0 + scale * act - q) - kd * qd, -effort, effort)
        over_tau += (np.abs(tau) > nominal).sum(0)
        over_speed += (np.abs(qd) > speed).sum(0)
        mean_abs += np.abs(act).sum(0)
        if prev is not None:
            mean_jump += np.abs(act - prev).sum(0)
        prev = act
        env_viol += (info["violations"] > 0).sum(0)
    n = a.envs * a.steps
    print(f"{a.policy}: {a.envs} envs x {a.steps} steps, observation noise off")
    print(f"{'joint':16s} {'tau>nominal %':>13s} {'speed>limit %':>13s} {'mean |a|':>9s} {'mean |da|':>9s}")
    for j, name in enumerate(JOINT_NAMES):
        print(
            f"{name:16s} {100 * over_tau[j] / n:13.1f} {100 * over_speed[j] / n:13.1f}"
            f" {mean_abs[j] / n:9.2f} {mean_jump[j] / (n - a.envs):9.3f}"
        )
    pairs = zip(lunar_cat.CONSTRAINT_NAMES, 100 * env_viol / n, strict=True)
    print("env violation time %: " + ", ".join(f"{k} {v:.2f}" for k, v in pairs))


if __name__ == "__main__":
    main()
