"""Export a lunar_cat policy (policy file or training checkpoint) to ONNX, with a JSON contract.

``export_onnx("runs/x/checkpoint.safetensors", "policy.onnx")`` writes ``policy.onnx`` and
``policy.json``. The ONNX graph maps raw observations to actions with everything baked in:

* input ``obs``: float32 ``[batch, 261]`` (dynamic batch; 267 with the task's
  ``observe_ee_error``), the observation exactly as the simulator builds it
  (``observation.layout`` in the contract);
* ``Sub(mean) → Mul(scale) → Clip(±clip)``: the running normaliser of the policy file,
  ``clip((obs − μ) / (σ + ε), ±clip)``, with ``scale = 1 / (σ + ε)`` computed in float32 exactly
  as ``crates/policy/src/normalizer.rs`` does;
* ``Gemm → Elu → … → Gemm``: the actor MLP (ELU with α = 1 on hidden layers, linear output);
* output ``action``: float32 ``[batch, 18]``, the Gaussian mean (deterministic, no sampling), as
  ``InferencePolicy::act`` returns it;
* output ``joint_targets``: float32 ``[batch, 18]``, the PD position targets (rad) the simulator
  derives from the action: ``default_q + scale * clip(action, ±action_clip)``.

The contract (``OUT.json``) holds what a deployer needs besides the graph: observation layout
and normalisation, action scales and clip, the default pose, joint names and order, the rates,
the PD gains and limits, the network config, the full task config, and the source file's name
and SHA-256.

This module needs only numpy and onnx (plus ``tomllib``, or ``tomli`` before Python 3.11); it
reads safetensors files itself.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np

#: Value of the ``format`` metadata key of a policy file (``crates/policy/src/io.rs``).
POLICY_FORMAT = "lunar_cat.policy"
#: Policy file layout version this exporter reads.
POLICY_FORMAT_VERSION = "1"
#: A policy file averaged with its mirror image (`mirror-average`): two passes of the network.
MIRROR_FORMAT_VERSION = "2"
#: Value of ``format`` in the JSON contract, and its version.
CONTRACT_FORMAT = "lunar_cat.onnx_contract"
CONTRACT_FORMAT_VERSION = 1
#: Opset used unless asked otherwise (Elu, Gemm and Clip with tensor bounds all exist at 11).
DEFAULT_OPSET = 17
MIN_OPSET = 11

#: Observation and action widths of the lunar task (``lunar_sim::task::{OBS_DIM, ACTION_DIM}``).
OBS_DIM = 261
ACTION_DIM = 18
#: Values that the task switch ``observe_ee_error`` appends (``lunar_sim::task::EE_ERROR_LAYOUT``).
EE_ERROR_DIM = 6
#: Values that the task switch ``observe_stance`` appends last (``lunar_sim::task::STANCE_OBS``).
STANCE_DIM = 3
#: Every observation width a lunar policy may read: the EE error and the stance each optional.
OBS_DIMS = tuple(OBS_DIM + e + s for e in (0, EE_ERROR_DIM) for s in (0, STANCE_DIM))
#: Joints 0..12 are the legs (``action_scale_legs``), 12..18 the arm (``action_scale_arm``).
NUM_LEG_JOINTS = 12
#: ``lunar_sim::config::JOINT_NAMES``: the order of every joint array (actions, q, q̇, default_q).
JOINT_NAMES = (
    "FL_hip_joint",
    "FL_thigh_joint",
    "FL_calf_joint",
    "FR_hip_joint",
    "FR_thigh_joint",
    "FR_calf_joint",
    "RL_hip_joint",
    "RL_thigh_joint",
    "RL_calf_joint",
    "RR_hip_joint",
    "RR_thigh_joint",
    "RR_calf_joint",
    "waist",
    "shoulder",
    "elbow",
    "forearm_roll",
    "wrist_angle",
    "wrist_rotate",
)
#: What each observation group holds (``lunar_sim::task::Task::observe``); all in the base frame.
OBS_DESCRIPTIONS = {
    "projected_gravity": "unit gravity direction (0, 0, -1) rotated into the base frame",
    "base_linear_velocity": "base linear velocity in the base frame, m/s",
    "base_angular_velocity": "base angular velocity in the base frame, rad/s",
    "joint_position_offset": "q - default_q per joint (joint order of action.joint_names), rad",
    "joint_velocity": "joint velocities, rad/s",
    "previous_action": "the previous policy step's action after clip(., ±action.clip); zeros after reset",
    "foot_contact": "1.0 if the foot touches the ground else 0.0, feet FL, FR, RL, RR",
    "height_scan": (
        "terrain height minus base height, clamped to [-1, 1] m, on a 17 x 11 grid aligned with "
        "the base heading (yaw only), 0.1 m spacing; point (i, k), i along the heading from -0.8 m, "
        "k across it from -0.5 m, is element i * 11 + k"
    ),
    "target_position": "end-effector target position relative to the base, in the base frame, m",
    "target_orientation_wxyz": (
        "target orientation relative to the base as a unit quaternion (w, x, y, z), w >= 0"
    ),
    "ee_position_error": "target minus end-effector position, in the base frame, m (observe_ee_error)",
    "ee_rotation_error": (
        "rotation vector of target * ee^-1 (world-frame rotation taking the end effector to the "
        "target), in the base frame, rad (observe_ee_error)"
    ),
    "stance_offset": (
        "the nearest admitted stance's position minus the base's, in the base's heading frame "
        "(yaw only), m; zeros when no stance is admitted (observe_stance)"
    ),
    "stance_yaw_error": (
        "the nearest admitted stance's yaw minus the base's, wrapped to [-pi, pi], rad (observe_stance)"
    ),
}
#: Gravity presets of ``lunar_sim::config::Gravity``, m/s².
GRAVITY = {"moon": 1.62, "mars": 3.71, "earth": 9.81}

_MAX_HEADER = 100 << 20
_DTYPES = {"F32": np.dtype("<f4"), "F64": np.dtype("<f8"), "U8": np.dtype("u1")}


class PolicyFileError(ValueError):
    """The file is not a lunar_cat policy file or checkpoint that can be exported."""


def read_safetensors(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Reads a safetensors file: ``(tensors by name, metadata)``, validating the header and
    every tensor's dtype, shape and offsets. Raises ``FileNotFoundError`` if there is no file and
    :class:`PolicyFileError` if it is not a valid safetensors file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no policy file at {path}")
    return parse_safetensors(path.read_bytes(), str(path))


def parse_safetensors(data: bytes, path: str = "<bytes>") -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """:func:`read_safetensors` on bytes already read (``path`` names them in errors)."""

    def bad(msg: str) -> PolicyFileError:
        return PolicyFileError(f"{path} is not a safetensors file: {msg}")

    if len(data) < 8:
        raise bad(f"{len(data)} bytes, shorter than the 8-byte header length")
    (n,) = struct.unpack("<Q", data[:8])
    if n > _MAX_HEADER or 8 + n > len(data):
        raise bad(f"header length {n} does not fit in a {len(data)}-byte file")
    try:
        header = json.loads(data[8 : 8 + n].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise bad(f"header is not JSON ({e})") from None
    if not isinstance(header, dict):
        raise bad("header is not a JSON object")
    body = memoryview(data)[8 + n :]
    metadata = header.pop("__metadata__", {})
    if not isinstance(metadata, dict) or not all(isinstance(v, str) for v in metadata.values()):
        raise bad("__metadata__ is not an object of strings")
    tensors: dict[str, np.ndarray] = {}
    spans = []
    for name, info in header.items():
        if not isinstance(info, dict) or info.get("dtype") not in _DTYPES:
            raise bad(f"tensor {name}: missing or unsupported dtype")
        dtype = _DTYPES[info["dtype"]]
        shape, offs = info.get("shape"), info.get("data_offsets")
        if not (isinstance(shape, list) and all(isinstance(s, int) and s >= 0 for s in shape)):
            raise bad(f"tensor {name}: bad shape")
        if not (isinstance(offs, list) and len(offs) == 2 and all(isinstance(o, int) for o in offs)):
            raise bad(f"tensor {name}: bad data_offsets")
        b, e = offs
        want = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if not (0 <= b <= e <= len(body) and e - b == want):
            raise bad(f"tensor {name}: offsets [{b}, {e}] do not hold {want} bytes within {len(body)}")
        spans.append((b, e))
        tensors[name] = np.frombuffer(body[b:e], dtype=dtype).reshape(shape)
    pos = 0
    for b, e in sorted(spans):
        if b != pos:
            raise bad(f"tensor data overlaps or has a gap at byte {pos}")
        pos = e
    if pos != len(body):
        raise bad(f"{len(body) - pos} trailing bytes after the last tensor")
    return tensors, dict(metadata)


def _parse_toml(text: str) -> dict[str, Any]:
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        try:
            import tomli as tomllib
        except ImportError:
            raise ImportError(
                "reading the task config needs Python >= 3.11 (tomllib) or the `tomli` package"
            ) from None
    return tomllib.loads(text)


class LunarPolicy:
    """The parts of a lunar_cat policy file or checkpoint that inference and deployment need,
    validated. Build with :meth:`load`."""

    def __init__(
        self,
        path: Path,
        sha256: str,
        metadata: dict[str, str],
        config: dict[str, Any],
        layers: list[tuple[np.ndarray, np.ndarray]],
        log_std: np.ndarray,
        obs_mean: np.ndarray,
        obs_var: np.ndarray,
        obs_count: float,
        obs_clip: float,
        obs_eps: float,
        task_config: dict[str, Any],
        task_config_toml: str,
        obs_layout: list[tuple[str, int, int]],
    ):
        self.path = path
        #: SHA-256 (hex) of the file's bytes, as read.
        self.sha256 = sha256
        self.metadata = metadata
        self.config = config
        self.layers = layers
        self.log_std = log_std
        self.obs_mean = obs_mean
        self.obs_var = obs_var
        self.obs_count = obs_count
        self.obs_clip = obs_clip
        self.obs_eps = obs_eps
        self.task_config = task_config
        self.task_config_toml = task_config_toml
        self.obs_layout = obs_layout

    @classmethod
    def load(cls, path: str | Path) -> LunarPolicy:
        """Reads and checks a policy file or checkpoint written by lunar_cat's ``train``.

        Raises ``FileNotFoundError`` if there is no file, :class:`PolicyFileError` if it is not
        a lunar_cat policy (other format, missing tensors or metadata, wrong shapes)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no policy file at {path}")
        data = path.read_bytes()  # once: hash and tensors come from the same bytes
        tensors, md = parse_safetensors(data, str(path))

        def mismatch(msg: str) -> PolicyFileError:
            return PolicyFileError(f"{path} is not an exportable lunar_cat policy: {msg}")

        fmt = md.get("format")
        if fmt != POLICY_FORMAT:
            raise mismatch(f"format metadata is {fmt!r}, expected {POLICY_FORMAT!r}")
        if md.get("format_version") == MIRROR_FORMAT_VERSION:
            source = md.get("mirror_averaged_from", "the policy it was averaged from")
            raise mismatch(
                f"it runs averaged with its mirror image (format_version {MIRROR_FORMAT_VERSION}), "
                f"which this exporter does not write; export {source} instead"
            )
        if md.get("format_version") != POLICY_FORMAT_VERSION:
            raise mismatch(
                f"format_version {md.get('format_version')!r} is not supported "
                f"(this exporter reads {POLICY_FORMAT_VERSION})"
            )
        for key in ("config", "obs_norm", "task_config", "obs_layout"):
            if key not in md:
                hint = ""
                if key in ("task_config", "obs_layout"):
                    hint = " (it was not written by a current lunar_cat train)"
                raise mismatch(f"missing metadata `{key}`{hint}")
        try:
            config = json.loads(md["config"])
            norm = json.loads(md["obs_norm"])
            layout_raw = json.loads(md["obs_layout"])
        except json.JSONDecodeError as e:
            raise mismatch(f"metadata is not valid JSON ({e})") from None
        try:
            obs_dim, action_dim = int(config["obs_dim"]), int(config["action_dim"])
            hidden = [int(h) for h in config["actor_hidden"]]
            clip, eps = float(norm["clip"]), float(norm["eps"])
        except (KeyError, TypeError, ValueError) as e:
            raise mismatch(f"bad config or obs_norm metadata ({e!r})") from None
        if obs_dim not in OBS_DIMS or action_dim != ACTION_DIM:
            widths = ", ".join(map(str, OBS_DIMS))
            raise mismatch(
                f"the policy maps {obs_dim} observations to {action_dim} actions; "
                f"the lunar task needs one of {widths} to {ACTION_DIM}"
            )
        if any(h <= 0 for h in hidden):
            raise mismatch(f"invalid actor_hidden {hidden}")

        def get(name: str, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
            if name not in tensors:
                raise mismatch(f"missing tensor `{name}`")
            t = tensors[name]
            if t.dtype != _DTYPES[dtype] or t.shape != shape:
                raise mismatch(
                    f"tensor `{name}` is {t.dtype} {list(t.shape)}, expected {dtype} {list(shape)}"
                )
            return t

        sizes = [obs_dim, *hidden, action_dim]
        layers = []
        for i in range(len(sizes) - 1):
            w = get(f"actor.{2 * i}.weight", "F32", (sizes[i + 1], sizes[i]))
            b = get(f"actor.{2 * i}.bias", "F32", (sizes[i + 1],))
            layers.append((w, b))
        extra = f"actor.{2 * (len(sizes) - 1)}.weight"
        if extra in tensors:
            raise mismatch(f"tensor `{extra}` does not fit actor_hidden {hidden}")
        log_std = get("log_std", "F32", (action_dim,))
        mean = get("obs_norm.mean", "F64", (obs_dim,))
        var = get("obs_norm.var", "F64", (obs_dim,))
        count = float(get("obs_norm.count", "F64", (1,))[0])

        try:
            layout = [(str(n), int(s), int(e)) for n, s, e in layout_raw]
        except (TypeError, ValueError) as e:
            raise mismatch(f"obs_layout is not a list of [name, start, end] ({e})") from None
        pos = 0
        for n, s, e in layout:
            if s != pos or e <= s:
                raise mismatch(f"obs_layout entry {n} [{s}, {e}) does not continue at {pos}")
            pos = e
        if pos != obs_dim:
            raise mismatch(f"obs_layout covers {pos} of {obs_dim} observations")
        try:
            task = _parse_toml(md["task_config"])
        except ValueError as e:  # tomllib.TOMLDecodeError is a ValueError
            raise mismatch(f"task_config is not valid TOML ({e})") from None
        try:
            robot = task["world"]["robot"]
            checks = [
                len(robot["default_q"]) == ACTION_DIM,
                len(robot["effort_limit"]) == ACTION_DIM,
                len(robot["velocity_limit"]) == ACTION_DIM,
                all(float(robot[g][k]) >= 0 for g in ("legs", "arm") for k in ("kp", "kd")),
                int(task["decimation"]) >= 1,
                float(task["world"]["dt"]) > 0,
                float(task["action_clip"]) > 0,
                float(task["action_scale_legs"]) >= 0,
                float(task["action_scale_arm"]) >= 0,
            ]
        except (KeyError, TypeError, ValueError) as e:
            raise mismatch(f"task_config lacks a needed setting ({e!r})") from None
        want = (
            OBS_DIM
            + (EE_ERROR_DIM if task.get("observe_ee_error", False) else 0)
            + (STANCE_DIM if task.get("observe_stance", False) else 0)
        )
        if obs_dim != want:
            raise mismatch(
                f"the policy reads {obs_dim} observations; its task_config's observation has {want}"
            )
        if float(task.get("arm_rate_scale", 0.0)) > 0:
            raise mismatch(
                "its arm's actions are joint speeds (arm_rate_scale > 0), which the deployment "
                "integrates into the PD targets; the graph's joint_targets assume offsets "
                "from the default pose"
            )
        if any(float(s) > 0 for s in task.get("arm_twist_scale", [0.0, 0.0])):
            raise mismatch(
                "its arm's actions are the EE's velocity (arm_twist_scale > 0), which the "
                "deployment maps through the arm's Jacobian and integrates into the PD "
                "targets; the graph's joint_targets assume offsets from the default pose"
            )
        if not all(checks):
            raise mismatch(
                "task_config has invalid decimation, dt, action scales, clip, gains or joint arrays"
            )
        return cls(
            path,
            hashlib.sha256(data).hexdigest(),
            md,
            config,
            layers,
            log_std,
            mean,
            var,
            count,
            clip,
            eps,
            task,
            md["task_config"],
            layout,
        )

    @property
    def obs_dim(self) -> int:
        """Observation width: 261, or 267 with the task's ``observe_ee_error``."""
        return int(self.config["obs_dim"])

    # ---- the exact float32 quantities the Rust code uses ----

    def obs_mean32(self) -> np.ndarray:
        """μ as float32 (``RunningNorm::mean32``)."""
        return self.obs_mean.astype(np.float32)

    def obs_std32(self) -> np.ndarray:
        """σ = sqrt(var) computed in float64 and rounded to float32, as the Rust code does."""
        return np.sqrt(self.obs_var).astype(np.float32)

    def obs_scale32(self) -> np.ndarray:
        """``1 / (σ + ε)`` in float32 (``RunningNorm::inv_std32``)."""
        return np.float32(1.0) / (self.obs_std32() + np.float32(self.obs_eps))

    def action_scale32(self) -> np.ndarray:
        """Per-joint action scale: ``action_scale_legs`` for the legs, ``action_scale_arm`` for the arm."""
        t = self.task_config
        s = np.full(ACTION_DIM, np.float32(t["action_scale_arm"]), dtype=np.float32)
        s[:NUM_LEG_JOINTS] = np.float32(t["action_scale_legs"])
        return s

    def default_q32(self) -> np.ndarray:
        return np.asarray(self.task_config["world"]["robot"]["default_q"], dtype=np.float32)

    def action_clip32(self) -> np.float32:
        return np.float32(self.task_config["action_clip"])


def build_onnx_model(policy: LunarPolicy, opset: int = DEFAULT_OPSET):
    """The ONNX graph (an ``onnx.ModelProto``, checked with ``onnx.checker``) for ``policy``."""
    onnx = _import_onnx()
    from onnx import TensorProto, helper, numpy_helper

    max_opset = onnx.defs.onnx_opset_version()
    if not MIN_OPSET <= opset <= max_opset:
        raise ValueError(f"opset {opset} is outside the supported range {MIN_OPSET}..{max_opset}")

    inits = []

    def const(name: str, value) -> str:
        inits.append(numpy_helper.from_array(np.ascontiguousarray(value, dtype=np.float32), name))
        return name

    clip = np.float32(policy.obs_clip)
    nodes = [
        helper.make_node("Sub", ["obs", const("obs_norm.mean", policy.obs_mean32())], ["obs_centered"]),
        helper.make_node(
            "Mul", ["obs_centered", const("obs_norm.scale", policy.obs_scale32())], ["obs_scaled"]
        ),
        helper.make_node(
            "Clip",
            ["obs_scaled", const("obs_norm.clip_min", -clip), const("obs_norm.clip_max", clip)],
            ["obs_normalized"],
        ),
    ]
    h = "obs_normalized"
    nl = len(policy.layers)
    for i, (w, b) in enumerate(policy.layers):
        out = "action" if i == nl - 1 else f"actor.{2 * i}.out"
        nodes.append(
            helper.make_node(
                "Gemm",
                [h, const(f"actor.{2 * i}.weight", w), const(f"actor.{2 * i}.bias", b)],
                [out],
                transB=1,
            )
        )
        h = out
        if i < nl - 1:
            nodes.append(helper.make_node("Elu", [h], [f"actor.{2 * i + 1}.out"], alpha=1.0))
            h = f"actor.{2 * i + 1}.out"
    ac = policy.action_clip32()
    nodes += [
        helper.make_node(
            "Clip",
            ["action", const("action.clip_min", -ac), const("action.clip_max", ac)],
            ["action_clipped"],
        ),
        helper.make_node(
            "Mul", ["action_clipped", const("action.scale", policy.action_scale32())], ["joint_offsets"]
        ),
        helper.make_node(
            "Add", ["joint_offsets", const("default_q", policy.default_q32())], ["joint_targets"]
        ),
    ]
    graph = helper.make_graph(
        nodes,
        "lunar_cat_actor",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", policy.obs_dim])],
        [
            helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", ACTION_DIM]),
            helper.make_tensor_value_info("joint_targets", TensorProto.FLOAT, ["batch", ACTION_DIM]),
        ],
        initializer=inits,
    )
    opsets = [helper.make_opsetid("", opset)]
    model = helper.make_model(
        graph,
        opset_imports=opsets,
        producer_name="lunar_cat",
        doc_string=(
            f"lunar_cat actor: obs [batch, {policy.obs_dim}] -> action (Gaussian mean) and joint_targets "
            "(PD position targets, rad), both [batch, 18]. See the JSON contract beside this file."
        ),
    )
    # The oldest IR version that carries this opset, so older runtimes load the file.
    model.ir_version = helper.find_min_ir_version_for(opsets)
    helper.set_model_props(
        model,
        {
            "lunar_cat.source_file": policy.path.name,
            "lunar_cat.source_sha256": policy.sha256,
            "lunar_cat.contract_format": f"{CONTRACT_FORMAT} v{CONTRACT_FORMAT_VERSION}",
        },
    )
    onnx.checker.check_model(model, full_check=True)
    return model


def _floats(a) -> list[float]:
    """float32 values as JSON numbers (Python floats: each round-trips to the same float32)."""
    return [float(x) for x in np.asarray(a, dtype=np.float32).ravel()]


def build_contract(policy: LunarPolicy, model, onnx_file: str, onnx_sha256: str) -> dict[str, Any]:
    """The JSON contract describing ``model`` (stored as ``onnx_file``, whose bytes hash to
    ``onnx_sha256``) and its source."""
    t = policy.task_config
    robot = t["world"]["robot"]
    dt, dec = float(t["world"]["dt"]), int(t["decimation"])
    gravity = t["world"].get("gravity", "moon")
    if isinstance(gravity, dict) and "custom" in gravity:
        g = float(gravity["custom"])
    else:
        g = GRAVITY.get(str(gravity))
    md = policy.metadata
    kind = "checkpoint" if md.get("checkpoint_format") == "lunar_cat.checkpoint" else "policy"
    source: dict[str, Any] = {
        "file": policy.path.name,
        "sha256": policy.sha256,
        "kind": kind,
        "format": md["format"],
        "format_version": int(md["format_version"]),
    }
    if kind == "checkpoint":
        try:
            state = json.loads(md["checkpoint"])
            source["iteration"] = int(state["iteration"])
            source["total_env_steps"] = int(state["total_env_steps"])
        except (KeyError, TypeError, ValueError):
            pass
    tensor = {"dtype": "float32"}
    return {
        "format": CONTRACT_FORMAT,
        "format_version": CONTRACT_FORMAT_VERSION,
        "onnx": {
            "file": onnx_file,
            "sha256": onnx_sha256,
            "opset": int(model.opset_import[0].version),
            "ir_version": int(model.ir_version),
            "inputs": [
                {
                    "name": "obs",
                    **tensor,
                    "shape": ["batch", policy.obs_dim],
                    "description": "raw observation",
                }
            ],
            "outputs": [
                {
                    "name": "action",
                    **tensor,
                    "shape": ["batch", ACTION_DIM],
                    "description": "deterministic action: the policy's Gaussian mean, before clipping",
                },
                {
                    "name": "joint_targets",
                    **tensor,
                    "shape": ["batch", ACTION_DIM],
                    "description": "PD position targets, rad: default_q + scale * clip(action, -clip, clip)",
                },
            ],
            "graph": "Sub(mean) -> Mul(scale) -> Clip(+-clip) -> [Gemm -> Elu] x hidden -> Gemm = action",
        },
        "source": source,
        "network": {
            **policy.config,
            "actor_layers": [[int(w.shape[1]), int(w.shape[0])] for w, _ in policy.layers],
            "hidden_activation": "elu (alpha = 1)",
            "output_activation": "linear",
            "log_std": _floats(policy.log_std),
        },
        "observation": {
            "dim": policy.obs_dim,
            "layout": [
                {"name": n, "start": s, "end": e, "description": OBS_DESCRIPTIONS.get(n, "")}
                for n, s, e in policy.obs_layout
            ],
            "noise": "the simulator adds training noise to observations; a deployer feeds measured values",
            "normalization": {
                "formula": "clip((obs - mean) * scale, -clip, clip), scale = 1 / (std + eps), in float32",
                "baked_into_onnx": True,
                "mean": _floats(policy.obs_mean32()),
                "std": _floats(policy.obs_std32()),
                "scale": _floats(policy.obs_scale32()),
                "eps": float(np.float32(policy.obs_eps)),
                "clip": float(np.float32(policy.obs_clip)),
                "count": policy.obs_count,
            },
        },
        "action": {
            "dim": ACTION_DIM,
            "joint_names": list(JOINT_NAMES),
            "clip": float(policy.action_clip32()),
            "scale": _floats(policy.action_scale32()),
            "scale_legs": float(t["action_scale_legs"]),
            "scale_arm": float(t["action_scale_arm"]),
            "leg_joints": [0, NUM_LEG_JOINTS],
            "arm_joints": [NUM_LEG_JOINTS, ACTION_DIM],
            "default_q": _floats(policy.default_q32()),
            "joint_target_formula": "q_target = default_q + scale * clip(action, -clip, clip), rad",
        },
        "rates": {
            "physics_dt": dt,
            "decimation": dec,
            "policy_dt": dt * dec,
            "policy_hz": 1.0 / (dt * dec),
        },
        "robot": {
            "pd_legs": {k: robot["legs"][k] for k in ("kp", "kd")},
            "pd_arm": {k: robot["arm"][k] for k in ("kp", "kd")},
            "pd_law": (
                "tau = clip(kp * (q_target - q) - kd * qd, -effort_limit, effort_limit), evaluated every "
                "physics step (1 / physics_dt Hz) with q_target held for decimation steps"
            ),
            "effort_limit": list(robot["effort_limit"]),
            "velocity_limit": list(robot["velocity_limit"]),
            "gravity": gravity,
            "gravity_m_s2": g,
        },
        "task_config_toml": policy.task_config_toml,
    }


def contract_path_for(onnx_path: str | Path) -> Path:
    """``OUT.json`` beside ``OUT.onnx`` (the suffix is replaced; ``.json`` appended if none)."""
    p = Path(onnx_path)
    return p.with_suffix(".json") if p.suffix else p.with_name(p.name + ".json")


def export_onnx(
    checkpoint: str | Path, out: str | Path, opset: int = DEFAULT_OPSET
) -> tuple[Path, Path, dict[str, Any]]:
    """Exports the policy in ``checkpoint`` (a policy file or training checkpoint) to the ONNX
    file ``out`` and its contract beside it. Returns ``(onnx path, contract path, contract)``."""
    onnx = _import_onnx()

    policy = LunarPolicy.load(checkpoint)
    model = build_onnx_model(policy, opset)
    out = Path(out)
    contract_file = contract_path_for(out)
    if Path(checkpoint).resolve() in (out.resolve(), contract_file.resolve()):
        raise ValueError(f"refusing to overwrite the source file {checkpoint}")
    if not out.parent.is_dir():
        raise FileNotFoundError(f"output directory {out.parent} does not exist")
    onnx_bytes = model.SerializeToString()
    _write_atomic(out, onnx_bytes)
    contract = build_contract(policy, model, out.name, hashlib.sha256(onnx_bytes).hexdigest())
    _write_atomic(contract_file, (json.dumps(contract, indent=2) + "\n").encode())
    onnx.checker.check_model(str(out))
    return out, contract_file, contract


def _import_onnx():
    try:
        import onnx
    except ImportError:
        raise ImportError("ONNX export needs the `onnx` package (pip install onnx)") from None
    return onnx


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
