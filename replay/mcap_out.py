"""Write a replay or simulation to one named MCAP file in exactly the monitor's log format.

``monitor.mcap_log.McapLog`` owns the format (channels, schemas, flushing) but names its own files
(``{basename}-{UTC start}-{index}.mcap``, rotating). ``-o OUT.mcap`` needs one file at a given path,
so this adapter writes with ``McapLog`` into the output's folder under a temporary stem, with
rotation disabled, and renames the finished file to the requested path. A killed process leaves
the ``.partial`` file, readable like any killed monitor log.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from monitor.mcap_log import McapLog

#: Chunk size of replay outputs [bytes, uncompressed]: small enough that a cut file keeps most of its
#: data and a killed replay loses little, large enough for good compression.
DEFAULT_CHUNK_BYTES = 64 * 1024
#: zstd level of replay outputs: level 1 compresses the replay's records about 1.5x faster than the
#: monitor's level 3, to the same size (``monitor.mcap_writer.McapChunkWriter``); ~0.8 us per sample of ``-o``.
ZSTD_LEVEL = 1
#: Large enough that one output file never rotates [bytes], [s].
_NO_ROTATION_BYTES = 1 << 62
_NO_ROTATION_S = 1e12


@contextmanager
def mcap_output(path, *, metadata: dict[str, dict] | None = None,
                chunk_size: int = DEFAULT_CHUNK_BYTES, prefix: str = "blower") -> Iterator[McapLog]:
    """``with mcap_output("out.mcap") as log: log.write_sample(...)``; the file appears at ``path``
    when the block ends (also on an exception, with what was written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    log = McapLog(path.parent, basename=f".{path.stem}.partial", max_bytes=_NO_ROTATION_BYTES,
                  max_seconds=_NO_ROTATION_S, chunk_size=chunk_size, prefix=prefix, zstd_level=ZSTD_LEVEL)
    try:
        for name, data in (metadata or {}).items():
            log.add_metadata(name, data)
        yield log
    finally:
        log.finish()
        os.replace(log.path, path)
