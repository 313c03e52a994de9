"""Numbers the README quotes for the reference rotor's torsional mode and for the Eq. 8 / slice-model
comparison are what the model computes (they were "near 4700 rpm" and "16 % higher" against
nothing named)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from model.bearings import catalogue_geometry
from model.bearings.bending import solve_slices
from model.bearings.radial import eq8_coefficients, radial_stiffness_n_m
from model.rotor import build_rotor
from model.rotor_file import load_rotor_file
from model.torsion import rotor_torsion_rpm
from rotor_helpers import ROTORS

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _bullet(starts: str) -> str:
    text = README[README.index(starts):]
    return " ".join(text[:text.index("\n- ")].split())


def test_readme_torsional_mode_is_the_models():
    bullet = _bullet("- **Critical speeds**")
    assert "4700" not in bullet
    cpm, hz, below = re.search(r"first torsional natural frequency at \*\*(\d+) cpm \(([\d.]+) Hz\), ([\d.]+) % below",
                               bullet).groups()
    rf = load_rotor_file(ROTORS / "air_blower.toml")
    first = rotor_torsion_rpm(rf, build_rotor(rf).stations.position_m, n_modes=1)[0]
    assert int(cpm) == round(first) and float(hz) == round(first / 60, 1)
    assert float(below) == round(100 * (1 - first / rf.rotor.working_speed_rpm), 1)


def test_readme_eq8_bullet_says_what_the_slice_model_is_compared_with():
    bullet = _bullet("- **Eq. 8's printed cup term**")
    quoted = re.findall(r"\*\*(\d+) % higher\*\* at the \w+ load \(([\d.e+]+) against ([\d.e+]+) N/m at (\d+) N\)", bullet)
    assert len(quoted) == 2, bullet
    rotor = build_rotor(load_rotor_file(ROTORS / "air_blower.toml"))
    assert sorted(int(q[3]) for q in quoted) == sorted(round(b.radial_load_n) for b in rotor.bearings)
    geometry = catalogue_geometry("30218")
    m, n = eq8_coefficients(geometry)
    for pct, slices_text, eq8_text, load in quoted:
        slices = solve_slices(geometry, float(load), 0.0).radial_stiffness_n_m
        eq8 = radial_stiffness_n_m(float(load), m, n, 0.0)  # Eq. 8 without the film term
        assert int(pct) == round(100 * (slices / eq8 - 1))
        assert float(slices_text) == pytest.approx(slices, rel=5e-3)
        assert float(eq8_text) == pytest.approx(eq8, rel=5e-3)
