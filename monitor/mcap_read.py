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

Speed (offline replay reads whole days; ``bench/bench_replay.py``): an intact chunk is decoded with
one ``orjson.loads`` for all its messages. With at least ``MIN_INDEXED_MESSAGES`` messages and a
MessageIndex whose offsets chain exactly through the chunk, the record headers are read with one
numpy gather and no Python loop per message (:func:`_indexed_chunk_messages`); otherwise one
``unpack_from`` per record (:func:`_chunk_messages`). Anything orjson would read differently from
the stdlib decoder falls back to it (:func:`_decode_chunk`). The messages are kept column-wise
(:class:`LogMessages`). Every fast path is checked against its plain path in
``tests/test_offline_fast_paths.py``.
"""

from __future__ import annotations

import io
import json
import logging
import mmap
import struct
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Chunk, Metadata

from monitor.mcap_log import CHANNEL_RECORD_KEY, TOPICS, LogMessage

log = logging.getLogger(__name__)

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_OP_METADATA = 0x0C
_OP_ATTACHMENT = 0x09
_KNOWN_OPCODES = frozenset(range(0x01, 0x10))
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")          # channel id, sequence, log time, publish time
_OP_MESSAGE_INDEX = 0x07
_TOPIC_OBJECTS = {t: t for t in TOPICS}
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
try:
    import orjson as _orjson
except ImportError:  # pragma: no cover - a declared dependency; the stdlib decoder gives the same objects
    _orjson = None


@dataclass(frozen=True)
class Skipped:
    """A byte range of the file that could not be used, and why."""

    offset: int
    length: int
    reason: str


class LogMessages(Sequence):
    """The recovered messages in file order: a read-only sequence of :class:`LogMessage`.

    Stored column-wise (topic, log time, publish time, decoded JSON) and turned into LogMessage
    objects only when they are read one by one: building a LogMessage cost 1.1 us per message,
    more than reading and decoding it (bench/bench_replay.py), and offline replay
    (``replay.offline.replay_log``) reads the columns through :meth:`rows` without them."""

    __slots__ = ("topics", "log_times_ns", "publish_times_ns", "data")

    def __init__(self, messages=()):
        self.topics: list[str] = []
        self.log_times_ns: list[int] = []
        self.publish_times_ns: list[int] = []
        self.data: list = []
        for m in messages:
            self.append(m)

    def __len__(self) -> int:
        return len(self.topics)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self.topics)))]
        return LogMessage(self.topics[i], self.log_times_ns[i], self.publish_times_ns[i], self.data[i])

    def __iter__(self) -> Iterator[LogMessage]:
        return map(LogMessage, self.topics, self.log_times_ns, self.publish_times_ns, self.data)

    def __eq__(self, other) -> bool:
        if isinstance(other, LogMessages):
            return (self.topics == other.topics and self.log_times_ns == other.log_times_ns
                    and self.publish_times_ns == other.publish_times_ns and self.data == other.data)
        return isinstance(other, (list, tuple)) and list(self) == list(other)

    __hash__ = None

    def __repr__(self) -> str:
        return f"LogMessages({len(self.topics)} messages)"

    def append(self, m: LogMessage) -> None:
        self.add(m.topic, m.log_time_ns, m.publish_time_ns, m.data)

    def add(self, topic: str, log_time_ns: int, publish_time_ns: int, data) -> None:
        self.topics.append(topic)
        self.log_times_ns.append(log_time_ns)
        self.publish_times_ns.append(publish_time_ns)
        self.data.append(data)

    def rows(self) -> Iterator[tuple[str, int, int, object]]:
        """``(topic, log_time_ns, publish_time_ns, data)`` of every message, in file order."""
        return zip(self.topics, self.log_times_ns, self.publish_times_ns, self.data)


@dataclass
class RecoveredLog:
    """Everything usable in one file."""

    path: Path
    size_bytes: int = 0
    messages: LogMessages = field(default_factory=LogMessages)
    skipped: list[Skipped] = field(default_factory=list)
    complete: bool = False            # the footer was reached
    valid_magic: bool = False
    undecodable_messages: int = 0     # messages on unknown channels or with invalid JSON
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)   # name -> the last record of that name
    attachments: dict[str, bytes] = field(default_factory=dict)         # name -> data (CRC checked)
    channels: dict[str, str] = field(default_factory=dict)              # channel topic -> record kind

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
        if not self.valid_magic and not self.messages and self.size_bytes:
            # the first thing wrong with a file that is no MCAP at all, not "no footer" after it
            return f"{self.path}: not an MCAP file (no MCAP magic at the start)"
        parts = [f"{self.path}: {len(self.messages)} messages recovered"]
        if self.complete and not self.skipped and not self.undecodable_messages:
            parts.append("file complete")
        else:
            if not self.valid_magic:
                parts.append("no MCAP magic at the start")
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


def recover_log(path, progress=None) -> RecoveredLog:
    """Read every intact message of an MCAP file written by the monitor (or by ``replay``).

    Never raises for damaged content; raises ``OSError`` only when the file cannot be opened.
    ``progress``: an object with ``update(bytes_read)`` and ``close()`` (``model.clikit.progress_bar``
    with the file size as total), told after every chunk; or None.
    """
    path = Path(path)
    out = RecoveredLog(path)
    with open(path, "rb") as f:
        size = out.size_bytes = f.seek(0, io.SEEK_END)
        if size == 0:
            out.skipped.append(Skipped(0, 0, "empty file"))
            return out
        try:
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
                with memoryview(buf) as view:
                    _walk(view, out, progress)
        finally:
            if progress is not None:
                progress.close()
    log.info("%s", out.summary())
    return out


def _walk(buf: memoryview, out: RecoveredLog, progress=None) -> None:
    size = len(buf)
    channels: dict[int, str] = {}
    pending: list[tuple[int, int, int, bytes]] = []     # messages seen before their channel
    topic_tables: dict = {}                             # see _topics_of
    decompressor = _zstd.ZstdDecompressor() if _zstd is not None else None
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
                data = _chunk_data(buf[body:end], decompressor)
                if not _indexed_chunk_messages(data, _message_indexes(buf, end), channels, out, topic_tables):
                    _chunk_messages(data, channels, pending, out)
            except _BadChunk as exc:
                out.skipped.append(Skipped(pos, end - pos, f"corrupted chunk ({exc})"))
                pos = end
                continue
            if progress is not None:
                progress.update(end)
        elif opcode in (_OP_CHANNEL, _OP_MESSAGE):
            _take(opcode, bytes(buf[body:end]), channels, pending, out)
        elif opcode == _OP_METADATA:
            try:
                md = Metadata.read(ReadDataStream(io.BytesIO(bytes(buf[body:end]))))
                out.metadata[md.name] = dict(md.metadata)
            except Exception:  # noqa: BLE001 - a damaged metadata record is just skipped
                out.skipped.append(Skipped(pos, end - pos, "unreadable metadata record"))
        elif opcode == _OP_ATTACHMENT:
            _take_attachment(buf[body:end], pos, out)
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
            # a channel named after a Zenoh key says its record kind in its metadata; an old log's
            # channel is named after its kind. The module's own topic string objects, so that
            # replay's topic tests hit identity.
            kind = _TOPIC_OBJECTS.get(ch.metadata.get(CHANNEL_RECORD_KEY)) or _TOPIC_OBJECTS.get(ch.topic, ch.topic)
            channels[ch.id] = kind
            out.channels[ch.topic] = kind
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


def _take_attachment(body: memoryview, pos: int, out: RecoveredLog) -> None:
    """Keep an Attachment record whose CRC (MCAP "Attachment": of every field before it) holds."""
    try:
        att = Attachment.read(ReadDataStream(io.BytesIO(bytes(body))))
        (crc,) = struct.unpack_from("<I", body, len(body) - 4)
    except Exception:  # noqa: BLE001 - a damaged attachment is reported and skipped
        out.skipped.append(Skipped(pos, len(body) + _RECORD_HEAD.size, "unreadable attachment record"))
        return
    if crc and zlib.crc32(body[:len(body) - 4]) != crc:
        out.skipped.append(Skipped(pos, len(body) + _RECORD_HEAD.size, f"attachment {att.name!r}: CRC mismatch"))
        return
    out.attachments[att.name] = att.data


_unpack_message_head = _MESSAGE_HEAD.unpack_from
#: a message record with its record header: opcode, length, then the message header [MCAP "Message"]
_MESSAGE_RECORD = struct.Struct("<BQHIQQ")
_unpack_record_head = _RECORD_HEAD.unpack_from
_unpack_message_record = _MESSAGE_RECORD.unpack_from
_OPEN_BRACE = ord("{")


def _message_indexes(buf: memoryview, pos: int) -> list[bytes]:
    """The bodies of the MessageIndex records that follow a chunk ending at ``pos`` (MCAP
    "Message Index": channel id u16, then a u32-prefixed array of (log time u64, offset u64)),
    or [] when they list fewer than ``MIN_INDEXED_MESSAGES`` messages in all."""
    spans = []
    size = len(buf)
    entries = 0
    while pos + _RECORD_HEAD.size <= size:
        op, length = _unpack_record_head(buf, pos)
        start = pos + _RECORD_HEAD.size
        if op != _OP_MESSAGE_INDEX or start + length > size:
            break
        spans.append((start, length))
        entries += length
        pos = start + length
    if entries < MIN_INDEXED_MESSAGES * 16 + 6 * len(spans):
        return []
    return [bytes(buf[start:start + length]) for start, length in spans]   # copies: no numpy view may pin the mmap


#: a message record's header and its first payload byte (MCAP "Message"), packed
_HEAD_DTYPE = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                        ("log_time", "<u8"), ("publish_time", "<u8"), ("first", "u1")])
_HEADER_VOID = np.dtype(f"V{_MESSAGE_RECORD.size}")
_BLANK_HEADER = np.frombuffer(b" " * _MESSAGE_RECORD.size, _HEADER_VOID)[0]
#: fewer messages than this in a chunk: the per-message loop is cheaper than the fixed numpy cost
MIN_INDEXED_MESSAGES = 64


def _topics_of(channels: dict, channel_ids: np.ndarray, tables: dict) -> list | None:
    """The topic of every channel id, or None if some id has no known JSON channel. ``tables``
    caches, per state of ``channels``, an array of topics by id (one walk's cache)."""
    key = tuple(channels.items())
    table = tables.get(key)
    if table is None:
        size = max(channels, default=-1) + 1
        names = np.full(size, None, dtype=object)
        known = np.zeros(size, dtype=bool)
        for channel_id, topic in channels.items():
            names[channel_id], known[channel_id] = topic, True
        if len(tables) >= 16:
            tables.clear()
        table = tables[key] = (names, known)
    names, known = table
    if len(channel_ids) == 0 or int(channel_ids.max()) >= len(known) or not known[channel_ids].all():
        return None
    return names[channel_ids].tolist()


def _indexed_chunk_messages(data: bytes, indexes: list, channels: dict, out: RecoveredLog, tables: dict) -> bool:
    """Add the messages of one decompressed chunk using its MessageIndex records, without a Python
    loop over the messages; False (nothing changed) when the fast path does not apply.

    The index is only a hint: the offsets it lists must chain exactly through the chunk
    (the first at 0, each record ending where the next begins, the last at the end), which makes
    them the records :func:`_chunk_messages` would walk. They must all be messages on known
    channels whose payload starts with "{". Then the 31 header bytes of every record are
    overwritten with JSON whitespace and a comma in a copy of the chunk, and a single
    ``orjson.loads`` of that ``[...]`` array decodes every payload (see :func:`_decode_chunk` for
    why that equals decoding each payload alone). Anything else is left to ``_chunk_messages``."""
    if not indexes or _orjson is None:
        return False
    n = len(data)
    try:
        parts = []
        for body in indexes:
            (records_length,) = struct.unpack_from("<I", body, 2)
            if records_length % 16 or 6 + records_length != len(body):
                return False
            parts.append(np.frombuffer(body, "<u8", records_length // 8, 6)[1::2])
        offsets = np.sort(np.concatenate(parts))
    except (struct.error, ValueError):
        return False
    m = len(offsets)
    if m < MIN_INDEXED_MESSAGES or offsets[0] != 0 or offsets[-1] > n - _HEAD_DTYPE.itemsize:
        return False
    offsets = offsets.astype(np.intp)     # all < n now
    # every record's header (and first payload byte) in one gather: a packed structured view
    # with a 1-byte step, so that a header can start at any offset
    heads = np.ndarray((n - _HEAD_DTYPE.itemsize + 1,), _HEAD_DTYPE, data, 0, (1,))[offsets]
    lengths = heads["length"]
    if not (lengths <= n).all():          # no overflow below
        return False
    ends = offsets + _RECORD_HEAD.size + lengths.astype(np.intp)
    if (ends[-1] != n or not (ends[:-1] == offsets[1:]).all()
            or not ((heads["op"] == _OP_MESSAGE) & (heads["first"] == _OPEN_BRACE)
                    & (lengths > _MESSAGE_HEAD.size)).all()):
        return False
    topics = _topics_of(channels, heads["channel"], tables)
    if topics is None:
        return False
    text = bytearray(n + 1)
    text[:n] = data
    blanks = np.ndarray((n - _MESSAGE_RECORD.size + 2,), _HEADER_VOID, text, 0, (1,))
    blanks[offsets] = _BLANK_HEADER                          # 31 spaces over each header
    chars = np.frombuffer(text, np.uint8)
    chars[offsets[1:]] = 0x2C                                 # ","
    chars[0] = 0x5B                                           # "["
    chars[n] = 0x5D                                           # "]"
    try:
        objects = _orjson.loads(text)
    except _orjson.JSONDecodeError:
        return False
    if type(objects) is not list or len(objects) != m:
        return False
    messages = out.messages
    messages.topics += topics
    messages.log_times_ns += heads["log_time"].tolist()
    messages.publish_times_ns += heads["publish_time"].tolist()
    messages.data += objects
    return True


def _chunk_messages(data: bytes, channels: dict, pending: list, out: RecoveredLog) -> None:
    """Add the messages of one decompressed chunk to ``out`` (all of them, or none: on _BadChunk
    every change this chunk made to ``channels``, ``pending`` and ``out`` is undone).

    The hot loop of reading a log: one ``unpack_from`` per message record, then one JSON decode
    for all the chunk's messages (:func:`_decode_chunk`)."""
    n = len(data)
    heads, payloads = [], []            # (topic, log time, publish time) and JSON bytes per message
    n_pending, n_undecodable, saved_channels = len(pending), out.undecodable_messages, None
    all_objects = True      # every payload starts with "{" (the batch decode needs it, see _decode_chunk)
    # the loop runs once per message of a small chunk: constants and bound methods in locals
    unpack_message_record, get_topic = _unpack_message_record, channels.get
    add_head, add_payload = heads.append, payloads.append
    last_full = n - 31                  # _MESSAGE_RECORD.size: a whole message header fits from here
    pos = 0
    try:
        while pos < n:
            if pos <= last_full:
                op, length, channel_id, _seq, log_ns, pub_ns = unpack_message_record(data, pos)
            elif pos + 9 <= n:          # _RECORD_HEAD.size
                op, length = _unpack_record_head(data, pos)
            else:
                raise _BadChunk("record header cut inside the chunk")
            start = pos + 9
            pos = start + length
            if pos > n:
                raise _BadChunk("record runs past the end of the chunk")
            if op == 5 and length >= 22:    # _OP_MESSAGE with a whole _MESSAGE_HEAD, unpacked above
                start += 22
                topic = get_topic(channel_id)
                if topic is None:
                    pending.append((channel_id, log_ns, pub_ns, data[start:pos]))
                    continue
                if start == pos or data[start] != 123:      # "{"
                    all_objects = False
                add_head((topic, log_ns, pub_ns))
                add_payload(data[start:pos])
            else:
                if op == _OP_CHANNEL and saved_channels is None:
                    saved_channels = dict(channels)
                _take(op, data[start:pos], channels, pending, out)
    except _BadChunk:
        del pending[n_pending:]
        out.undecodable_messages = n_undecodable
        if saved_channels is not None:
            channels.clear()
            channels.update(saved_channels)
        raise
    if not payloads:
        return
    objects = _decode_chunk(payloads, all_objects)
    messages = out.messages
    if objects is not None:
        topics, log_times, pub_times = zip(*heads)
        messages.topics += topics
        messages.log_times_ns += log_times
        messages.publish_times_ns += pub_times
        messages.data += objects
        return
    for (topic, log_ns, pub_ns), payload in zip(heads, payloads):
        obj = _decode_one(payload)
        if obj is None:
            out.undecodable_messages += 1
        else:
            messages.add(topic, log_ns, pub_ns, obj)


def _decode_chunk(payloads: list[bytes], all_objects: bool) -> list | None:
    """The decoded JSON of every payload, or None when some payload needs :func:`_decode_one`.

    One ``orjson.loads`` of ``[p1,p2,...]`` (0.8 us per message here, against 5.2 us for
    ``json.loads`` of one record). It equals decoding each payload alone when every payload starts
    with "{" (a payload of two values, or none, breaks the array or its length) and orjson accepts
    them: orjson is stricter than the stdlib decoder (no NaN/Infinity, no lone surrogates, only JSON
    whitespace after the value), and for what it accepts it gives the same objects, except that an
    integer literal outside 64 bits becomes a float (the monitor writes none: ns timestamps fit in
    63 bits until 2262)."""
    if _orjson is None or not all_objects:
        return None
    try:
        objects = _orjson.loads(b"[" + b",".join(payloads) + b"]")
    except _orjson.JSONDecodeError:
        return None
    return objects if len(objects) == len(payloads) else None


def _decode_one(payload: bytes):
    """One message's JSON (see :func:`_decode_chunk`), or None if it is not exactly one JSON value."""
    if _orjson is not None and payload[:1] == b"{":
        try:
            return _orjson.loads(payload)
        except _orjson.JSONDecodeError:
            pass
    return _decode_json(payload, 0, len(payload))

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
    obj = _decode_one(data)
    if obj is None:
        out.undecodable_messages += 1
        return
    out.messages.add(topic, log_ns, pub_ns, obj)


def _chunk_records(body: memoryview) -> tuple[bytes, list[tuple[int, int, int]]]:
    """The decompressed chunk and the (opcode, start, stop) of each record body in it; raises
    _BadChunk when the chunk is damaged."""
    data = _chunk_data(body)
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


_CHUNK_HEAD = struct.Struct("<QQQII")   # start time, end time, uncompressed size, CRC, compression length
_U64 = struct.Struct("<Q")


def _chunk_header(body: memoryview) -> tuple[int, int, str, memoryview | bytes]:
    """``(uncompressed_size, uncompressed_crc, compression, compressed records)`` of a chunk
    record body (MCAP "Chunk"). When every field lies inside the body they are unpacked here
    (mcap's ``Chunk.read`` through a BytesIO copy of the body cost 20 us per chunk); otherwise
    ``Chunk.read`` decides, so a damaged header fails exactly as it always did."""
    size = len(body)
    if size >= _CHUNK_HEAD.size + 8:
        _start, _end, uncompressed_size, crc, compression_length = _CHUNK_HEAD.unpack_from(body, 0)
        data_at = _CHUNK_HEAD.size + compression_length + 8
        if data_at <= size:
            (data_length,) = _U64.unpack_from(body, data_at - 8)
            if data_at + data_length <= size and (data_length > 0 or data_at < size):
                try:
                    compression = str(body[_CHUNK_HEAD.size:data_at - 8], "utf-8")
                except UnicodeDecodeError:
                    pass
                else:
                    return uncompressed_size, crc, compression, body[data_at:data_at + data_length]
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(bytes(body))))
    except Exception as exc:  # noqa: BLE001 - a damaged header may fail in any of several ways
        raise _BadChunk(f"header: {type(exc).__name__}") from None
    return chunk.uncompressed_size, chunk.uncompressed_crc, chunk.compression, chunk.data


def _chunk_data(body: memoryview, zstd_decompressor=None) -> bytes:
    """The decompressed records of a chunk record body; raises _BadChunk when the header,
    the decompression, the size or the CRC is wrong. One walk passes its own decompressor
    (creating one per chunk cost a few us, much of a small chunk's time)."""
    uncompressed_size, crc, compression, compressed = _chunk_header(body)
    if uncompressed_size > MAX_PLAUSIBLE_RECORD_BYTES:
        raise _BadChunk(f"implausible uncompressed size {uncompressed_size}")
    try:
        if compression == "zstd" and _zstd is not None:
            decompressor = zstd_decompressor if zstd_decompressor is not None else _zstd.ZstdDecompressor()
            data = decompressor.decompress(compressed, max_output_size=uncompressed_size)
        elif compression == "lz4" and _lz4 is not None:
            data = _lz4.decompress(compressed)
        elif compression == "":
            data = bytes(compressed)
        else:
            raise _BadChunk(f"unsupported compression {compression!r}")
    except _BadChunk:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd/lz4 errors are not ValueError subclasses
        raise _BadChunk(f"{compression} decompression failed: {exc}") from None
    if len(data) != uncompressed_size:
        raise _BadChunk(f"decompressed {len(data)} bytes, header says {uncompressed_size}")
    if crc and zlib.crc32(data) != crc:
        raise _BadChunk("CRC mismatch")
    return data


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
