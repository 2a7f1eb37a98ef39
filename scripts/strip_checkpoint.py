"""Write the deployable part of a lunar_cat checkpoint: the policy tensors, the
normaliser, CaT's running maxima (for δ in `play`) and all metadata, without the
optimiser moments and runner state (a third of the size). The result loads
wherever a policy file does (eval, play, Python, ONNX export).

    python3 scripts/strip_checkpoint.py CHECKPOINT OUT
"""

import json
import os
import struct
import sys

DROP_PREFIXES = ("optim.", "runner.", "env.")


def strip(src: str, dst: str) -> None:
    with open(src, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    body = data[8 + n :]
    out_header, chunks, offset = {}, [], 0
    for name, t in header.items():
        if name == "__metadata__":
            out_header[name] = t
            continue
        if name.startswith(DROP_PREFIXES):
            continue
        start, end = t["data_offsets"]
        chunks.append(body[start:end])
        out_header[name] = {**t, "data_offsets": [offset, offset + end - start]}
        offset += end - start
    text = json.dumps(out_header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(chunks))
    os.replace(tmp, dst)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    strip(sys.argv[1], sys.argv[2])
