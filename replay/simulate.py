"""A simulated plant: timed speed and 1X accelerometer samples consistent with a response map.

Pure functions, no I/O: a :class:`Scenario` describes a speed profile, an unbalance profile and
sensor dropouts over time; :func:`simulate` turns it into the sample sequence a plant gateway would
send, using the model's own prediction so that a healthy machine is exactly as the model says.

Physics used (conventions of ``model.response_map``):
- the response is linear in unbalance, so the 1X reading of sensor ``s`` at speed ``n`` for an
  unbalance ``u`` times the reference one is ``u |A_s(n)|`` with ``A_s`` the map's complex 0-peak
  phasor in the sensor's own quantity (``ResponseMap.sensor_phasor``: acceleration [m/s^2] for an
  accelerometer, velocity [m/s], displacement [m]), interpolated on the map grid exactly as
  ``ResponseMap.predict_acceleration_m_s2`` does (linear in amplitude) so that measured / predicted =
  u / u_grade when the noise is off;
- its ``phase_deg`` is the phase lag of that reading behind the keyphasor, ``(-arg A_s(n)) mod 360``
  (interfaces.md "Phase", ``model.phase``; the map's phasor holds the reference unbalance's angle and
  the sensor's mounting angle), unwrapped and linearly interpolated on the grid;
- the balance-grade unbalance (ISO 21940-11, ``standards.md`` "Balance quality") is
  ``U [kg m] = G [m/s] m_p [kg] / W [rad/s]`` at the working speed, ``m_p`` the static mass share
  of the plane the reference unbalance sits on (:func:`grade_unbalance_scale`); scenarios state
  unbalance as a multiple of it, so a ratio of 1.0 is a rotor balanced exactly to the grade on that
  plane, and ``blower-model balance`` reads the same ratio back (on the reference blower, the
  impeller's 380.8 kg: 3818 g mm at G6.3; the healthy 0.8 x is 3054 g mm).

Every scenario declares the alert transitions it is designed to raise (``expected_alerts``); the
tests run each scenario through the offline comparator and check that exactly those occur.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field, replace
from collections.abc import Iterator
from typing import Callable

import numpy as np

from model.balance import reference_permissible_scale
from model.response_map import ResponseMap
from monitor.events import AccelSample, SpeedSample

#: ISO 21940-11 balance grade of a fan, G6.3 [mm/s] (``standards.md`` "Balance quality", firm).
FAN_BALANCE_GRADE_MM_S = 6.3
#: Gateway publish rate used unless a scenario says otherwise [Hz] (interfaces: 10 Hz per sensor).
DEFAULT_SAMPLE_RATE_HZ = 10.0
#: Fixed transport delay given to simulated receive times [ns]: deterministic, like a LAN hop.
SIMULATED_LATENCY_NS = 1_000_000
#: Longest simulated history [s]: 24 h, a day of plant operation. At 10 Hz and two sensors that is
#: 2.6 million samples (``simulate`` holds them all, about 0.5 GB; ``simulate -o`` writes them
#: block by block, :func:`simulate_blocks`); a longer history is a series of runs.
MAX_SIMULATED_S = 24 * 3600.0


@dataclass(frozen=True)
class ExpectedAlert:
    """One alert transition a scenario is designed to produce (``sensor`` None: asset-level)."""

    rule: str
    state: str
    sensor: str | None = None

    def key(self) -> tuple[str, str, str | None]:
        return (self.rule, self.state, self.sensor)


@dataclass(frozen=True)
class Dropout:
    """A sensor that sends nothing during ``[start_s, end_s)`` [s from scenario start]."""

    sensor: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class NoiseModel:
    """Measurement noise; Gaussian, independent per sample.

    speed_sigma_rpm : tachometer noise [rpm].
    amplitude_sigma_rel : relative 1-sigma error of a 1X amplitude [-] (order filter scatter).
    phase_sigma_deg : 1-sigma phase noise [deg].
    """

    speed_sigma_rpm: float = 0.5
    amplitude_sigma_rel: float = 0.02
    phase_sigma_deg: float = 1.0


@dataclass(frozen=True)
class Scenario:
    """A scripted plant history.

    speed_knots : ((time_s, speed_rpm), ...) piecewise-linear shaft speed [s, rpm].
    unbalance_knots : ((time_s, ratio), ...) piecewise-linear unbalance as a multiple of the
        balance-grade unbalance [s, -].
    dropouts : sensors silent over intervals.
    expected_alerts : the transitions the scenario is designed to raise, in any order.
    """

    name: str
    description: str
    duration_s: float
    speed_knots: tuple[tuple[float, float], ...]
    unbalance_knots: tuple[tuple[float, float], ...]
    dropouts: tuple[Dropout, ...] = ()
    expected_alerts: tuple[ExpectedAlert, ...] = ()
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ
    noise: NoiseModel = field(default_factory=NoiseModel)

    def __post_init__(self):
        for label, knots in (("speed_knots", self.speed_knots), ("unbalance_knots", self.unbalance_knots)):
            times = [t for t, _ in knots]
            if len(knots) < 1 or any(b < a for a, b in zip(times, times[1:])):
                raise ValueError(f"scenario {self.name!r}: {label} must be non-empty and ordered in time")
        if any(v < 0 for _, v in self.speed_knots):
            raise ValueError(f"scenario {self.name!r}: negative speed in speed_knots")
        if not (self.duration_s > 0 and self.sample_rate_hz > 0):
            raise ValueError(f"scenario {self.name!r}: duration_s and sample_rate_hz must be positive")
        if not self.duration_s <= MAX_SIMULATED_S:
            raise ValueError(f"scenario {self.name!r}: duration_s = {self.duration_s:g} s; at most "
                             f"{MAX_SIMULATED_S:g} s (24 h) of simulated time")

    def speed_rpm_at(self, time_s) -> np.ndarray:
        """Shaft speed [rpm] at ``time_s`` [s]."""
        t, v = np.array(self.speed_knots, dtype=float).T
        return np.interp(time_s, t, v)

    def unbalance_ratio_at(self, time_s) -> np.ndarray:
        """Unbalance / balance-grade unbalance [-] at ``time_s`` [s]."""
        t, v = np.array(self.unbalance_knots, dtype=float).T
        return np.interp(time_s, t, v)


def grade_unbalance_scale(response_map: ResponseMap, balance_grade_mm_s: float = FAN_BALANCE_GRADE_MM_S) -> float:
    """Multiple of the map's reference unbalance that equals the ISO 21940-11 permissible unbalance:
    ``U_per = G m_p / W`` for the static mass share ``m_p`` of the plane it sits on, at the working
    speed (``model.balance.reference_permissible_scale``, the one definition that ``excess-response``,
    ``blower-model balance`` and ``--truth unbalance_ratio.PLANE`` use)."""
    return reference_permissible_scale(balance_grade_mm_s, response_map)


#: Ticks per list of samples :func:`simulate_blocks` yields: a few MB of sample objects, so that
#: ``simulate -o`` writes a day in the memory of the signal's numpy columns and one block.
SIMULATE_BLOCK_TICKS = 8192


def simulate(scenario: Scenario, response_map: ResponseMap, **options) -> list[SpeedSample | AccelSample]:
    """The samples of ``scenario`` as a gateway would send them, in time order: every block of
    :func:`simulate_blocks` (the same keyword ``options``) in one list."""
    return [s for block in simulate_blocks(scenario, response_map, **options) for s in block]


def simulate_blocks(
    scenario: Scenario,
    response_map: ResponseMap,
    *,
    unbalance_scale: float,
    start_ns: int,
    seed: int = 0,
    sensors: tuple[str, ...] | None = None,
    block_ticks: int = SIMULATE_BLOCK_TICKS,
) -> Iterator[list[SpeedSample | AccelSample]]:
    """The samples of ``scenario`` as a gateway would send them, in time order, as lists of the
    samples of ``block_ticks`` ticks each (the signal is computed as numpy columns over the whole
    scenario, at most ``MAX_SIMULATED_S``; the sample objects one block at a time).

    Parameters
    ----------
    unbalance_scale : multiple of the map's reference unbalance that the scenario's unbalance
        ratio 1.0 stands for (normally :func:`grade_unbalance_scale` with the monitor's grade) [-].
    start_ns : timestamp of the first sample [ns since the Unix epoch].
    seed : seed of the noise generator; the same seed gives the same samples.
    sensors : sensors to simulate (default: every sensor of the map).

    Each tick (``1 / sample_rate_hz``) yields one speed sample then one 1X sample per sensor, all
    with the tick's timestamp; ``receive_ns`` is ``timestamp_ns`` + a fixed simulated latency.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r}: the noise seed is an integer >= 0")
    rng = np.random.default_rng(seed)
    sensors = tuple(response_map.sensor_names) if sensors is None else tuple(sensors)
    n_ticks = int(math.floor(scenario.duration_s * scenario.sample_rate_hz)) + 1
    period_ns = int(round(1e9 / scenario.sample_rate_hz))
    tick_ns = start_ns + np.arange(n_ticks, dtype=np.int64) * period_ns
    time_s = (tick_ns - start_ns) / 1e9
    true_speed_rpm = scenario.speed_rpm_at(time_s)
    ratio = scenario.unbalance_ratio_at(time_s) * unbalance_scale
    noise = scenario.noise
    speed_rpm = np.maximum(true_speed_rpm + rng.normal(0.0, noise.speed_sigma_rpm, n_ticks), 0.0)
    speed_rpm[true_speed_rpm == 0.0] = 0.0  # a stopped shaft reads exactly zero on a tachometer

    grid_rpm = response_map.speed_rpm
    amplitudes, phases, present = {}, {}, {}
    for sensor in sensors:
        reading = response_map.sensor_phasor(sensor)
        amp = np.interp(true_speed_rpm, grid_rpm, np.abs(reading))
        lag_rad = np.interp(true_speed_rpm, grid_rpm, np.unwrap(-np.angle(reading)))
        scatter = np.maximum(1.0 + rng.normal(0.0, noise.amplitude_sigma_rel, n_ticks), 0.0)
        amplitudes[sensor] = amp * ratio * scatter
        phases[sensor] = np.mod(np.degrees(lag_rad) + rng.normal(0.0, noise.phase_sigma_deg, n_ticks), 360.0)
        keep = np.ones(n_ticks, dtype=bool)
        for d in scenario.dropouts:
            if d.sensor == sensor:
                keep &= ~((time_s >= d.start_s) & (time_s < d.end_s))
        present[sensor] = keep

    asset = response_map.asset
    for lo in range(0, n_ticks, block_ticks):
        hi = min(n_ticks, lo + block_ticks)
        out: list[SpeedSample | AccelSample] = []
        ts_list = tick_ns[lo:hi].tolist()
        speed_list = speed_rpm[lo:hi].tolist()
        per_sensor = [(s, amplitudes[s][lo:hi].tolist(), phases[s][lo:hi].tolist(), present[s][lo:hi].tolist())
                      for s in sensors]
        for k, ts in enumerate(ts_list):
            rx = ts + SIMULATED_LATENCY_NS
            out.append(SpeedSample(asset=asset, timestamp_ns=ts, speed_rpm=speed_list[k], receive_ns=rx))
            for sensor, amp, ph, keep in per_sensor:
                if keep[k]:
                    out.append(AccelSample(asset=asset, sensor=sensor, timestamp_ns=ts, amplitude_m_s2=amp[k],
                                           kind="1x-peak", receive_ns=rx, phase_deg=ph[k]))
        yield out


# -- scenarios ---------------------------------------------------------------------------------
# Builders take the map (critical and working speeds) and a few timing knobs so that one scenario can
# be run at the plant's pace or compressed for the demo. Defaults leave generous room around the
# monitor's default delays (standards.md "Alarm practice": 3-15 s delays).

#: Healthy unbalance: a rotor balanced somewhat better than its grade [-], a fraction of the plane's
#: permissible (:func:`grade_unbalance_scale`): ``balance`` on such a log reads 0.8 x.
HEALTHY_UNBALANCE_RATIO = 0.8


def _criticals(response_map: ResponseMap) -> list[float]:
    return [float(c) for c in np.sort(response_map.critical_speeds_rpm)]


def _passages(response_map: ResponseMap, low_rpm: float, high_rpm: float) -> tuple[ExpectedAlert, ...]:
    # a passage is reported as a raised/cleared pair at the same instant (monitor.rules.critical_speed_proximity)
    crossed = [c for c in _criticals(response_map) if low_rpm < c < high_rpm]
    return tuple(ExpectedAlert("critical-speed-passage", state) for _ in crossed for state in ("raised", "cleared"))


def run_up(response_map: ResponseMap, *, run_up_s: float = 30.0, steady_s: float = 30.0,
           idle_rpm: float = 300.0) -> Scenario:
    """Start from idle, run up at constant rate through every critical speed to the working speed,
    then run steadily. Designed alerts: one passage per critical speed crossed."""
    work = response_map.working_speed_rpm
    return Scenario(
        name="run-up",
        description=f"run-up {idle_rpm:.0f} -> {work:.0f} rpm in {run_up_s:g} s, then {steady_s:g} s steady",
        duration_s=run_up_s + steady_s,
        speed_knots=((0.0, idle_rpm), (run_up_s, work)),
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO),),
        expected_alerts=_passages(response_map, idle_rpm, work),
    )


def ramp_up(response_map: ResponseMap, *, rate_rpm_per_s: float = 100.0, start_rpm: float = 0.0,
            steady_s: float = 5.0) -> Scenario:
    """A run-up at a constant rate from ``start_rpm`` (default standstill) to the working speed,
    then ``steady_s`` at it: the test run of calibration (``blower-model calibrate``), whose rate
    and the sample rate set how many 1X readings fall inside each half-power band. Designed
    alerts: one passage per critical speed crossed."""
    work = response_map.working_speed_rpm
    ramp_s = (work - start_rpm) / rate_rpm_per_s
    return Scenario(
        name="ramp-up",
        description=f"run-up {start_rpm:.0f} -> {work:.0f} rpm at {rate_rpm_per_s:g} rpm/s, then {steady_s:g} s steady",
        duration_s=ramp_s + steady_s,
        speed_knots=((0.0, start_rpm), (ramp_s, work)),
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO),),
        expected_alerts=_passages(response_map, start_rpm, work),
    )


def dwell(response_map: ResponseMap, *, dwell_s: float = 40.0, offset_pct: float = -3.0,
          ramp_s: float = 10.0, idle_rpm: float = 300.0) -> Scenario:
    """Run up to ``offset_pct`` from the first critical speed, dwell there, then run on up to the
    working speed. Designed alerts: proximity raised during the dwell and cleared when leaving the
    band, plus a passage for every higher critical speed crossed afterwards."""
    nc1 = _criticals(response_map)[0]
    work = response_map.working_speed_rpm
    hold_rpm = nc1 * (1.0 + offset_pct / 100.0)
    if not idle_rpm < hold_rpm < work:   # the dwell is on the way up: idle -> hold -> working speed
        raise ValueError(f"offset_pct = {offset_pct:g} % puts the dwell at {hold_rpm:.0f} rpm ({nc1:.0f} rpm "
                         f"{offset_pct:+g} %); it must lie between idle_rpm = {idle_rpm:g} rpm and the working "
                         f"speed {work:.0f} rpm")
    t_hold = ramp_s * (hold_rpm - idle_rpm) / (work - idle_rpm)
    t_leave = t_hold + dwell_s
    t_work = t_leave + ramp_s * (work - hold_rpm) / (work - idle_rpm)
    return Scenario(
        name="dwell",
        description=f"dwell {dwell_s:g} s at {hold_rpm:.0f} rpm ({offset_pct:+g} % from {nc1:.0f} rpm)",
        duration_s=t_work + 10.0,
        speed_knots=((0.0, idle_rpm), (t_hold, hold_rpm), (t_leave, hold_rpm), (t_work, work)),
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO),),
        # leaving the band after a dwell alert clears it and is not also reported as a passage
        expected_alerts=(ExpectedAlert("critical-speed-proximity", "raised"),
                         ExpectedAlert("critical-speed-proximity", "cleared"))
        + _passages(response_map, nc1, work),
    )


def unbalance_growth(response_map: ResponseMap, *, excess_ratio: float = 1.25, growth_s: float = 60.0,
                     hold_s: float = 20.0) -> Scenario:
    """Steady running at the working speed while the unbalance grows linearly from healthy to 25 %
    beyond ``excess_ratio`` (the monitor's excess-response threshold, measured / predicted), then
    holds. Designed alerts: excess-response raised on every sensor (it is not cleared: the
    unbalance stays)."""
    work = response_map.working_speed_rpm
    top = 1.25 * excess_ratio
    return Scenario(
        name="unbalance-growth",
        description=f"unbalance {HEALTHY_UNBALANCE_RATIO:g} -> {top:g} x grade over {growth_s:g} s at {work:.0f} rpm",
        duration_s=growth_s + hold_s,
        speed_knots=((0.0, work),),
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO), (growth_s, top)),
        expected_alerts=tuple(ExpectedAlert("excess-response", "raised", s) for s in response_map.sensor_names),
    )


def sensor_dropout(response_map: ResponseMap, *, sensor: str | None = None, silent_s: float = 15.0,
                   before_s: float = 10.0, after_s: float = 10.0) -> Scenario:
    """Steady running; one accelerometer goes silent for ``silent_s`` then comes back. Designed
    alerts: stale-data raised and cleared for that sensor."""
    sensor = sensor or response_map.sensor_names[0]
    work = response_map.working_speed_rpm
    return Scenario(
        name="sensor-dropout",
        description=f"{sensor} silent for {silent_s:g} s at {work:.0f} rpm",
        duration_s=before_s + silent_s + after_s,
        speed_knots=((0.0, work),),
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO),),
        dropouts=(Dropout(sensor, before_s, before_s + silent_s),),
        expected_alerts=(ExpectedAlert("stale-data", "raised", sensor),
                         ExpectedAlert("stale-data", "cleared", sensor)),
    )


def coast_down(response_map: ResponseMap, *, steady_s: float = 10.0, coast_s: float = 40.0,
               stop_rpm: float = 300.0) -> Scenario:
    """Steady running, then the drive is switched off: speed decays as a fan does under
    aerodynamic drag (torque ~ W^2, so W(t) = W0 / (1 + t / tau)), through every critical speed,
    down to ``stop_rpm`` at ``coast_s``. Designed alerts: one passage per critical speed crossed."""
    work = response_map.working_speed_rpm
    tau_s = coast_s / (work / stop_rpm - 1.0)
    t = np.linspace(0.0, coast_s, 41)
    knots = ((0.0, work),) + tuple((steady_s + ti, work / (1.0 + ti / tau_s)) for ti in t)
    return Scenario(
        name="coast-down",
        description=f"coast-down {work:.0f} -> {stop_rpm:.0f} rpm in {coast_s:g} s",
        duration_s=steady_s + coast_s,
        speed_knots=knots,
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO),),
        expected_alerts=_passages(response_map, stop_rpm, work),
    )


def demo(response_map: ResponseMap, *, duration_s: float = 30.0, excess_ratio: float = 1.25) -> Scenario:
    """The demo's script, compressed into ``duration_s``: a run-up through the critical speeds
    (0-40 %), steady running (40-50 %), then an unbalance growing to 25 % beyond the excess-response
    threshold (50-60 %) that stays (the threshold is crossed at about 56 %, so a monitor delay of up
    to 40 % of the duration still raises). Designed alerts: the passages and excess-response on
    every sensor."""
    work = response_map.working_speed_rpm
    top = 1.25 * excess_ratio
    return Scenario(
        name="demo",
        description=f"run-up, steady, unbalance growth to {top:g} x grade, in {duration_s:g} s",
        duration_s=duration_s,
        speed_knots=((0.0, 300.0), (0.4 * duration_s, work)),
        unbalance_knots=((0.0, HEALTHY_UNBALANCE_RATIO), (0.5 * duration_s, HEALTHY_UNBALANCE_RATIO),
                         (0.6 * duration_s, top)),
        expected_alerts=_passages(response_map, 300.0, work)
        + tuple(ExpectedAlert("excess-response", "raised", s) for s in response_map.sensor_names),
    )


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "run-up": run_up,
    "ramp-up": ramp_up,
    "dwell": dwell,
    "unbalance-growth": unbalance_growth,
    "sensor-dropout": sensor_dropout,
    "coast-down": coast_down,
    "demo": demo,
}


def scenario_knobs(name: str) -> dict[str, object]:
    """``{knob: default}`` of scenario ``name``: the keyword-only parameters of its builder, so the
    command line's ``--set`` help and errors can never list a knob the builder does not take."""
    builder = _builder(name)
    return {p.name: p.default for p in inspect.signature(builder).parameters.values()
            if p.kind is inspect.Parameter.KEYWORD_ONLY}


def describe_knobs(name: str) -> str:
    """``"run_up_s=30, steady_s=30, idle_rpm=300"``: the knobs of ``name`` with their defaults."""
    return ", ".join(f"{k}={'(first sensor)' if v is None else f'{v:g}' if isinstance(v, float) else v}"
                     for k, v in scenario_knobs(name).items())


# -- knob ranges ----------------------------------------------------------------------------------
# The range of a knob follows from its unit suffix (names carry units), so a knob added to a builder
# gets a range without a second list to keep in step; a suffix without a rule fails the tests.

#: Largest unbalance a scenario scripts, as a multiple of the balance-grade unbalance [-]: 100 x G6.3
#: is G630, far beyond any fan's grade, where the linear response model says nothing useful.
MAX_UNBALANCE_RATIO = 100.0
#: Largest dwell offset from the first critical speed [%]: a dwell is scripted *near* a critical speed
#: (the proximity bands are a few %); 50 % away it is a dwell somewhere else.
MAX_OFFSET_PCT = 50.0
#: Durations the scenario divides by (a coast-down's decay time, the demo's whole length): 0 is no scenario.
_POSITIVE_DURATIONS = frozenset({"coast_s", "duration_s"})
#: Fastest scripted run-up [rpm/s]: the working speed in a tenth of a second, far beyond any motor
#: (a blower takes seconds to minutes), so every real run-up rate is accepted.
RAMP_SECONDS_MIN = 0.1
#: A coast-down decays towards 0 rpm and never reaches it (W0 / (1 + t / tau)).
_POSITIVE_SPEEDS = frozenset({"stop_rpm"})


@dataclass(frozen=True)
class KnobRange:
    """The values a numeric knob may take: ``low`` .. ``high`` [``unit``], each end open or closed."""

    low: float
    high: float
    low_open: bool
    high_open: bool
    unit: str
    why: str

    def contains(self, value: float) -> bool:
        return (math.isfinite(value) and (value > self.low if self.low_open else value >= self.low)
                and (value < self.high if self.high_open else value <= self.high))

    def __str__(self) -> str:
        return (f"{'>' if self.low_open else '>='} {self.low:g} and {'<' if self.high_open else '<='} "
                f"{self.high:g} {self.unit} ({self.why})")


def knob_range(knob: str, response_map: ResponseMap) -> KnobRange:
    """The range of numeric knob ``knob`` for ``response_map``; LookupError for a suffix without a rule."""
    if knob.endswith("_rpm_per_s"):         # before "_s": a rate is not a duration
        work = response_map.working_speed_rpm
        return KnobRange(0.0, work / RAMP_SECONDS_MIN, True, False, "rpm/s",
                         f"a run-up to {work:.0f} rpm taking at least {RAMP_SECONDS_MIN:g} s")
    if knob.endswith("_s"):
        return KnobRange(0.0, MAX_SIMULATED_S, knob in _POSITIVE_DURATIONS, False, "s",
                         "simulated time, at most 24 h")
    if knob.endswith("_rpm"):
        work = response_map.working_speed_rpm
        return KnobRange(0.0, work, knob in _POSITIVE_SPEEDS, True, "rpm",
                         f"below the working speed {work:.0f} rpm that the scenario runs to or from")
    if knob.endswith("_ratio"):
        return KnobRange(0.0, MAX_UNBALANCE_RATIO, True, False, "x",
                         "a multiple of the balance-grade unbalance")
    if knob.endswith("_pct"):
        return KnobRange(-MAX_OFFSET_PCT, MAX_OFFSET_PCT, False, False, "%",
                         "offset from the first critical speed")
    raise LookupError(f"knob {knob!r} has no range rule (unit suffix _s, _rpm, _ratio or _pct)")


def check_knobs(name: str, response_map: ResponseMap, knobs: dict[str, object]) -> None:
    """Every knob of scenario ``name`` (``knobs`` over the defaults) within its range, before any work:
    a ValueError naming the knob, its value and its range otherwise."""
    values = {**scenario_knobs(name), **knobs}
    for knob, value in values.items():
        origin = "" if knob in knobs else " (its default)"
        if knob == "sensor":
            sensors = tuple(response_map.sensor_names)
            if value is not None and value not in sensors:
                raise ValueError(f"sensor = {value!r}{origin}: the rotor has no such sensor; choose one of "
                                 f"{', '.join(sensors)}")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{knob} = {value!r}{origin}: not a number")
        bounds = knob_range(knob, response_map)
        if not bounds.contains(float(value)):
            raise ValueError(f"{knob} = {value:g} {bounds.unit}{origin}: must be {bounds}")
    durations = {k: float(v) for k, v in values.items() if k.endswith("_s") and not k.endswith("_rpm_per_s")}
    if sum(durations.values()) > MAX_SIMULATED_S:
        raise ValueError(f"{' + '.join(durations)} = {sum(durations.values()):g} s: a scenario lasts at most "
                         f"{MAX_SIMULATED_S:g} s (24 h) of simulated time")


def _builder(name: str) -> Callable[..., Scenario]:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}") from None


def build_scenario(name: str, response_map: ResponseMap, **knobs) -> Scenario:
    """The scenario ``name`` for ``response_map``; an unknown name or knob raises ValueError listing
    the valid ones, a knob out of its range (:func:`check_knobs`) one naming the knob and the range."""
    builder = _builder(name)
    unknown = sorted(set(knobs) - set(scenario_knobs(name)))
    if unknown:
        raise ValueError(f"scenario {name!r} has no knob {', '.join(unknown)}; its knobs (default): "
                         f"{describe_knobs(name)}")
    check_knobs(name, response_map, knobs)
    return builder(response_map, **knobs)


def with_noise(scenario: Scenario, noise: NoiseModel) -> Scenario:
    """The same scenario with another noise model (e.g. noise-free for exact checks)."""
    return replace(scenario, noise=noise)
