#!/usr/bin/env bash
# Keep a copy of every checkpoint a training run writes: `train` overwrites
# DIR/checkpoint.safetensors (every `checkpoint_every` iterations); this copies each new one
# to DIR/checkpoint-at-N.safetensors, N its iteration (read from the file's metadata), so that
# several snapshots of one run can be evaluated and averaged. It looks every 20 s, so a
# checkpoint that train overwrites sooner than that is missed. Runs until killed.
#   bash scripts/keep_snapshots.sh runs/go &
set -euo pipefail
dir="$1"
scripts="$(cd "$(dirname "$0")" && pwd)"
last=""
while true; do
    f="$dir/checkpoint.safetensors"
    if [[ -f "$f" ]]; then
        stamp=$(stat -c %Y "$f")
        if [[ "$stamp" != "$last" ]]; then
            it=$(PYTHONPATH="$scripts" python3 - "$f" <<'PY'
import json, sys
from strip_checkpoint import read_safetensors
header, _ = read_safetensors(sys.argv[1])
print(json.loads(header["__metadata__"]["checkpoint"])["iteration"])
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
