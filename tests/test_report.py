"""The model report (``model.report``): the API 684 separation margins in ``report.md`` and on
``bode.png``, the embedded rotor sketch, the torsional information, and one report for
``blower-model report`` and the demo."""

from __future__ import annotations

import re

import numpy as np
import pytest

import model
from model.api684 import required_separation_margin_pct, separation_band_rpm, separation_margin
from model.report import write_rotor_report
from model.report_figures import GID_BAND, GID_HALF_POWER, GID_OPERATING, bode_figure
from rotor_helpers import ROTORS

ROTOR = ROTORS / "air_blower.toml"


@pytest.fixture(scope="module")
def reference():
    rotor = model.load_rotor(ROTOR)
    return rotor, model.compute_response_map(rotor)


@pytest.fixture(scope="module")
def report_md(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    paths = write_rotor_report(ROTOR, out)
    assert [p.name for p in paths] == ["rotor.png", "bode.png", "modes.png", "report.md"]
    return paths[-1].read_text()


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
