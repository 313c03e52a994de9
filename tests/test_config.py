"""Monitor configuration: the shipped monitor.toml, defaults from standards.md, clear errors."""

from __future__ import annotations

import tomllib

import pytest

from monitor.config import ConfigError, MonitorConfig, default_config_path, load_config


def test_shipped_config_loads_and_equals_the_defaults():
    assert load_config(default_config_path()) == MonitorConfig()


def test_shipped_config_sets_every_threshold_explicitly_with_a_source():
    """Every rule key appears in the file (no silent default) and each has a source comment."""
    text = default_config_path().read_text()
    data = tomllib.loads(text)
    # a level's limit_mm_s defaults to None, "the category's ISO 14694 limit": not a silent default
    defaults = MonitorConfig().rules.model_dump(exclude_none=True)
    rules = data["rules"]

    def keys(d, prefix=""):
        for k, v in d.items():
            yield from keys(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"]

    assert set(keys(rules)) == set(keys(defaults))
    for key in ("balance_grade_mm_s", "threshold_ratio", "dwell_s", "passage_setpoint_multiplier",
                "max_speed_rpm", "speed_timeout_s"):
        line = next(li for li in text.splitlines() if li.startswith(key))
        assert "standards.md" in line or "no standard" in line, line


def test_defaults_are_the_published_numbers():
    """standards.md "Fan vibration limits" (BV-3 rigid, G6.3) and "Alarm practice" (3-15 s delays)."""
    rules = MonitorConfig().rules
    zone = rules.severity_zone
    assert (zone.category, zone.support, zone.limits_mm_s) == ("BV-3", "rigid", (4.5, 7.1, 9.0))
    assert rules.excess_response.balance_grade_mm_s == 6.3
    for delay in (zone.startup.delay_s, zone.alarm.delay_s, zone.shutdown.delay_s, rules.excess_response.delay_s):
        assert delay in (3.0, 5.0, 10.0, 15.0)
    assert rules.critical_speed_proximity.passage_setpoint_multiplier in (2.0, 3.0)


def write(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, names", [
    ('prefix = 5\n', ["prefix", "5"]),
    ('[rules.excess_response]\nthreshold_ratio = "2"\n', ["rules.excess_response.threshold_ratio", "'2'"]),
    ('[rules.excess_response]\ndelay_s = true\n', ["rules.excess_response.delay_s", "True"]),
    ('[rules.excess_response]\ndelay_s = -1.0\n', ["rules.excess_response.delay_s", "-1.0"]),
    ('[rules.excess_respons]\ndelay_s = 1.0\n', ["unknown key", "rules.excess_respons"]),
    ('[rules.stale_data]\nspeed_timeout = 1.0\n', ["unknown key", "rules.stale_data.speed_timeout"]),
    ('[zenoh]\nmode = "server"\n', ["zenoh.mode", "'server'"]),
    ('[zenoh]\nconnect = "tcp/127.0.0.1:7447"\n', ["zenoh.connect"]),
    ('[rules.severity_zone.alarm]\nlimit_mm_s = 4.0\ndelay_s = 5.0\nhysteresis_mm_s = 0.5\n',
     ["rules.severity_zone", "alarm.limit_mm_s = 4.0", "startup.limit_mm_s = 4.5"]),
    ('[rules.severity_zone.alarm]\nlimit_mm_s = 8.0\n', ["missing key", "rules.severity_zone.alarm.delay_s"]),
    ('[rules.excess_response]\nthreshold_ratio = 1.0\nhysteresis_ratio = 1.0\n', ["hysteresis_ratio = 1.0"]),
    ('[ingest]\nqueue_size = 0\n', ["ingest.queue_size", "0"]),
])
def test_errors_name_file_key_and_value(tmp_path, text, names):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert str(path) in message
    for name in names:
        assert name in message


def test_unreadable_and_invalid_toml(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, "prefix = \n"))


def test_partial_file_keeps_other_defaults(tmp_path):
    cfg = load_config(write(tmp_path, 'prefix = "plant"\n[zenoh]\nconnect = ["tcp/127.0.0.1:7447"]\n'))
    assert cfg.prefix == "plant" and cfg.zenoh.connect == ("tcp/127.0.0.1:7447",)
    assert cfg.rules == MonitorConfig().rules


def test_with_overrides_merges_sections_and_validates():
    cfg = MonitorConfig().with_overrides(log_dir="/tmp/x", zenoh={"listen": ["tcp/127.0.0.1:1"]},
                                         rules={"stale_data": {"speed_timeout_s": 2.0}})
    assert cfg.log_dir == "/tmp/x" and cfg.zenoh.listen == ("tcp/127.0.0.1:1",)
    assert cfg.zenoh.mode is None       # unset: client when it only connects, else peer (zenoh_session)
    assert cfg.rules.stale_data.speed_timeout_s == 2.0 and cfg.rules.stale_data.vibration_timeout_s == 5.0
    with pytest.raises(ConfigError, match="rules.stale_data.speed_timeout_s"):
        MonitorConfig().with_overrides(rules={"stale_data": {"speed_timeout_s": 0.0}})


def test_config_is_frozen():
    with pytest.raises(Exception):
        MonitorConfig().prefix = "x"


def test_a_prefix_with_wildcards_is_refused_in_a_config_file(tmp_path):
    # a prefix "a/*" would subscribe to other plants' keys; found by the review of issue 8
    from monitor.config import ConfigError, load_config

    path = tmp_path / "monitor.toml"
    path.write_text('prefix = "a/*"\n')
    with pytest.raises(ConfigError, match=r"monitor.toml: key 'prefix' = 'a/\*'.*wildcards"):
        load_config(path)
