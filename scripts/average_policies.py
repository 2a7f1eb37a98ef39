"""Average the policies of several snapshots of one run into one policy file.

    python3 scripts/average_policies.py [--resumable] OUT CHECKPOINT...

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
TYPECODES = {"F32": "f", "F64": "d"}
SAME_METADATA = ("config", "obs_layout", "obs_norm", "task_config")


def tensor(header: dict, body: bytes, name: str) -> array:
    t = header[name]
    start, end = t["data_offsets"]
    values = array(TYPECODES[t["dtype"]])
    values.frombytes(body[start:end])
    return values


def average(out: str, paths: list[str], resumable: bool = False) -> None:
    if len(paths) < 2:
        raise SystemExit("give at least two checkpoints to average")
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
    out_header, chunks, offset = {}, [], 0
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
        chunks.append(raw)
        out_header[name] = {**t, "data_offsets": [offset, offset + len(raw)]}
        offset += len(raw)
    metadata = dict(last_header["__metadata__"])
    metadata["averaged_from"] = json.dumps(paths)
    out_header["__metadata__"] = metadata
    write_safetensors(out, out_header, chunks)


if __name__ == "__main__":
    args = sys.argv[1:]
    resumable = args[:1] == ["--resumable"]
    args = args[resumable:]
    if len(args) < 3:
        raise SystemExit(__doc__)
    average(args[0], args[1:], resumable)
