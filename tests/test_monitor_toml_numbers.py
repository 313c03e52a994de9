"""The numbers monitor.toml's comments quote for the reference rotor are the model's (model.api684),
so that they cannot go stale again (the file once gave 4154..5737 rpm for a band of 3836..5715)."""

from __future__ import annotations

import re

import pytest

import model
from model.api684 import separation_band_rpm
from monitor.config import default_config_path
from rotor_helpers import ROTORS

TEXT = default_config_path().read_text()


@pytest.fixture(scope="module")
def rmap():
    return model.compute_response_map(model.load_rotor(ROTORS / "air_blower.toml"))


def test_quoted_bands_are_model_api684s(rmap):
    bands = [separation_band_rpm(nc, af) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors)]
    quoted = [(int(a), int(b)) for a, b in re.findall(r"(\d{4})\.\.(\d{4})", TEXT)]
    assert quoted, "monitor.toml quotes no band"
    expected = {(round(lo), round(hi)) for lo, hi in bands}
    assert set(quoted) <= expected, f"monitor.toml quotes {quoted}; model.api684 gives {sorted(expected)}"
    assert set(quoted) == expected  # both bands are quoted


def test_quoted_criticals_and_amplification_factors_are_the_models(rmap):
    header = re.search(r"criticals ~(\d+) and ~(\d+) rpm", TEXT)
    assert [int(v) for v in header.groups()] == [round(v) for v in rmap.critical_speeds_rpm]
    pairs = re.findall(r"Nc (\d+) rpm AF ([\d.]+)", TEXT)
    assert [(int(n), float(af)) for n, af in pairs] == [
        (round(nc), round(af, 1)) for nc, af in zip(rmap.critical_speeds_rpm, rmap.amplification_factors)]


def test_dwell_comment_passage_time_is_the_widest_bands(rmap):
    line = next(li for li in TEXT.splitlines() if li.startswith("dwell_s"))
    seconds, rate = (float(v) for v in re.search(r"takes (\d+) s at (\d+) rpm/s", line).groups())
    widest = max(hi - lo for lo, hi in (separation_band_rpm(nc, af) for nc, af in
                                        zip(rmap.critical_speeds_rpm, rmap.amplification_factors)))
    assert seconds == round(widest / rate)
    dwell = float(re.match(r"dwell_s\s*=\s*([\d.]+)", line).group(1))
    assert dwell > seconds  # a normal run-up passes the band before the dwell alert
