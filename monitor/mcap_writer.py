"""A lean MCAP chunk writer: the ``mcap`` package's file format, a cheaper message path.

Why not ``mcap.writer.Writer``: its ``add_message`` builds a ``Message`` dataclass and writes it
through a ``BytesIO`` with one ``struct.pack`` per field and a seek back for the length, ~6 us per
message in pure Python, the largest single cost of the monitor's logging (measured,
``notes/perf-live.md``). Here a message is one ``struct.pack`` of its 31-byte head and two list
appends; the chunk is joined, compressed and indexed when it closes.

The file is what the MCAP specification (``mcap.dev/spec``, "Records") describes and what the
``mcap`` package's writer produces, record for record, except that Schema and Channel records sit
in the data section right after the Header rather than inside the first chunk (the specification
allows both; a damaged first chunk then costs no channel). Written: Header; Schema and Channel
records; Metadata and Attachment records as they come (between chunks); per chunk a Chunk record (zstd, lz4 or none, with the CRC
of its uncompressed records) followed by one MessageIndex per channel in it; on ``finish``
DataEnd (with the data-section CRC), a summary section (Schema, Channel, Statistics, ChunkIndex,
AttachmentIndex, MetadataIndex groups), SummaryOffset records, Footer (with the summary CRC) and the closing magic.
The ChunkIndex records wait in a temporary file until then, so writing a log of any length holds
one chunk in memory.
The rare records are written with ``mcap.records``, so only the message path is our own code.
"""

from __future__ import annotations

import struct
import tempfile
import zlib

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, ChunkIndex, DataEnd, Header, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)

MCAP_MAGIC = b"\x89MCAP0\r\n"

# opcode u8, record length u64, then the Message body: channel id u16, sequence u32, log time u64,
# publish time u64, data (specification, "Message")
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_HEAD_BYTES = _MESSAGE_HEAD.size          # 31
_MESSAGE_BODY_FIXED = _MESSAGE_HEAD_BYTES - 9     # 22: the body without its data
# Chunk body up to its compression string: start u64, end u64, uncompressed size u64, crc u32
_CHUNK_HEAD = struct.Struct("<BQQQQI")
_FOOTER_HEAD = struct.Struct("<BQQQ")


class McapChunkWriter:
    """Write one MCAP file to a binary stream; messages are grouped in compressed chunks.

    Parameters
    ----------
    stream : a binary file opened for writing (not closed here).
    chunk_size : close the open chunk once its uncompressed records exceed this [bytes].
    compression : ``"zstd"``, ``"lz4"`` or ``""`` (none).
    zstd_level : zstd's compression level (3, zstandard's default and ``mcap.writer.Writer``'s; 1 is
        about 1.5x faster on the monitor's records at the same size or smaller: 252 against 172 MB/s,
        ratio 8.6 against 8.1 on 64 KiB chunks of an offline replay's output, load 8).
    """

    def __init__(self, stream, *, chunk_size: int = 1024 * 1024, compression: str = "zstd", zstd_level: int = 3):
        self._stream = stream
        self.chunk_size = int(chunk_size)
        self.compression = compression
        if compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=zstd_level).compress
        elif compression == "lz4":
            import lz4.frame

            self._compress = lz4.frame.compress
        elif compression == "":
            self._compress = None
        else:
            raise ValueError(f"McapChunkWriter: unsupported compression {compression!r}")
        self._offset = 0                 # bytes written to the stream so far
        self._data_crc = 0               # CRC-32 of every byte of the data section so far
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        # the summary's ChunkIndex records, serialized as each chunk closes and kept in a temporary
        # file: one per chunk, they were the only part of a long log's writing that grew with it
        # (about 0.7 kB per chunk as objects, 100 MB for a 20 M-sample replay output)
        self._chunk_index_spill = None
        self._chunk_count = 0
        self._metadata_indexes: list[MetadataIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        # last sequence number per channel id (index 0 unused): MCAP "Message" sequence, per channel
        self._sequences: list[int] = [0]
        self._channel_counts: dict[int, int] = {}
        self._message_count = 0
        self._start_time: int | None = None
        self._end_time = 0
        self._finished = False
        self._reset_chunk()

    def _reset_chunk(self) -> None:
        self._parts: list[bytes] = []
        self._chunk_bytes = 0
        # channel id -> flat [log_time, offset, log_time, offset, ...] (the MessageIndex records)
        self._index: dict[int, list[int]] = {}

    # -- low level ------------------------------------------------------------------------------
    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._offset += len(data)

    def _write_record(self, record) -> int:
        """Write one ``mcap.records`` record outside any chunk; returns its length [bytes]."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        self._write(data)
        return len(data)

    def tell(self) -> int:
        """Bytes written to the stream so far (the open chunk is not counted)."""
        return self._offset

    # -- records --------------------------------------------------------------------------------
    def start(self, profile: str = "", library: str = "") -> None:
        self._write(MCAP_MAGIC)
        self._write_record(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=bytes(data))
        self._schemas.append(schema)
        self._write_record(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata=None,
                         last_sequence: int = 0) -> int:
        """A Channel record; its messages are numbered ``last_sequence + 1``, ``+ 2``, ... (a rotated
        file continues its predecessor's numbers, so a gap between files shows)."""
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        if channel.id > 0xFFFF:
            raise ValueError("McapChunkWriter: more than 65535 channels")
        self._channels.append(channel)
        self._sequences.append(int(last_sequence))
        self._write_record(channel)
        return channel.id

    def last_sequence(self, channel_id: int) -> int:
        """The sequence number of the channel's latest message (its ``last_sequence`` if none)."""
        return self._sequences[channel_id]

    def add_attachment(self, name: str, media_type: str, data: bytes, log_time: int, create_time: int) -> None:
        """An Attachment record (with its CRC), written at once between chunks and indexed in the summary."""
        offset = self._offset
        record = Attachment(create_time=int(create_time), log_time=int(log_time), name=name, media_type=media_type,
                            data=bytes(data))
        length = self._write_record(record)
        self._attachment_indexes.append(AttachmentIndex(
            offset=offset, length=length, log_time=record.log_time, create_time=record.create_time,
            data_size=len(record.data), name=name, media_type=media_type))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record, written at once between chunks (like ``mcap.writer.Writer``)."""
        offset = self._offset
        length = self._write_record(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int) -> None:
        """Append one message to the open chunk (times in ns, unsigned 64-bit; the channel's next
        sequence number)."""
        n = len(data)
        sequences = self._sequences
        seq = sequences[channel_id] = (sequences[channel_id] + 1) & 0xFFFFFFFF
        self._parts.append(_MESSAGE_HEAD.pack(5, _MESSAGE_BODY_FIXED + n, channel_id, seq, log_time, publish_time))
        self._parts.append(data)
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append(log_time)
        index.append(self._chunk_bytes)
        self._chunk_bytes += _MESSAGE_HEAD_BYTES + n
        if self._chunk_bytes > self.chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        if not self._parts:
            return
        records = b"".join(self._parts)
        index = self._index
        start = min(min(v[0::2]) for v in index.values())
        end = max(max(v[0::2]) for v in index.values())
        self._reset_chunk()
        payload = records if self._compress is None else self._compress(records)
        compression = self.compression.encode()
        chunk_offset = self._offset
        body_len = 8 + 8 + 8 + 4 + 4 + len(compression) + 8 + len(payload)
        head = _CHUNK_HEAD.pack(Opcode.CHUNK, body_len, start, end, len(records), zlib.crc32(records))
        self._write(head + struct.pack("<I", len(compression)) + compression + struct.pack("<Q", len(payload)))
        self._write(payload)
        chunk_length = self._offset - chunk_offset
        index_start = self._offset
        offsets = {}
        pieces = []
        pos = index_start
        for channel_id, flat in index.items():
            n = len(flat)
            rec = struct.pack(f"<BQHI{n}Q", Opcode.MESSAGE_INDEX, 6 + 8 * n, channel_id, 8 * n, *flat)
            offsets[channel_id] = pos
            pos += len(rec)
            pieces.append(rec)
            count = n // 2
            self._channel_counts[channel_id] = self._channel_counts.get(channel_id, 0) + count
            self._message_count += count
        self._write(b"".join(pieces))
        builder = RecordBuilder()
        ChunkIndex(message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
                   chunk_length=chunk_length, message_index_offsets=offsets, message_index_length=pos - index_start,
                   compression=self.compression, compressed_size=len(payload),
                   uncompressed_size=len(records)).write(builder)
        if self._chunk_index_spill is None:
            self._chunk_index_spill = tempfile.TemporaryFile()
        self._chunk_index_spill.write(builder.end())
        self._chunk_count += 1
        self._start_time = start if self._start_time is None else min(self._start_time, start)
        self._end_time = max(self._end_time, end)

    def flush(self) -> None:
        """Close the open chunk (if it has messages) and flush the stream to the OS."""
        self._close_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Close the open chunk and write DataEnd, the summary, the Footer and the magic."""
        if self._finished:
            return
        self._finished = True
        self._close_chunk()
        self._write_record(DataEnd(data_section_crc=self._data_crc))
        summary_start = self._offset
        offsets: list[SummaryOffset] = []
        summary_crc = 0

        def emit(data: bytes) -> None:
            # the summary goes straight to the stream; its CRC (Footer) over every byte of it
            nonlocal summary_crc
            self._stream.write(data)
            summary_crc = zlib.crc32(data, summary_crc)
            self._offset += len(data)

        def group(opcode, records) -> None:
            if not records:
                return
            builder = RecordBuilder()
            for r in records:
                r.write(builder)
            data = builder.end()
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=self._offset, group_length=len(data)))
            emit(data)

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [Statistics(
            message_count=self._message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=len(self._attachment_indexes), metadata_count=len(self._metadata_indexes),
            chunk_count=self._chunk_count, message_start_time=self._start_time or 0,
            message_end_time=self._end_time, channel_message_counts=dict(sorted(self._channel_counts.items())))])
        if self._chunk_index_spill is not None:
            spill, self._chunk_index_spill = self._chunk_index_spill, None
            with spill:
                group_start = self._offset
                spill.seek(0)
                while block := spill.read(1 << 20):
                    emit(block)
                offsets.append(SummaryOffset(group_opcode=Opcode.CHUNK_INDEX, group_start=group_start,
                                             group_length=self._offset - group_start))
        group(Opcode.ATTACHMENT_INDEX, self._attachment_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = self._offset
        builder = RecordBuilder()
        for r in offsets:
            r.write(builder)
        emit(builder.end())
        footer_head = _FOOTER_HEAD.pack(Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        summary_crc = zlib.crc32(footer_head, summary_crc)
        self._stream.write(footer_head + struct.pack("<I", summary_crc) + MCAP_MAGIC)
        self._offset += len(footer_head) + 4 + len(MCAP_MAGIC)
        self._stream.flush()
