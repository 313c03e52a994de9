"""The model report (``model.report``): the API 684 separation margins in ``report.md`` and on
``bode.png``, the embedded rotor sketch, the torsional information, one report for ``blower-model
report`` and the demo; the two-plane part: the Campbell diagram with the 1X line, the operating speed
and the API 684 bands, the stability screening with the API 684 Level I limits and the orbits, their
data equal to what ``blower-model campbell`` and ``blower-model stability`` print."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import model
from model import lateral_tmm
from model.api684 import level1_limit, required_separation_margin_pct, separation_band_rpm, separation_margin
from model.report import campbell_command, orbit_rows
from model.stability import governing_onset_n_m
from model.report_figures import (GID_1X, GID_BAND, GID_CROSSING, GID_HALF_POWER, GID_LEAST_STABLE, GID_LEVEL1,
                                  GID_LOG_DECREMENT, GID_MODE, GID_ONSET, GID_OPERATING, bode_figure, campbell_figure, stability_figure)
from model.response import sensor_displacements
from report_helpers import REFERENCE_ROTOR, reference_report

ROTOR = REFERENCE_ROTOR
ENV = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}


@pytest.fixture(scope="module")
def reference():
    rotor = model.load_rotor(ROTOR)
    return rotor, model.compute_response_map(rotor)


@pytest.fixture(scope="module")
def report_and_commands():
    """The report's files by name, and the JSON that ``blower-model campbell`` (the command line the
    report prints) and ``blower-model stability --json`` print, run as a user would while the report
    is written (both are the slow part: the wall time is the longer of the two, not the sum)."""
    rotor = model.load_rotor(ROTOR)
    commands = {"campbell": shlex.split(campbell_command(rotor)),
                "stability": ["blower-model", "stability", str(ROTOR), "--json"]}
    procs = {k: subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
             for k, argv in commands.items()}
    try:
        paths = reference_report()
        printed = {}
        for name, proc in procs.items():
            out, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, err
            printed[name] = json.loads(out)
    finally:
        for proc in procs.values():
            proc.kill()
    return {p.name: p for p in paths}, printed, commands


@pytest.fixture(scope="module")
def report_md(report_and_commands):
    files = report_and_commands[0]
    assert list(files) == ["rotor.png", "bode.png", "modes.png", "campbell.png", "stability.png", "orbits.png",
                           "campbell.json", "stability.json", "report.md"]
    return files["report.md"].read_text()


def _sm_rows(text: str) -> list[list[str]]:
    header = next(line for line in text.splitlines() if line.startswith("| critical | Nc [rpm]"))
    lines = text.splitlines()
    start = lines.index(header) + 2
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def test_report_md_has_the_api684_separation_margin_table(reference, report_md):
    rotor, rmap = reference
    rows = _sm_rows(report_md)
    assert len(rows) == rmap.critical_speeds_rpm.size == 2
    op = rotor.working_speed_rpm
    for row, nc, af, (n1, n2) in zip(rows, rmap.critical_speeds_rpm, rmap.amplification_factors,
                                     rmap.half_power_speeds_rpm):
        # independently: the critical is below 6000 rpm, so its margin is 100 (N - Nc) / N >= SM_below
        below = required_separation_margin_pct(af, critical_below_operating=True)
        above = required_separation_margin_pct(af, critical_below_operating=False)
        margin = 100 * (op - nc) / op
        low, high = separation_band_rpm(nc, af)
        assert float(row[1]) == pytest.approx(nc, abs=0.05)
        assert row[2] == f"{n1:.1f} / {n2:.1f}"
        assert float(row[3]) == pytest.approx(af, abs=0.005)
        assert float(row[4]) == pytest.approx(below, abs=0.05) and float(row[5]) == pytest.approx(above, abs=0.05)
        assert row[6] == "below N"
        assert float(row[7]) == pytest.approx(margin, abs=0.05)
        assert row[8] == f"{low:.0f}-{high:.0f}"
        assert row[9].startswith("pass" if margin >= below else "FAIL")
    # the reference rotor's numbers, as the README quotes them
    assert [r[8] for r in rows] == ["1734-2543", "3836-5715"]
    assert [r[9].split()[0] for r in rows] == ["pass", "pass"]


def test_separation_margin_check_agrees_with_the_band_on_both_sides():
    for nc, af, op in [(2165.0, 9.46, 6000.0), (4820.0, 14.2, 6000.0), (4820.0, 14.2, 4000.0),
                       (4820.0, 14.2, 5000.0), (7000.0, 3.0, 6000.0), (7000.0, 3.0, 5000.0), (3000.0, 2.0, 3000.0)]:
        m = separation_margin(nc, af, op)
        low, high = m.band_rpm
        assert m.passes == (not low < op < high), (nc, af, op)
        assert m.required_pct == required_separation_margin_pct(af, critical_below_operating=nc < op)


def test_report_md_embeds_the_rotor_sketch_and_prints_the_torsional_mode(report_md):
    assert "![Rotor](rotor.png)" in report_md and "![Bode](bode.png)" in report_md
    first = re.search(r"Torsional natural frequencies.*?: (\d+) cpm", report_md)
    assert first and 4520 <= int(first.group(1)) <= 4545, "the FE torsion model's first mode, not 4700"


def test_report_has_the_gyroscopic_and_speed_dependent_rows(report_md):
    assert "| with gyroscopic moments (J_d - J_p, synchronous forward whirl) | 2321.3, 4904.5 |" in report_md
    assert "| speed-dependent bearing coefficients (Eq. 8 film term follows the speed) |" in report_md
    assert "| k_r = 0 (point support) |" in report_md and "| k_r = 6.38e4 N m/rad (paper) |" in report_md


def test_bode_figure_shows_the_bands_half_power_points_operating_speed_and_sensors(reference):
    rotor, rmap = reference
    op = rotor.working_speed_rpm
    margins = [separation_margin(nc, af, op) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors)]
    fig = bode_figure(rmap, op, margins, "test")
    ax_a, ax_p = fig.axes
    for ax in (ax_a, ax_p):
        spans = sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax.patches if p.get_gid() == GID_BAND)
        expected = sorted(separation_band_rpm(nc, af) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors))
        np.testing.assert_allclose(spans, expected, rtol=1e-12)
        (line,) = [ln for ln in ax.lines if ln.get_gid() == GID_OPERATING]
        assert np.allclose(line.get_xdata(), op)
    points = [ln for ln in ax_a.lines if ln.get_gid() == GID_HALF_POWER]
    np.testing.assert_allclose([ln.get_xdata() for ln in points], rmap.half_power_speeds_rpm)
    legend = [t.get_text() for t in ax_a.get_legend().get_texts()]
    assert "operating speed 6000 rpm" in legend and "API 684 separation-margin band" in legend
    assert all(f"sensor {name}" in legend for name in rmap.sensor_names)
    texts = [t.get_text() for t in ax_a.texts]
    for m in margins:
        assert any(f"{m.critical_speed_rpm:.0f} rpm\nAF {m.amplification_factor:.1f}" in t for t in texts)
        assert f"SM {m.required_below_pct:.1f} %" in texts and f"SM {m.required_above_pct:.1f} %" in texts


# -- the two-plane part -----------------------------------------------------------------------------------

def api684_band(nc: float, af: float) -> tuple[float, float]:
    """standards.md "Critical speeds", written out again (not model.api684): the operating speeds N
    that violate the required margin. N > Nc needs 100 (N - Nc) / N >= SM_below, N < Nc needs
    100 (Nc - N) / N >= SM_above; no margin for AF < 2.5."""
    if af < 2.5:
        return nc, nc
    sm_below = min(16.0, 17.0 * (1 - 1 / (af - 1.5)))
    sm_above = min(26.0, 10.0 + 17.0 * (1 - 1 / (af - 1.5)))
    return nc / (1 + sm_above / 100), nc / (1 - sm_below / 100)


def test_report_has_the_two_plane_sections_and_their_data_are_the_commands(report_and_commands, report_md):
    files, printed, commands = report_and_commands
    for heading in ("## Campbell diagram", "## Stability screening (API 684 Level I)", "## Orbits at the operating speed"):
        assert heading + "\n" in report_md
    for image in ("![Campbell](campbell.png)", "![Stability](stability.png)", "![Orbits](orbits.png)"):
        assert image in report_md
    # the command line the report prints is the one that reproduces its data, exactly
    assert f"`{shlex.join(commands['campbell'])}`" in report_md
    assert json.loads(files["campbell.json"].read_text()) == printed["campbell"]
    assert json.loads(files["stability.json"].read_text()) == printed["stability"]
    # the tables print those numbers: crossings, onset, curve
    campbell, screening = printed["campbell"], printed["stability"]
    for whirl, crossings in campbell["crossings_rpm"].items():
        for nc in crossings:
            assert f"| {whirl} | {nc:.1f} | {100 * abs(6000 - nc) / 6000:.1f} |" in report_md
    assert f"| onset of instability q0 [N/m] | {screening['onset_cross_coupling_n_m']:.4g} |" in report_md
    rotor_onset = screening["rotor_onset"]
    assert (f"| the rotor loses stability (any of its lowest 6 modes) at q [N/m] | "
            f"{rotor_onset['cross_coupling_n_m']:.4g}: its forward mode at {rotor_onset['frequency_hz']:.4g} Hz |") in report_md
    for q, d, least in zip(screening["curve"]["cross_coupling_n_m"], screening["curve"]["log_decrement"],
                           screening["curve"]["least_log_decrement"]):
        assert f"| {q:.4g} | {d:+.4f} | {least:+.4f} |" in report_md
    # the reference rotor's numbers as the README quotes them (Campbell diagram, Stability screening)
    assert [round(v, 1) for v in campbell["crossings_rpm"]["forward"]] == [2165.0, 4820.1]
    assert round(screening["first_forward_mode"]["log_decrement"], 3) == 0.324
    assert f"{screening['onset_cross_coupling_n_m']:.3g}" == "3.63e+07"
    assert f"{rotor_onset['cross_coupling_n_m']:.3g}" == "6.3e+06" and round(rotor_onset["frequency_hz"], 1) == 80.3
    # the lower onset / 2 governs: the second forward mode's, 3.15e6 N/m (the first forward mode's
    # log decrement is 0.29 there, above 0.1)
    assert "| largest Q_A passing Level I [N/m] | 3.148e+06 |" in report_md


def test_campbell_figure_draws_the_command_json_the_1x_line_the_operating_speed_and_the_api684_bands(
        reference, report_and_commands):
    rotor, rmap = reference
    campbell = report_and_commands[1]["campbell"]
    op = rotor.working_speed_rpm
    margins = [separation_margin(nc, af, op) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors)]
    (ax,) = campbell_figure(campbell, op, margins, "test").axes
    speed = np.array(campbell["speed_rpm"])
    modes = [ln for ln in ax.lines if ln.get_gid() == GID_MODE]
    assert len(modes) == len(campbell["modes"]) == 8
    for line, mode in zip(modes, campbell["modes"]):
        np.testing.assert_array_equal(line.get_xdata(), speed)
        np.testing.assert_array_equal(line.get_ydata(), np.array(mode["frequency_hz"], dtype=float))
    (one_x,) = [ln for ln in ax.lines if ln.get_gid() == GID_1X]
    np.testing.assert_allclose(one_x.get_ydata(), speed / 60.0, rtol=1e-15)
    crossings = sorted(x for ln in ax.lines if ln.get_gid() == GID_CROSSING for x in ln.get_xdata())
    assert crossings == sorted(v for vals in campbell["crossings_rpm"].values() for v in vals)
    (line,) = [ln for ln in ax.lines if ln.get_gid() == GID_OPERATING]
    assert np.allclose(line.get_xdata(), op)
    # the bands' edges: API 684's formula from the response map's AF (1e-12: the same arithmetic)
    spans = sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax.patches if p.get_gid() == GID_BAND)
    expected = sorted(api684_band(nc, af) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors))
    np.testing.assert_allclose(spans, expected, rtol=1e-12)
    assert [round(v) for band in spans for v in band] == [1734, 2543, 3836, 5715]   # the table's bands


def test_stability_figure_draws_the_command_json_and_the_level1_limits(report_and_commands):
    screening = report_and_commands[1]["stability"]
    q, delta, least, onset, rotor_onset = (
        screening["curve"]["cross_coupling_n_m"], screening["curve"]["log_decrement"],
        screening["curve"]["least_log_decrement"], screening["onset_cross_coupling_n_m"],
        screening["rotor_onset"]["cross_coupling_n_m"])
    assert governing_onset_n_m(screening) == rotor_onset < onset
    limit = level1_limit(q, delta, rotor_onset)
    (ax,) = stability_figure(screening, limit).axes
    for gid, values in ((GID_LOG_DECREMENT, delta), (GID_LEAST_STABLE, least)):
        (curve,) = [ln for ln in ax.lines if ln.get_gid() == gid]
        np.testing.assert_array_equal(curve.get_xdata(), q)
        np.testing.assert_array_equal(curve.get_ydata(), values)
    (level,) = [ln for ln in ax.lines if ln.get_gid() == GID_LEVEL1]
    assert np.all(np.asarray(level.get_ydata()) == 0.1)
    assert (sorted(float(ln.get_xdata()[0]) for ln in ax.lines if ln.get_gid() == GID_ONSET)
            == [rotor_onset / 2, rotor_onset, onset])
    # the curve runs to 2 q0 in steps of q0 / 4, with the rotor's onset and its half added: each
    # onset and half-onset is a point of it, and each curve is zero at its own onset
    np.testing.assert_allclose(q, np.unique(np.r_[np.linspace(0, 2 * onset, 9), rotor_onset, rotor_onset / 2]), rtol=1e-15)
    assert abs(delta[q.index(onset)]) < 1e-6                      # brentq's 1e-6 relative
    assert abs(least[q.index(rotor_onset)]) < 1e-6


def test_level1_limit_on_linear_curves():
    # log decrement d0 (1 - q / q0): the 0.1 crossing is q0 (1 - 0.1 / d0), exact for linear interpolation
    q0 = 4.0e7
    q = np.linspace(0, 2 * q0, 9)
    for d0, governs in ((0.4, "ratio"), (0.15, "decrement")):
        limit = level1_limit(q, d0 * (1 - q / q0), q0)
        assert limit.ratio_limit_n_m == q0 / 2
        np.testing.assert_allclose(limit.decrement_limit_n_m, q0 * (1 - 0.1 / d0), rtol=1e-12)
        assert limit.largest_n_m == (q0 / 2 if governs == "ratio" else limit.decrement_limit_n_m)
    assert level1_limit(q, 0.05 * (1 - q / q0), q0).largest_n_m == 0.0          # below 0.1 already at q = 0
    stable = level1_limit(q, np.full(9, 0.3), None)                            # no onset, never below 0.1
    assert stable.ratio_limit_n_m is None and stable.decrement_limit_n_m is None and stable.largest_n_m is None


def test_orbits_of_the_isotropic_reference_rotor_are_the_single_plane_response(reference, report_md):
    # isotropic supports: every orbit is a forward circle whose radius is the single-plane TMM's
    # displacement amplitude (an independent code path, model.response); README "Two-plane
    # reference model": the two models agree to 1e-9 on this rotor
    rotor, _ = reference
    op = rotor.working_speed_rpm
    rows, orbits = orbit_rows(rotor, lateral_tmm.two_plane_rotor(rotor), op)
    single = np.abs(sensor_displacements(rotor, [op], rotor.stations.unbalance_kg_m)).ravel()
    by_name = {name: r for r in rows for name in r["names"]}
    for s, amplitude in zip(rotor.sensors, single):
        row = by_name[f"sensor {s.name}"]
        np.testing.assert_allclose([row["major_m"], row["minor_m"]], amplitude, rtol=1e-9)
        assert row["whirl"] == "forward"
        np.testing.assert_allclose(row["readings"][0][1], amplitude * (op * np.pi / 30) ** 2, rtol=1e-9)  # m/s^2
    assert np.all(orbits.whirl == "forward")
    assert [r["names"] for r in rows] == [["sensor NDE-accel", "bearing NDE"], ["sensor DE-accel", "bearing DE"],
                                          ["disk impeller"], ["disk pulley"]]
    for r in rows:
        assert (f"| {' / '.join(r['names'])} | {r['position_m']:.3f} | {r['major_m'] * 1e6:.3f} | "
                f"{r['minor_m'] * 1e6:.3f} | circle | forward |") in report_md
