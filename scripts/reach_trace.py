"""How a policy reaches over an episode (TRAINING_LOG section 18): the mean EE position and
orientation errors of the episodes still running at 0, 1, 2, 4, 6, 8 s and the end, the
target's horizontal distance from the base, and how far the arm's joints are from their
default pose at the end. Last, the episodes that left their target (TRAINING_LOG section 37):
those that ran to the end, came within 4 cm of it after 6 s and ended over 6 cm off, their
share of the mean, and those among them whose forearm roll, wrist angle and wrist rotate
each turned over 1 rad from where the EE was closest, the arm turned over on the way to
another pose of the same EE. Then how often the base travelled over 5 cm, turned or tilted
over 5° since the EE was closest (TRAINING_LOG section 38), in those that left their target
and in those that came as close and stayed: the horizontal and yaw velocities observed,
summed over the steps (the observation's noise has mean 0, and a base that turns as it
goes is counted a little short), and the angle between the gravity observed then and at
the end.

    python3 scripts/reach_trace.py POLICY [--envs 64] [--seed 5] [--list]

`--list` prints each episode that left its target: when and how close it came, its final
errors, how far the base travelled, turned and tilted and each arm joint turned since.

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
# An episode left its target when it came within NEAR_M of it after NEAR_AFTER_S and ended
# over LEFT_M off; it turned over when each wrist joint turned over TURN_RAD since then.
NEAR_AFTER_S, NEAR_M, LEFT_M, TURN_RAD = 6.0, 0.04, 0.06, 1.0
# The base moved since the EE was closest when it travelled over MOVED_M, or turned or tilted
# over MOVED_DEG.
MOVED_M, MOVED_DEG = 0.05, 5.0


def left_and_turned(
    running: np.ndarray, closest: np.ndarray, final_pos: np.ndarray, joint_turn: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Which episodes left their target, and which of those turned the arm over: `running`
    (ran to the end), `closest` (m, after NEAR_AFTER_S), `final_pos` (m), `joint_turn` (each
    arm joint's turn since the closest point, rad, in ARM's order)."""
    left = running & (closest < NEAR_M) & (final_pos > LEFT_M)
    return left, left & (joint_turn[:, 3:] > TURN_RAD).all(axis=1)


def base_moved(
    travel: np.ndarray, turn: np.ndarray, tilt_deg: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which bases travelled (`travel`, m), turned (`turn`, rad, either way) and tilted
    (`tilt_deg`, °) more than MOVED_M and MOVED_DEG since the EE was closest."""
    return travel > MOVED_M, np.abs(np.degrees(turn)) > MOVED_DEG, tilt_deg > MOVED_DEG


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle between each row of `a` and of `b`, rad (0 where either is zero)."""
    norms = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    cos = np.divide((a * b).sum(axis=1), norms, out=np.ones(len(a)), where=norms > 0)
    return np.arccos(np.clip(cos, -1.0, 1.0))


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
    parser.add_argument("--list", action="store_true", help="one line per episode that left its target")
    args = parser.parse_args()
    policy = lunar_cat.Policy.load(args.policy)
    env = lunar_cat.VecEnv(config=observed_task(policy.task_config), num_envs=args.envs, seed=args.seed)
    layout = env.obs_layout
    pos, rot = (slice(*layout[k]) for k in ("ee_position_error", "ee_rotation_error"))
    arm = slice(layout["joint_position_offset"][0] + 12, layout["joint_position_offset"][1])
    target = slice(*layout["target_position"])
    velocity = slice(*layout["base_linear_velocity"])
    yaw_rate = layout["base_angular_velocity"][0] + 2
    gravity = slice(*layout["projected_gravity"])
    obs, _ = env.reset()
    # One step short of the time limit: the last step's observation would be the next
    # episode's first (auto-reset).
    steps = env.episode_steps - 1
    marks = sorted({0, *(round(s / env.dt) - 1 for s in (1, 2, 4, 6, 8)), steps - 1})
    running = np.ones(args.envs, bool)
    # Each episode's closest EE position error after NEAR_AFTER_S, m, and the arm's joints there.
    closest = np.full(args.envs, np.inf)
    closest_at = np.zeros(args.envs)
    arm_at_closest = np.zeros((args.envs, len(ARM)))
    # The base's horizontal displacement since then, in its own frame, m, and its turn, rad.
    travel = np.zeros((args.envs, 2))
    turn = np.zeros(args.envs)
    gravity_at_closest = np.zeros((args.envs, 3))
    print(f"{args.policy}: {args.envs} episodes, seed {args.seed}")
    print("time s | running | EE position error m | orientation error ° | target from base m")
    for t in range(steps):
        obs, _, terminated, truncated, _ = env.step(
            policy.act(np.ascontiguousarray(obs[:, : policy.obs_dim]))
        )
        running &= ~(terminated | truncated)
        if (t + 1) * env.dt >= NEAR_AFTER_S:
            e_now = np.linalg.norm(obs[:, pos], axis=1)
            nearer = running & (e_now < closest)
            closest[nearer] = e_now[nearer]
            closest_at[nearer] = (t + 1) * env.dt
            arm_at_closest[nearer] = obs[nearer, arm]
            travel += obs[:, velocity][:, :2] * env.dt
            turn += obs[:, yaw_rate] * env.dt
            travel[nearer], turn[nearer] = 0.0, 0.0
            gravity_at_closest[nearer] = obs[nearer, gravity]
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
    final_pos = np.linalg.norm(obs[:, pos], axis=1)
    final_rot = np.degrees(np.linalg.norm(obs[:, rot], axis=1))
    joint_turn = np.abs(obs[:, arm] - arm_at_closest)
    base_travel = np.linalg.norm(travel, axis=1)
    tilt = np.degrees(angle_between(obs[:, gravity], gravity_at_closest))
    left, turned = left_and_turned(running, closest, final_pos, joint_turn)
    if args.list:
        print(
            "episode | closest m at s | final m, ° | base travel m, turn °, tilt ° since"
            + " | arm joints' turn since, rad: "
            + " ".join(ARM)
        )
        for e in np.flatnonzero(left):
            turns = " ".join(f"{v:.2f}" for v in joint_turn[e])
            print(
                f"{e} | {closest[e]:.3f} at {closest_at[e]:.2f} | {final_pos[e]:.3f}, {final_rot[e]:.0f} | "
                f"{base_travel[e]:.3f}, {math.degrees(turn[e]):.0f}, {tilt[e]:.0f} | {turns}"
                + (" | turned over" if turned[e] else "")
            )
    stayed = running & (closest < NEAR_M) & ~left
    travelled, turned_base, tilted = base_moved(base_travel, turn, tilt)
    for name, chosen in (("left their target", left), ("came within it and stayed", stayed)):
        if chosen.any():
            print(
                f"base travel since the EE was closest, {name}: "
                f"median {np.median(base_travel[chosen]):.3f} m, "
                f"over {100 * MOVED_M:.0f} cm in {travelled[chosen].sum()} of {chosen.sum()}; "
                f"turn over {MOVED_DEG:.0f}° in {turned_base[chosen].sum()}, "
                f"tilt over {MOVED_DEG:.0f}° in {tilted[chosen].sum()}"
            )
    for name, chosen in (("left their target", left), ("turned the arm over", turned)):
        share_pos, share_rot = final_pos[chosen].sum() / args.envs, final_rot[chosen].sum() / args.envs
        print(
            f"{name}: {chosen.sum()} of {running.sum()} that ran to the end, "
            f"{100 * share_pos:.2f} cm and {share_rot:.2f}° of the mean"
            + (
                f", {100 * final_pos[chosen].mean():.1f} cm and {final_rot[chosen].mean():.0f}° off"
                if chosen.any()
                else ""
            )
        )


if __name__ == "__main__":
    main()
