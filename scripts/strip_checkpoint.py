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


def read_safetensors(path: str) -> tuple[dict, bytes]:
    """The header (with `__metadata__`) and the tensor bytes of a safetensors file."""
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    return json.loads(data[8 : 8 + n]), data[8 + n :]


def write_safetensors(path: str, header: dict, chunks: list[bytes]) -> None:
    """Write `header` (its `data_offsets` already those of `chunks` laid end to end) and the
    chunks atomically: to a temporary file, then renamed, so a crash leaves no half file."""
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(chunks))
    os.replace(tmp, path)


def strip(src: str, dst: str) -> None:
    header, body = read_safetensors(src)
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
    write_safetensors(dst, out_header, chunks)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    strip(sys.argv[1], sys.argv[2])
