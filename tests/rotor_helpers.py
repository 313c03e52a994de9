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
