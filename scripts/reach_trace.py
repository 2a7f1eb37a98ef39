"""How a policy reaches over an episode (TRAINING_LOG section 18): the mean EE position and
orientation errors of the episodes still running at 0, 1, 2, 4, 6, 8 s and the end, the
target's horizontal distance from the base, and how far the arm's joints are from their
default pose at the end.

    python3 scripts/reach_trace.py POLICY [--envs 64] [--seed 5]

It runs the policy on its own task (noise and randomisation as trained) with the EE error
observed: a policy trained without it reads the first 261 values only, so its actions are the
same, and the error is read from the observation's `ee_position_error` and
`ee_rotation_error` slices (docs/TASK.md).
"""

import argparse
import math

import lunar_cat
import numpy as np

ARM = ["waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate"]


def observed_task(task_config: str) -> str:
    """The task with the EE error observed (a TOML edit of the top-level switch)."""
    if "observe_ee_error = true" in task_config:
        return task_config
    edited = task_config.replace("observe_ee_error = false", "observe_ee_error = true")
    if edited == task_config:
        raise SystemExit("reach_trace: the policy's task config has no observe_ee_error switch")
    return edited


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", help="policy file or checkpoint")
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    policy = lunar_cat.Policy.load(args.policy)
    env = lunar_cat.VecEnv(config=observed_task(policy.task_config), num_envs=args.envs, seed=args.seed)
    layout = env.obs_layout
    pos, rot = (slice(*layout[k]) for k in ("ee_position_error", "ee_rotation_error"))
    arm = slice(layout["joint_position_offset"][0] + 12, layout["joint_position_offset"][1])
    target = slice(*layout["target_position"])
    obs, _ = env.reset()
    # One step short of the time limit: the last step's observation would be the next
    # episode's first (auto-reset).
    steps = env.episode_steps - 1
    marks = sorted({0, *(round(s / env.dt) - 1 for s in (1, 2, 4, 6, 8)), steps - 1})
    running = np.ones(args.envs, bool)
    print(f"{args.policy}: {args.envs} episodes, seed {args.seed}")
    print("time s | running | EE position error m | orientation error ° | target from base m")
    for t in range(steps):
        obs, _, terminated, truncated, _ = env.step(
            policy.act(np.ascontiguousarray(obs[:, : policy.obs_dim]))
        )
        running &= ~(terminated | truncated)
        if t in marks and not running.any():
            print(f"{(t + 1) * env.dt:6.2f} |       0 | every episode has ended")
        elif t in marks:
            live = obs[running]
            e_pos = np.linalg.norm(live[:, pos], axis=1).mean()
            e_rot = math.degrees(np.linalg.norm(live[:, rot], axis=1).mean())
            d = np.linalg.norm(live[:, target][:, :2], axis=1).mean()
            print(f"{(t + 1) * env.dt:6.2f} | {running.sum():7d} | {e_pos:19.3f} | {e_rot:19.1f} | {d:.3f}")
    offsets = np.abs(obs[running, arm]).mean(axis=0)
    print(
        "arm |q - q_default| at the end, rad: "
        + ", ".join(f"{n} {v:.3f}" for n, v in zip(ARM, offsets, strict=True))
    )


if __name__ == "__main__":
    main()
