"""``[rules.severity_zone] category`` and ``support`` choose the ISO 14694 limits (standards.md
"Fan vibration limits"); the rule uses what they choose."""

from __future__ import annotations

import subprocess
import sys

import pytest

from monitor.config import ConfigError, MonitorConfig, default_config_path, load_config
from monitor.rules.severity_zone import SeverityZone

# standards.md "Fan vibration limits", typed here from the table, not imported from monitor.config
STANDARD = {("BV-2", "rigid"): (5.6, 9.0, None), ("BV-2", "flexible"): (9.0, 14.0, None),
            ("BV-3", "rigid"): (4.5, 7.1, 9.0), ("BV-3", "flexible"): (6.3, 11.8, 12.5),
            ("BV-4", "rigid"): (2.8, 4.5, 7.1), ("BV-4", "flexible"): (4.5, 7.1, 11.2)}


def shipped_with(**zone) -> MonitorConfig:
    return load_config(default_config_path()).with_overrides(rules={"severity_zone": zone})


@pytest.mark.parametrize("category, support", [k for k, v in STANDARD.items() if v[2] is not None])
def test_a_category_gives_the_standards_limits_and_the_rule_uses_them(category, support):
    cfg = shipped_with(category=category, support=support)
    assert cfg.rules.severity_zone.limits_mm_s == STANDARD[category, support]
    rule = SeverityZone("a", ["s"], cfg.rules.severity_zone, hold_ns=0)
    assert rule.limits == list(STANDARD[category, support])
    assert rule.category == f"{category} {support}"


def test_bv4_in_a_file_changes_the_limits(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(default_config_path().read_text().replace('category = "BV-3"', 'category = "BV-4"'))
    assert load_config(path).rules.severity_zone.limits_mm_s == (2.8, 4.5, 7.1)
    assert MonitorConfig().rules.severity_zone.limits_mm_s == (4.5, 7.1, 9.0)


def test_bv2_needs_its_shutdown_limit_from_history():
    with pytest.raises(ConfigError, match="BV-2 rigid has no shutdown limit.*give shutdown.limit_mm_s"):
        shipped_with(category="BV-2")
    cfg = shipped_with(category="BV-2", shutdown={"limit_mm_s": 11.0})
    assert cfg.rules.severity_zone.limits_mm_s == (5.6, 9.0, 11.0)
    assert "shutdown limit set" in cfg.rules.severity_zone.label


@pytest.mark.parametrize("category", ["BV-1", "BV-5", "BV-3 rigid", "bv-3"])
def test_an_unknown_category_is_a_named_error(tmp_path, category):
    path = tmp_path / "m.toml"
    path.write_text(default_config_path().read_text().replace('category = "BV-3"', f'category = "{category}"'))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert str(path) in message and "rules.severity_zone.category" in message and repr(category) in message
    assert "BV-2, BV-3, BV-4" in message


def test_an_unknown_category_on_the_command_line_exits_2_in_one_line():
    r = subprocess.run([sys.executable, "-m", "monitor.cli", "run", "--set", "rules.severity_zone.category=BV-5"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "BV-5" in r.stderr and "rules.severity_zone.category" in r.stderr
