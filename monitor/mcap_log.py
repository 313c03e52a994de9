"""MCAP log of everything the monitor sees and decides (its reader is :mod:`monitor.mcap_read`).

Channels are named after the Zenoh keys (``interfaces.md``, "Key expressions"), as a Zenoh
recorder would write them, so a Foxglove user plots one sensor's channel without a filter:

- ``PREFIX/ASSET/speed``, ``PREFIX/ASSET/accel/SENSOR``: the accepted samples, on the key they
  arrived on;
- ``PREFIX/ASSET/prediction/SENSOR``: the model's 1X prediction for each accelerometer sample;
- ``PREFIX/ASSET/alert``, ``PREFIX/ASSET/status`` (and ``PREFIX/_monitor/status``): what the
  monitor published;
- ``PREFIX/ASSET/rejected``: rejected samples of a known asset; ``PREFIX/rejected`` the rest (a
  key naming no known asset gets no channel of its own: garbage keys must not grow the channel list);
- ``PREFIX/ASSET/map``: the response map the monitor uses from that message on (its hash, source
  and the name of the attachment that holds its bytes).

Each channel's metadata ``record`` names its record kind, one of :data:`TOPICS` (the fixed topic
names of earlier logs, ``/monitor/speed`` ...); the reader gives every message its kind as
``LogMessage.topic``, so code reading a log works on old and new files alike. Every channel
numbers its messages (MCAP ``sequence``, from 1, continued across rotated files).

A file is self-describing (``interfaces.md``, "The log carries what is needed to replay it"):
attachments ``map/ASSET/CONTENT_HASH.npz`` (every response map used, also those that came from a
model process, and replacements) and ``rotor/ASSET/SHA256.toml`` (the rotor files given); the
monitor adds metadata ``config`` (the validated configuration after every ``--set``, JSON),
``software`` (package version, ``git describe``) and ``command_line``; the header's ``library``
names the version too. Attachments and metadata are repeated in every rotated file, and the maps
in use are re-announced at the start of each, so each file replays alone.

For samples, MCAP *log time* is the monitor's receive time and *publish time* is the sample's own
``timestamp_ns`` (issue 4, "Logging"); predictions carry their sample's times; alerts and status
are logged at the processing time that produced them.

Loss after SIGKILL: the MCAP writer keeps its open chunk in memory and a killed process loses it
(``ecosystem-notes.md``, "MCAP": 2 461 of 20 000 messages with 1 MiB chunks). ``Writer.flush()``
closes the chunk, so the log is flushed every ``flush_interval_s`` of wall time (checked on every
write and on :meth:`McapLog.maybe_flush`, which the service calls when idle): the loss is bounded by
that interval plus the idle poll period.
"""

from __future__ import annotations

import base64
import hashlib
import json
import logging
import os
import secrets
import subprocess
import time
import tomllib
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import orjson
from mcap.decoder import DecoderFactory as _McapDecoderFactory
from mcap.writer import CompressionType

from .events import AccelSample, Alert, Prediction, Rejected, SpeedSample
from .mcap_writer import McapChunkWriter
from .payloads import _ACCEL_KINDS, short_repr

log = logging.getLogger(__name__)

# Record kinds: the topic names of the logs before issue 9, now the ``record`` of a channel's
# metadata and the ``topic`` the reader gives each message.
TOPIC_SPEED = "/monitor/speed"
TOPIC_ACCEL = "/monitor/accel"
TOPIC_REJECTED = "/monitor/rejected"
TOPIC_PREDICTION = "/monitor/prediction"
TOPIC_ALERT = "/monitor/alert"
TOPIC_STATUS = "/monitor/status"
TOPIC_MAP = "/monitor/map"
TOPIC_UNBALANCE = "/monitor/unbalance"

#: The channel metadata key naming a channel's record kind.
CHANNEL_RECORD_KEY = "record"
#: Names of the metadata records the monitor writes (see the module docstring).
METADATA_CONFIG, METADATA_SOFTWARE, METADATA_COMMAND_LINE = "config", "software", "command_line"
MAP_ATTACHMENT_PREFIX, ROTOR_ATTACHMENT_PREFIX = "map/", "rotor/"
PACKAGE = "blower-vibration-monitor"

#: Raw payload bytes kept in a rejected record; an oversized payload is cut here (its size is kept).
REJECTED_PAYLOAD_KEEP_BYTES = 4096

_NS = {"type": "integer", "description": "ns since the Unix epoch (UTC)"}
_KEY = {"type": ["string", "null"], "description": "zenoh key expression the sample arrived on"}

SCHEMAS: dict[str, dict] = {
    TOPIC_SPEED: {
        "title": "blower.SpeedSample", "type": "object",
        "properties": {"key": _KEY, "asset": {"type": "string"}, "timestamp_ns": _NS, "receive_ns": _NS,
                       "speed_rpm": {"type": "number", "description": "shaft speed [rpm]"}},
        "required": ["asset", "timestamp_ns", "receive_ns", "speed_rpm"],
    },
    TOPIC_ACCEL: {
        "title": "blower.AccelSample", "type": "object",
        "properties": {"key": _KEY, "asset": {"type": "string"}, "sensor": {"type": "string"},
                       "timestamp_ns": _NS, "receive_ns": _NS,
                       "amplitude_m_s2": {"type": "number",
                                          "description": "acceleration [m/s^2]: 0-peak for 1x-peak, r.m.s. for overall-rms"},
                       "kind": {"enum": ["1x-peak", "overall-rms"]},
                       "phase_deg": {"type": ["number", "null"], "description": "1X phase [deg]"}},
        "required": ["asset", "sensor", "timestamp_ns", "receive_ns", "amplitude_m_s2", "kind"],
    },
    TOPIC_REJECTED: {
        "title": "blower.RejectedSample", "type": "object",
        "properties": {"key": {"type": "string"}, "reason": {"type": "string"}, "detail": {"type": "string"},
                       "receive_ns": _NS,
                       "payload_base64": {"type": "string", "description": "raw payload (first bytes if oversized)"},
                       "payload_size": {"type": "integer", "description": "full payload size [bytes]"},
                       "payload_truncated": {"type": "boolean"}},
        "required": ["key", "reason", "detail", "receive_ns", "payload_base64", "payload_size"],
    },
    TOPIC_PREDICTION: {
        "title": "blower.Prediction", "type": "object",
        "properties": {"asset": {"type": "string"}, "sensor": {"type": "string"}, "timestamp_ns": _NS,
                       "speed_rpm": {"type": "number"},
                       "predicted_amplitude_m_s2": {"type": ["number", "null"], "description": "0-peak [m/s^2]"},
                       "measured_amplitude_m_s2": {"type": "number", "description": "0-peak [m/s^2]"},
                       "ratio": {"type": ["number", "null"], "description": "measured / predicted"},
                       "map_hash": {"type": "string"}},
        "required": ["asset", "sensor", "timestamp_ns", "speed_rpm", "measured_amplitude_m_s2", "map_hash"],
    },
    TOPIC_ALERT: {
        "title": "blower.Alert", "type": "object",
        "properties": {"timestamp_ns": _NS, "asset": {"type": "string"}, "rule": {"type": "string"},
                       "state": {"enum": ["raised", "cleared"]},
                       "severity": {"enum": ["info", "warning", "alarm", "danger"]},
                       "sensor": {"type": ["string", "null"]}, "message": {"type": "string"},
                       "values": {"type": "object"},
                       "monitor_id": {"type": "string", "description": "the monitor that computed it"},
                       "published": {"type": "boolean",
                                     "description": "put on Zenoh (false: a standby's evaluation, held)"},
                       "trigger_stream": {"type": ["string", "null"],
                                          "description": "stream of the sample that computed it (speed, accel/SENSOR/KIND)"},
                       "trigger_timestamp_ns": {"anyOf": [_NS, {"type": "null"}],
                                                "description": "that sample's timestamp as its gateway stamped it"}},
        "required": ["timestamp_ns", "asset", "rule", "state", "severity", "message"],
    },
    TOPIC_STATUS: {
        "title": "blower.Status", "type": "object",
        "properties": {"asset": {"type": "string"}, "timestamp_ns": _NS},
        "required": ["asset", "timestamp_ns"], "additionalProperties": True,
    },
    TOPIC_UNBALANCE: {
        "title": "blower.UnbalanceEstimate", "type": "object",
        "properties": {"asset": {"type": "string"}, "timestamp_ns": _NS, "speed_rpm": {"type": "number"},
                       "planes": {"type": "array", "description": "per balancing plane, as blower-model balance"},
                       "max_grade_mm_s": {"type": "number", "description": "worst plane's ISO 21940-11 grade [mm/s]"},
                       "residual_rms_m_s2": {"type": "number"}, "map_hash": {"type": "string"}},
        "required": ["asset", "timestamp_ns", "speed_rpm", "planes"], "additionalProperties": True,
    },
    TOPIC_MAP: {
        "title": "blower.MapInUse", "type": "object",
        "properties": {"asset": {"type": "string"}, "timestamp_ns": _NS,
                       "content_hash": {"type": "string", "description": "the response map's content hash"},
                       "source": {"type": "string", "description": "rotor file, map file or model process"},
                       "attachment": {"type": "string", "description": "name of the attachment with the map's .npz"},
                       "critical_speeds_rpm": {"type": "array", "items": {"type": "number"}},
                       "clears_alerts": {"type": "integer",
                                         "description": "alert records right after this one that the change cleared"}},
        "required": ["asset", "timestamp_ns", "content_hash", "attachment"],
    },
}
TOPICS = tuple(SCHEMAS)


def map_attachment_name(asset: str, content_hash: str) -> str:
    """The attachment that holds a response map's ``.npz`` bytes (replay finds maps by hash)."""
    return f"{MAP_ATTACHMENT_PREFIX}{asset}/{content_hash}.npz"


def software_version(with_git: bool = True) -> dict[str, str]:
    """``{"package": version, "git": describe}`` of this code; ``git`` is "" outside a checkout."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        package = version(PACKAGE)
    except PackageNotFoundError:
        package = "unknown"
    git = ""
    if with_git:
        try:
            done = subprocess.run(["git", "describe", "--always", "--dirty", "--tags"], cwd=Path(__file__).parent,
                                  capture_output=True, text=True, timeout=5.0, check=False)
            git = done.stdout.strip() if done.returncode == 0 else ""
        except (OSError, subprocess.SubprocessError):
            git = ""
    return {"package": package, "git": git}


def library_name(software: dict[str, str]) -> str:
    """The MCAP header's ``library``: ``blower-monitor 0.1.0 (git describe)``."""
    return f"blower-monitor {software['package']}" + (f" ({software['git']})" if software.get("git") else "")


_COMPRESSION_NAME = {CompressionType.ZSTD: "zstd", CompressionType.LZ4: "lz4", CompressionType.NONE: ""}
#: orjson writes NaN and +-inf as null (JSON has none) and numpy scalars as numbers.
_ORJSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


def _finite_or_none(x):
    # JSON has no NaN/Infinity; a prediction outside the map grid is NaN and is written as null
    return x if x is None or x == x and x not in (float("inf"), float("-inf")) else None


def _dumps(obj) -> bytes:
    """One record's JSON: compact, UTF-8, NaN and infinities as null."""
    return orjson.dumps(obj, option=_ORJSON_OPTIONS)


def new_run_id() -> str:
    """A writing process's part of its file names: the pid (which process on this host) and 4 random
    hex digits (two hosts writing to one shared folder may have the same pid)."""
    return f"{os.getpid()}-{secrets.token_hex(2)}"


class McapLog:
    """A ``with``-able, rotating MCAP writer for the monitor's channels.

    Parameters
    ----------
    log_dir : folder for the files (created).
    basename : file name stem; files are ``{basename}-{UTC start}-{run_id}-{index:03d}.mcap``.
    run_id : this writer's part of the name (default: pid and a random suffix); files are created
        exclusively, so a second writer with the same name fails instead of corrupting the first.
    max_bytes : rotate when the current file exceeds this size [bytes] (checked at each flush).
    max_seconds : rotate when the current file is older than this [s] of wall time.
    flush_interval_s : close the open chunk at least this often [s]; bounds the loss after a SIGKILL.
    chunk_size : MCAP chunk size [bytes]; a chunk is also closed when it fills.
    zstd_level : zstd compression level (``monitor.mcap_writer.McapChunkWriter``).
    prefix : the Zenoh key prefix the channel names start with.
    library : the header's ``library`` (default: ``blower-monitor`` and the package version).
    """

    def __init__(self, log_dir, *, basename: str = "monitor", max_bytes: int = 512 * 1024 * 1024,
                 max_seconds: float = 3600.0, flush_interval_s: float = 0.5, chunk_size: int = 1024 * 1024,
                 compression: CompressionType = CompressionType.ZSTD, zstd_level: int = 3, run_id: str | None = None,
                 prefix: str = "blower", library: str | None = None):
        if flush_interval_s <= 0 or max_bytes <= 0 or max_seconds <= 0:
            raise ValueError("McapLog: flush_interval_s, max_bytes and max_seconds must be positive")
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.basename = basename
        self.run_id = run_id or new_run_id()
        self.max_bytes = int(max_bytes)
        self.max_seconds = float(max_seconds)
        self.flush_interval_s = float(flush_interval_s)
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.zstd_level = int(zstd_level)
        self.prefix = prefix
        self.library = library if library is not None else library_name(software_version(with_git=False))
        self.paths: list[Path] = []
        self.messages_written = 0
        self._metadata: dict[str, dict[str, str]] = {}
        # name -> (media type, bytes, log time): repeated in every rotated file
        self._attachments: dict[str, tuple[str, bytes, int]] = {}
        self._maps_in_use: dict[str, dict] = {}     # asset -> its latest map record
        self._assets: set[str] = set()              # assets with channels of their own
        self._kinds: dict[str, str] = {}            # channel topic -> record kind, across files
        self._sequences: dict[str, int] = {}        # channel topic -> last sequence, across files
        self._file = None
        self._writer: McapChunkWriter | None = None
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}         # channel topic -> id in the current file
        self._finished = False
        self._open_next()

    # -- lifecycle ----------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """The file being written now."""
        return self.paths[-1]

    def _open_next(self) -> None:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        path = self.log_dir / f"{self.basename}-{stamp}-{self.run_id}-{len(self.paths):03d}.mcap"
        self._file = open(path, "xb")   # never another writer's file (two monitors, one folder)
        self._writer = McapChunkWriter(self._file, chunk_size=self.chunk_size,
                                       compression=_COMPRESSION_NAME[self.compression], zstd_level=self.zstd_level)
        self._writer.start(profile="", library=self.library)
        self._schema_ids = {kind: self._writer.register_schema(name=schema["title"], encoding="jsonschema",
                                                               data=json.dumps(schema).encode())
                            for kind, schema in SCHEMAS.items()}
        self._channels = {}
        for topic, kind in self._kinds.items():     # a rotated file keeps its predecessor's channels
            self._register(topic, kind)
        for name, data in self._metadata.items():
            self._writer.add_metadata(name, data)
        for name, (media_type, data, log_ns) in self._attachments.items():
            self._writer.add_attachment(name, media_type, data, log_ns, log_ns)
        self._writer.flush()   # header and channels reach the disk before the first chunk
        self.paths.append(path)
        self._opened_at = time.monotonic()
        self._last_flush = self._opened_at
        now = time.time_ns()
        for record in self._maps_in_use.values():   # each file says which maps are in use from its start
            self._add(TOPIC_MAP, self._topic(record["asset"], "map"), now, now, dict(record, clears_alerts=0))
        log.info("MCAP log: writing %s", path)

    def _close_current(self) -> None:
        if self._writer is not None:
            for topic, channel_id in self._channels.items():
                self._sequences[topic] = self._writer.last_sequence(channel_id)
            self._writer.finish()
            self._file.close()
            self._writer = None
            self._file = None
            self._channels = {}     # a write after finish finds no channel and raises in _channel

    def finish(self) -> None:
        """Write the summary and footer and close the file. Idempotent."""
        if self._finished:
            return
        self._finished = True
        self._close_current()
        log.info("MCAP log: finished %s (%d messages in %d file(s))", self.path, self.messages_written,
                 len(self.paths))

    close = finish

    def __enter__(self) -> "McapLog":
        return self

    def __exit__(self, *exc) -> None:
        self.finish()

    def add_metadata(self, name: str, data: dict) -> None:
        """A metadata record (string values) in this file and every later rotated file."""
        data = {str(k): str(v) for k, v in data.items()}
        self._metadata[name] = data
        if self._writer is not None:
            self._writer.add_metadata(name, data)

    def add_attachment(self, name: str, data: bytes, media_type: str, log_ns: int | None = None) -> None:
        """An attachment in this file and every later rotated file; a name already attached is kept
        as it is (names carry content hashes)."""
        if name in self._attachments:
            return
        log_ns = time.time_ns() if log_ns is None else int(log_ns)
        self._attachments[name] = (media_type, bytes(data), log_ns)
        if self._writer is not None:
            self._writer.add_attachment(name, media_type, data, log_ns, log_ns)

    def add_rotor_file(self, path, asset: str | None = None) -> str:
        """Attach a rotor file's bytes as ``rotor/ASSET/SHA256.toml``; returns the name."""
        data = Path(path).read_bytes()
        if asset is None:
            try:
                asset = str(tomllib.loads(data.decode("utf-8"))["rotor"]["name"])
            except (UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
                asset = Path(path).stem
        name = f"{ROTOR_ATTACHMENT_PREFIX}{asset}/{hashlib.sha256(data).hexdigest()}.toml"
        self.add_attachment(name, data, "application/toml")
        return name

    def add_run_metadata(self, config, argv=None) -> None:
        """The metadata a replay of this file needs besides its maps (module docstring): ``config``
        (a ``MonitorConfig`` as validated, JSON), ``software`` and ``command_line`` (``argv``,
        default ``sys.argv``)."""
        import shlex
        import sys

        argv = list(sys.argv if argv is None else argv)
        self.add_metadata(METADATA_CONFIG, {"format": "json", "data": config.model_dump_json()})
        self.add_metadata(METADATA_SOFTWARE, dict(software_version(), python=sys.version.split()[0]))
        self.add_metadata(METADATA_COMMAND_LINE, {"argv": json.dumps(argv), "text": shlex.join(argv),
                                                  "pid": os.getpid()})

    def write_map(self, asset: str, response_map, source: str, log_ns: int, clears_alerts: int = 0) -> None:
        """The map ``asset`` is monitored with from here on: its ``.npz`` as an attachment and a
        record on ``PREFIX/ASSET/map`` in the message order (replay switches maps exactly there)."""
        name = map_attachment_name(asset, response_map.content_hash)
        if name not in self._attachments:
            self.add_attachment(name, response_map.to_bytes(), "application/x-npz", log_ns)
        record = {"asset": asset, "timestamp_ns": int(log_ns), "content_hash": response_map.content_hash,
                  "source": source, "attachment": name,
                  "critical_speeds_rpm": [float(n) for n in response_map.critical_speeds_rpm],
                  "clears_alerts": int(clears_alerts)}
        self._maps_in_use[asset] = record
        self._assets.add(asset)
        self._add(TOPIC_MAP, self._topic(asset, "map"), log_ns, log_ns, record)
        # earlier readers found the map in this metadata record; kept for them
        self.add_metadata(f"map/{asset}", {"content_hash": response_map.content_hash, "source": source,
                                           "critical_speeds_rpm": json.dumps(record["critical_speeds_rpm"])})

    def maybe_flush(self) -> None:
        """Flush if the flush interval has passed, and rotate when due. Cheap; call it often."""
        if self._writer is None:
            return
        now = time.monotonic()
        if now - self._last_flush >= self.flush_interval_s:
            self.flush()
            if self._writer.tell() >= self.max_bytes or now - self._opened_at >= self.max_seconds:
                self._close_current()
                self._open_next()

    def flush(self) -> None:
        """Close the open chunk and push it to the OS (survives a SIGKILL, not a power cut)."""
        if self._writer is not None:
            self._writer.flush()
            self._last_flush = time.monotonic()

    # -- channels -----------------------------------------------------------------------------
    def _topic(self, asset: str, suffix: str) -> str:
        return f"{self.prefix}/{asset}/{suffix}"

    def _register(self, topic: str, kind: str) -> int:
        channel_id = self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=self._schema_ids[kind],
            metadata={CHANNEL_RECORD_KEY: kind}, last_sequence=self._sequences.get(topic, 0))
        return channel_id

    def _channel(self, topic: str, kind: str) -> int:
        """The id of ``topic``'s channel in the current file, registered on first use."""
        if self._writer is None:
            raise RuntimeError(f"McapLog: {self.path} is finished; cannot write {topic}")
        known = self._kinds.setdefault(topic, kind)
        if known != kind:
            raise ValueError(f"McapLog: channel {topic} holds {known} records, not {kind}")
        channel_id = self._channels.get(topic)
        return channel_id if channel_id is not None else self._register(topic, kind)

    def _rejected_topic(self, key) -> str:
        # a key of a known asset gets that asset's channel; any other (garbage) key the shared one
        head = f"{self.prefix}/"
        if isinstance(key, str) and key.startswith(head):
            asset = key[len(head):].split("/", 1)[0]
            if asset in self._assets:
                return self._topic(asset, "rejected")
        return f"{self.prefix}/rejected"

    # -- writing ------------------------------------------------------------------------------
    def _add(self, kind: str, topic: str, log_ns: int, publish_ns: int, obj: dict) -> None:
        self._raw(self._channel(topic, kind), int(log_ns), int(publish_ns), _dumps(obj))

    def _raw(self, channel_id: int, log_ns: int, publish_ns: int, data: bytes) -> None:
        self._writer.add_message(channel_id, log_ns, data, publish_ns)
        self.messages_written += 1
        if self.messages_written & 63 == 0:   # the clock is read every 64 messages, not every one
            self.maybe_flush()

    # The hot records go straight to orjson: json.dumps of a dict cost as much as the MCAP write
    # itself (~4 us of ~15 us per message), and orjson.dumps is faster than the hand-made f-string
    # formatting that replaced it, for the same bytes on ordinary values (bench/bench_replay.py
    # prints the ratio). The channel is one dict look-up by key (registered on a miss).
    def _sample_channel(self, topic: str, kind: str, asset: str) -> int:
        """The channel of a sample's key: one dict look-up, registered (and the asset noted) on a miss."""
        channel_id = self._channels.get(topic)
        if channel_id is None:
            channel_id = self._channel(topic, kind)
            self._assets.add(asset)
        return channel_id

    def write_speed(self, s: SpeedSample, key: str | None = None) -> None:
        channel_id = self._sample_channel(key or f"{self.prefix}/{s.asset}/speed", TOPIC_SPEED, s.asset)
        self._raw(channel_id, s.receive_ns, s.timestamp_ns, orjson.dumps(
            {"key": key, "asset": s.asset, "timestamp_ns": s.timestamp_ns, "receive_ns": s.receive_ns,
             "speed_rpm": s.speed_rpm}, option=_ORJSON_OPTIONS))

    def write_accel(self, a: AccelSample, key: str | None = None) -> None:
        channel_id = self._sample_channel(key or f"{self.prefix}/{a.asset}/accel/{a.sensor}", TOPIC_ACCEL, a.asset)
        self._raw(channel_id, a.receive_ns, a.timestamp_ns, orjson.dumps(
            {"key": key, "asset": a.asset, "sensor": a.sensor, "timestamp_ns": a.timestamp_ns,
             "receive_ns": a.receive_ns, "amplitude_m_s2": a.amplitude_m_s2, "kind": a.kind,
             "phase_deg": a.phase_deg}, option=_ORJSON_OPTIONS))

    def write_sample(self, sample: SpeedSample | AccelSample, key: str | None = None) -> None:
        if isinstance(sample, SpeedSample):
            self.write_speed(sample, key)
        else:
            self.write_accel(sample, key)

    def write_rejected(self, r: Rejected) -> None:
        payload = bytes(r.payload)
        kept = payload[:REJECTED_PAYLOAD_KEEP_BYTES]
        self._add(TOPIC_REJECTED, self._rejected_topic(r.key), r.receive_ns, r.receive_ns,
                  {"key": r.key, "reason": r.reason, "detail": r.detail, "receive_ns": r.receive_ns,
                   "payload_base64": base64.b64encode(kept).decode("ascii"), "payload_size": len(payload),
                   "payload_truncated": len(kept) < len(payload)})

    def write_prediction(self, p: Prediction, receive_ns: int) -> None:
        topic = f"{self.prefix}/{p.asset}/prediction/{p.sensor}"
        channel_id = self._channels.get(topic)
        if channel_id is None:
            channel_id = self._channel(topic, TOPIC_PREDICTION)
        self._raw(channel_id, receive_ns, p.timestamp_ns, orjson.dumps(
            {"asset": p.asset, "sensor": p.sensor, "timestamp_ns": p.timestamp_ns, "speed_rpm": p.speed_rpm,
             "predicted_amplitude_m_s2": p.predicted_amplitude_m_s2,
             "measured_amplitude_m_s2": p.measured_amplitude_m_s2, "ratio": p.ratio, "map_hash": p.map_hash},
            option=_ORJSON_OPTIONS))

    def write_alert(self, a: Alert, log_ns: int, extra: dict | None = None) -> None:
        """``extra``: fields beside the transition (a live monitor's ``monitor_id`` and ``published``)."""
        d = a.to_dict() if not extra else dict(a.to_dict(), **extra)
        self._add(TOPIC_ALERT, self._topic(a.asset, "alert"), log_ns, a.timestamp_ns, json_safe(d))

    def write_status(self, status: dict, log_ns: int) -> None:
        obj = json_safe(dict(status))
        obj.setdefault("timestamp_ns", int(log_ns))
        asset = obj.get("asset")
        topic = self._topic(asset, "status") if isinstance(asset, str) and asset else f"{self.prefix}/status"
        self._add(TOPIC_STATUS, topic, log_ns, obj["timestamp_ns"], obj)

    def write_unbalance(self, estimate: dict, log_ns: int) -> None:
        """A live unbalance estimate (``monitor.unbalance_estimate``) on ``PREFIX/ASSET/unbalance``."""
        obj = json_safe(dict(estimate))
        self._add(TOPIC_UNBALANCE, self._topic(obj["asset"], "unbalance"), log_ns, obj["timestamp_ns"], obj)


def json_safe(obj):
    """Replace non-finite floats (and numpy scalars) so the record is strict JSON."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    try:
        f = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    if hasattr(obj, "dtype") and getattr(obj.dtype, "kind", "") in "iu":
        return int(obj)
    return _finite_or_none(f)


# -- reading --------------------------------------------------------------------------------------
class JsonDecoderFactory(_McapDecoderFactory):
    """``mcap`` ships no JSON decoder; pass this to ``make_reader(..., decoder_factories=[...])``."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return lambda data: json.loads(data)
        return None


@dataclass(frozen=True, slots=True)
class LogMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: dict


def read_log(path):
    """Every intact message of one MCAP file, with what was skipped: :func:`monitor.mcap_read.recover_log`."""
    from .mcap_read import recover_log  # mcap_read imports LogMessage from here

    return recover_log(path)


# -- checking a logged record before it is replayed -----------------------------------------------
# A log from elsewhere (a Zenoh recorder, a hand-edited file, another tool) may hold records of our
# kinds whose fields are null, missing or of another JSON type; replaying one must reject it, as the
# live monitor rejects such a payload (``interfaces.md``, "Bad input on the wire"), never crash.
# Reasons are the wire's (``monitor.payloads.REJECT_REASONS``).


def _text(v):
    return None if type(v) is str else "wrong-type"


def _text_or_null(v):
    return None if v is None or type(v) is str else "wrong-type"


def _time_ns(v):
    # a JSON integer (type is int: a bool is no timestamp), ns since the epoch, so not negative
    if type(v) is not int:
        return "wrong-type"
    return "negative" if v < 0 else None


def _amount(v):
    # a JSON number, finite and not negative (speed [rpm], amplitude [m/s^2]), as on the wire
    if type(v) is not float and type(v) is not int:
        return "wrong-type"
    if v - v != 0:
        return "non-finite"
    return "negative" if v < 0 else None


def _number_or_null(v):
    if v is None:
        return None
    if type(v) is not float and type(v) is not int:
        return "wrong-type"
    return None if v - v == 0 else "non-finite"


def _count_or_null(v):
    return None if v is None or type(v) is int else "wrong-type"


def _accel_kind(v):
    return None if type(v) is str and v in _ACCEL_KINDS else "wrong-type"


def _base64(v):
    if type(v) is not str:
        return "wrong-type"
    try:
        base64.b64decode(v, validate=True)
    except ValueError:
        return "wrong-type"
    return None


#: kind -> ((field, check, required), ...): the fields replay reads from a record of that kind
RECORD_FIELDS = {
    TOPIC_SPEED: (("key", _text_or_null, False), ("asset", _text, True), ("timestamp_ns", _time_ns, True),
                  ("receive_ns", _time_ns, True), ("speed_rpm", _amount, True)),
    TOPIC_ACCEL: (("key", _text_or_null, False), ("asset", _text, True), ("sensor", _text, True),
                  ("timestamp_ns", _time_ns, True), ("receive_ns", _time_ns, True),
                  ("amplitude_m_s2", _amount, True), ("kind", _accel_kind, True),
                  ("phase_deg", _number_or_null, False)),
    TOPIC_REJECTED: (("key", _text, True), ("reason", _text, True), ("detail", _text, True),
                     ("receive_ns", _time_ns, True), ("payload_base64", _base64, True)),
    TOPIC_MAP: (("asset", _text, True), ("content_hash", _text, True), ("source", _text_or_null, False),
                ("clears_alerts", _count_or_null, False)),
}


def record_problem(kind: str, d) -> tuple[str, str] | None:
    """``(reason, detail)`` when a logged record of ``kind`` cannot be replayed: not a JSON object,
    a field of :data:`RECORD_FIELDS` missing, of the wrong type, non-finite or negative (the
    detail names the field and its value); None when it can (and for kinds replay does not read)."""
    fields = RECORD_FIELDS.get(kind)
    if fields is None:
        return None
    if type(d) is not dict:
        return "wrong-type", f"{kind} record is not a JSON object: {short_repr(d)}"
    for name, check, required in fields:
        if name not in d:
            if required:
                return "missing-field", f"{kind} record: field {name!r} is missing"
            continue
        reason = check(d[name])
        if reason is not None:
            return reason, f"{kind} record: {name} = {short_repr(d[name])}: {reason}"
    return None


def message_to_event(m: LogMessage) -> SpeedSample | AccelSample | Rejected | None:
    """Rebuild the monitor's input event from a logged sample (for offline replay); None otherwise.
    A record :func:`record_problem` finds fault with raises ValueError with its detail."""
    d = m.data
    problem = record_problem(m.topic, d)
    if problem is not None:
        raise ValueError(problem[1])
    if m.topic == TOPIC_SPEED:
        return SpeedSample(asset=d["asset"], timestamp_ns=d["timestamp_ns"], speed_rpm=float(d["speed_rpm"]),
                           receive_ns=d["receive_ns"])
    if m.topic == TOPIC_ACCEL:
        phase = d.get("phase_deg")
        return AccelSample(asset=d["asset"], sensor=d["sensor"], timestamp_ns=d["timestamp_ns"],
                           amplitude_m_s2=float(d["amplitude_m_s2"]), kind=d["kind"], receive_ns=d["receive_ns"],
                           phase_deg=None if phase is None else float(phase))
    if m.topic == TOPIC_REJECTED:
        return Rejected(key=d["key"], payload=base64.b64decode(d["payload_base64"]), reason=d["reason"],
                        detail=d["detail"], receive_ns=d["receive_ns"])
    return None
