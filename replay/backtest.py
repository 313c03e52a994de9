"""Backtests: the alerts each combination of settings would have raised over recorded logs.

``blower-replay backtest LOG.mcap... [--set KEY=V1,V2,...]...`` (``interfaces.md``). Every
combination of the ``--set`` lists (their cartesian product, in the order given) is applied to the
base configuration (``--config``, else the shipped ``monitor.toml``) and each log is replayed
offline with it: ``replay.offline.replay_log`` over ``monitor.mcap_read.stream_log``, the
comparator the live monitor runs, maps from ``--rotor``/``--map`` (``replay.offline.maps_for_log``),
else the maps the log holds, switched where the monitor switched them (``settings_for_log``). So a backtest of a log with the settings it was recorded with gives the
offline replay's alerts, which are the live ones.

Parallel: the work is split into jobs of (one log, a slice of the combinations), run in worker
processes (``concurrent.futures.ProcessPoolExecutor``); a job reads its log once and replays it
once per combination of its slice. Results are put back in (combination, log) order, so the
output does not depend on the number of workers or on which job finished first. ``workers=1``
runs in-process (no pool). ``scheduler=ADDRESS`` runs the same jobs on a Dask cluster instead
(``replay.cluster``, the optional ``[cluster]`` extra), as many at once as it has worker threads.
"""

from __future__ import annotations

import itertools
import json
import os
from collections import Counter
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from monitor.config import ConfigError, MonitorConfig
from monitor.testing import resolve_config

#: Jobs per worker process: more than one, so that a slow log does not leave the other workers
#: idle at the end; few, so that each job's read of its log and map set-up is amortised.
JOBS_PER_WORKER = 2


class BacktestError(ValueError):
    """A backtest cannot run: a bad ``--set``, a log that is missing or unreadable, no map."""


@dataclass(frozen=True)
class Setting:
    """One ``--set KEY=V1,V2,...``: a dotted configuration key and the values to try."""

    key: str
    values: tuple


def parse_value(text: str):
    """A ``--set`` value as TOML would read it: ``true``/``false``, an integer, a float, else the
    text itself (``BV-3``)."""
    text = text.strip()
    if text in ("true", "false"):
        return text == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_settings(pairs: Sequence[str]) -> list[Setting]:
    """``--set`` arguments as :class:`Setting` s; raises :class:`BacktestError` (one line) for a
    malformed pair or a key given twice."""
    out: list[Setting] = []
    seen = set()
    for pair in pairs:
        key, sep, values = (part.strip() for part in pair.partition("="))
        if not sep or not key:
            raise BacktestError(f"--set {pair!r}: expected KEY=V1,V2,... with a dotted configuration key, "
                                f"e.g. rules.excess_response.threshold_ratio=1.25,1.5")
        items = [v.strip() for v in values.split(",")]
        if not values or any(not v for v in items):
            raise BacktestError(f"--set {pair!r}: empty value in the list {values!r}")
        if key in seen:
            raise BacktestError(f"--set {key}: given twice; put all its values in one list")
        seen.add(key)
        out.append(Setting(key, tuple(parse_value(v) for v in items)))
    return out


def combinations(settings: Sequence[Setting]) -> list[dict]:
    """Every combination of the settings' values, the first setting varying slowest; ``[{}]``
    (the base configuration alone) when there is none."""
    keys = [s.key for s in settings]
    return [dict(zip(keys, values)) for values in itertools.product(*(s.values for s in settings))]


def configs_for(base: MonitorConfig, combos: Sequence[dict]) -> list[MonitorConfig]:
    """The validated configuration of each combination; :class:`BacktestError` naming the setting
    for an unknown key or a value the configuration does not accept."""
    out = []
    for combo in combos:
        try:
            out.append(resolve_config(base, combo))
        except ConfigError as exc:
            what = " ".join(f"{k}={v}" for k, v in combo.items())
            raise BacktestError(f"--set {what}: {str(exc).replace(chr(10), '; ')}") from None
    return out


@dataclass
class LogOutcome:
    """What one log gave with one combination of settings."""

    log: str
    samples: int
    rejected: int
    alerts: list[dict]
    #: what a damaged log lost (``RecoveredLog.summary``; the intact rest was replayed), else None
    damage: str | None = None

    def counts(self) -> dict[str, dict[str, int]]:
        return rule_counts(self.alerts)

    def to_dict(self) -> dict:
        return {"log": self.log, "samples": self.samples, "rejected": self.rejected, "damage": self.damage,
                "alert_transitions": len(self.alerts), "counts": self.counts(), "alerts": self.alerts}


def rule_counts(alerts: Sequence[dict]) -> dict[str, dict[str, int]]:
    """``{rule: {"raised": n, "cleared": m}}``, rules sorted by name."""
    c = Counter((a["rule"], a["state"]) for a in alerts)
    return {rule: {"raised": c[(rule, "raised")], "cleared": c[(rule, "cleared")]}
            for rule in sorted({r for r, _s in c})}


@dataclass
class BacktestResult:
    """Outcomes per combination (outer, in :func:`combinations` order) and log (inner, as given)."""

    settings: list[Setting]
    combos: list[dict]
    logs: list[str]
    outcomes: list[list[LogOutcome]] = field(default_factory=list)

    def to_dict(self) -> dict:
        results = []
        for combo, row in zip(self.combos, self.outcomes):
            alerts = [a for o in row for a in o.alerts]
            results.append({"settings": combo, "alert_transitions": len(alerts), "counts": rule_counts(alerts),
                            "logs": [o.to_dict() for o in row]})
        return {"logs": self.logs, "settings": {s.key: list(s.values) for s in self.settings}, "results": results}


@dataclass(frozen=True)
class _Job:
    log_index: int
    path: str
    combo_indices: tuple[int, ...]
    configs: tuple[MonitorConfig, ...]
    #: ``{asset: ResponseMap}`` from ``--rotor``/``--map``, resolved once by the parent (a map
    #: takes 0.3 s to compute, pickling it 1 ms); None: from what the log names, per job
    maps: dict | None


def _run_job(job: _Job) -> list[tuple[int, int, LogOutcome]]:
    """Replay one log once per configuration of the job (in a worker process, or in-process)."""
    from monitor.comparator import Comparator
    from monitor.mcap_read import stream_log

    from .offline import alert_record, replay_log, settings_for_log

    try:
        # streamed: each replay below walks the file chunk by chunk, so a job's memory does not
        # grow with the log (the price: each combination decodes the log again)
        recovered = stream_log(job.path)
    except OSError as exc:
        raise BacktestError(f"{job.path}: cannot read ({exc.strerror or exc})") from None
    if not recovered.readable:
        raise BacktestError(f"{recovered.summary()}; nothing readable to backtest")
    if job.maps is not None:
        maps, maps_by_hash = job.maps, None
    else:   # the maps the log holds, switched where the monitor switched them (as offline replay does)
        from_log = settings_for_log(recovered)
        maps, maps_by_hash = from_log.maps, from_log.maps_by_hash
    out = []
    for combo_index, config in zip(job.combo_indices, job.configs):
        result = replay_log(recovered.messages, Comparator(config, maps), maps_by_hash=maps_by_hash)
        if result.samples + result.rejected == 0:
            raise BacktestError(f"{job.path}: no sample in the log")
        out.append((combo_index, job.log_index,
                    LogOutcome(job.path, result.samples, result.rejected, [alert_record(a) for a in result.alerts])))
    # the counts of malformed and undecodable records are final once a replay has walked the log
    damaged = (not recovered.complete or recovered.skipped or recovered.undecodable_messages
               or recovered.bad_records)
    for _ci, _li, outcome in out:
        outcome.damage = recovered.summary() if damaged else None
    return out


def _jobs(logs: Sequence[str], configs: Sequence[MonitorConfig], workers: int, maps: dict | None) -> list[_Job]:
    """Slices of the combinations per log: about ``JOBS_PER_WORKER`` jobs per worker in all."""
    per_log = max(1, min(len(configs), -(-JOBS_PER_WORKER * workers // len(logs)))) if workers > 1 else 1
    size = -(-len(configs) // per_log)
    jobs = []
    for li, path in enumerate(logs):
        for start in range(0, len(configs), size):
            idx = tuple(range(start, min(start + size, len(configs))))
            jobs.append(_Job(li, path, idx, tuple(configs[i] for i in idx), maps))
    return jobs


def check_logs(logs: Sequence[str]) -> None:
    """Each log is an existing file that starts like an MCAP file, before any worker starts."""
    from monitor.mcap_read import MCAP_MAGIC

    for path in logs:
        p = Path(path)
        if not p.is_file():
            raise BacktestError(f"{p}: {'is a directory' if p.is_dir() else 'no such file'}; give MCAP logs "
                                f"written by blower-monitor run or blower-replay simulate -o")
        with open(p, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BacktestError(f"{p}: not an MCAP file (no MCAP magic at the start)")


def backtest(logs: Sequence[str], settings: Sequence[Setting] = (), *, config: MonitorConfig | str | None = None,
             rotors: Sequence[str] = (), maps: Sequence[str] = (), workers: int | None = None,
             scheduler: str | None = None) -> BacktestResult:
    """Replay every log with every combination of ``settings`` (module docstring).

    ``config``: the base configuration (a MonitorConfig or a TOML path; None: the shipped one).
    ``workers``: worker processes (default: the CPU count, at most the number of jobs); 1 runs here.
    ``scheduler``: the address of a Dask scheduler (``tcp://HOST:8786``) to run the jobs on instead;
    ``workers`` is then the cluster's worker threads."""
    if not logs:
        raise BacktestError("give at least one LOG.mcap")
    logs = [str(p) for p in logs]
    check_logs(logs)
    combos = combinations(settings)
    configs = configs_for(resolve_config(config), combos)
    given = None
    if rotors or maps:
        from .offline import maps_for_log

        given = maps_for_log(rotors, maps)
    result = BacktestResult(list(settings), combos, logs)
    slots: list[list[LogOutcome | None]] = [[None] * len(logs) for _ in combos]
    if scheduler is not None:
        from . import cluster

        with cluster.connect(scheduler) as client:
            jobs = _jobs(logs, configs, cluster.worker_slots(client), given)
            for part in cluster.run_jobs(client, _run_job, jobs):
                _place(slots, part)
        result.outcomes = slots
        return result
    workers = workers or os.cpu_count() or 1
    jobs = _jobs(logs, configs, workers, given)
    if workers == 1 or len(jobs) == 1:
        for job in jobs:
            _place(slots, _run_job(job))
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            try:
                for part in pool.map(_run_job, jobs):
                    _place(slots, part)
            except BaseException:
                # the first failed job decides (a log without a map): the queued ones are not run
                pool.shutdown(cancel_futures=True)
                raise
    result.outcomes = slots
    return result


def _place(slots, part) -> None:
    for ci, li, outcome in part:
        slots[ci][li] = outcome


def result_json(result: BacktestResult) -> str:
    return json.dumps(result.to_dict())


def backtest_table(result: BacktestResult, *, width: int | None = None) -> str:
    """One row per (combination, log): the settings (keys by their last part where unambiguous),
    the log, samples, alert transitions, and the raised count of each rule that fired anywhere."""
    from .table import rows_table

    rules = sorted({a["rule"] for row in result.outcomes for o in row for a in o.alerts})
    columns = ["settings", "log", "samples", "transitions", *rules]
    names = _short_keys([st.key for st in result.settings])
    rows = []
    for combo, row in zip(result.combos, result.outcomes):
        label = " ".join(f"{names[k]}={v}" for k, v in combo.items()) or "(base configuration)"
        for o in row:
            counts = o.counts()
            rows.append([label, Path(o.log).name, str(o.samples), str(len(o.alerts)),
                         *(str(counts.get(r, {}).get("raised", 0)) for r in rules)])
    # every column may fold: on a narrow terminal rich shares the width out instead of cutting
    # columns to an ellipsis; into a file nothing folds (replay.table.FILE_WIDTH)
    return rows_table(columns, rows, right=set(columns[2:]), wrap=set(columns), width=width)


def _short_keys(keys: Sequence[str]) -> dict[str, str]:
    """Each dotted key by its last part (``dwell_s``) where that is unambiguous, else in full."""
    last = Counter(k.rsplit(".", 1)[-1] for k in keys)
    return {k: k.rsplit(".", 1)[-1] if last[k.rsplit(".", 1)[-1]] == 1 else k for k in keys}
