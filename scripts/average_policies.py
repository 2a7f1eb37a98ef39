"""Average the policies of several snapshots of one run into one policy file.

    python3 scripts/average_policies.py [--resumable] OUT CHECKPOINT...
    python3 scripts/average_policies.py --state-from STATE [--iteration N] OUT POLICY...

Why: within a run, snapshots 200 iterations apart differ in mean error by up to 5 cm, mostly
in how many episodes end early (TRAINING_LOG sections 24-26); the average of nearby weights
(as in stochastic weight averaging) lies in the same basin and smooths that out. The
actor, critic, log-std and normaliser tensors are averaged element by element (the
normaliser's statistics barely move between snapshots: their counts are in the tens of
millions); a mirror-averaged policy's maps (`mirror.*`) must be the same in every input and
are kept; the optimiser, runner and curriculum state are dropped, as
`strip_checkpoint.py` does, so the result loads wherever a policy file does. Metadata is
the last snapshot's, with `averaged_from` naming the inputs. Every input must hold the
same tensors with the same shapes, and the same network and observation layout. Written
atomically. No third-party packages, so that it runs before any install.

With `--resumable`, the last snapshot's other tensors (the optimiser's moments, the runner's
and the env's state) are kept too, so that `train --resume` goes on from the average with
them, at the last snapshot's iteration. Why: the average was the closest policy, and a run
resumed from it can only start from a checkpoint (TRAINING_LOG section 29).

With `--state-from STATE`, the training state (the optimiser's moments, the runner's, the
env's and CaT's tensors, and the checkpoint's metadata) is STATE's instead, a checkpoint of
the same network and observation layout, and one POLICY is enough. `--iteration N` sets the
iteration the run goes on from (and its sample count, in proportion). Why: the snapshots an
average was made from are not committed, only the average (a policy file); this makes a
committed policy resumable from a committed checkpoint of the run it came from (TRAINING_LOG
section 31). Adam's moments are then another policy's; they are running averages of recent
gradients with a time constant of 1/(1 − β₂) = 1000 steps, some 50 iterations at 20 steps
an iteration.
"""

import json
import sys
from array import array

from strip_checkpoint import read_safetensors, write_safetensors

AVERAGED_PREFIXES = ("actor.", "critic.", "log_std", "obs_norm.mean", "obs_norm.var")
KEPT_PREFIXES = ("obs_norm.count", "cat.")
#: The maps of a policy averaged with its mirror image (format version 2): kept, and the same
#: in every input, since an average of policies with different mirrors is none of them.
SAME_PREFIXES = ("mirror.",)
#: What a policy is, against its training state: `--state-from` takes everything else from STATE.
POLICY_PREFIXES = AVERAGED_PREFIXES + ("obs_norm.count",) + SAME_PREFIXES
TYPECODES = {"F32": "f", "F64": "d"}
SAME_METADATA = ("config", "obs_layout", "obs_norm", "task_config")
#: What `--state-from` must share with the policies: the network and what it reads.
STATE_SAME_METADATA = ("config", "obs_layout", "obs_norm")
#: The metadata of the training state, taken from `--state-from`'s checkpoint.
STATE_METADATA = ("checkpoint", "checkpoint_format", "checkpoint_version", "train_config")


def tensor(header: dict, body: bytes, name: str) -> array:
    t = header[name]
    start, end = t["data_offsets"]
    values = array(TYPECODES[t["dtype"]])
    values.frombytes(body[start:end])
    return values


def average(
    out: str,
    paths: list[str],
    resumable: bool = False,
    state_from: str | None = None,
    iteration: int | None = None,
) -> None:
    if len(paths) < (1 if state_from else 2):
        raise SystemExit("give a policy" if state_from else "give at least two checkpoints to average")
    if iteration is not None and not state_from:
        raise SystemExit("--iteration needs --state-from")
    files = [read_safetensors(p) for p in paths]
    last_header, last_body = files[-1]
    names = sorted(k for k in last_header if k != "__metadata__")
    for path, (header, body) in zip(paths, files, strict=True):
        theirs = sorted(k for k in header if k != "__metadata__")
        if theirs != names:
            raise SystemExit(f"{path}: its tensors differ from {paths[-1]}'s")
        for name in names:
            if header[name]["shape"] != last_header[name]["shape"]:
                raise SystemExit(f"{path}: {name} has shape {header[name]['shape']}")
            if name.startswith(SAME_PREFIXES) and tensor(header, body, name) != tensor(
                last_header, last_body, name
            ):
                raise SystemExit(f"{path}: its {name} differs from {paths[-1]}'s")
        for key in SAME_METADATA:
            if header["__metadata__"].get(key) != last_header["__metadata__"].get(key):
                raise SystemExit(f"{path}: its {key} differs from {paths[-1]}'s")
    tensors = {}  # name -> (header entry, bytes), laid out at the end
    for name in names:
        t = last_header[name]
        if name.startswith(AVERAGED_PREFIXES):
            if t["dtype"] not in TYPECODES:
                raise SystemExit(f"{name}: cannot average dtype {t['dtype']}")
            sums = [0.0] * len(tensor(last_header, last_body, name))
            for header, body in files:
                for i, v in enumerate(tensor(header, body, name)):
                    sums[i] += v
            raw = array(TYPECODES[t["dtype"]], [s / len(files) for s in sums]).tobytes()
        elif resumable or name.startswith(KEPT_PREFIXES + SAME_PREFIXES):
            start, end = t["data_offsets"]
            raw = last_body[start:end]
        else:
            continue
        tensors[name] = (t, raw)
    metadata = dict(last_header["__metadata__"])
    metadata["averaged_from"] = json.dumps(paths)
    if state_from:
        state_header, state_body = read_safetensors(state_from)
        for key in STATE_SAME_METADATA:
            if state_header["__metadata__"].get(key) != metadata.get(key):
                raise SystemExit(f"{state_from}: its {key} differs from {paths[-1]}'s")
        if "checkpoint" not in state_header["__metadata__"]:
            raise SystemExit(f"{state_from} is not a training checkpoint")
        for name in (k for k in state_header if k != "__metadata__"):
            t = state_header[name]
            if name.startswith(AVERAGED_PREFIXES):
                if name not in tensors or t["shape"] != tensors[name][0]["shape"]:
                    raise SystemExit(f"{state_from}: {name} differs from {paths[-1]}'s")
            elif not name.startswith(POLICY_PREFIXES):
                # The state's, even where the policy has its own (CaT's maxima go with the
                # state's constraint list).
                start, end = t["data_offsets"]
                tensors[name] = (t, state_body[start:end])
        for key in STATE_METADATA:
            if key in state_header["__metadata__"]:
                metadata[key] = state_header["__metadata__"][key]
        metadata["state_from"] = state_from
        if iteration is not None:
            info = json.loads(metadata["checkpoint"])
            per_iteration = info["total_env_steps"] // max(info["iteration"], 1)
            info["iteration"], info["total_env_steps"] = iteration, iteration * per_iteration
            metadata["checkpoint"] = json.dumps(info, separators=(",", ":"))
    out_header, chunks, offset = {"__metadata__": metadata}, [], 0
    for name in sorted(tensors):
        t, raw = tensors[name]
        chunks.append(raw)
        out_header[name] = {**t, "data_offsets": [offset, offset + len(raw)]}
        offset += len(raw)
    write_safetensors(out, out_header, chunks)


if __name__ == "__main__":
    args = sys.argv[1:]
    resumable = args[:1] == ["--resumable"]
    args = args[resumable:]
    state_from, iteration = None, None
    while args[:1] in (["--state-from"], ["--iteration"]) and len(args) > 1:
        if args[0] == "--state-from":
            state_from = args[1]
        elif not args[1].isdigit():
            raise SystemExit(f"--iteration {args[1]}: give a whole number")
        else:
            iteration = int(args[1])
        args = args[2:]
    if len(args) < (2 if state_from else 3) or (resumable and state_from):
        raise SystemExit(__doc__)
    average(args[0], args[1:], resumable, state_from, iteration)
