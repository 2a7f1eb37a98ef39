"""lunar_cat: the lunar reach task (Go2 + WX250s on Rapier) and its CaT-PPO trainer, from Python.

* :class:`VecEnv` — N environments stepped in parallel in Rust, Gymnasium vector-env style:
  ``obs, info = env.reset(seed=0)``; ``obs, reward, terminated, truncated, info = env.step(a)``.
* :class:`Policy` — ``Policy.load("runs/x/policy.safetensors").act(obs)``: deterministic actions.
* :func:`train` — the ``train`` binary as a function; returns the last iteration's metrics.
* :func:`evaluate` — the paper's evaluation protocol; returns the JSON report as a dict.
* :func:`mirror_average` — a policy file averaged with its left–right mirror image.

Arrays are numpy float32 (actions and observations must be float32 already: other dtypes, wrong
shapes and NaN/inf raise ``ValueError``); missing files raise ``FileNotFoundError``. Every call
that steps physics or runs a network releases the GIL.
"""

from ._lunar_cat import (
    ACTION_DIM,
    CONSTRAINT_NAMES,
    HARD_CONSTRAINTS,
    OBS_DIM,
    OBS_LAYOUT,
    REWARD_TERMS,
    Policy,
    VecEnv,
    __version__,
    evaluate,
    mirror_average,
    preset_names,
    train,
)

__all__ = [
    "ACTION_DIM",
    "CONSTRAINT_NAMES",
    "HARD_CONSTRAINTS",
    "OBS_DIM",
    "OBS_LAYOUT",
    "REWARD_TERMS",
    "Policy",
    "VecEnv",
    "__version__",
    "evaluate",
    "mirror_average",
    "preset_names",
    "train",
]
