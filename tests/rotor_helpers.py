"""Small helpers for model tests: rotor dicts from the shipped verification files."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

ROTORS = Path(__file__).resolve().parents[1] / "model" / "rotors"


def rotor_dict(name: str) -> dict:
    with open(ROTORS / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


def build(data: dict):
    from model.rotor import build_rotor
    from model.rotor_file import parse_rotor_file

    return build_rotor(parse_rotor_file(copy.deepcopy(data)))


def write_rotor(tmp_path, data: dict, name: str = "bad.toml"):
    """Write a rotor dict as a TOML file (tables, arrays of tables, scalars, arrays; nan and inf as TOML writes them)."""
    lines = []

    def value(v):
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    for key, table in data.items():
        if isinstance(table, list):
            for entry in table:
                lines.append(f"[[{key}]]")
                lines += [f"{k} = {value(v)}" for k, v in entry.items()]
        else:
            lines.append(f"[{key}]")
            lines += [f"{k} = {value(v)}" for k, v in table.items()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path
