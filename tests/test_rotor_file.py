"""Bad rotor files: every error names the file, the table and index, the key and the value."""

import copy
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import model
from model.errors import RotorFileError
from tests.rotor_helpers import ROTORS, rotor_dict
from tests.rotor_helpers import write_rotor as write


def mutate(fn):
    d = copy.deepcopy(rotor_dict("air_blower"))
    fn(d)
    return d


CASES = [
    ("unknown key", lambda d: d["segment"][1].update(lenght=0.2), ["[[segment]] #2", "'lenght'", "0.2", "unknown key"]),
    ("bearing typo", lambda d: d["bearing"][0].update(radial_stifness=1e9), ["[[bearing]] #1 ('NDE')", "radial_stifness"]),
    ("negative length", lambda d: d["segment"][0].update(length=-0.1), ["[[segment]] #1", "'length'", "-0.1"]),
    ("zero diameter", lambda d: d["segment"][2].update(outer_diameter=0.0), ["[[segment]] #3", "'outer_diameter'", "0.0"]),
    ("zero mass", lambda d: d["disk"][0].update(mass=0.0), ["[[disk]] #1 ('impeller')", "'mass'", "0.0"]),
    ("bore too big", lambda d: d["segment"][0].update(inner_diameter=0.09), ["[[segment]] #1", "inner_diameter 0.09", "outer_diameter 0.09"]),
    ("disk outside", lambda d: d["disk"][1].update(position=2.5), ["[[disk]] #2 ('pulley')", "'position' = 2.5", "outside the shaft"]),
    ("bearing outside", lambda d: d["bearing"][1].update(position=9.0), ["[[bearing]] #2 ('DE')", "9.0", "outside the shaft"]),
    ("sensor outside", lambda d: d["sensor"][0].update(position=3.0), ["[[sensor]] #1 ('NDE-accel')", "3.0", "outside"]),
    ("duplicate name", lambda d: d["disk"][1].update(name="impeller"), ["[[disk]] #2 ('impeller')", "duplicate name"]),
    ("unknown disk", lambda d: d["unbalance"][0].update(disk="impellor"), ["[[unbalance]] #1", "'disk' = 'impellor'", "no such disk"]),
    ("one support", lambda d: d.update(bearing=d["bearing"][:1]), ["[[bearing]]", "at least two supports"]),
    ("empty range", lambda d: d["rotor"].update(speed_range_rpm=[8000.0, 8000.0]), ["[rotor] key 'speed_range_rpm'", "empty"]),
    ("wrong type", lambda d: d["disk"][0].update(mass="heavy"), ["[[disk]] #1 ('impeller')", "'mass'", "'heavy'"]),
    ("unknown material", lambda d: d["segment"][0].update(material="unobtainium"), ["[[segment]] #1", "'unobtainium'", "unknown material"]),
    ("working speed outside", lambda d: d["rotor"].update(working_speed_rpm=9000.0), ["[rotor]", "'working_speed_rpm' = 9000.0"]),
]


@pytest.mark.parametrize("label, change, fragments", CASES, ids=[c[0] for c in CASES])
def test_bad_rotor_file_is_a_clear_error(tmp_path, label, change, fragments):
    path = write(tmp_path, mutate(change))
    with pytest.raises(RotorFileError) as info:
        model.load_rotor(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_missing_key_and_bad_toml(tmp_path):
    d = mutate(lambda d: d["disk"][0].pop("mass"))
    with pytest.raises(RotorFileError, match=r"\[\[disk\]\] #1 \('impeller'\) key 'mass': required key is missing"):
        model.load_rotor(write(tmp_path, d))
    broken = tmp_path / "broken.toml"
    broken.write_text("[rotor\nname = 1\n")
    with pytest.raises(RotorFileError, match="broken.toml: not valid TOML"):
        model.load_rotor(broken)
    with pytest.raises(RotorFileError, match="cannot read"):
        model.load_rotor(tmp_path / "absent.toml")


def test_written_reference_file_round_trips(tmp_path):
    # the test writer above reproduces the shipped file's model exactly: the cases test what they claim
    a = model.load_rotor(ROTORS / "air_blower.toml")
    b = model.load_rotor(write(tmp_path, rotor_dict("air_blower")))
    assert model.critical_speeds_rpm(a).tolist() == model.critical_speeds_rpm(b).tolist()


def test_mesh_has_stations_at_every_feature_and_conserves_mass():
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    d = rotor_dict("air_blower")
    x = rotor.stations.position_m.tolist()
    for table in ("disk", "bearing", "sensor"):
        for entry in d[table]:
            assert min(abs(p - entry["position"]) for p in x) < 1e-12
    import numpy as np

    area = [np.pi / 4 * s["outer_diameter"] ** 2 * s["length"] for s in d["segment"]]
    shaft = 7850.0 * sum(area)
    assert rotor.shaft_mass_kg == pytest.approx(shaft, rel=1e-12)
    assert rotor.total_mass_kg == pytest.approx(shaft + 264.45 + 158.97, rel=1e-12)


def test_bearing_loads_by_lever_rule_with_a_horizontal_belt_pull():
    import numpy as np

    from model.rotor import GRAVITY_M_S2

    d = rotor_dict("air_blower")
    rotor = model.load_rotor(ROTORS / "air_blower.toml")
    weight_share = {b.name: b.radial_load_n for b in rotor.bearings}
    # closed form: total weight W at its centre of gravity; the two reactions sum to W
    assert sum(weight_share.values()) == pytest.approx(rotor.total_mass_kg * GRAVITY_M_S2, rel=1e-12)
    pulley = next(x["position"] for x in d["disk"] if x["name"] == "pulley")
    xa, xb = sorted(b["position"] for b in d["bearing"])
    pull = 3000.0
    d["load"] = [{"name": "belt", "position": pulley, "force": pull, "direction_deg": 90.0}]
    from tests.rotor_helpers import build

    loaded = {b.name: b.radial_load_n for b in build(d).bearings}
    hb = pull * (pulley - xa) / (xb - xa)
    ha = pull - hb
    assert loaded["NDE"] == pytest.approx(np.hypot(weight_share["NDE"], ha), rel=1e-9)
    assert loaded["DE"] == pytest.approx(np.hypot(weight_share["DE"], hb), rel=1e-9)


# -- two-plane keys (issue 10): k_xx .. c_yx, support_*_x/_y ------------------------------------------

def _explicit(d, **keys):
    """Bearing #1 of the reference rotor as an explicit bearing with ``keys``."""
    d["bearing"][0] = {"name": "NDE", "position": 0.06, **keys}


TWO_PLANE_CASES = [
    ("k_xx with radial_stiffness", lambda d: _explicit(d, radial_stiffness=5e8, k_xx=5e8, k_yy=1e8),
     ["[[bearing]] #1 ('NDE')", "'k_xx' = 500000000.0", "'radial_stiffness'", "not both"]),
    ("k_xx alone", lambda d: _explicit(d, k_xx=5e8), ["[[bearing]] #1 ('NDE')", "'k_xx' = 500000000.0", "without key 'k_yy'"]),
    ("c_yy alone", lambda d: _explicit(d, k_xx=5e8, k_yy=1e8, c_yy=1e3), ["'c_yy' = 1000.0", "without key 'c_xx'"]),
    ("c_xx with damping", lambda d: _explicit(d, radial_stiffness=5e8, damping=1e3, c_xx=1e3, c_yy=1e3), ["'c_xx'", "'damping'", "not both"]),
    ("k_xy too large", lambda d: _explicit(d, radial_stiffness=5e8, k_xy=-1e17), ["[[bearing]] #1 ('NDE') key 'k_xy' = -1e+17", "Limits of a rotor file"]),
    ("negative k_yy", lambda d: _explicit(d, k_xx=5e8, k_yy=-1.0), ["key 'k_yy' = -1.0"]),
    ("negative c_xx", lambda d: _explicit(d, radial_stiffness=5e8, c_xx=-1.0, c_yy=1.0), ["key 'c_xx' = -1.0"]),
    ("support_stiffness_x alone", lambda d: _explicit(d, radial_stiffness=5e8, support_stiffness_x=2e8),
     ["'support_stiffness_x' = 200000000.0", "without key 'support_stiffness_y'"]),
    ("support_stiffness and _x", lambda d: _explicit(d, radial_stiffness=5e8, support_stiffness=2e8, support_stiffness_x=2e8, support_stiffness_y=5e7),
     ["'support_stiffness_x'", "'support_stiffness'", "not both"]),
    ("support_damping_x without pedestal", lambda d: _explicit(d, radial_stiffness=5e8, support_damping_x=1e3, support_damping_y=1e3),
     ["support_damping/support_mass need support_stiffness"]),
    ("tapered-roller k_xy as a string", lambda d: d["bearing"][1].update(k_xy="1e6"), ["[[bearing]] #2 ('DE') key 'k_xy' = '1e6'"]),
]


@pytest.mark.parametrize("label, change, fragments", TWO_PLANE_CASES, ids=[c[0] for c in TWO_PLANE_CASES])
def test_bad_two_plane_key_is_a_clear_error(tmp_path, label, change, fragments):
    test_bad_rotor_file_is_a_clear_error(tmp_path, label, change, fragments)


def test_isotropic_per_direction_keys_build_the_same_single_plane_model(tmp_path):
    # k_xx = k_yy (no coupling) and support_stiffness_x = _y are the isotropic rotor: StationArrays
    # and every single-plane result identical to the radial_stiffness / support_stiffness spelling
    plain = mutate(lambda d: _explicit(d, radial_stiffness=5e8, damping=800.0, support_stiffness=2e8, support_damping=50.0, support_mass=20.0))
    split = mutate(lambda d: _explicit(d, k_xx=5e8, k_yy=5e8, k_xy=0.0, c_xx=800.0, c_yy=800.0, support_stiffness_x=2e8,
                                       support_stiffness_y=2e8, support_damping_x=50.0, support_damping_y=50.0, support_mass=20.0))
    a, b = model.load_rotor(write(tmp_path, plain, "a.toml")), model.load_rotor(write(tmp_path, split, "b.toml"))
    for field in ("k_t_n_m", "c_n_s_m", "k_r_n_m_rad", "inertia_kg_m2"):
        assert getattr(a.stations, field).tolist() == getattr(b.stations, field).tolist()
    assert a.stations.pedestals.stiffness_n_m.tolist() == b.stations.pedestals.stiffness_n_m.tolist()
    assert model.critical_speeds_rpm(a).tolist() == model.critical_speeds_rpm(b).tolist()
    np.testing.assert_array_equal(a.lateral_supports.stiffness_n_m, b.lateral_supports.stiffness_n_m)


def test_lateral_supports_carry_the_per_direction_coefficients(tmp_path):
    d = mutate(lambda d: _explicit(d, k_xx=5e8, k_yy=1.25e8, k_xy=3e6, k_yx=-3e6, c_xx=1e3, c_yy=2e3, c_xy=5.0,
                                   support_stiffness_x=2e8, support_stiffness_y=5e7, support_mass=30.0))
    d["bearing"][1]["k_yy"] = 2.0e8  # a tapered-roller bearing: its computed k_t stays on k_xx, C on both
    rotor = model.load_rotor(write(tmp_path, d), two_plane=True)
    sup = rotor.lateral_supports
    np.testing.assert_array_equal(sup.stiffness_n_m[0], [[5e8, 3e6], [-3e6, 1.25e8]])
    np.testing.assert_array_equal(sup.damping_n_s_m[0], [[1e3, 5.0], [0.0, 2e3]])
    np.testing.assert_array_equal(sup.pedestal_stiffness_n_m[0], [2e8, 5e7])
    assert sup.pedestal_damping_n_s_m[0].tolist() == [0.0, 0.0] and sup.pedestal_mass_kg[0] == 30.0
    de = rotor.bearings[1]
    assert sup.stiffness_n_m[1].tolist() == [[de.radial_stiffness_n_m, 0.0], [0.0, 2.0e8]]
    assert sup.damping_n_s_m[1].tolist() == [[de.damping_n_s_m, 0.0], [0.0, de.damping_n_s_m]]
    assert sup.on_pedestal.tolist() == [True, False]
    positions = rotor.stations.position_m[sup.stations]
    assert positions.tolist() == [b.position_m for b in rotor.bearings]
    # the single-plane stations carry each bearing's mean of x and y (the tapered-roller one included),
    # so the two-plane FE accepts the rotor as built (review: it refused a lone k_yy on the DE bearing)
    np.testing.assert_allclose(rotor.stations.k_t_n_m[sup.stations], [(5e8 + 1.25e8) / 2, (de.radial_stiffness_n_m + 2e8) / 2])
    from model.fem_lateral import assemble_lateral
    assert assemble_lateral(rotor).stiffness.shape[0] > 0


SINGLE_PLANE_REFUSALS = [
    (dict(radial_stiffness=5e8, k_xy=1e6), "'k_xy' = 1000000.0"),
    (dict(k_xx=5e8, k_yy=1.25e8), "'k_yy' = 125000000.0"),
    (dict(radial_stiffness=5e8, c_xx=1e3, c_yy=2e3), "'c_yy' = 2000.0"),
    (dict(radial_stiffness=5e8, support_stiffness_x=2e8, support_stiffness_y=5e7), "'support_stiffness_y' = 50000000.0"),
]


@pytest.mark.parametrize("keys, fragment", SINGLE_PLANE_REFUSALS, ids=[f for _, f in SINGLE_PLANE_REFUSALS])
def test_single_plane_model_refuses_anisotropic_supports(tmp_path, keys, fragment):
    path = write(tmp_path, mutate(lambda d: _explicit(d, **keys)))
    with pytest.raises(RotorFileError) as info:
        model.load_rotor(path)
    message = str(info.value)
    for part in (str(path), "[[bearing]] #1 ('NDE')", fragment, "two-plane"):
        assert part in message, f"{part!r} not in {message!r}"
    assert model.load_rotor(path, two_plane=True).lateral_supports is not None


def test_single_plane_command_refuses_an_anisotropic_rotor_in_one_line(tmp_path):
    path = write(tmp_path, mutate(lambda d: _explicit(d, k_xx=5e8, k_yy=1.25e8)))
    script = Path(sys.executable).with_name("blower-model")
    argv = [str(script)] if script.exists() else [sys.executable, "-m", "model.cli"]
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    r = subprocess.run(argv + ["bearings", str(path), "--json"], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "'k_yy' = 125000000.0" in lines[0] and "two-plane" in lines[0], r.stderr
    assert r.stdout == ""
