"""Print the shell commands of README.md's "## Two commands" section, one per line, in order.

`.ci/run` executes exactly these, so the README's commands are what CI proves on every submission.
"""

from __future__ import annotations

import sys
from pathlib import Path

SECTION = "## Two commands"


def readme_commands(text: str) -> list[str]:
    """Non-empty, non-comment lines of the ```sh blocks between SECTION and the next ``## `` heading."""
    lines = text.splitlines()
    try:
        start = lines.index(SECTION) + 1
    except ValueError:
        raise SystemExit(f"README.md: no {SECTION!r} section") from None
    commands, in_block = [], False
    for line in lines[start:]:
        if line.startswith("## ") and not in_block:
            break
        if line.startswith("```"):
            in_block = not in_block and line.strip() in ("```sh", "```bash", "```shell")
            continue
        if in_block and line.strip() and not line.lstrip().startswith("#"):
            commands.append(line.strip())
    return commands


if __name__ == "__main__":
    print("\n".join(readme_commands(Path(sys.argv[1]).read_text(encoding="utf-8"))))
