"""``blower-model report`` and ``blower-model stability`` on the reference rotor: this tree against a
baseline commit, in the same run.

Both run as a user runs them (``python -m model.cli report ROTOR -o DIR``, ``... stability ROTOR
--json``, in a subprocess, so the wall time includes the start-up and the imports), alternately,
best of ``--repeat`` each; the
baseline is ``git archive`` of ``--base`` (default b973785, before the report's two-plane part:
Campbell diagram, stability screening, orbits) in a temporary directory. Prints both times, the
ratio and the load (``os.getloadavg``): on a shared machine only the ratio means much.

    python bench/bench_report.py [--base COMMIT] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROTOR = ROOT / "model" / "rotors" / "air_blower.toml"


def run_command(source_root: Path, args: list[str]) -> float:
    """Wall time [s] of one ``blower-model ARGS`` from the package in ``source_root`` (its working
    directory comes first on ``sys.path``, before the editable install's finder)."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "model.cli", *args], cwd=source_root, check=True, capture_output=True,
                   timeout=600, env={**os.environ, "MPLBACKEND": "Agg"})
    return time.perf_counter() - t


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default="b973785")
    p.add_argument("--repeat", type=int, default=2)
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base], check=True, capture_output=True).stdout
        archive_path = Path(tmp) / "base.tar"
        archive_path.write_bytes(archive)
        with tarfile.open(archive_path) as tar:
            tar.extractall(base, filter="data")
        roots = {"base": base, "this tree": ROOT}
        times = {(cmd, name): [] for cmd in ("report", "stability") for name in roots}
        for i in range(args.repeat):
            for name, root in roots.items():
                out = Path(tmp) / f"out-{name.replace(' ', '-')}-{i}"
                times["report", name].append(run_command(root, ["report", str(ROTOR), "-o", str(out)]))
                times["stability", name].append(run_command(root, ["stability", str(ROTOR), "--json"]))
        files = {name: sorted(q.name for q in (Path(tmp) / f"out-{name.replace(' ', '-')}-0").iterdir()) for name in roots}
    load = os.getloadavg()
    print(f"reference rotor, best of {args.repeat} (load {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}):")
    for cmd in ("report", "stability"):
        b, n = min(times[cmd, "base"]), min(times[cmd, "this tree"])
        print(f"  blower-model {cmd:<9}: base {args.base} {b:6.1f} s, this tree {n:6.1f} s, ratio this / base {n / b:.2f}")
    for name, names in files.items():
        print(f"  report files, {name}: {', '.join(names)}")


if __name__ == "__main__":
    main()
