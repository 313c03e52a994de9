"""Rerun recording of the monitor: speed, measured and predicted 1X amplitude per sensor, critical
speeds with their separation-margin band as reference lines, and alerts as text log entries.

The recording stream is always passed explicitly (no global recording). Samples are buffered per
entity and sent with ``rr.send_columns``: ``rr.log`` per sample manages only 21-35k samples/s
(``ecosystem-notes.md``, "Rerun"), columns millions per second.

Entity layout, per asset ``A`` and sensor ``S`` (one time-series plot per folder):
``A/speed/measured`` [rpm], ``A/speed/critical-K`` and ``A/speed/critical-K-margin-low|high`` [rpm],
``A/accel/S`` with two series per row, measured and predicted 1X 0-peak [m/s^2] (NaN when there is
no prediction), ``A/accel/S/overall-rms`` [m/s^2], ``A/alerts`` (text log).
Each ``send_columns`` call costs ~0.14 ms whatever its length (measured; 0.4-1.1 ms on a loaded
machine), so entities are few (measured and predicted share one), batches are sent every
``flush_interval_s`` (1 s), and the reference lines (two points span a line) only every
``reference_interval_s``. A flush costs one call per entity, so at a trickle (few rows per
entity) the next flush waits longer, until an entity holds ``min_rows`` rows on average, at most
``max_stale_s`` (5 s), and never longer than ``flush_interval_s`` while an alert waits: the Rerun
cost per sample stays that of a busy monitor (at 2 500 samples/s over 50 assets, 150 entities
flushed every second were ~0.1 core of a 2-core machine, measured).
Timeline ``time``: the sample's own timestamp (when the value was measured).
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np
import rerun as rr

from model.api684 import required_separation_margin_pct, separation_band_rpm

from .events import AccelSample, Alert, SpeedSample

log = logging.getLogger(__name__)

TIMELINE = "time"
APPLICATION_ID = "blower-monitor"
_LEVEL = {"info": rr.TextLogLevel.INFO, "warning": rr.TextLogLevel.WARN,
          "alarm": rr.TextLogLevel.ERROR, "danger": rr.TextLogLevel.CRITICAL}


class RerunLog:
    """Buffered writer of the monitor's state into one explicit ``rr.RecordingStream``.

    ``flush_interval_s`` [s] is the shortest flush period (alerts wait no longer), ``max_stale_s``
    [s] bounds how stale the viewer is, ``min_rows`` the mean rows per entity a flush waits for in
    between; ``max_buffered_rows`` bounds memory.
    """

    def __init__(self, recording: rr.RecordingStream, *, flush_interval_s: float = 1.0,
                 reference_interval_s: float = 10.0, max_buffered_rows: int = 200_000,
                 min_rows: int = 64, max_stale_s: float = 5.0):
        self.recording = recording
        self.flush_interval_s = float(flush_interval_s)
        self.max_stale_s = max(float(max_stale_s), self.flush_interval_s)
        self.min_rows = int(min_rows)
        self._interval_s = self.flush_interval_s      # the next flush's period (see flush)
        self.reference_interval_s = float(reference_interval_s)
        self._last_reference = -float("inf")
        self.max_buffered_rows = int(max_buffered_rows)
        self.rows_sent = 0
        self._scalars: dict[str, tuple[list[int], list[float]]] = {}
        self._pairs: dict[str, tuple[list[int], list[float]]] = {}   # entity -> (times, flat [m, p, m, p...])
        # the hot buffers by the sample's own fields (no entity string formatted per sample):
        self._speed: dict[str, tuple[str, list[int], list[float]]] = {}              # asset -> (entity, t, v)
        self._pair_of: dict[tuple[str, str], tuple[list[int], list[float]]] = {}     # (asset, sensor) -> _pairs[e]
        self._texts: dict[str, tuple[list[int], list[str], list[str]]] = {}
        self._buffered = 0
        self._styled: set[str] = set()
        self._references: dict[str, list[tuple[str, float]]] = {}   # asset -> (entity, speed_rpm)
        self._asset_span: dict[str, tuple[int, int]] = {}           # asset -> (t_min, t_max) this batch
        self._rows_since: float | None = None     # when maybe_flush first saw the buffered rows
        self._texts_since: float | None = None    # ... the buffered alerts
        self._closed = False

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def open(cls, path: str | Path | None, *, connect_url: str | None = None, spawn: bool = False,
             application_id: str = APPLICATION_ID, recording_id: str | None = None, **kwargs) -> "RerunLog":
        """A recording saved to ``path`` (``.rrd``), and/or streamed live to a viewer.

        ``connect_url``: a running viewer's gRPC URL (start it with ``rerun --bind 127.0.0.1``: the CLI
        binds every interface otherwise). ``spawn``: start a local viewer and stream to it.
        """
        rec = rr.RecordingStream(application_id, recording_id=recording_id)
        sinks = []
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(path)))
        if connect_url:
            sinks.append(rr.GrpcSink(connect_url))
        if spawn:
            rec.spawn(connect=False)
            sinks.append(rr.GrpcSink())
        if not sinks:
            raise ValueError("RerunLog.open: give a path, a connect_url or spawn=True")
        rec.set_sinks(*sinks)
        log.info("Rerun: recording to %s%s", path, f", viewer {connect_url or 'spawned'}" if connect_url or spawn else "")
        return cls(rec, **kwargs)

    # -- static context -----------------------------------------------------------------------
    def set_map(self, asset: str, response_map) -> None:
        """Critical speeds and separation-margin bands of ``asset`` as reference lines on the speed plot."""
        refs = []
        for k, (nc, af) in enumerate(zip(response_map.critical_speeds_rpm, response_map.amplification_factors), 1):
            nc = float(nc)
            low, high = separation_band_rpm(nc, af)  # the comparator's band (model.api684)
            base = f"{asset}/speed/critical-{k}"
            refs.append((base, nc))
            self._style(base, f"critical {k} ({nc:.0f} rpm, AF {af:.1f})", (200, 60, 60), 1.0)
            # below Nc the critical is above the operating speed, and the other way round
            for edge, value, above in (("low", low, True), ("high", high, False)):
                margin = required_separation_margin_pct(af, critical_below_operating=not above)
                if math.isfinite(value):
                    refs.append((f"{base}-margin-{edge}", value))
                    self._style(f"{base}-margin-{edge}", f"critical {k} margin {margin:.1f} % ({edge})",
                                (230, 160, 160), 0.5)
        self._references[asset] = refs
        # the series styles now rather than at each entity's first sample: ~0.3 ms per rr.log, which
        # for 100 assets was ~0.1 s of recorder work in the first second of data (measured)
        self._style(f"{asset}/speed/measured", "speed [rpm]", (40, 40, 40))
        for name, quantity in zip(response_map.sensor_names, response_map.sensor_quantities):
            if quantity == "acceleration":
                self._style_pair(asset, name)
        self.recording.log(f"{asset}/map", rr.TextDocument(
            f"response map {response_map.content_hash}: criticals "
            + ", ".join(f"{float(n):.0f} rpm" for n in response_map.critical_speeds_rpm)), static=True)

    def _style_pair(self, asset: str, sensor: str) -> str:
        """Style the 1X entity of a sensor (measured and predicted series) once; returns its path."""
        entity = f"{asset}/accel/{sensor}"
        if entity not in self._styled:
            self._styled.add(entity)
            self.recording.log(entity, rr.SeriesLines(
                names=[f"{sensor} measured 1X 0-peak [m/s^2]", f"{sensor} predicted 1X 0-peak [m/s^2]"],
                colors=[(30, 100, 200), (230, 140, 20)], widths=[1.5, 1.5]), static=True)
        return entity

    def _style(self, entity: str, name: str, color=None, width: float = 1.5) -> None:
        if entity in self._styled:
            return
        self._styled.add(entity)
        kw = {"names": [name], "widths": [width]}
        if color is not None:
            kw["colors"] = [color]
        self.recording.log(entity, rr.SeriesLines(**kw), static=True)

    # -- samples ----------------------------------------------------------------------------------
    def _scalar(self, entity: str, t_ns: int, value: float) -> None:
        buf = self._scalars.get(entity)
        if buf is None:
            buf = self._scalars[entity] = ([], [])
        buf[0].append(t_ns)
        buf[1].append(value)
        self._buffered += 1
        if self._buffered >= self.max_buffered_rows:
            self.flush()

    def log_speed(self, s: SpeedSample) -> None:
        buf = self._speed.get(s.asset)
        if buf is None:
            entity = f"{s.asset}/speed/measured"
            if entity not in self._styled:
                self._style(entity, "speed [rpm]", (40, 40, 40))
            buf = self._speed[s.asset] = (entity, [], [])
        buf[1].append(s.timestamp_ns)
        buf[2].append(s.speed_rpm)
        self._buffered += 1
        if self._buffered >= self.max_buffered_rows:
            self.flush()

    def log_accel(self, a: AccelSample, predicted_m_s2: float = math.nan) -> None:
        """A 1X sample with the prediction it was compared with (NaN: none), or an overall value."""
        if a.kind != "1x-peak":
            entity = f"{a.asset}/accel/{a.sensor}/overall-rms"
            if entity not in self._styled:
                self._style(entity, f"{a.sensor} overall r.m.s. [m/s^2]", (120, 120, 200))
            self._scalar(entity, a.timestamp_ns, a.amplitude_m_s2)
            return
        buf = self._pair_of.get((a.asset, a.sensor))
        if buf is None:
            entity = self._style_pair(a.asset, a.sensor)
            buf = self._pair_of[(a.asset, a.sensor)] = self._pairs[entity] = ([], [])
        buf[0].append(a.timestamp_ns)
        buf[1].append(a.amplitude_m_s2)
        buf[1].append(predicted_m_s2)
        self._buffered += 1
        if self._buffered >= self.max_buffered_rows:
            self.flush()

    def log_unbalance(self, estimate: dict) -> None:
        """A live unbalance estimate (``monitor.unbalance_estimate``): each plane's equivalent
        ISO 21940-11 grade [mm/s], one series per plane."""
        for plane in estimate["planes"]:
            entity = f"{estimate['asset']}/unbalance/{plane['name']}"
            if entity not in self._styled:
                self._style(entity, f"{plane['name']} unbalance grade G [mm/s]")
            self._scalar(entity, estimate["timestamp_ns"], plane["equivalent_grade_mm_s"])

    def log_alert(self, a: Alert) -> None:
        entity = f"{a.asset}/alerts"
        buf = self._texts.get(entity)
        if buf is None:
            buf = self._texts[entity] = ([], [], [])
        buf[0].append(a.timestamp_ns)
        buf[1].append(f"[{a.state}] {a.rule}{' ' + a.sensor if a.sensor else ''}: {a.message}")
        buf[2].append(_LEVEL.get(a.severity, rr.TextLogLevel.INFO))
        self._buffered += 1

    # -- flushing --------------------------------------------------------------------------------
    def maybe_flush(self) -> None:
        """Flush when the oldest buffered row (seen by the first call after it) is a period old."""
        if not self._buffered:
            return
        now = time.monotonic()
        if self._rows_since is None:
            self._rows_since = now
        if self._texts and self._texts_since is None:
            self._texts_since = now
        if now - self._rows_since >= self._interval_s:
            self.flush()
        elif self._texts_since is not None and now - self._texts_since >= self.flush_interval_s:
            self._flush_texts()     # alerts are few: their entities alone, every flush_interval_s

    def flush(self) -> None:
        """Send every buffered column (one ``send_columns`` per entity); the next period is the one
        that would have given ``min_rows`` rows per entity at this flush's rate (within
        ``flush_interval_s`` .. ``max_stale_s``)."""
        since, self._rows_since = self._rows_since, None
        if not self._buffered:
            return
        rec = self.recording
        rows0 = self.rows_sent
        # over how long these rows came (a flush without maybe_flush, on max_buffered_rows: "at once")
        period_s = 1e-3 if since is None else max(time.monotonic() - since, 1e-3)
        calls = 0
        for asset, (entity, times, values) in self._speed.items():
            if times:
                # first and latest speed time since the reference lines were last drawn
                span = self._asset_span.get(asset)
                self._asset_span[asset] = (times[0] if span is None else span[0], times[-1])
                self._scalars[entity] = (times, values)
        now = time.monotonic()
        if now - self._last_reference >= self.reference_interval_s:
            self._last_reference = now
            for asset, (t0, t1) in self._asset_span.items():
                # two points per span draw a horizontal line up to the newest sample
                for entity, value in self._references.get(asset, ()):
                    buf = self._scalars.setdefault(entity, ([], []))
                    buf[0].extend((t0, t1))
                    buf[1].extend((value, value))
            self._asset_span = {}
        for entity, (times, values) in self._scalars.items():
            if times:
                rr.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, timestamp=np.asarray(times, dtype="datetime64[ns]"))],
                                columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
                                recording=rec)
                self.rows_sent += len(times)
                calls += 1
        for entity, (times, values) in self._pairs.items():
            if times:
                rr.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, timestamp=np.asarray(times, dtype="datetime64[ns]"))],
                                # (rows, 2): Scalars.columns partitions it in rows of two itself
                                columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64).reshape(-1, 2)),
                                recording=rec)
                self.rows_sent += len(times)
                calls += 1
        if calls:
            rows_per_s = (self.rows_sent - rows0) / calls / period_s
            self._interval_s = min(self.max_stale_s, max(self.flush_interval_s, self.min_rows / max(rows_per_s, 1e-9)))
        self._flush_texts()
        self._scalars = {}
        self._pairs = {}
        self._speed = {}
        self._pair_of = {}
        self._buffered = 0

    def _flush_texts(self) -> None:
        """Send the buffered alerts (one ``send_columns`` per asset's ``alerts`` entity)."""
        for entity, (times, texts, levels) in self._texts.items():
            rr.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, timestamp=np.asarray(times, dtype="datetime64[ns]"))],
                            columns=rr.TextLog.columns(text=texts, level=levels), recording=self.recording)
            self.rows_sent += len(times)
            self._buffered -= len(times)
        self._texts = {}
        self._texts_since = None

    def close(self) -> None:
        """Flush and finish the recording (the ``.rrd`` gets its footer). Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._last_reference = -float("inf")   # the reference lines reach the last sample
        self._buffered += 1
        self.flush()
        self.recording.flush(timeout_sec=10.0)
        self.recording.disconnect()

    finish = close

    def __enter__(self) -> "RerunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
