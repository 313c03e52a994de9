"""Bad rotor files: every error names the file, the table and index, the key and the value."""

import copy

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
