"""Copy a resumable lunar_cat checkpoint with the σ schedule's current kernel widths
replaced. A resumed run restores σ_pos and σ_rot from the checkpoint, not from the
config (the schedule only ever tightens), so an experiment that resumes with a wider
kernel must change the stored state. Everything else is copied byte for byte.

    python3 scripts/set_reward_sigmas.py CHECKPOINT OUT [--sigma-pos M2] [--sigma-rot RAD]
"""

import argparse
import json
import os
import struct

# Layout of the `env.curriculum` tensor (src/lunar_env.rs, `curriculum_state`).
SIGMA_POS, SIGMA_ROT = 0, 1


def set_sigmas(src: str, dst: str, sigma_pos: float | None, sigma_rot: float | None) -> None:
    with open(src, "rb") as f:
        data = bytearray(f.read())
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    t = header.get("env.curriculum")
    if t is None or t["dtype"] != "F32" or t["shape"] != [6]:
        raise SystemExit(f"{src}: no 6-value F32 `env.curriculum` tensor (a stripped policy?)")
    base = 8 + n + t["data_offsets"][0]
    for name, index, value in (("sigma_pos", SIGMA_POS, sigma_pos), ("sigma_rot", SIGMA_ROT, sigma_rot)):
        if value is None:
            continue
        if not value > 0:
            raise SystemExit(f"a kernel width must be positive, got {value}")
        old = struct.unpack_from("<f", data, base + 4 * index)[0]
        struct.pack_into("<f", data, base + 4 * index, value)
        print(f"{name}: {old:g} -> {value:g}")
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, dst)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("out")
    parser.add_argument("--sigma-pos", type=float, help="σ_pos, m² (squared-error kernel)")
    parser.add_argument("--sigma-rot", type=float, help="σ_rot, rad")
    args = parser.parse_args()
    set_sigmas(args.checkpoint, args.out, args.sigma_pos, args.sigma_rot)
