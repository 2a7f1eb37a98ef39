#!/usr/bin/env bash
# Keep a copy of every checkpoint a training run writes: `train` overwrites
# DIR/checkpoint.safetensors (every `checkpoint_every` iterations); this copies each new one
# to DIR/checkpoint-at-N.safetensors, N its iteration (read from the file's metadata), so that
# several snapshots of one run can be evaluated and averaged. Runs until killed.
#   bash scripts/keep_snapshots.sh runs/go &
set -euo pipefail
dir="$1"
last=""
while true; do
    f="$dir/checkpoint.safetensors"
    if [[ -f "$f" ]]; then
        stamp=$(stat -c %Y "$f")
        if [[ "$stamp" != "$last" ]]; then
            it=$(python3 - "$f" <<'PY'
import json, struct, sys
with open(sys.argv[1], "rb") as fh:
    n = struct.unpack("<Q", fh.read(8))[0]
    meta = json.loads(fh.read(n))["__metadata__"]
print(json.loads(meta["checkpoint"])["iteration"])
PY
)
            # train writes to a temporary name and renames, so the file read is whole.
            cp "$f" "$dir/checkpoint-at-$it.safetensors.tmp"
            mv "$dir/checkpoint-at-$it.safetensors.tmp" "$dir/checkpoint-at-$it.safetensors"
            last="$stamp"
        fi
    fi
    sleep 20
done
