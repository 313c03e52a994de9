"""Test alert thresholds without Zenoh: timestamped samples in, the monitor's alert transitions out.

For plant integrators who want to pin their thresholds in their own test suite::

    from monitor.testing import alerts_for, speed, accel

    samples = [speed("air-blower", t_ns, 2165.0) for t_ns in range(0, 40 * 10**9, 10**8)]
    alerts = alerts_for({"rules.critical_speed_proximity.dwell_s": 10}, "air_blower.toml", samples)
    assert [(a.rule, a.state) for a in alerts] == [("critical-speed-proximity", "raised")]

:func:`alerts_for` runs the live monitor's own pieces in the live monitor's order: wire-form
samples are validated by :class:`monitor.payloads.SampleValidator` (a bad payload becomes a
rejected sample, as on the wire), the events go to
:meth:`monitor.comparator.Comparator.evaluate_batch` with their receive times, a batch between two
ticks, and the comparator's stale-data timer is ticked at the live cadence
(``monitor.service.TICK_PERIOD_S``) on the monitor's clock between samples. The rules run on
measurement time (``interfaces.md``, "Time"), so nothing sleeps: an hour of samples takes what
the comparator needs to evaluate them.

Samples, in any mix:

- :class:`monitor.events.SpeedSample` / :class:`AccelSample` / :class:`Rejected` objects (what
  ``replay.simulate.simulate`` returns); they keep their own ``receive_ns``;
- dicts shaped like the wire payloads plus the key's parts: ``{"asset": A, "timestamp_ns": T,
  "speed_rpm": S}``, or with ``"sensor": NAME`` an accelerometer sample (``amplitude_m_s2``,
  ``kind`` default ``1x-peak``, optional ``phase_deg``); :func:`speed` and :func:`accel` build them;
- ``(key, payload)`` pairs as a gateway publishes them: ``("blower/air-blower/speed",
  {"timestamp_ns": T, "speed_rpm": S})``, the payload a dict, JSON text or bytes.

Wire-form samples are received at their own ``timestamp_ns`` (a gateway with no delay) unless
``receive_ns`` says otherwise.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path

from .config import MonitorConfig, default_config_path, load_config
from .events import AccelSample, Alert, Rejected, SpeedSample

__all__ = ["alerts_for", "predicted_1x_m_s2", "resolve_config", "resolve_maps", "speed", "accel"]

#: A tick that finds nothing due changes nothing: in a silence, ticks stop this long after the
#: last stale-data deadline could fall (bounds the loop for a gap of any length) [timeout periods].
_TICK_SLACK_PERIODS = 2

ConfigLike = MonitorConfig | str | Path | Mapping | None


def speed(asset: str, timestamp_ns: int, speed_rpm: float) -> dict:
    """A speed sample in the wire form :func:`alerts_for` takes."""
    return {"asset": asset, "timestamp_ns": int(timestamp_ns), "speed_rpm": float(speed_rpm)}


def accel(asset: str, sensor: str, timestamp_ns: int, amplitude_m_s2: float, *, kind: str = "1x-peak",
          phase_deg: float | None = None) -> dict:
    """An accelerometer sample (0-peak 1X by default) in the wire form :func:`alerts_for` takes."""
    d = {"asset": asset, "sensor": sensor, "timestamp_ns": int(timestamp_ns),
         "amplitude_m_s2": float(amplitude_m_s2), "kind": kind}
    if phase_deg is not None:
        d["phase_deg"] = float(phase_deg)
    return d


def resolve_config(config: ConfigLike = None, overrides: Mapping | None = None) -> MonitorConfig:
    """A validated :class:`MonitorConfig` from a config, a TOML path, or a mapping of overrides of
    the shipped ``monitor.toml``; then ``overrides`` on top.

    Overrides are nested (``{"rules": {"excess_response": {"delay_s": 5}}}``) or dotted
    (``{"rules.excess_response.delay_s": 5}``). Raises :class:`monitor.config.ConfigError`
    naming the key and value for an unknown key or a value out of range."""
    if isinstance(config, MonitorConfig):
        base = config
    elif isinstance(config, (str, Path)):
        base = load_config(config)
    else:
        base = load_config(default_config_path())
        if config is not None:
            base = base.with_overrides(**_nested(config))
    if not overrides:
        return base
    return base.with_overrides(**_nested(overrides))


def _nested(overrides: Mapping) -> dict:
    """Dotted keys as nested dicts, merged with nested ones: ``{"a.b": 1}`` -> ``{"a": {"b": 1}}``."""
    out: dict = {}
    for key, value in overrides.items():
        parts = str(key).split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        if isinstance(value, Mapping) and isinstance(node.get(parts[-1]), dict):
            node[parts[-1]].update(_nested(value))
        else:
            node[parts[-1]] = _nested(value) if isinstance(value, Mapping) else value
    return out


def resolve_maps(rotor_or_map) -> dict:
    """``{asset: ResponseMap}`` from a rotor file (``.toml``), a response-map file, a
    :class:`model.response_map.ResponseMap`, a mapping ``asset -> any of these``, or a sequence of them."""
    from model.response_map import ResponseMap

    from .service import load_maps

    if isinstance(rotor_or_map, ResponseMap):
        return {rotor_or_map.asset: rotor_or_map}
    if isinstance(rotor_or_map, (str, Path)):
        path = Path(rotor_or_map)
        loaded = load_maps([path], []) if path.suffix == ".toml" else load_maps([], [path])
        return {asset: rmap for asset, (rmap, _source) in loaded.items()}
    if isinstance(rotor_or_map, Mapping):
        out = {}
        for asset, item in rotor_or_map.items():
            maps = resolve_maps(item)
            if len(maps) != 1:
                raise ValueError(f"maps[{asset!r}]: expected one rotor or map, got {len(maps)}")
            out[asset] = next(iter(maps.values()))
        return out
    if isinstance(rotor_or_map, Sequence):
        out = {}
        for item in rotor_or_map:
            out.update(resolve_maps(item))
        return out
    raise TypeError(f"rotor_or_map: expected a rotor path, a map path, a ResponseMap or a mapping of them, "
                    f"got {type(rotor_or_map).__name__}")


def alerts_for(config: ConfigLike, rotor_or_map, samples: Iterable, *,
               receive_ns: Sequence[int] | Callable[[int], int] | None = None,
               until_ns: int | None = None) -> list[Alert]:
    """The alert transitions the monitor publishes for ``samples``, in the order it publishes them.

    Parameters
    ----------
    config : a :class:`MonitorConfig`, a TOML path, a mapping of overrides of the shipped
        ``monitor.toml`` (nested or dotted keys, :func:`resolve_config`), or None (shipped defaults).
    rotor_or_map : rotor file, response-map file, ResponseMap, or ``{asset: any of these}``
        (:func:`resolve_maps`); samples of another asset are counted as unattributed, as live.
    samples : events, wire-form dicts or ``(key, payload)`` pairs (module docstring), in the order
        the monitor receives them (not necessarily timestamp order: that is what a test of a
        buffering or reordering gateway feeds).
    receive_ns : the monitor's receive time of each sample [ns]: a sequence (one per sample) or a
        function of the sample's ``timestamp_ns``. Default: event objects keep their
        ``receive_ns``, wire-form samples are received at their ``timestamp_ns``. Receive times
        must not decrease (they are one clock).
    until_ns : keep the monitor's clock running (ticking stale-data) until this receive time after
        the last sample; default: stop at the last sample.

    Returns the same :class:`monitor.events.Alert` objects the live monitor would publish on
    ``PREFIX/ASSET/alert``: ``timestamp_ns`` on the asset's timeline, ``rule``, ``state``,
    ``severity``, ``sensor``, ``message``, ``values``.
    """
    from .comparator import Comparator
    from .payloads import AssetInfo, SampleValidator
    from .service import TICK_PERIOD_S

    cfg = resolve_config(config)
    maps = resolve_maps(rotor_or_map)
    comparator = Comparator(cfg, maps)
    validator = SampleValidator.from_config(cfg, {a: AssetInfo.from_map(m) for a, m in maps.items()})
    rules = cfg.rules.stale_data
    tick_ns = round(TICK_PERIOD_S * 1e9)
    quiet_ns = round(max(rules.speed_timeout_s, rules.vibration_timeout_s) * 1e9) + _TICK_SLACK_PERIODS * tick_ns
    receive_at = _receive_times(receive_ns)

    alerts: list[Alert] = []
    batch: list = []            # the samples since the last tick: one Comparator.evaluate_batch
    next_tick = last_rx = None
    for i, item in enumerate(samples):
        event = _event(item, i, receive_at, validator, cfg.prefix, last_rx)
        rx = event.receive_ns
        if last_rx is not None and rx < last_rx:
            raise ValueError(f"samples[{i}]: receive time {rx} ns is before the previous one ({last_rx} ns); "
                             f"the monitor's clock does not run backwards")
        if next_tick is None:
            next_tick = rx + tick_ns
        if next_tick < rx and batch:
            _evaluate(comparator, alerts, batch)
        next_tick = _tick_until(comparator, alerts, next_tick, rx, last_rx, tick_ns, quiet_ns)
        last_rx = rx
        batch.append(event)
    _evaluate(comparator, alerts, batch)
    if until_ns is not None and last_rx is not None:
        _tick_until(comparator, alerts, next_tick, until_ns + 1, last_rx, tick_ns, quiet_ns)
    return alerts


def _evaluate(comparator, alerts: list, batch: list) -> None:
    """The batch's alerts (each event evaluated at its receive time), then an empty batch."""
    alerts += [a for _i, a in comparator.evaluate_batch(batch).alerts]
    batch.clear()


def predicted_1x_m_s2(config: ConfigLike, rotor_or_map, sensor: str, speed_rpm: float, *,
                      asset: str | None = None) -> float | None:
    """The 0-peak 1X acceleration [m/s^2] the comparator predicts for ``sensor`` at ``speed_rpm``
    (the map at the configured balance grade), which ``excess-response`` divides the measured 1X
    by (it judges the ratio only above ``min_speed_rpm`` and ``min_predicted_m_s2``); None outside
    the map's speeds. ``asset``: needed only when the maps hold several.
    Asked of the comparator itself (one speed and one 1X sample), so it is the value it compares with."""
    from .comparator import Comparator

    cfg = resolve_config(config)
    maps = resolve_maps(rotor_or_map)
    if asset is None:
        if len(maps) != 1:
            raise ValueError(f"predicted_1x_m_s2: give asset= (the maps hold {', '.join(sorted(maps))})")
        asset = next(iter(maps))
    comparator = Comparator(cfg, maps)
    t_ns = 1
    comparator.evaluate(SpeedSample(asset, t_ns, float(speed_rpm), t_ns), t_ns)
    prediction = comparator.evaluate(AccelSample(asset, sensor, t_ns, 1.0, "1x-peak", t_ns), t_ns).prediction
    return None if prediction is None else prediction.predicted_amplitude_m_s2


def _tick_until(comparator, alerts: list, next_tick: int, before_ns: int, last_rx: int | None,
                tick_ns: int, quiet_ns: int) -> int:
    """Run the live timer's ticks that fall before ``before_ns``; the next tick time. In a silence
    the ticks stop ``quiet_ns`` after the last sample: every stale-data deadline has passed by then."""
    if last_rx is not None and before_ns - next_tick > quiet_ns:
        stop = last_rx + quiet_ns
        while next_tick < stop:
            alerts += comparator.tick(next_tick)
            next_tick += tick_ns
        # on the same grid as the live timer, the first tick after the silence
        next_tick += (before_ns - next_tick) // tick_ns * tick_ns
    while next_tick < before_ns:
        alerts += comparator.tick(next_tick)
        next_tick += tick_ns
    return next_tick


def _receive_times(receive_ns) -> Callable[[int, int | None], int | None]:
    """``(index, timestamp_ns) -> receive time or None (the sample's default)``."""
    if receive_ns is None:
        return lambda i, ts: None
    if callable(receive_ns):
        return lambda i, ts: None if ts is None else int(receive_ns(ts))
    times = list(receive_ns)

    def at(i: int, ts) -> int:
        if i >= len(times):
            raise ValueError(f"receive_ns has {len(times)} entries, samples has more")
        return int(times[i])
    return at


def _event(item, i: int, receive_at, validator, prefix: str, last_rx: int | None):
    """One sample as the comparator's event, validated as the live monitor validates it."""
    if isinstance(item, (SpeedSample, AccelSample, Rejected)):
        rx = receive_at(i, getattr(item, "timestamp_ns", None))
        return item if rx is None or rx == item.receive_ns else replace(item, receive_ns=rx)
    key, payload = _wire(item, i, prefix)
    ts = _timestamp_of(payload)
    rx = receive_at(i, ts)
    if rx is None:
        # no usable timestamp: received when the previous sample was (a gateway with no delay)
        rx = ts if ts is not None else (last_rx or 0)
    return validator.parse(key, payload, rx)


def _wire(item, i: int, prefix: str) -> tuple[str, bytes]:
    """``(key, payload bytes)`` of a wire-form sample."""
    if isinstance(item, Mapping):
        d = dict(item)
        try:
            asset = d.pop("asset")
        except KeyError:
            raise ValueError(f"samples[{i}]: a dict sample needs 'asset' (and 'sensor' for an accelerometer)") from None
        sensor = d.pop("sensor", None)
        if sensor is not None:
            d.setdefault("kind", "1x-peak")
        key = f"{prefix}/{asset}/speed" if sensor is None else f"{prefix}/{asset}/accel/{sensor}"
        return key, json.dumps(d).encode()
    if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
        key, payload = item
        if isinstance(payload, Mapping):
            payload = json.dumps(dict(payload))
        if isinstance(payload, str):
            payload = payload.encode()
        return key, bytes(payload)
    raise TypeError(f"samples[{i}]: expected a SpeedSample/AccelSample, a dict or a (key, payload) pair, "
                    f"got {type(item).__name__}")


def _timestamp_of(payload: bytes) -> int | None:
    """The payload's ``timestamp_ns`` if it has an integer one (the validator judges the rest)."""
    try:
        ts = json.loads(payload).get("timestamp_ns")
    except (ValueError, AttributeError, UnicodeDecodeError):
        return None
    return ts if type(ts) is int else None
