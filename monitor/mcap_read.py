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

Memory (a log of any length; ``bench/bench_memory.py``): :func:`stream_log` walks the file twice
and holds no more than one chunk's messages. The first walk (the scan) finds every damaged range,
the channels, metadata, attachments and the map records, checking each chunk's CRC but decoding no
other JSON; :meth:`StreamedLog.chunks` then walks again and yields the messages one MCAP chunk at a
time as :class:`LogMessages`. The file is memory-mapped and the pages behind each walk are handed
back (``madvise(MADV_DONTNEED)``; resident pages count in RSS). :func:`recover_log` is the same
walks collected into one :class:`LogMessages`, for short logs and tests.

Records of the kinds replay reads (speed, accelerometer, rejected, map) whose fields are null,
missing or of the wrong type (a log from another writer) are held to
:func:`monitor.mcap_log.record_problem`: a sample becomes a rejected record, the others are
dropped, and each is counted (``bad_records``), so that no consumer meets a malformed record.

Speed (offline replay reads whole days; ``bench/bench_replay.py``): an intact chunk is decoded with
one ``orjson.loads`` for all its messages. With at least ``MIN_INDEXED_MESSAGES`` messages and a
MessageIndex whose offsets chain exactly through the chunk, the record headers are read with one
numpy gather and no Python loop per message (:func:`_indexed_chunk_messages`), and its speed and
accelerometer records are decoded by msgspec into dicts of the fields replay reads, checked as
they are decoded (types, signs, finiteness: what the field checks below accept; one decode per
kind, :func:`_typed_objects`; any other field of such a record is not kept), the rest by one
``orjson.loads``; a chunk with a record the typed decode refuses is decoded and checked as below.
Otherwise one ``unpack_from`` per record (:func:`_chunk_messages`). Anything orjson would read differently from
the stdlib decoder falls back to it (:func:`_decode_chunk`). The messages are kept column-wise
(:class:`LogMessages`). Every fast path is checked against its plain path in
``tests/test_offline_fast_paths.py``.
"""

from __future__ import annotations

import base64
import io
import json
import logging
import mmap
import struct
import sys
import zlib
from collections import Counter, deque
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from itertools import chain, count
from pathlib import Path
from typing import Annotated, Literal, NotRequired, Optional, TypedDict, Union

import msgspec
import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Chunk, Metadata

import orjson

from monitor.mcap_log import (CHANNEL_RECORD_KEY, REJECTED_PAYLOAD_KEEP_BYTES, TOPIC_ACCEL, TOPIC_MAP,
                              TOPIC_REJECTED, TOPIC_SPEED, TOPICS, LogMessage, record_problem)
from monitor.payloads import _ACCEL_KINDS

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

    __slots__ = ("topics", "log_times_ns", "publish_times_ns", "data", "checked")

    def __init__(self, messages=()):
        #: the speed and accelerometer records were checked as they were decoded (``_typed_objects``)
        self.checked = False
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
    #: the ``TOPIC_MAP`` records (LogMessage, file order) that replay switches maps at; found by
    #: the scan before any other message is decoded (:func:`stream_log`)
    map_records: list[LogMessage] = field(default_factory=list)
    #: records of the replayed kinds that :func:`monitor.mcap_log.record_problem` finds fault with:
    #: samples become rejected records (reason and detail), others are dropped; the first few details
    bad_records: int = 0
    bad_record_examples: list[str] = field(default_factory=list)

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
        if self.complete and not self.skipped and not self.undecodable_messages and not self.bad_records:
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
            if self.bad_records:
                parts.append(f"{self.bad_records} malformed record(s) (samples replayed as rejected, others "
                             f"dropped): " + "; ".join(self.bad_record_examples)
                             + (" ..." if self.bad_records > len(self.bad_record_examples) else ""))
        return ", ".join(parts)


class StreamedMessages(LogMessages):
    """The messages of a :class:`StreamedLog`, read anew from the file by every iteration: ``rows()``
    and ``iter()`` walk :meth:`StreamedLog.chunks`, ``len()`` is the scan's count (exact once a
    walk has ended); no indexing. So code written for a whole :class:`LogMessages`
    (``replay.offline.replay_log(log.messages, ...)``) runs over a log of any length in the memory
    of one chunk."""

    __slots__ = ("_log",)

    def __init__(self, log: "StreamedLog"):
        self._log = log

    def __len__(self) -> int:
        return self._log.message_count

    def __getitem__(self, i):
        raise TypeError("the messages of a streamed log are read in order (rows(), iteration), not indexed")

    def __iter__(self) -> Iterator[LogMessage]:
        return chain.from_iterable(map(iter, self._log.chunks()))

    def rows(self) -> Iterator[tuple[str, int, int, object]]:
        return chain.from_iterable(c.rows() for c in self._log.chunks())

    def __eq__(self, other) -> bool:
        return self is other

    __hash__ = None

    def __repr__(self) -> str:
        return f"StreamedMessages({self._log.path}, {self._log.message_count} messages)"


@dataclass
class StreamedLog(RecoveredLog):
    """An MCAP file read chunk by chunk (:func:`stream_log`).

    Known before any message is decoded (the scan): ``path``, ``size_bytes``, ``valid_magic``,
    ``complete``, ``skipped`` (every damaged range), ``metadata``, ``attachments``, ``channels``,
    ``map_records`` and ``message_count`` (the message records on known JSON channels).
    :meth:`chunks` yields the messages as :class:`LogMessages` of at most ``MAX_BATCH_MESSAGES``
    each, in file order, decoding one MCAP chunk at a time; when a walk ends, ``message_count``,
    ``undecodable_messages`` (invalid JSON) and ``bad_records`` are that walk's exact counts.
    ``messages`` (:class:`StreamedMessages`) is the same walk as one sequence."""

    message_count: int = 0
    _channel_kinds: dict = field(default_factory=dict, repr=False)    # channel id -> record kind
    _channel_topics: dict = field(default_factory=dict, repr=False)   # channel id -> channel topic

    def __post_init__(self):
        self.messages = StreamedMessages(self)

    def chunks(self) -> Iterator[LogMessages]:
        """The messages, decoded one chunk at a time, in file order (a new walk of the file each call)."""
        sink = _DecodeSink(self._channel_kinds, self._channel_topics, str(self.path))
        scratch = RecoveredLog(self.path)   # the scan recorded the damage; a second walk finds the same
        with _mapped(self.path) as mapped:
            if mapped is None:
                return
            view, release = mapped
            for _ in _walk(view, scratch, sink, release, first_pass=False):
                while sink.ready:
                    yield sink.ready.popleft()
            sink.flush()
            while sink.ready:
                yield sink.ready.popleft()
        # a chunk whose CRC held but whose records do not parse is found only by decoding it
        for skipped in scratch.skipped:
            if skipped not in self.skipped:
                self.skipped.append(skipped)
        self.skipped.sort(key=lambda s: s.offset)
        self.message_count = sink.decoded
        self.undecodable_messages = sink.undecodable
        self.bad_records = sink.bad
        self.bad_record_examples = sink.bad_examples


class _BadChunk(Exception):
    pass


def stream_log(path, progress=None) -> StreamedLog:
    """Scan an MCAP file written by the monitor (or by ``replay``) without keeping its messages, for
    reading them chunk by chunk (:class:`StreamedLog`); the memory a log of any length needs is
    one chunk's.

    The scan walks the whole file as the reader does (damaged chunks, resync, truncation), checking
    every chunk's decompression and CRC and reading the record headers (one numpy gather per indexed
    chunk), but decodes the JSON of the map records only. Never raises for damaged content;
    raises ``OSError`` only when the file cannot be opened. ``progress``: an object with
    ``update(bytes_read)`` and ``close()`` (``model.clikit.progress_bar`` with the file size as
    total), told after every chunk of the scan; or None.
    """
    path = Path(path)
    out = StreamedLog(path)
    sink = _ScanSink(str(path))
    try:
        with _mapped(path) as mapped:
            out.size_bytes = path.stat().st_size
            if mapped is None:
                out.skipped.append(Skipped(0, 0, "empty file"))
                return out
            view, release = mapped
            for _ in _walk(view, out, sink, release, progress=progress, first_pass=True):
                pass
    finally:
        if progress is not None:
            progress.close()
    out._channel_kinds, out._channel_topics = sink.channels, sink.topics
    out.map_records = sink.map_records
    counts = sink.counts
    out.message_count = sum(n for channel_id, n in counts.items() if channel_id in sink.channels)
    out.undecodable_messages = sink.undecodable + sum(n for channel_id, n in counts.items()
                                                      if channel_id not in sink.channels)
    log.info("%s", out.summary())
    return out


def recover_log(path, progress=None) -> RecoveredLog:
    """Read every intact message of an MCAP file written by the monitor (or by ``replay``) into
    memory: :func:`stream_log` and all of its :meth:`StreamedLog.chunks` in one :class:`LogMessages`.
    For tests and short logs; a log of any length is replayed through :func:`stream_log`."""
    streamed = stream_log(path, progress)
    messages = LogMessages()
    for chunk in streamed.chunks():
        messages.topics += chunk.topics
        messages.log_times_ns += chunk.log_times_ns
        messages.publish_times_ns += chunk.publish_times_ns
        messages.data += chunk.data
    return RecoveredLog(streamed.path, streamed.size_bytes, messages, streamed.skipped, streamed.complete,
                        streamed.valid_magic, streamed.undecodable_messages, streamed.metadata,
                        streamed.attachments, streamed.channels, streamed.map_records, streamed.bad_records,
                        streamed.bad_record_examples)


#: Largest LogMessages :meth:`StreamedLog.chunks` yields: a chunk of the monitor's 1 MiB holds about
#: 5 000 messages; loose (unchunked) messages are batched up to this, a larger chunk is cut.
MAX_BATCH_MESSAGES = 65536
#: Pages of the mapped file behind the walk are given back at least this often [bytes]: RSS counts
#: every page of a mapping that was touched, so without it a walk of a 10 GB file holds 10 GB.
RELEASE_BYTES = 8 << 20
#: The resync scan looks for the next chunk in windows of this size, released after each [bytes].
RESYNC_WINDOW_BYTES = 16 << 20
#: Details of malformed records kept for the summary.
MAX_BAD_RECORD_EXAMPLES = 3


@contextmanager
def _mapped(path):
    """``(memoryview of the file, release(pos))`` for the walk, or None for an empty file.

    ``release(pos)`` drops the mapping's pages before ``pos`` from this process (``madvise``
    ``MADV_DONTNEED``: a read-only file mapping re-reads them from the page cache if touched again),
    so the resident memory of a walk is a few windows of the file, whatever its length."""
    with open(path, "rb") as f:
        size = f.seek(0, io.SEEK_END)
        if size == 0:
            yield None
            return
        buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        released = 0
        can_release = hasattr(buf, "madvise") and hasattr(mmap, "MADV_DONTNEED")

        def release(pos: int) -> None:
            nonlocal released
            if can_release and pos - released >= RELEASE_BYTES:
                end = min(pos, size) // mmap.PAGESIZE * mmap.PAGESIZE
                if end > released:
                    buf.madvise(mmap.MADV_DONTNEED, released, end - released)
                    released = end

        view = memoryview(buf)
        try:
            yield view, release
        finally:
            _unmap(path, view, buf)


def _unmap(path, view: memoryview, buf: mmap.mmap) -> None:
    """Close the walk's mapping, or leave it to be unmapped with its last view.

    A slice of the mapping can outlive the walk through no fault of ours: a sampling profiler (Dask's
    worker profiler reads ``sys._current_frames()`` every 10 ms) holds a frame of the walk, and with
    it the frame's locals, for a moment after it returned. ``mmap.close`` then raises BufferError
    ("cannot close exported pointers exist"); the mapping is read-only and unmapped when that view
    goes, so the right answer is to let it go, not to fail the replay."""
    try:
        view.release()
        buf.close()
    except BufferError:
        log.debug("%s: a view of the mapping is still referenced; it is unmapped when that goes", path)


def _walk(buf: memoryview, out: RecoveredLog, sink, release, progress=None, first_pass: bool = True) -> Iterator[None]:
    """The walk of the file's record stream (module docstring); yields after every record.

    Damage goes to ``out.skipped``; intact chunks to ``sink.chunk(data, indexes)`` (which may raise
    _BadChunk for a chunk whose records do not parse), channel and message records outside chunks
    to ``sink.channel`` / ``sink.message``; the first pass also reads metadata and attachments."""
    size = len(buf)
    pos = 0
    if bytes(buf[:8]) == MCAP_MAGIC:
        out.valid_magic = True
        pos = 8
    else:
        pos = _resync(buf, 0, release)
        out.skipped.append(Skipped(0, pos if pos is not None else size, "no MCAP magic at the start"))
    while pos is not None and pos < size:
        release(pos)
        if pos + _RECORD_HEAD.size > size:
            out.skipped.append(Skipped(pos, size - pos, "truncated record header at the end of the file"))
            break
        opcode, length = _RECORD_HEAD.unpack_from(buf, pos)
        body = pos + _RECORD_HEAD.size
        end = body + length
        if opcode not in _KNOWN_OPCODES or length > MAX_PLAUSIBLE_RECORD_BYTES:
            nxt = _resync(buf, pos + 1, release)
            out.skipped.append(Skipped(pos, (nxt if nxt is not None else size) - pos,
                                       f"unreadable record (opcode 0x{opcode:02x}, length {length})"))
            pos = nxt
            continue
        if end > size:
            # a record running past the end: the tail of a killed writer, unless a later chunk exists
            nxt = _resync(buf, pos + 1, release, limit=size)
            out.skipped.append(Skipped(pos, (nxt if nxt is not None else size) - pos,
                                       "record cut off by the end of the file" if nxt is None
                                       else f"record length {length} runs past the end of the file"))
            pos = nxt
            continue
        if opcode == _OP_CHUNK:
            try:
                sink.chunk(_chunk_data(buf[body:end], sink.decompressor), _message_indexes(buf, end))
            except _BadChunk as exc:
                out.skipped.append(Skipped(pos, end - pos, f"corrupted chunk ({exc})"))
                pos = end
                yield
                continue
            if progress is not None:
                progress.update(end)
        elif opcode == _OP_CHANNEL:
            sink.channel(bytes(buf[body:end]), out)
        elif opcode == _OP_MESSAGE:
            sink.message(bytes(buf[body:end]))
        elif opcode == _OP_METADATA and first_pass:
            try:
                md = Metadata.read(ReadDataStream(io.BytesIO(bytes(buf[body:end]))))
                out.metadata[md.name] = dict(md.metadata)
            except Exception:  # noqa: BLE001 - a damaged metadata record is just skipped
                out.skipped.append(Skipped(pos, end - pos, "unreadable metadata record"))
        elif opcode == _OP_ATTACHMENT and first_pass:
            _take_attachment(buf[body:end], pos, out)
        elif opcode == _OP_FOOTER:
            out.complete = True
            break
        pos = end
        yield


def _channel_record(rec: bytes) -> tuple[int, str, str] | None:
    """``(id, topic, record kind)`` of a JSON channel record, else None (other encodings, damage)."""
    try:
        ch = Channel.read(ReadDataStream(io.BytesIO(rec)))
    except Exception:  # noqa: BLE001 - any malformed channel record is just unusable
        return None
    if ch.message_encoding != "json":
        return None
    # a channel named after a Zenoh key says its record kind in its metadata; an old log's channel
    # is named after its kind. The module's own topic string objects, so that replay's topic
    # tests hit identity.
    kind = _TOPIC_OBJECTS.get(ch.metadata.get(CHANNEL_RECORD_KEY)) or _TOPIC_OBJECTS.get(ch.topic, ch.topic)
    return ch.id, ch.topic, kind


class _ScanSink:
    """The first pass: channels, message counts per channel id, the map records; no other JSON."""

    def __init__(self, path: str):
        self.path = path
        self.channels: dict[int, str] = {}       # id -> record kind
        self.topics: dict[int, str] = {}         # id -> channel topic
        self.counts: Counter = Counter()         # channel id -> message records
        self.undecodable = 0                     # message records too short to hold a message header
        self.map_records: list[LogMessage] = []
        self.decompressor = _zstd.ZstdDecompressor() if _zstd is not None else None

    def channel(self, rec: bytes, out: RecoveredLog | None = None, channels=None, topics=None) -> None:
        got = _channel_record(rec)
        if got is not None:
            channel_id, topic, kind = got
            (self.channels if channels is None else channels)[channel_id] = kind
            (self.topics if topics is None else topics)[channel_id] = topic
            if out is not None:
                out.channels[topic] = kind

    def _map(self, channels: dict, channel_id: int, log_ns: int, pub_ns: int, payload: bytes, into: list) -> None:
        if channels.get(channel_id) is TOPIC_MAP:
            obj = _decode_one(payload)
            if obj is not None and record_problem(TOPIC_MAP, obj) is None:
                into.append(LogMessage(TOPIC_MAP, log_ns, pub_ns, obj))

    def message(self, rec: bytes) -> None:
        if len(rec) < _MESSAGE_HEAD.size:
            self.undecodable += 1
            return
        channel_id, _seq, log_ns, pub_ns = _MESSAGE_HEAD.unpack_from(rec, 0)
        self.counts[channel_id] += 1
        self._map(self.channels, channel_id, log_ns, pub_ns, rec[_MESSAGE_HEAD.size:], self.map_records)

    def chunk(self, data: bytes, indexes: list) -> None:
        counts = _index_counts(indexes)
        if counts is not None and not any(self.channels.get(c) is TOPIC_MAP for c in counts):
            # the usual chunk: counted from its MessageIndex, no record read (the CRC held; if the
            # records do not parse after all, the decoding walk reports the chunk as skipped)
            self.counts.update(counts)
            return
        found = _indexed_heads(data, indexes)
        if found is not None:
            offsets, heads = found
            ids = heads["channel"]
            uniq, counts = np.unique(ids, return_counts=True)
            self.counts.update(dict(zip(uniq.tolist(), counts.tolist())))
            maps = [c for c in uniq.tolist() if self.channels.get(c) is TOPIC_MAP]
            if maps:
                for i in np.flatnonzero(np.isin(ids, maps)).tolist():
                    start = int(offsets[i]) + _MESSAGE_RECORD.size
                    stop = int(offsets[i]) + _RECORD_HEAD.size + int(heads["length"][i])
                    self._map(self.channels, int(ids[i]), int(heads["log_time"][i]), int(heads["publish_time"][i]),
                              data[start:stop], self.map_records)
            return
        # a chunk without a usable index: its records one by one, kept only if all of them parse
        channels, topics, counts, maps, undecodable = self.channels, self.topics, Counter(), [], 0
        for op, start, stop in _record_spans(data):
            if op == _OP_CHANNEL:
                if channels is self.channels:
                    channels, topics = dict(channels), dict(topics)
                self.channel(data[start:stop], None, channels, topics)
            elif op == _OP_MESSAGE:
                if stop - start < _MESSAGE_HEAD.size:
                    undecodable += 1
                    continue
                channel_id, _seq, log_ns, pub_ns = _MESSAGE_HEAD.unpack_from(data, start)
                counts[channel_id] += 1
                self._map(channels, channel_id, log_ns, pub_ns, data[start + _MESSAGE_HEAD.size:stop], maps)
        self.channels, self.topics = channels, topics
        self.counts.update(counts)
        self.map_records += maps
        self.undecodable += undecodable


class _DecodeSink:
    """The second pass: every message decoded, one LogMessages per chunk in ``ready``, checked
    (:func:`_check_records`). Channels are the scan's (all of the file's), so a message whose
    channel record comes later in the file is still read in its place."""

    def __init__(self, channels: dict, topics: dict, path: str):
        self.channels, self.topics, self.path = channels, topics, path
        self.tables: dict = {}
        self.ready: deque[LogMessages] = deque()
        self.loose = LogMessages()               # messages outside chunks, batched
        self.loose_ids: list[int] = []
        self.decoded = self.undecodable = self.bad = 0
        self.bad_examples: list[str] = []
        self.decompressor = _zstd.ZstdDecompressor() if _zstd is not None else None

    def channel(self, rec: bytes, out=None) -> None:
        pass    # the scan read them all

    def message(self, rec: bytes) -> None:
        if len(rec) < _MESSAGE_HEAD.size:
            self.undecodable += 1
            return
        channel_id, _seq, log_ns, pub_ns = _MESSAGE_HEAD.unpack_from(rec, 0)
        topic = self.channels.get(channel_id)
        obj = None if topic is None else _decode_one(rec[_MESSAGE_HEAD.size:])
        if obj is None:
            self.undecodable += 1
            return
        self.loose.add(topic, log_ns, pub_ns, obj)
        self.loose_ids.append(channel_id)
        if len(self.loose) >= MAX_BATCH_MESSAGES:
            self.flush()

    def flush(self) -> None:
        if self.loose:
            self._put(self.loose, self.loose_ids)
            self.loose, self.loose_ids = LogMessages(), []

    def chunk(self, data: bytes, indexes: list) -> None:
        found = _indexed_chunk_messages(data, indexes, self.channels, self.tables)
        if found is None:
            found = _chunk_messages(data, self.channels, self)
        self.flush()    # loose messages before this chunk stay before it
        self._put(*found)

    def _put(self, messages: LogMessages, channel_ids) -> None:
        _check_records(messages, channel_ids, self)
        self.decoded += len(messages)
        for start in range(0, len(messages), MAX_BATCH_MESSAGES):
            if start == 0 and len(messages) <= MAX_BATCH_MESSAGES:
                part = messages
            else:
                part = LogMessages()
                stop = start + MAX_BATCH_MESSAGES
                part.topics, part.log_times_ns = messages.topics[start:stop], messages.log_times_ns[start:stop]
                part.publish_times_ns, part.data = messages.publish_times_ns[start:stop], messages.data[start:stop]
            if part:
                self.ready.append(part)

    def bad_record(self, detail: str) -> None:
        self.bad += 1
        if len(self.bad_examples) < MAX_BAD_RECORD_EXAMPLES:
            self.bad_examples.append(detail)


def _check_records(messages: LogMessages, channel_ids, sink: _DecodeSink) -> None:
    """Hold every record of a replayed kind to :func:`monitor.mcap_log.record_problem`, in place.

    A speed or accelerometer record at fault becomes a rejected record (its reason, the detail,
    the record's JSON as payload, its log time as receive time), as the live monitor rejects such a
    payload; a rejected or map record at fault is dropped. Both are counted (``bad_records``).
    The comprehension accepts the records of the writer's exact shape at once (its conditions imply
    ``record_problem`` is None); only what it does not accept is looked at one by one."""
    topics, data = messages.topics, messages.data
    speed, accel, kinds = TOPIC_SPEED, TOPIC_ACCEL, _ACCEL_KINDS
    if messages.checked:
        speed = accel = None    # their records hold already (the typed decode's checks)
    suspects = [i for i, t, d in zip(count(), topics, data)
                if (t is accel and not (
                    type(d) is dict and type(d.get("asset")) is str and type(d.get("sensor")) is str
                    and type(d.get("timestamp_ns")) is int and d["timestamp_ns"] >= 0
                    and type(d.get("receive_ns")) is int and d["receive_ns"] >= 0
                    and type(d.get("amplitude_m_s2")) is float and d["amplitude_m_s2"] >= 0
                    and d["amplitude_m_s2"] - d["amplitude_m_s2"] == 0
                    and d.get("kind") in kinds and type(d["kind"]) is str
                    and (d.get("phase_deg") is None or type(d["phase_deg"]) is float and d["phase_deg"] - d["phase_deg"] == 0)
                    and (d.get("key") is None or type(d["key"]) is str)))
                or (t is speed and not (
                    type(d) is dict and type(d.get("asset")) is str
                    and type(d.get("timestamp_ns")) is int and d["timestamp_ns"] >= 0
                    and type(d.get("receive_ns")) is int and d["receive_ns"] >= 0
                    and type(d.get("speed_rpm")) is float and d["speed_rpm"] >= 0 and d["speed_rpm"] - d["speed_rpm"] == 0
                    and (d.get("key") is None or type(d["key"]) is str)))
                or t is TOPIC_REJECTED or t is TOPIC_MAP]
    drop = []
    for i in suspects:
        kind, d = topics[i], data[i]
        problem = record_problem(kind, d)
        if problem is None:
            continue
        reason, detail = problem
        log_ns = messages.log_times_ns[i]
        sink.bad_record(f"log time {log_ns}: {detail}")
        if kind is TOPIC_REJECTED or kind is TOPIC_MAP:
            drop.append(i)
            continue
        key = d.get("key") if type(d) is dict else None
        if type(key) is not str:
            key = sink.topics.get(int(channel_ids[i]), kind)
        try:
            payload = orjson.dumps(d)
        except (TypeError, orjson.JSONEncodeError):
            payload = repr(d).encode()
        topics[i] = TOPIC_REJECTED
        data[i] = {"key": key, "reason": reason, "detail": detail, "receive_ns": log_ns,
                   "payload_base64": base64.b64encode(payload[:REJECTED_PAYLOAD_KEEP_BYTES]).decode("ascii"),
                   "payload_size": len(payload), "payload_truncated": len(payload) > REJECTED_PAYLOAD_KEEP_BYTES}
    if drop:
        gone = set(drop)
        keep = [i for i in range(len(topics)) if i not in gone]
        messages.topics = [topics[i] for i in keep]
        messages.log_times_ns = [messages.log_times_ns[i] for i in keep]
        messages.publish_times_ns = [messages.publish_times_ns[i] for i in keep]
        messages.data = [data[i] for i in keep]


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


def _index_counts(indexes: list) -> dict[int, int] | None:
    """``{channel id: messages}`` that the MessageIndex records of a chunk list, or None when there
    are none or one is malformed (MCAP "Message Index": channel id u16, u32 byte length of
    (log time u64, offset u64) pairs)."""
    if not indexes:
        return None
    out: dict[int, int] = {}
    for body in indexes:
        if len(body) < 6:
            return None
        channel_id, records_length = struct.unpack_from("<HI", body, 0)
        if records_length % 16 or 6 + records_length != len(body):
            return None
        out[channel_id] = out.get(channel_id, 0) + records_length // 16
    return out


def _indexed_heads(data: bytes, indexes: list) -> tuple[np.ndarray, np.ndarray] | None:
    """``(offsets, heads)`` of every record of a decompressed chunk from its MessageIndex records,
    without a Python loop over the messages; None when the index cannot be trusted.

    The index is only a hint: the offsets it lists must chain exactly through the chunk (the first
    at 0, each record ending where the next begins, the last at the end), which makes them the
    records :func:`_record_spans` would walk; and they must all be messages whose payload starts
    with "{" (at least ``MIN_INDEXED_MESSAGES`` of them). ``heads`` is a :data:`_HEAD_DTYPE` array."""
    if not indexes:
        return None
    n = len(data)
    try:
        parts = []
        for body in indexes:
            (records_length,) = struct.unpack_from("<I", body, 2)
            if records_length % 16 or 6 + records_length != len(body):
                return None
            parts.append(np.frombuffer(body, "<u8", records_length // 8, 6)[1::2])
        offsets = np.sort(np.concatenate(parts))
    except (struct.error, ValueError):
        return None
    m = len(offsets)
    if m < MIN_INDEXED_MESSAGES or offsets[0] != 0 or offsets[-1] > n - _HEAD_DTYPE.itemsize:
        return None
    offsets = offsets.astype(np.intp)     # all < n now
    # every record's header (and first payload byte) in one gather: a packed structured view
    # with a 1-byte step, so that a header can start at any offset
    heads = np.ndarray((n - _HEAD_DTYPE.itemsize + 1,), _HEAD_DTYPE, data, 0, (1,))[offsets]
    lengths = heads["length"]
    if not (lengths <= n).all():          # no overflow below
        return None
    ends = offsets + _RECORD_HEAD.size + lengths.astype(np.intp)
    if (ends[-1] != n or not (ends[:-1] == offsets[1:]).all()
            or not ((heads["op"] == _OP_MESSAGE) & (heads["first"] == _OPEN_BRACE)
                    & (lengths > _MESSAGE_HEAD.size)).all()):
        return None
    return offsets, heads


def _indexed_chunk_messages(data: bytes, indexes: list, channels: dict, tables: dict):
    """``(LogMessages, channel ids)`` of one decompressed chunk through its MessageIndex records
    (:func:`_indexed_heads`), or None when that path does not apply.

    All messages must be on known channels. The 31 header bytes of every record are overwritten
    with JSON whitespace and a comma in a copy of the chunk, and a single ``orjson.loads`` of that
    ``[...]`` array decodes every payload (see :func:`_decode_chunk` for why that equals decoding
    each payload alone). Anything else is left to :func:`_chunk_messages`."""
    if _orjson is None:
        return None
    found = _indexed_heads(data, indexes)
    if found is None:
        return None
    offsets, heads = found
    n, m = len(data), len(offsets)
    topics = _topics_of(channels, heads["channel"], tables)
    if topics is None:
        return None
    messages = LogMessages()
    messages.topics = topics
    messages.log_times_ns = heads["log_time"].tolist()
    messages.publish_times_ns = heads["publish_time"].tolist()
    objects = _typed_objects(data, offsets, topics)
    if objects is not None:
        messages.data, messages.checked = objects, True
        return messages, heads["channel"]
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
        return None
    if type(objects) is not list or len(objects) != m:
        return None
    messages.data = objects
    return messages, heads["channel"]


#: Speed and accelerometer records as ``monitor.mcap_log.record_problem`` accepts them, for
#: msgspec: a typed decode checks what the field checks would (strings, times as integers >= 0,
#: amounts >= 0 and finite, int or float as JSON has them, the accelerometer kinds, optional
#: phase and key) while it decodes, in C. Fields not named here are not kept.
_TIME = Annotated[int, msgspec.Meta(ge=0)]
_FINITE = sys.float_info.max
_AMOUNT = Union[Annotated[int, msgspec.Meta(ge=0)], Annotated[float, msgspec.Meta(ge=0.0, le=_FINITE)]]
_NUMBER = Union[int, Annotated[float, msgspec.Meta(ge=-_FINITE, le=_FINITE)]]
_SpeedRecord = TypedDict("_SpeedRecord", {"key": NotRequired[Optional[str]], "asset": str, "timestamp_ns": _TIME,
                                          "receive_ns": _TIME, "speed_rpm": _AMOUNT})
_AccelRecord = TypedDict("_AccelRecord", {"key": NotRequired[Optional[str]], "asset": str, "sensor": str,
                                          "timestamp_ns": _TIME, "receive_ns": _TIME, "amplitude_m_s2": _AMOUNT,
                                          "kind": Literal[tuple(sorted(_ACCEL_KINDS))],
                                          "phase_deg": NotRequired[Optional[_NUMBER]]})
_TYPED_DECODERS = {TOPIC_SPEED: msgspec.json.Decoder(list[_SpeedRecord]),
                   TOPIC_ACCEL: msgspec.json.Decoder(list[_AccelRecord])}


def _typed_objects(data: bytes, offsets: np.ndarray, topics: list) -> list | None:
    """The decoded JSON of every message of an indexed chunk (``offsets``: its records, chained),
    the speed and accelerometer records checked as they are decoded (``_TYPED_DECODERS``: one
    decode per kind of all its payloads), the others by one ``orjson.loads``; None when any
    payload does not decode or a sample record is not of the checked shape (then the chunk is
    decoded and checked as before, record by record where needed)."""
    starts = (offsets + _MESSAGE_RECORD.size).tolist()
    stops = [*offsets[1:].tolist(), len(data)]
    by_kind: dict = {}
    for i, topic in enumerate(topics):
        by_kind.setdefault(topic if topic in _TYPED_DECODERS else None, []).append(i)
    objects: list = [None] * len(topics)
    for kind, idx in by_kind.items():
        joined = b"[" + b",".join([data[starts[i]:stops[i]] for i in idx]) + b"]"
        try:
            decoded = _orjson.loads(joined) if kind is None else _TYPED_DECODERS[kind].decode(joined)
        except (_orjson.JSONDecodeError, msgspec.DecodeError):    # (ValidationError is a DecodeError)
            return None
        if type(decoded) is not list or len(decoded) != len(idx):
            return None
        for i, obj in zip(idx, decoded):
            objects[i] = obj
    return objects


def _chunk_messages(data: bytes, channels: dict, sink) -> tuple[LogMessages, list[int]]:
    """``(LogMessages, channel ids)`` of one decompressed chunk, record by record; raises _BadChunk
    when its records do not parse (and then ``sink.undecodable`` is as it was).

    The hot loop of reading a small chunk: one ``unpack_from`` per message record, then one JSON
    decode for all the chunk's messages (:func:`_decode_chunk`). Messages on channels the file
    does not define, or with invalid JSON, count in ``sink.undecodable``."""
    n = len(data)
    heads, payloads = [], []            # (topic, log time, publish time, channel id) and JSON bytes
    undecodable = 0
    all_objects = True      # every payload starts with "{" (the batch decode needs it, see _decode_chunk)
    # the loop runs once per message of a small chunk: constants and bound methods in locals
    unpack_message_record, get_topic = _unpack_message_record, channels.get
    add_head, add_payload = heads.append, payloads.append
    last_full = n - 31                  # _MESSAGE_RECORD.size: a whole message header fits from here
    pos = 0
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
        if op == 5:                 # _OP_MESSAGE
            if length < 22:         # no whole _MESSAGE_HEAD
                undecodable += 1
                continue
            start += 22
            topic = get_topic(channel_id)
            if topic is None:
                undecodable += 1
                continue
            if start == pos or data[start] != 123:      # "{"
                all_objects = False
            add_head((topic, log_ns, pub_ns, channel_id))
            add_payload(data[start:pos])
    sink.undecodable += undecodable
    messages = LogMessages()
    if not payloads:
        return messages, []
    objects = _decode_chunk(payloads, all_objects)
    if objects is not None:
        topics, log_times, pub_times, ids = zip(*heads)
        messages.topics, messages.log_times_ns = list(topics), list(log_times)
        messages.publish_times_ns, messages.data = list(pub_times), objects
        return messages, ids
    ids = []
    for (topic, log_ns, pub_ns, channel_id), payload in zip(heads, payloads):
        obj = _decode_one(payload)
        if obj is None:
            sink.undecodable += 1
        else:
            messages.add(topic, log_ns, pub_ns, obj)
            ids.append(channel_id)
    return messages, ids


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


def _record_spans(data: bytes) -> list[tuple[int, int, int]]:
    """The (opcode, start, stop) of each record body in a decompressed chunk; raises _BadChunk when
    the records do not parse (the same two faults :func:`_chunk_messages` raises for)."""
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
    return spans


def _chunk_records(body: memoryview) -> tuple[bytes, list[tuple[int, int, int]]]:
    """The decompressed chunk and the (opcode, start, stop) of each record body in it; raises
    _BadChunk when the chunk is damaged."""
    data = _chunk_data(body)
    return data, _record_spans(data)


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


def _resync(buf: memoryview, start: int, release, limit: int | None = None) -> int | None:
    """Offset of the next intact chunk record at or after ``start`` (None if there is none).

    A candidate is a 0x06 byte whose length fits in the file and whose body decompresses and passes
    its CRC; an uncompressed chunk without CRC is accepted only if its records parse. The search
    goes through windows of ``RESYNC_WINDOW_BYTES``, each released when passed (``_mapped``).
    """
    raw = buf.obj if hasattr(buf, "obj") else buf
    size = len(buf)
    stop = limit if limit is not None else size
    pos = start
    while pos < stop:
        window_end = min(stop, pos + RESYNC_WINDOW_BYTES)
        found = raw.find(bytes([_OP_CHUNK]), pos, window_end)
        if found < 0:
            release(window_end)
            pos = window_end
            continue
        pos = found
        if pos + _RECORD_HEAD.size > size:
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
    return None


def log_samples(recovered: RecoveredLog):
    """The speed and accelerometer samples of a recovered log, in file order (as the monitor saw
    them), as one list (:func:`log_sample_chunks` for a log of any length)."""
    return [s for chunk in log_sample_chunks(recovered) for s in chunk]


def log_sample_chunks(recovered: RecoveredLog):
    """The speed and accelerometer samples of a log, in file order, one list per chunk of messages
    (:meth:`StreamedLog.chunks` of a streamed log: the memory of one chunk); records that do not
    rebuild into a sample are counted in ``undecodable_messages``."""
    from monitor.mcap_log import TOPIC_ACCEL, TOPIC_SPEED, message_to_event

    chunks = recovered.chunks() if isinstance(recovered, StreamedLog) else [recovered.messages]
    for messages in chunks:
        out = []
        for m in messages:
            if m.topic in (TOPIC_SPEED, TOPIC_ACCEL):
                try:
                    out.append(message_to_event(m))
                except (KeyError, TypeError):
                    recovered.undecodable_messages += 1
        yield out
