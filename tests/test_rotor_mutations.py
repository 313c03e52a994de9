"""Hostile rotor files (issue 8 section 3): strict types, physical and plausibility bounds, bounded work.

The property test mutates the reference rotor file: every variant is either a named
:class:`RotorFileError` (one line, naming the file) or a model whose critical speeds are finite and
whose response map builds in bounded time and size. ``ROTOR_MUTATION_EXAMPLES=400 pytest -s
tests/test_rotor_mutations.py`` runs a long campaign by hand and prints its tally.
"""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import model
from model.critical_speeds import MAX_SCAN_POINTS, critical_speeds_rpm
from model.errors import RotorFileError
from model.response import MAX_MAP_CRITICAL_SPEEDS, MAX_MAP_POINTS, compute_response_map
from model.rotor import MAX_STATIONS
from model.rotor_file import MAX_SPEED_RPM, MAX_TABLE_ENTRIES
from tests.rotor_helpers import ROTORS, rotor_dict, write_rotor

REFERENCE = rotor_dict("air_blower")
BIN = Path(sys.executable).parent
#: Generous wall bound per mutated file (load, criticals, map) on a shared two-core machine; the
#: slowest variant seen by hand is written in the README's limits.
WALL_BOUND_S = 20.0
#: Most speeds a map may hold: the capped uniform grid plus 201 band points per critical.
MAX_MAP_SIZE = MAX_MAP_POINTS + 201 * MAX_MAP_CRITICAL_SPEEDS
EXAMPLES = int(os.environ.get("ROTOR_MUTATION_EXAMPLES", "60"))

HOSTILE_VALUES = [
    True, False, "yes", "0.1", "", 0, 0.0, -1.0, -1e-3, 1, 2, 1e308, -1e308, 1e-300, math.nan, math.inf, -math.inf,
    2**62, 1e9, 1e6, 3e5, 0.5, 10.0, 200, 201, 5000, [0.0, 1e9], [0.0, 1e6], [0.0, 3e5], [1e9, 0.0], [], [0.0], ["a", "b"],
]
#: Optional keys the reference file does not set, per table (plus typos): mutations may add them.
OPTIONAL_KEYS = {
    "rotor": ["gyroscopic", "speed_dependent_bearings", "spead_range_rpm"],
    "segment": ["inner_diameter", "elements", "material", "lenght"],
    "disk": ["damping", "polar_inertia"],
    "bearing": ["radial_stiffness", "bending_stiffness", "damping", "radial_load", "support_stiffness", "support_mass",
                "roller_count", "roller_length_m", "youngs_modulus_pa", "viscosity_pa_s", "model"],
    "sensor": ["location", "quantity"],
    "unbalance": ["position", "phase_deg"],
}


def _paths(data: dict) -> list[tuple]:
    out = [("rotor", None, k) for k in list(data["rotor"]) + OPTIONAL_KEYS["rotor"]]
    for table, entries in data.items():
        if isinstance(entries, list):
            for i, entry in enumerate(entries):
                out += [(table, i, k) for k in sorted(set(entry) | set(OPTIONAL_KEYS.get(table, [])))]
    return out


PATHS = _paths(REFERENCE)
ARRAY_TABLES = [t for t, v in REFERENCE.items() if isinstance(v, list)]

mutation = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(PATHS), st.sampled_from(HOSTILE_VALUES)),
    st.tuples(st.just("delete"), st.sampled_from(PATHS), st.none()),
    st.tuples(st.just("duplicate"), st.sampled_from(ARRAY_TABLES), st.integers(0, 4)),
    st.tuples(st.just("drop"), st.sampled_from(ARRAY_TABLES), st.integers(0, 4)),
    st.tuples(st.just("material"), st.sampled_from(["youngs_modulus", "density", "poisson_ratio", "massless"]),
              st.sampled_from(HOSTILE_VALUES)),
)


def apply(data: dict, change) -> None:
    kind, where, value = change
    if kind in ("set", "delete"):
        table, index, key = where
        entries = data.get(table)
        entry = entries if index is None else (entries[index] if isinstance(entries, list) and index < len(entries) else None)
        if not isinstance(entry, dict):
            return
        if kind == "set":
            entry[key] = copy.deepcopy(value)
        else:
            entry.pop(key, None)
    elif kind in ("duplicate", "drop"):
        entries = data.get(where, [])
        if entries:
            i = value % len(entries)
            if kind == "duplicate":
                entries.append(copy.deepcopy(entries[i]))  # same name twice
            else:
                entries.pop(i)
    else:  # a material of the shaft's first segment with one hostile property
        mat = {"name": "hostile", "youngs_modulus": 2.06e11, "density": 7850.0, where: copy.deepcopy(value)}
        data.setdefault("material", []).append(mat)
        data["segment"][0]["material"] = "hostile"


def check_variant(path: Path) -> str:
    """``"error"`` for a named error, ``"valid"`` for a model that passed every bound; asserts either."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy overflow warning is a defect, not a side note
        try:
            rotor = model.load_rotor(path)
            criticals = critical_speeds_rpm(rotor)
            rmap = compute_response_map(rotor)
        except RotorFileError as exc:
            message = str(exc)
            assert message.startswith(str(path)), message
            assert "\n" not in message, message
            assert "[" in message, f"no table named: {message!r}"
            assert time.perf_counter() - t0 < WALL_BOUND_S
            return "error"
    elapsed = time.perf_counter() - t0
    assert elapsed < WALL_BOUND_S, f"{path}: {elapsed:.1f} s"
    lo, hi = rotor.speed_range_rpm
    assert hi <= MAX_SPEED_RPM
    assert rotor.stations.n_stations <= MAX_STATIONS
    assert np.all(np.isfinite(criticals)) and np.all((criticals >= lo) & (criticals <= hi))
    assert np.all(np.diff(criticals) > 0)
    assert rmap.speed_rpm.size <= MAX_MAP_SIZE
    assert np.all(np.isfinite(rmap.displacement_m)) and np.all(np.isfinite(rmap.critical_speeds_rpm))
    return "valid"


TALLY = {"error": 0, "valid": 0, "max_s": 0.0}


@settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 60,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(mutation, min_size=1, max_size=3))
def test_mutated_reference_rotor_is_a_named_error_or_a_bounded_finite_model(changes):
    data = copy.deepcopy(REFERENCE)
    for change in changes:
        apply(data, change)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_rotor(Path(tmp), data, "mutated.toml")
        t0 = time.perf_counter()
        outcome = check_variant(path)
        TALLY[outcome] += 1
        TALLY["max_s"] = max(TALLY["max_s"], time.perf_counter() - t0)


def test_zz_mutation_tally_printed():
    # run after the property (file order): with -s it prints the campaign's numbers
    print(f"\nrotor mutations: {TALLY['error']} named errors, {TALLY['valid']} valid models, "
          f"slowest {TALLY['max_s']:.2f} s")
    assert TALLY["error"] + TALLY["valid"] > 0


# -- the defects the issue found, one by one -------------------------------------------------------

def _variant(tmp_path, change) -> Path:
    data = copy.deepcopy(REFERENCE)
    change(data)
    return write_rotor(tmp_path, data, "variant.toml")


def _error(tmp_path, change) -> str:
    path = _variant(tmp_path, change)
    with pytest.raises(RotorFileError) as info:
        model.compute_response_map(model.load_rotor(path))
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    return message


NAMED_ERRORS = [
    ("length true", lambda d: d["segment"][0].update(length=True), ["[[segment]] #1", "'length' = True", "boolean is not a number"]),
    ("gyroscopic yes", lambda d: d["rotor"].update(gyroscopic="yes"), ["[rotor]", "'gyroscopic' = 'yes'", "not a boolean"]),
    ("elements float", lambda d: d["segment"][0].update(elements=4.0), ["[[segment]] #1", "'elements' = 4.0"]),
    ("name number", lambda d: d["disk"][0].update(name=7), ["[[disk]] #1", "'name' = 7"]),
    ("density 0", lambda d: (d.setdefault("material", []).append({"name": "s", "youngs_modulus": 2e11, "density": 0}),
                             d["segment"][0].update(material="s")), ["[[material]] #1 ('s')", "'density' = 0", "massless = true"]),
    ("massless with density", lambda d: (d.setdefault("material", []).append(
        {"name": "s", "youngs_modulus": 2e11, "density": 7850.0, "massless": True}), d["segment"][0].update(material="s")),
     ["'density' = 7850.0", "'massless' = true"]),
    ("poisson 0.5", lambda d: (d.setdefault("material", []).append(
        {"name": "s", "youngs_modulus": 2e11, "density": 7850.0, "poisson_ratio": 0.5}), d["segment"][0].update(material="s")),
     ["[[material]] #1 ('s')", "'poisson_ratio' = 0.5"]),
    ("coefficients and model", lambda d: d["bearing"][0].update(radial_stiffness=1e9),
     ["[[bearing]] #1 ('NDE')", "'radial_stiffness' = 1000000000.0", "'model' = 'tapered-roller'", "not both"]),
    ("damping and model", lambda d: d["bearing"][1].update(damping=500.0), ["[[bearing]] #2 ('DE')", "'damping'", "'model'"]),
    ("length 1e308", lambda d: d["segment"][0].update(length=1e308), ["[[segment]] #1", "'length' = 1e+308", "Limits of a rotor file"]),
    ("outer 1e308", lambda d: d["segment"][1].update(outer_diameter=1e308), ["[[segment]] #2", "'outer_diameter' = 1e+308"]),
    ("outer 1e-300", lambda d: d["segment"][1].update(outer_diameter=1e-300), ["[[segment]] #2", "'outer_diameter' = 1e-300"]),
    ("wall 1e-12", lambda d: d["segment"][1].update(inner_diameter=0.13 - 1e-12), ["[[segment]] #2", "wall thinner"]),
    ("shaft 101 m", lambda d: d["segment"][4].update(length=99.0), ["[[segment]]", "'length'", "longer than the 100 m"]),
    ("range 1e9", lambda d: d["rotor"].update(speed_range_rpm=[0, 1e9]), ["[rotor] key 'speed_range_rpm'[1] = 1000000000.0"]),
    ("range 1e6", lambda d: d["rotor"].update(speed_range_rpm=[0, 1e6]), ["'speed_range_rpm'[1] = 1000000.0", "300000"]),
    ("range 1 rpm", lambda d: d["rotor"].update(speed_range_rpm=[5999.5, 6000.5]), ["'speed_range_rpm'", "narrower"]),
    ("unbalance 1e308", lambda d: d["unbalance"][0].update(magnitude=1e308), ["[[unbalance]] #1", "'magnitude' = 1e+308"]),
    ("radial load 1e308", lambda d: d["bearing"][0].update(radial_load=1e308), ["[[bearing]] #1 ('NDE')", "'radial_load'"]),
    ("geometry 1e308", lambda d: d["bearing"][0].update(youngs_modulus_pa=1e308), ["[[bearing]] #1 ('NDE')", "'youngs_modulus_pa' = 1e+308"]),
    ("elements 100001", lambda d: d["segment"][0].update(elements=100_001), ["[[segment]] #1", "'elements' = 100001"]),
    ("elements shorter than the merge tolerance", lambda d: d["segment"][1].update(elements=1000),
     ["[[segment]] #2 key 'elements' = 1000", "0.587 mm", "at most 586"]),
    ("one segment of 2000 elements", lambda d: d["segment"][1].update(length=5.0, elements=2000),
     ["[[segment]] key 'elements'", f"more than {MAX_STATIONS}"]),
    ("mesh of 2100 stations", lambda d: [s.update(length=5.0, elements=420) for s in d["segment"]],
     ["[[segment]] key 'elements'", f"more than {MAX_STATIONS}"]),
    ("101 sensors", lambda d: d.update(sensor=[{"name": f"s{i}", "position": 0.01 * i} for i in range(MAX_TABLE_ENTRIES + 1)]),
     ["[[sensor]]", "at most 100"]),
]


@pytest.mark.parametrize("label, change, fragments", NAMED_ERRORS, ids=[c[0] for c in NAMED_ERRORS])
def test_hostile_value_is_a_named_error(tmp_path, label, change, fragments):
    message = _error(tmp_path, change)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_integers_still_read_as_floats_and_the_massless_idealisation_is_kept(tmp_path):
    # TOML `length = 1` is 1.0 m (strict types refuse bools, not ints); the Jeffcott file says massless = true
    rotor = model.load_rotor(_variant(tmp_path, lambda d: d["segment"][0].update(length=1)))
    assert rotor.shaft_length_m == pytest.approx(2.681, abs=1e-12)
    jeffcott = model.load_rotor(ROTORS / "jeffcott.toml")
    assert jeffcott.shaft_mass_kg == 0.0


def test_rotor_without_sensors_gives_critical_speeds_and_an_empty_map(tmp_path):
    # found by the property test: no [[sensor]] made the map a numpy reshape ValueError
    rotor = model.load_rotor(_variant(tmp_path, lambda d: d.pop("sensor")))
    rmap = compute_response_map(rotor)
    assert rmap.sensor_names == () and rmap.displacement_m.shape == (0, rmap.speed_rpm.size)
    assert [round(float(v), 1) for v in rmap.critical_speeds_rpm] == [2165.0, 4820.1]


def test_reference_physics_unchanged():
    rpm = model.critical_speeds_rpm(model.load_rotor(ROTORS / "air_blower.toml"))
    assert [round(float(v), 1) for v in rpm] == [2165.0, 4820.1]


def test_speed_range_at_the_limit_gives_a_capped_map_in_bounded_time(tmp_path):
    # before the caps [0, 1e6] took 44 s and 1.2 GB (1 rpm grid, 5 rpm scan); the top of the range
    # is now MAX_SPEED_RPM, and the grids do not grow with the range beyond their caps
    rotor = model.load_rotor(_variant(tmp_path, lambda d: d["rotor"].update(speed_range_rpm=[0.0, MAX_SPEED_RPM])))
    t0 = time.perf_counter()
    rmap = compute_response_map(rotor)
    assert time.perf_counter() - t0 < WALL_BOUND_S
    assert MAX_MAP_POINTS <= rmap.speed_rpm.size <= MAX_MAP_POINTS + 201 * rmap.critical_speeds_rpm.size
    assert np.all(np.isfinite(rmap.displacement_m))
    # the criticals found on the coarser scan are the reference ones below 8000 rpm
    np.testing.assert_allclose(rmap.critical_speeds_rpm[:2], critical_speeds_rpm(model.load_rotor(ROTORS / "air_blower.toml")),
                               rtol=1e-9)


def test_critical_speed_scan_does_not_grow_with_the_range():
    # an API caller's range is not bounded by a file: the scan's step scales instead (before: 6e6
    # scan points for this range, about a minute and gigabytes); so far above the reference's
    # criticals the determinant's sign is round-off, which is said as a named error
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    t0 = time.perf_counter()
    with pytest.raises(RotorFileError, match=r"air_blower.toml: speeds 0 to 3e\+07 rpm: the frequency determinant"):
        critical_speeds_rpm(rotor, (0.0, 3.0e7))
    assert time.perf_counter() - t0 < 10.0
    assert MAX_SCAN_POINTS <= 20_001


def test_too_many_criticals_for_a_map_is_a_named_error(tmp_path):
    # a long slender shaft: dozens of lateral criticals below 300 000 rpm
    def slender(d):
        d["rotor"]["speed_range_rpm"] = [0.0, MAX_SPEED_RPM]
        for s in d["segment"]:
            s["outer_diameter"] = 0.02
            s["elements"] = 40
    t0 = time.perf_counter()
    message = _error(tmp_path, slender)
    # its 21 true criticals (the plain product's round-off once gave 8357 sign changes, refused as
    # more than MAX_CRITICAL_SPEEDS; the Riccati function finds the modes themselves)
    assert "[rotor] key 'speed_range_rpm'" in message and f"more than the {MAX_MAP_CRITICAL_SPEEDS} a response map measures" in message
    assert time.perf_counter() - t0 < WALL_BOUND_S  # before: 8357 brackets refined, 3 minutes


def test_more_criticals_than_a_map_measures_is_a_named_error(tmp_path):
    # 17 extra disks: 22 genuine lateral criticals below 300 000 rpm, under the scan's limit
    def many_disks(d):
        d["rotor"]["speed_range_rpm"] = [0.0, MAX_SPEED_RPM]
        d["disk"] += [{"name": f"d{i}", "position": 0.05 + 0.1 * i, "mass": 20.0, "diametral_inertia": 0.1} for i in range(17)]
        for s in d["segment"]:
            s["elements"] = 6
    message = _error(tmp_path, many_disks)
    assert "[rotor] key 'speed_range_rpm'" in message and f"more than the {MAX_MAP_CRITICAL_SPEEDS} a response map measures" in message


def test_overflow_inside_the_bounds_is_a_named_error():
    # bounds hold value by value; a combination that still leaves floating point is said, not
    # returned as NaN or as no critical speeds (the 1e-300 diameter case before the bounds)
    from dataclasses import replace

    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    weak = replace(rotor, stations=replace(rotor.stations, field_ei_n_m2=rotor.stations.field_ei_n_m2 * 1e-300))
    with pytest.raises(RotorFileError, match=r"air_blower.toml: .* overflows floating point"):
        critical_speeds_rpm(weak)
    with pytest.raises(RotorFileError, match="overflows floating point"):
        compute_response_map(weak)


def test_response_blocks_give_the_same_map_as_one_block():
    # the memory bound (speed blocks of RESPONSE_BLOCK_STATION_SPEEDS / n_stations) must not change a
    # number: a map over several blocks equals one unblocked transfer-matrix solve
    from model.response import RESPONSE_BLOCK_STATION_SPEEDS
    from model.tmm import unbalance_response

    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    speeds = np.linspace(100.0, 8000.0, 2 * RESPONSE_BLOCK_STATION_SPEEDS // rotor.stations.n_stations + 7)
    rmap = compute_response_map(rotor, speeds)
    y, _ = unbalance_response(rotor.stations, model.rpm_to_rad_s(speeds))
    assert np.array_equal(rmap.displacement_m, y[[s.station for s in rotor.sensors]])


# -- through the console scripts -------------------------------------------------------------------

CLI_BAD = {
    "length-true": lambda d: d["segment"][0].update(length=True),
    "gyroscopic-yes": lambda d: d["rotor"].update(gyroscopic="yes"),
    "length-1e308": lambda d: d["segment"][0].update(length=1e308),
    "range-1e9": lambda d: d["rotor"].update(speed_range_rpm=[0, 1e9]),
    "coefficients-and-model": lambda d: d["bearing"][0].update(bending_stiffness=6.38e4),
}


def test_console_scripts_on_mutated_files(tmp_path):
    runs = {}
    for name, change in CLI_BAD.items():
        data = copy.deepcopy(REFERENCE)
        change(data)
        path = write_rotor(tmp_path, data, f"{name}.toml")
        runs[name] = (path, [str(BIN / "blower-model"), "critical-speeds", str(path), "--json"])
    path = write_rotor(tmp_path, copy.deepcopy(REFERENCE), "reference.toml")
    runs["monitor-length-1e308"] = (runs["length-1e308"][0], [str(BIN / "blower-monitor"), "run", "--rotor", str(runs["length-1e308"][0])])
    runs["map-speeds-1e9"] = (path, [str(BIN / "blower-model"), "map", str(path), "--json", "--speeds", "0:1e9:1"])
    runs["valid"] = (path, [str(BIN / "blower-model"), "critical-speeds", str(path), "--json"])
    procs = {name: subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for name, (_, cmd) in runs.items()}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=60)
        if name == "valid":
            assert proc.returncode == 0, err
            assert [round(v, 1) for v in json.loads(out)["critical_speeds_rpm"]] == [2165.0, 4820.1]
            continue
        assert proc.returncode == 2, (name, err)
        assert "Traceback" not in err, (name, err)
        if name == "map-speeds-1e9":  # argparse's usage line, then the error
            assert "--speeds '0:1e9:1' gives 1000000001 speeds; at most" in err.strip().splitlines()[-1], err
        else:
            assert len(err.strip().splitlines()) == 1 and str(runs[name][0]) in err, (name, err)
