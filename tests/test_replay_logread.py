"""Reading damaged MCAP logs: a complete file, a cut one, a corrupted chunk, a broken length, junk.

The expectations come from the ``mcap`` package's own readers on the intact file (chunk offsets
from its summary, chunk contents from its stream reader), never from our reader.
"""

from __future__ import annotations

import json
import os

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from monitor.mcap_read import recover_log
from replay_helpers import write_run_up_log

START_NS = 1_700_000_000_000_000_000


@pytest.fixture(scope="module")
def log_file(tmp_path_factory):
    """A real monitor log (the monitor's own writer), small chunks so that there are many."""
    return write_run_up_log(tmp_path_factory.mktemp("log"), START_NS, with_map=False)


def _chunks(path):
    """[(start_offset, end_offset, [(log_time, data), ...])] per chunk, from mcap's own readers."""
    with open(path, "rb") as f:
        indexes = make_reader(f).get_summary().chunk_indexes
    with open(path, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(indexes) == len(chunks) > 5
    out = []
    for idx, chunk in zip(indexes, chunks):
        msgs = [(r.log_time, json.loads(r.data)) for r in breakup_chunk(chunk) if isinstance(r, Message)]
        out.append((idx.chunk_start_offset, idx.chunk_start_offset + idx.chunk_length, msgs))
    return out


def _got(recovered):
    return [(m.log_time_ns, m.data) for m in recovered.messages]


def test_complete_file_yields_every_message_in_file_order(log_file):
    expected = [m for _, _, msgs in _chunks(log_file) for m in msgs]
    r = recover_log(log_file)
    assert r.complete and not r.skipped and r.readable
    assert _got(r) == expected
    assert "file complete" in r.summary()


@pytest.mark.parametrize("keep_fraction", [0.13, 0.5, 0.77, 0.999])
def test_cut_file_recovers_every_chunk_before_the_cut(log_file, tmp_path, keep_fraction):
    data = log_file.read_bytes()
    cut = int(len(data) * keep_fraction)
    damaged = tmp_path / "cut.mcap"
    damaged.write_bytes(data[:cut])
    chunks = _chunks(log_file)
    expected = [m for _, end, msgs in chunks if end <= cut for m in msgs]
    r = recover_log(damaged)
    assert not r.complete
    assert _got(r) == expected
    assert "no footer" in r.summary()
    if expected and cut < chunks[-1][1]:
        assert r.skipped and r.skipped[-1].offset + r.skipped[-1].length == cut


def test_corrupted_chunk_costs_only_that_chunk(log_file, tmp_path):
    data = bytearray(log_file.read_bytes())
    chunks = _chunks(log_file)
    start, end, _ = chunks[3]
    middle = (start + end) // 2
    data[middle:middle + 64] = bytes(b ^ 0x5A for b in data[middle:middle + 64])
    damaged = tmp_path / "corrupt.mcap"
    damaged.write_bytes(bytes(data))
    r = recover_log(damaged)
    expected = [m for i, (_, _, msgs) in enumerate(chunks) if i != 3 for m in msgs]
    assert _got(r) == expected
    assert r.complete
    assert [(s.offset, s.length) for s in r.skipped] == [(start, end - start)]
    assert "corrupted chunk" in r.summary()


def test_broken_length_field_resyncs_at_the_next_intact_chunk(log_file, tmp_path):
    data = bytearray(log_file.read_bytes())
    chunks = _chunks(log_file)
    start, end, _ = chunks[2]
    data[start + 1:start + 9] = (2**62).to_bytes(8, "little")
    damaged = tmp_path / "length.mcap"
    damaged.write_bytes(bytes(data))
    r = recover_log(damaged)
    expected = [m for i, (_, _, msgs) in enumerate(chunks) if i != 2 for m in msgs]
    assert _got(r) == expected
    assert r.skipped[0].offset == start and r.skipped[0].offset + r.skipped[0].length == chunks[3][0]


def test_junk_and_empty_files_are_not_readable(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(4096))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    for path in (junk, empty):
        r = recover_log(path)
        assert not r.readable and not r.complete
        assert r.skipped_bytes() == path.stat().st_size
    assert "no MCAP magic" in recover_log(junk).summary()
    assert "empty file" in recover_log(empty).summary()


def test_missing_file_raises_oserror(tmp_path):
    with pytest.raises(OSError):
        recover_log(tmp_path / "nope.mcap")


def test_damaged_zstd_frame_costs_only_that_chunk(log_file, tmp_path):
    """A zstd error is not a ValueError: the reader must still skip just that chunk."""
    data = bytearray(log_file.read_bytes())
    chunks = _chunks(log_file)
    start, end, _ = chunks[1]
    # chunk body: start, end time, uncompressed size (u64 x3), crc (u32), "zstd" (u32 + 4), data length (u64)
    frame = start + 9 + 8 + 8 + 8 + 4 + 4 + len("zstd") + 8
    data[frame:frame + 4] = b"\x00\x00\x00\x00"
    damaged = tmp_path / "zstd.mcap"
    damaged.write_bytes(bytes(data))
    r = recover_log(damaged)
    assert _got(r) == [m for i, (_, _, msgs) in enumerate(chunks) if i != 1 for m in msgs]
    assert "zstd decompression failed" in r.summary()
