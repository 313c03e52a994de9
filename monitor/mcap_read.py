"""Read what is intact in a monitor MCAP log: complete, killed (no footer), truncated or corrupted.

The ``mcap`` package's readers stop at the first damaged byte (and its non-seeking reader raises
``zstandard.ZstdError``, not an MCAP error, on a damaged chunk). A corrupted chunk in the middle of a
day's log should cost that chunk, not the rest of the day, so this reader, the one every part of the
project uses (``monitor.mcap_log.read_log`` is this), walks the MCAP record stream itself (``opcode u8, length u64, body``, MCAP specification "Records"):

- a chunk whose header, decompression or CRC fails is skipped and the walk goes on after it (its
  length field is still there);
- a record whose length field is itself implausible (past the end of the file, unknown opcode) is
  skipped by scanning forward for the next chunk that decompresses and passes its CRC;
- a record cut off by the end of the file is the truncated tail of a killed writer.

Messages come back in file order, which is the order the monitor processed them (its single worker
writes each sample before the comparator's outputs for it); every skipped byte range is reported.
"""

from __future__ import annotations

import io
import json
import logging
import mmap
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Metadata

from monitor.mcap_log import LogMessage

log = logging.getLogger(__name__)

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_OP_METADATA = 0x0C
_KNOWN_OPCODES = frozenset(range(0x01, 0x10))
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")          # channel id, sequence, log time, publish time
#: Largest chunk the monitor writes is about 1 MiB; anything claiming more than this is corrupt [bytes].
MAX_PLAUSIBLE_RECORD_BYTES = 1 << 30

try:
    import zstandard as _zstd
except ImportError:  # pragma: no cover - mcap's zstd dependency is installed with the package
    _zstd = None
try:
    import lz4.frame as _lz4
except ImportError:
    _lz4 = None


@dataclass(frozen=True)
class Skipped:
    """A byte range of the file that could not be used, and why."""

    offset: int
    length: int
    reason: str


@dataclass
class RecoveredLog:
    """Everything usable in one file."""

    path: Path
    size_bytes: int = 0
    messages: list[LogMessage] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    complete: bool = False            # the footer was reached
    valid_magic: bool = False
    undecodable_messages: int = 0     # messages on unknown channels or with invalid JSON
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)   # name -> the last record of that name

    @property
    def readable(self) -> bool:
        return bool(self.messages)

    @property
    def error(self) -> str | None:
        """Why the file is not whole (no footer, skipped ranges), or None for a clean file."""
        return None if self.complete and not self.skipped else self.summary()

    def topic(self, topic: str) -> list[LogMessage]:
        return [m for m in self.messages if m.topic == topic]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for m in self.messages:
            out[m.topic] = out.get(m.topic, 0) + 1
        return out

    def skipped_bytes(self) -> int:
        return sum(s.length for s in self.skipped)

    def summary(self) -> str:
        parts = [f"{self.path}: {len(self.messages)} messages recovered"]
        if self.complete and not self.skipped and not self.undecodable_messages:
            parts.append("file complete")
        else:
            if not self.complete:
                parts.append("no footer (writer killed or file truncated)")
            if self.skipped:
                parts.append(f"skipped {self.skipped_bytes()} of {self.size_bytes} bytes in "
                             f"{len(self.skipped)} range(s): "
                             + "; ".join(f"@{s.offset}+{s.length}: {s.reason}" for s in self.skipped[:5])
                             + (" ..." if len(self.skipped) > 5 else ""))
            if self.undecodable_messages:
                parts.append(f"{self.undecodable_messages} undecodable message(s) dropped")
        return ", ".join(parts)


class _BadChunk(Exception):
    pass


def recover_log(path) -> RecoveredLog:
    """Read every intact message of an MCAP file written by the monitor (or by ``replay``).

    Never raises for damaged content; raises ``OSError`` only when the file cannot be opened.
    """
    path = Path(path)
    out = RecoveredLog(path)
    with open(path, "rb") as f:
        size = out.size_bytes = f.seek(0, io.SEEK_END)
        if size == 0:
            out.skipped.append(Skipped(0, 0, "empty file"))
            return out
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            with memoryview(buf) as view:
                _walk(view, out)
    log.info("%s", out.summary())
    return out


def _walk(buf: memoryview, out: RecoveredLog) -> None:
    size = len(buf)
    channels: dict[int, str] = {}
    pending: list[tuple[int, int, int, bytes]] = []     # messages seen before their channel
    pos = 0
    if bytes(buf[:8]) == MCAP_MAGIC:
        out.valid_magic = True
        pos = 8
    else:
        pos = _resync(buf, 0, channels, out)
        out.skipped.append(Skipped(0, pos if pos is not None else size, "no MCAP magic at the start"))
    while pos is not None and pos < size:
        if pos + _RECORD_HEAD.size > size:
            out.skipped.append(Skipped(pos, size - pos, "truncated record header at the end of the file"))
            break
        opcode, length = _RECORD_HEAD.unpack_from(buf, pos)
        body = pos + _RECORD_HEAD.size
        end = body + length
        if opcode not in _KNOWN_OPCODES or length > MAX_PLAUSIBLE_RECORD_BYTES:
            nxt = _resync(buf, pos + 1, channels, out)
            out.skipped.append(Skipped(pos, (nxt if nxt is not None else size) - pos,
                                       f"unreadable record (opcode 0x{opcode:02x}, length {length})"))
            pos = nxt
            continue
        if end > size:
            # a record running past the end: the tail of a killed writer, unless a later chunk exists
            nxt = _resync(buf, pos + 1, channels, out, limit=size)
            out.skipped.append(Skipped(pos, (nxt if nxt is not None else size) - pos,
                                       "record cut off by the end of the file" if nxt is None
                                       else f"record length {length} runs past the end of the file"))
            pos = nxt
            continue
        if opcode == _OP_CHUNK:
            try:
                records = _chunk_records(buf[body:end])
            except _BadChunk as exc:
                out.skipped.append(Skipped(pos, end - pos, f"corrupted chunk ({exc})"))
                pos = end
                continue
            data, spans = records
            messages = out.messages
            for op, start, stop in spans:
                if op == _OP_MESSAGE and stop - start >= _MESSAGE_HEAD.size:
                    # the hot path, inlined: one message record -> LogMessage
                    channel_id, _seq, log_ns, pub_ns = _unpack_message_head(data, start)
                    topic = channels.get(channel_id)
                    if topic is None:
                        pending.append((channel_id, log_ns, pub_ns, data[start + _MESSAGE_HEAD.size:stop]))
                        continue
                    obj = _decode_json(data, start + _MESSAGE_HEAD.size, stop)
                    if obj is None:
                        out.undecodable_messages += 1
                    else:
                        messages.append(LogMessage(topic, log_ns, pub_ns, obj))
                else:
                    _take(op, data[start:stop], channels, pending, out)
        elif opcode in (_OP_CHANNEL, _OP_MESSAGE):
            _take(opcode, bytes(buf[body:end]), channels, pending, out)
        elif opcode == _OP_METADATA:
            try:
                md = Metadata.read(ReadDataStream(io.BytesIO(bytes(buf[body:end]))))
                out.metadata[md.name] = dict(md.metadata)
            except Exception:  # noqa: BLE001 - a damaged metadata record is just skipped
                out.skipped.append(Skipped(pos, end - pos, "unreadable metadata record"))
        elif opcode == _OP_FOOTER:
            out.complete = True
            break
        pos = end
    # messages whose channel record came later (or never)
    for channel_id, log_ns, pub_ns, data in pending:
        topic = channels.get(channel_id)
        if topic is None:
            out.undecodable_messages += 1
        else:
            _append(out, topic, log_ns, pub_ns, data)


def _take(opcode: int, rec: bytes, channels: dict, pending: list, out: RecoveredLog) -> None:
    if opcode == _OP_CHANNEL:
        try:
            ch = Channel.read(ReadDataStream(io.BytesIO(rec)))
        except Exception:  # noqa: BLE001 - any malformed channel record is just unusable
            return
        if ch.message_encoding == "json":
            channels[ch.id] = ch.topic
    elif opcode == _OP_MESSAGE:
        if len(rec) < _MESSAGE_HEAD.size:
            out.undecodable_messages += 1
            return
        channel_id, _seq, log_ns, pub_ns = _MESSAGE_HEAD.unpack_from(rec, 0)
        data = rec[_MESSAGE_HEAD.size:]
        topic = channels.get(channel_id)
        if topic is None:
            pending.append((channel_id, log_ns, pub_ns, data))
        else:
            _append(out, topic, log_ns, pub_ns, data)


_unpack_message_head = _MESSAGE_HEAD.unpack_from
# the C scanner of the stdlib decoder without json.loads' per-call encoding detection (about 2x faster)
_scan_json = json.JSONDecoder().scan_once


def _decode_json(data: bytes, start: int, stop: int):
    """The JSON object in ``data[start:stop]``, or None if it is not exactly one valid JSON value."""
    try:
        text = data[start:stop].decode("utf-8")
        obj, end = _scan_json(text, 0)
    except (UnicodeDecodeError, StopIteration, ValueError):
        return None
    if end != len(text) and text[end:].strip():
        return None
    return obj


def _append(out: RecoveredLog, topic: str, log_ns: int, pub_ns: int, data: bytes) -> None:
    obj = _decode_json(data, 0, len(data))
    if obj is None:
        out.undecodable_messages += 1
        return
    out.messages.append(LogMessage(topic, log_ns, pub_ns, obj))


def _chunk_records(body: memoryview) -> tuple[bytes, list[tuple[int, int, int]]]:
    """The decompressed chunk and the (opcode, start, stop) of each record body in it; raises
    _BadChunk when the chunk is damaged."""
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(bytes(body))))
    except Exception as exc:  # noqa: BLE001 - a damaged header may fail in any of several ways
        raise _BadChunk(f"header: {type(exc).__name__}") from None
    if chunk.uncompressed_size > MAX_PLAUSIBLE_RECORD_BYTES:
        raise _BadChunk(f"implausible uncompressed size {chunk.uncompressed_size}")
    try:
        if chunk.compression == "zstd" and _zstd is not None:
            data = _zstd.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4" and _lz4 is not None:
            data = _lz4.decompress(chunk.data)
        elif chunk.compression == "":
            data = chunk.data
        else:
            raise _BadChunk(f"unsupported compression {chunk.compression!r}")
    except _BadChunk:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd/lz4 errors are not ValueError subclasses
        raise _BadChunk(f"{chunk.compression} decompression failed: {exc}") from None
    if len(data) != chunk.uncompressed_size:
        raise _BadChunk(f"decompressed {len(data)} bytes, header says {chunk.uncompressed_size}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise _BadChunk("CRC mismatch")
    spans, pos, n = [], 0, len(data)
    head = _RECORD_HEAD.size
    unpack = _RECORD_HEAD.unpack_from
    while pos < n:
        if pos + head > n:
            raise _BadChunk("record header cut inside the chunk")
        op, length = unpack(data, pos)
        start, pos = pos + head, pos + head + length
        if pos > n:
            raise _BadChunk("record runs past the end of the chunk")
        spans.append((op, start, pos))
    return data, spans


def _resync(buf: memoryview, start: int, channels: dict, out: RecoveredLog, limit: int | None = None) -> int | None:
    """Offset of the next intact chunk record at or after ``start`` (None if there is none).

    A candidate is a 0x06 byte whose length fits in the file and whose body decompresses and passes
    its CRC; an uncompressed chunk without CRC is accepted only if its records parse.
    """
    raw = buf.obj if hasattr(buf, "obj") else buf
    size = len(buf)
    pos = start
    while True:
        pos = raw.find(bytes([_OP_CHUNK]), pos, limit if limit is not None else size)
        if pos < 0 or pos + _RECORD_HEAD.size > size:
            return None
        _, length = _RECORD_HEAD.unpack_from(buf, pos)
        end = pos + _RECORD_HEAD.size + length
        if length >= 40 and end <= size:
            try:
                _chunk_records(buf[pos + _RECORD_HEAD.size:end])
                return pos
            except _BadChunk:
                pass
        pos += 1


def log_samples(recovered: RecoveredLog):
    """The speed and accelerometer samples of a recovered log, in file order (as the monitor saw
    them); records that do not rebuild into a sample are counted in ``undecodable_messages``."""
    from monitor.mcap_log import TOPIC_ACCEL, TOPIC_SPEED, message_to_event

    out = []
    for m in recovered.messages:
        if m.topic in (TOPIC_SPEED, TOPIC_ACCEL):
            try:
                out.append(message_to_event(m))
            except (KeyError, TypeError):
                recovered.undecodable_messages += 1
    return out
