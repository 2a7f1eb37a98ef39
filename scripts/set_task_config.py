"""Copy a lunar_cat policy file or checkpoint with keys of its task config set.

    python3 scripts/set_task_config.py CHECKPOINT OUT 'key = value' 'table.key = value'...

Why: a policy file carries the task it was trained on (`task_config`, TOML), and `eval`,
`play` and the Python package run it under that task. Some keys change what runs around
the policy and not what it learned, such as the arm servo's speed cap
(`arm_goal_speed_share`); a copy with the key set is a policy file that evaluates with one
command, and that records the change where the report's figures come from (TRAINING_LOG
section 28). Each assignment must be one TOML line for one key: of the task's top level
(`[task]` itself), or of one of its tables with the table's dotted name before it
(`reward.stance_rotation_tolerance = 0.07` for `[task.reward]`, TRAINING_LOG section 35); a
key already there is replaced, a new one is added at the end of its table; a table the
task does not have is refused. The loader checks the values when the copy is used
(`TaskConfig::validate`). The tensors and every other metadata entry are copied unchanged;
written atomically. No third-party packages, so that it runs before any install.
"""

import sys
import tomllib

from strip_checkpoint import read_safetensors, write_safetensors


def table_bounds(lines: list[str], table: str) -> tuple[int, int] | None:
    """The lines of `[table]`'s own keys, from the line after its header to the next header
    (`table` "" is the top level); None when the document has no such table."""
    headers = [i for i, line in enumerate(lines) if line.lstrip().startswith("[")]
    if table:
        named = [i for i in headers if lines[i].strip() == f"[{table}]"]
        if not named:
            return None
        start = named[0] + 1
    else:
        start = 0
    end = next((i for i in headers if i >= start), len(lines))
    return start, end


def set_task_keys(task_config: str, assignments: list[str]) -> str:
    """`task_config` with each `key = value` line set: a key of the top level, or a dotted
    `table.key` of one of its tables (`reward.stance_rotation_tolerance = 0.07`)."""
    lines = task_config.split("\n")
    for assignment in assignments:
        try:
            parsed = tomllib.loads(assignment)
        except tomllib.TOMLDecodeError as e:
            raise SystemExit(f"bad assignment {assignment!r}: {e}") from None
        if len(parsed) != 1:
            raise SystemExit(f"{assignment!r} must set one key")
        lhs, value = assignment.split("=", 1)
        *path, key = [part.strip() for part in lhs.split(".")]
        # The value must not be a table itself: only a key's value is replaced.
        node = parsed
        for part in path:
            node = node[part]
        if isinstance(node[key], dict):
            raise SystemExit(f"{assignment!r} must set one key, not a table")
        table = ".".join(path)
        bounds = table_bounds(lines, table)
        if bounds is None:
            raise SystemExit(f"{assignment!r}: the task config has no table [{table}]")
        start, end = bounds
        line = f"{key} = {value.strip()}"
        at = [i for i in range(start, end) if lines[i].split("=", 1)[0].strip() == key]
        if at:
            lines[at[0]] = line
        else:
            # After the table's last key, before the blank lines that end it.
            while end > start and not lines[end - 1].strip():
                end -= 1
            lines.insert(end, line)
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
