"""Monitor configuration: one frozen pydantic model, loaded from TOML (``monitor/monitor.toml``).

Every threshold default comes from ``shared/design/standards.md``; the comment beside each field
names the row. Values without a published source are marked ``no standard`` and say why they were
chosen. Durations are in seconds here (a person writes the file) and in ns inside the rules.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .keys import DEFAULT_PREFIX, prefix_problem
from .payloads import DEFAULT_MAX_FUTURE_NS, DEFAULT_MAX_PAYLOAD_BYTES, short_repr


class ConfigError(ValueError):
    """A configuration file that cannot be read or holds an invalid value (names file, key, value)."""


class _Section(BaseModel):
    # strict: a TOML string "5" or a boolean is not a number; TOML arrays become tuples below.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


PositiveS = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegativeS = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Locators = Annotated[tuple[str, ...], Field(strict=False)]


# -- I/O sections ---------------------------------------------------------------------------------
class ZenohConfig(_Section):
    """Zenoh session (``monitor.zenoh_session``): multicast scouting off, explicit endpoints.
    ``mode`` None: client when it only connects, peer when it listens."""

    mode: Literal["peer", "client", "router"] | None = None
    connect: Locators = ()  # e.g. ["tcp/127.0.0.1:7447"]
    listen: Locators = ()

    @model_validator(mode="after")
    def _locators(self):
        from .zenoh_session import check_locator   # the one locator check (imports zenoh: lazily)

        for e in self.connect:
            check_locator("connect", e)
        for e in self.listen:
            check_locator("listen", e, listen=True)
        return self


class IngestConfig(_Section):
    queue_size: int = Field(default=65536, gt=0)  # bounded hand-off queue; overflow is counted
    max_payload_bytes: int = Field(default=DEFAULT_MAX_PAYLOAD_BYTES, gt=0)
    max_future_s: NonNegativeS = DEFAULT_MAX_FUTURE_NS / 1e9


class McapConfig(_Section):
    enabled: bool = True
    rotate_bytes: int = Field(default=256 * 1024 * 1024, gt=0)  # start a new file past this size
    rotate_s: PositiveS = 3600.0                                # ... or past this age
    # ecosystem-notes.md (MCAP): a killed writer loses its unfinished chunk; flushing on a timer
    # bounds the loss in time. The issue allows about one second lost.
    flush_interval_s: PositiveS = 0.5


class RerunConfig(_Section):
    enabled: bool = True
    spawn_viewer: bool = False      # headless .rrd recording unless asked
    connect_url: str | None = None  # stream to a running viewer instead of spawning one

    @field_validator("connect_url")
    @classmethod
    def _grpc_url(cls, url: str | None) -> str | None:
        # Rerun 0.41's gRPC sink takes rerun://, rerun+http:// or rerun+https:// with the path /proxy;
        # checked here so a typo fails before the Zenoh session and the log files are opened
        if url is not None and not re.fullmatch(r"rerun(\+https?)?://[^/\s]+/proxy", url):
            raise ValueError(f"{url!r} is not a Rerun viewer URL like rerun+http://127.0.0.1:9876/proxy")
        return url


class FleetConfig(_Section):
    """Ownership and hot standby (``monitor.fleet``): ``--monitor-id``, ``--standby``."""

    monitor_id: str | None = None   # None: HOST-PID-XXXX (monitor.fleet.default_monitor_id)
    standby: bool = False           # start as every asset's standby (publishes nothing until a takeover)
    # no standard: see monitor.fleet (CLAIM_SETTLE_S, UNOWNED_TAKEOVER_S) for the reasons
    claim_settle_s: PositiveS = 0.5
    unowned_takeover_s: PositiveS = 10.0

    @field_validator("monitor_id")
    @classmethod
    def _key_chunk(cls, monitor_id: str | None) -> str | None:
        from .fleet import monitor_id_problem

        problem = None if monitor_id is None else monitor_id_problem(monitor_id)
        if problem is not None:
            raise ValueError(f"{monitor_id!r} is not a monitor id: {problem}; e.g. 'site-a-mon-1'")
        return monitor_id


# -- rule sections --------------------------------------------------------------------------------
class CriticalSpeedProximityConfig(_Section):
    """``critical-speed-proximity`` and ``critical-speed-passage``.

    Required margin per critical speed from its amplification factor, standards.md "Critical speeds
    (API 617 / API 684)", each side's formula (``model.api684.separation_band_rpm``): a critical below
    the operating speed SM = min(16, 17 (1 - 1/(AF - 1.5))) %, above it min(26, 10 + 17 (1 - 1/(AF -
    1.5))) %, 0 for AF < 2.5.
    """

    # no standard: longer than the slowest normal passage through the widest band. Reference
    # blower: the band of Nc2 (monitor.toml, tested against model.api684) takes about 19 s at a
    # 100 rpm/s run-up; 30 s leaves room. The 3-15 s level delays of standards.md "Alarm practice"
    # would alarm on a normal start.
    dwell_s: PositiveS = 30.0
    hysteresis_pct: NonNegativeS = 2.0  # no standard: cleared at margin >= SM + 2 % points
    # standards.md "Alarm practice": during a resonance passage protection systems multiply the
    # setpoints (x2 or x3); applied to excess-response and severity-zone while a passage is on.
    passage_setpoint_multiplier: float = Field(default=2.0, ge=1.0, allow_inf_nan=False)
    emit_passage: bool = True


class ExcessResponseConfig(_Section):
    """``excess-response``: measured 1X / predicted 1X at the balance-grade unbalance."""

    # standards.md "Fan vibration limits": BV-3 fans balance grade G6.3; "Balance quality
    # (ISO 21940-11)": U_per = 1000 G m / W [g mm].
    balance_grade_mm_s: float = Field(default=6.3, gt=0.0, allow_inf_nan=False)
    # no standard for a model ratio; by analogy with standards.md "ISO 10816-3 / 20816-3": alarm at
    # most 1.25 x the acceptance boundary. Ratio 1 = a rotor exactly at the G6.3 limit.
    threshold_ratio: float = Field(default=1.25, gt=0.0, allow_inf_nan=False)
    hysteresis_ratio: NonNegativeS = 0.1  # no standard: cleared below 1.15
    delay_s: NonNegativeS = 10.0          # standards.md "Alarm practice": delays 3, 5, 10, 15 s
    # no standard: below 10 Hz (600 rpm) the 1X acceleration of a balanced rotor is far below an
    # industrial accelerometer's noise, and the ratio means nothing.
    min_speed_rpm: NonNegativeS = 600.0
    # no standard: 0.5 mg, ~10x the narrow-band 1X noise of a 100 mV/g accelerometer; the reference
    # rotor at G6.3 shows ~0.016 m/s^2 at its first critical, so the ratio is still evaluated there.
    min_predicted_m_s2: NonNegativeS = 0.005

    @model_validator(mode="after")
    def _hysteresis_below_threshold(self):
        if self.hysteresis_ratio >= self.threshold_ratio:
            raise ValueError(
                f"hysteresis_ratio = {self.hysteresis_ratio} must be smaller than threshold_ratio = {self.threshold_ratio}"
            )
        return self


#: ISO 14694 in-situ limits [mm/s r.m.s.] (start-up, alarm, shutdown) per fan category and support,
#: standards.md "Fan vibration limits" (likely; agrees with AMCA 204). BV-2's shutdown is "set from
#: history": None, so a BV-2 configuration must give it. BV-1 and BV-5 are not in standards.md.
ISO_14694_LIMITS_MM_S: dict[str, dict[str, tuple[float, float, float | None]]] = {
    "BV-2": {"rigid": (5.6, 9.0, None), "flexible": (9.0, 14.0, None)},
    "BV-3": {"rigid": (4.5, 7.1, 9.0), "flexible": (6.3, 11.8, 12.5)},
    "BV-4": {"rigid": (2.8, 4.5, 7.1), "flexible": (4.5, 7.1, 11.2)},
}
SEVERITY_LEVELS = ("startup", "alarm", "shutdown")


class SeverityLevelConfig(_Section):
    # velocity [mm/s r.m.s.]; None: the category's ISO 14694 limit (SeverityZoneConfig.limits_mm_s)
    limit_mm_s: float | None = Field(default=None, gt=0.0, allow_inf_nan=False)
    delay_s: NonNegativeS
    hysteresis_mm_s: NonNegativeS


class SeverityZoneConfig(_Section):
    """``severity-zone``: bearing-housing velocity [mm/s r.m.s.] against ISO 14694 fan limits.

    ``category`` and ``support`` choose the start-up / alarm / shutdown limits from
    :data:`ISO_14694_LIMITS_MM_S` (standards.md "Fan vibration limits"); a level's ``limit_mm_s``
    overrides its limit. Default BV-3 rigid: 4.5 / 7.1 / 9.0 mm/s r.m.s. Severities warning /
    alarm / danger.
    """

    category: str = "BV-3"
    support: Literal["rigid", "flexible"] = "rigid"
    # delays: standards.md "Alarm practice" (3, 5, 10, 15 s), shorter for the higher levels.
    # hysteresis: no standard value (standards.md says only "clears below limit - hysteresis");
    # 0.5 mm/s is 5-11 % of the BV-3 limits.
    startup: SeverityLevelConfig = SeverityLevelConfig(delay_s=10.0, hysteresis_mm_s=0.5)
    alarm: SeverityLevelConfig = SeverityLevelConfig(delay_s=5.0, hysteresis_mm_s=0.5)
    shutdown: SeverityLevelConfig = SeverityLevelConfig(delay_s=3.0, hysteresis_mm_s=0.5)
    # 1X velocity = acceleration / W is meaningless at W -> 0 (same reason as excess-response).
    min_speed_rpm: NonNegativeS = 600.0

    @field_validator("category")
    @classmethod
    def _known_category(cls, value: str) -> str:
        if value not in ISO_14694_LIMITS_MM_S:
            raise ValueError(f"unknown ISO 14694 fan category (standards.md gives {', '.join(ISO_14694_LIMITS_MM_S)}; "
                             "the support, rigid or flexible, is the key 'support')")
        return value

    @property
    def label(self) -> str:
        """The category as alert messages name it, e.g. ``BV-3 rigid``."""
        custom = [n for n in SEVERITY_LEVELS if getattr(self, n).limit_mm_s is not None]
        return f"{self.category} {self.support}" + (f", {'/'.join(custom)} limit set" if custom else "")

    @property
    def limits_mm_s(self) -> tuple[float, float, float]:
        """Start-up, alarm and shutdown limits [mm/s r.m.s.]: a level's own ``limit_mm_s`` or the
        category's (validated present, ascending and above each hysteresis)."""
        standard = ISO_14694_LIMITS_MM_S[self.category][self.support]
        return tuple(std if getattr(self, n).limit_mm_s is None else getattr(self, n).limit_mm_s
                     for n, std in zip(SEVERITY_LEVELS, standard))

    @model_validator(mode="after")
    def _ascending(self):
        standard = ISO_14694_LIMITS_MM_S[self.category][self.support]
        for name, std in zip(SEVERITY_LEVELS, standard):
            if getattr(self, name).limit_mm_s is None and std is None:
                raise ValueError(f"ISO 14694 {self.category} {self.support} has no {name} limit (standards.md: set "
                                 f"from the machine's history): give {name}.limit_mm_s")
        limits = self.limits_mm_s
        for (name_a, a), (name_b, b) in zip(zip(SEVERITY_LEVELS, limits), list(zip(SEVERITY_LEVELS, limits))[1:]):
            if not a < b:
                raise ValueError(f"{name_b}.limit_mm_s = {b} must be above {name_a}.limit_mm_s = {a} ({self.label})")
        for name, limit in zip(SEVERITY_LEVELS, limits):
            hysteresis = getattr(self, name).hysteresis_mm_s
            if hysteresis >= limit:
                raise ValueError(f"{name}.hysteresis_mm_s = {hysteresis} must be smaller than its limit_mm_s = {limit} "
                                 f"({self.label})")
        return self


class SensorFaultConfig(_Section):
    """``sensor-fault``: absurd values, clock faults, non-finite or negative values."""

    # no standard: physically absurd for any blower this monitor serves (the reference runs at
    # 6000 rpm; 3x that would burst an impeller).
    max_speed_rpm: float = Field(default=20000.0, gt=0.0, allow_inf_nan=False)
    # no standard: 1000 m/s^2 = 102 g, beyond the range of the industrial accelerometers used on
    # bearing housings (typically +-50 g).
    max_acceleration_m_s2: float = Field(default=1000.0, gt=0.0, allow_inf_nan=False)
    clear_after_s: NonNegativeS = 10.0  # no standard: good samples for 10 s clear the fault


class StaleDataConfig(_Section):
    """``stale-data``: no valid speed / vibration for longer than a timeout."""

    # no standard: 5 s is 50 missed samples at the 10 Hz gateway rate, and longer than the 3 s
    # shortest level delay, so a gap shows up before a level alarm would have needed the data.
    speed_timeout_s: PositiveS = 5.0
    vibration_timeout_s: PositiveS = 5.0


class UnbalanceGradeConfig(_Section):
    """``unbalance-grade`` and the live unbalance estimate (``monitor.unbalance_estimate``) that
    ``PREFIX/ASSET/unbalance`` publishes."""

    enabled: bool = True
    # ISO 21940-11 grades form a x2.5 series (G2.5, G6.3, G16, G40); no standard says when to warn:
    # one grade step above the fans' G6.3 (standards.md "Balance quality") is a rotor that would fail
    # its balance acceptance by a whole grade, not by the estimate's scatter.
    limit_mm_s: float = Field(default=16.0, gt=0.0, allow_inf_nan=False)
    hysteresis_pct: float = Field(default=10.0, ge=0.0, lt=100.0, allow_inf_nan=False)  # no standard
    # standards.md "Alarm practice" delays are 3-15 s for levels; an estimate every interval_s needs
    # several in a row before a trend is more than one estimate's scatter: 6 estimates.
    delay_s: NonNegativeS = 30.0
    # no standard: an order tracker's 1X settles in seconds; 5 s at 10 Hz is 50 readings per sensor
    window_s: PositiveS = 5.0
    interval_s: PositiveS = 5.0   # the estimate's rate limit (measurement time)
    # estimates further apart than this are not continuous (the speed left its steady value between)
    hold_s: PositiveS = 12.0

    @model_validator(mode="after")
    def _hold_covers_interval(self):
        if self.hold_s < self.interval_s:
            raise ValueError(f"hold_s = {self.hold_s} must be at least interval_s = {self.interval_s}: "
                             "consecutive estimates would never be continuous")
        return self


class RulesConfig(_Section):
    critical_speed_proximity: CriticalSpeedProximityConfig = CriticalSpeedProximityConfig()
    excess_response: ExcessResponseConfig = ExcessResponseConfig()
    severity_zone: SeverityZoneConfig = SeverityZoneConfig()
    sensor_fault: SensorFaultConfig = SensorFaultConfig()
    stale_data: StaleDataConfig = StaleDataConfig()
    unbalance_grade: UnbalanceGradeConfig = UnbalanceGradeConfig()


class MonitorConfig(_Section):
    """Everything ``blower-monitor run`` needs. Command-line flags override via :meth:`with_overrides`."""

    prefix: str = Field(default=DEFAULT_PREFIX, min_length=1)

    @field_validator("prefix")
    @classmethod
    def _key_prefix(cls, prefix: str) -> str:
        problem = prefix_problem(prefix)
        if problem is not None:
            raise ValueError(f"{prefix!r} is not a key prefix: {problem}; e.g. {DEFAULT_PREFIX!r} or 'site-a/blowers'")
        return prefix

    @field_validator("assets")
    @classmethod
    def _asset_globs(cls, patterns: tuple) -> tuple:
        from .shard import PATTERN_EXAMPLE, pattern_problem

        for pattern in patterns:
            problem = pattern_problem(pattern)
            if problem is not None:
                raise ValueError(f"{pattern!r} is not an asset pattern: {problem}; {PATTERN_EXAMPLE}")
        return patterns
    log_dir: str = "."
    rotors: Locators = ()   # rotor files to compute maps from (else maps / model process)
    maps: Locators = ()     # response-map files
    # --assets: shell globs on asset names (monitor.shard); () = every asset with a map
    assets: Locators = ()
    status_period_s: PositiveS = 2.0  # interfaces.md: health "every few seconds"
    zenoh: ZenohConfig = ZenohConfig()
    ingest: IngestConfig = IngestConfig()
    mcap: McapConfig = McapConfig()
    rerun: RerunConfig = RerunConfig()
    fleet: FleetConfig = FleetConfig()
    rules: RulesConfig = RulesConfig()

    def with_overrides(self, **overrides) -> "MonitorConfig":
        """A validated copy with top-level fields replaced; nested sections as dicts are merged,
        e.g. ``with_overrides(prefix="p", zenoh={"connect": ["tcp/127.0.0.1:7447"]})``."""
        data = self.model_dump()
        for key, value in overrides.items():
            if isinstance(value, dict) and isinstance(data.get(key), dict):
                data[key] = _merge(data[key], value)
            else:
                data[key] = value
        try:
            return MonitorConfig.model_validate(data)
        except ValidationError as exc:
            raise ConfigError(_describe(exc, "override")) from None


def _merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _describe(exc: ValidationError, source: str) -> str:
    lines = []
    for err in exc.errors(include_url=False):
        key = ".".join(str(p) for p in err["loc"]) or "(top level)"
        if err["type"] == "extra_forbidden":
            lines.append(f"{source}: unknown key {key!r} (= {short_repr(err['input'])})")
        elif err["type"] == "missing":
            lines.append(f"{source}: missing key {key!r}")
        elif isinstance(err["input"], dict):  # a whole table: its message names the keys that matter
            lines.append(f"{source}: [{key}]: {err['msg']}")
        else:
            lines.append(f"{source}: key {key!r} = {short_repr(err['input'])}: {err['msg']}")
    return "\n".join(lines)


def default_config_path() -> Path:
    """The commented configuration of the reference blower shipped with the package."""
    return Path(__file__).with_name("monitor.toml")


def load_config(path) -> MonitorConfig:
    """Read a TOML configuration file. Raises :class:`ConfigError` naming the file, key and value."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read configuration ({exc})") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from exc
    try:
        return MonitorConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_describe(exc, str(path))) from None
