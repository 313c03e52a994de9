"""The reference rotor's model report, written once per test process: ``tests/test_report.py`` reads
it and ``tests/test_demo.py`` compares the demo's report with it (the report takes 10-30 s)."""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

import model

#: The reference rotor as the demo finds it (``replay.demo.reference_rotor``): the report names its source.
REFERENCE_ROTOR = Path(model.__file__).resolve().parent / "rotors" / "air_blower.toml"


@functools.cache
def reference_report() -> tuple[Path, ...]:
    """``write_rotor_report`` of the reference rotor into a temporary directory (removed at exit)."""
    from model.report import write_rotor_report

    out = Path(tempfile.mkdtemp(prefix="blower-report-"))
    atexit.register(shutil.rmtree, out, True)
    return tuple(write_rotor_report(REFERENCE_ROTOR, out))
