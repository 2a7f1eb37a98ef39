"""Copy a lunar_cat policy file or checkpoint with top-level keys of its task config set.

    python3 scripts/set_task_config.py CHECKPOINT OUT 'key = value'...

Why: a policy file carries the task it was trained on (`task_config`, TOML), and `eval`,
`play` and the Python package run it under that task. Some keys change what runs around
the policy and not what it learned, such as the arm servo's speed cap
(`arm_goal_speed_share`); a copy with the key set is a policy file that evaluates with one
command, and that records the change where the report's figures come from (TRAINING_LOG
section 28). Each assignment must be one TOML line for a key of the task's top level
(`[task]` itself, not one of its tables); a key already there is replaced, a new one is
added. The loader checks the values when the copy is used (`TaskConfig::validate`). The
tensors and every other metadata entry are copied unchanged; written atomically. No
third-party packages, so that it runs before any install.
"""

import sys
import tomllib

from strip_checkpoint import read_safetensors, write_safetensors


def set_task_keys(task_config: str, assignments: list[str]) -> str:
    """`task_config` with each `key = value` line set in its top level."""
    lines = task_config.split("\n")
    # The top level ends at the first table header.
    top = next((i for i, line in enumerate(lines) if line.lstrip().startswith("[")), len(lines))
    for assignment in assignments:
        try:
            parsed = tomllib.loads(assignment)
        except tomllib.TOMLDecodeError as e:
            raise SystemExit(f"bad assignment {assignment!r}: {e}") from None
        if len(parsed) != 1 or isinstance(next(iter(parsed.values())), dict):
            raise SystemExit(f"{assignment!r} must set one key of the task's top level")
        key = next(iter(parsed))
        at = [i for i in range(top) if lines[i].split("=", 1)[0].strip() == key]
        if at:
            lines[at[0]] = assignment.strip()
        else:
            lines.insert(top, assignment.strip())
            top += 1
    text = "\n".join(lines)
    tomllib.loads(text)  # still one TOML document
    return text


def set_task_config(src: str, dst: str, assignments: list[str]) -> None:
    header, body = read_safetensors(src)
    metadata = header.get("__metadata__", {})
    if "task_config" not in metadata:
        raise SystemExit(f"{src}: no task_config in its metadata (not a lunar_cat policy file?)")
    metadata["task_config"] = set_task_keys(metadata["task_config"], assignments)
    write_safetensors(dst, header, [body])


if __name__ == "__main__":
    if len(sys.argv) < 4:
        raise SystemExit(__doc__.strip().splitlines()[2].strip())
    set_task_config(sys.argv[1], sys.argv[2], sys.argv[3:])
