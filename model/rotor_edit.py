"""Edit a rotor file's text: set keys of its tables and replace its unbalance, keeping every comment.

A calibrated rotor file is the original file with the fitted values in place, each line saying
where it came from, so that a reviewer diffs it against the original and sees only what the
machine changed. The edit is on the text (no TOML writer: none of the stdlib, and a round trip
through one would lose the comments that document the reconstruction); :func:`edited_rotor_text`
re-reads its result and the caller checks it (``model.calibrate_cli``), so an edit that a file's
layout defeats is an error, never a silently wrong file.

Handled layout: ``[table]`` and ``[[table]]`` headers on their own lines, one ``key = value`` per
line with scalar values (what a rotor file's tables hold; arrays stay untouched).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.-]+)\s*\]\]?")


def _key_line(key: str) -> re.Pattern:
    return re.compile(rf"^(\s*){re.escape(key)}\s*=")


@dataclass(frozen=True)
class _Block:
    table: str
    index: int       # among the blocks of the same array table (0 for a plain table)
    start: int       # line of the header
    end: int         # first line after the block


def _blocks(lines: list[str]) -> list[_Block]:
    heads = []
    counts: dict[str, int] = {}
    for i, line in enumerate(lines):
        m = _HEADER.match(line)
        if m:
            name = m.group(2)
            heads.append((name, counts.get(name, 0), i))
            counts[name] = counts.get(name, 0) + 1
    return [_Block(name, k, i, heads[j + 1][2] if j + 1 < len(heads) else len(lines))
            for j, (name, k, i) in enumerate(heads)]


def toml_value(value) -> str:
    """A TOML scalar: strings quoted, booleans, floats to 7 significant digits (always a float)."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    text = f"{float(value):.7g}"
    return text if any(ch in text for ch in ".en") else text + ".0"


def edited_rotor_text(text: str, sets: dict[tuple[str, int], dict[str, tuple[object, str]]],
                      comment_out: dict[tuple[str, int], dict[str, str]], unbalance_blocks: list[str] | None,
                      header_note: str) -> str:
    """The rotor file ``text`` with edits.

    sets : ``{(table, index): {key: (value, comment)}}``: the key's line is replaced by the value and
        the comment followed by ``was:`` and the old line, or a line added after the table's keys.
    comment_out : ``{(table, index): {key: why}}``: the key's line becomes a comment saying why.
    unbalance_blocks : when not None, every ``[[unbalance]]`` table is commented out and these
        (complete TOML texts of ``[[unbalance]]`` tables) appended at the end.
    header_note : comment lines put at the top of the file (each starting with ``#``).
    """
    lines = text.splitlines()
    blocks = {(b.table, b.index): b for b in _blocks(lines)}
    replace_at: dict[int, list[str]] = {}
    insert_after: dict[int, list[str]] = {}
    for where, keys in list(sets.items()) + [(w, {k: None for k in ks}) for w, ks in comment_out.items()]:
        if where not in blocks:
            raise ValueError(f"no [[{where[0]}]] #{where[1] + 1} table in the rotor file's text")
        b = blocks[where]
        for key, spec in keys.items():
            found = next((i for i in range(b.start + 1, b.end) if _key_line(key).match(lines[i])), None)
            if spec is None:            # a comment_out entry
                if found is not None:
                    why = comment_out[where][key]
                    replace_at[found] = [f"# {lines[found].strip()}   # {why}"]
                continue
            value, comment = spec
            new = f"{key} = {toml_value(value)}   # {comment}"
            if found is not None:        # the old line stays readable in the new one's comment
                indent = _key_line(key).match(lines[found]).group(1)
                replace_at[found] = [f"{indent}{new}; was: {lines[found].strip()}"]
            else:
                last = max((i for i in range(b.start, b.end) if lines[i].strip() and not lines[i].lstrip().startswith("#")),
                           default=b.start)
                insert_after.setdefault(last, []).append(new)
    if unbalance_blocks is not None:
        for b in (b for b in blocks.values() if b.table == "unbalance"):
            for i in range(b.start, b.end):
                if lines[i].strip() and i not in replace_at:
                    replace_at[i] = [f"# {lines[i]}" if not lines[i].lstrip().startswith("#") else lines[i]]
            replace_at[b.start] = ["# (replaced by the fitted unbalance at the end of this file)", f"# {lines[b.start]}"]
    out = [line for line in header_note.splitlines()]
    for i, line in enumerate(lines):
        out.extend(replace_at.get(i, [line]))
        out.extend(insert_after.get(i, []))
    if unbalance_blocks:
        out.append("")
        for block in unbalance_blocks:
            out.extend(block.splitlines())
    return "\n".join(out) + "\n"
