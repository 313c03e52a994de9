"""Backtest jobs on a Dask cluster: ``blower-replay backtest LOG... --scheduler ADDRESS``.

``dask.distributed`` is the optional ``[cluster]`` extra (``pip install
'blower-vibration-monitor[cluster]'``): the default backtest runs in a standard-library process
pool (``replay.backtest``), which needs no scheduler and starts in a fraction of a second, where a
Dask ``LocalCluster`` takes 2-3 s to import and start its worker processes on this machine
(``bench/bench_backtest.py`` prints both). A cluster is worth it when the logs x settings are more
than one machine's cores can replay.

The scheduler gets the same jobs the pool gets (``replay.backtest._run_job`` over one log and a
slice of the combinations); ``Client.gather`` returns them in submission order, and the caller puts
each outcome in its (combination, log) slot, so the result is the same as in-process whatever
worker ran what. Every worker must import this package (the same version) and read the logs at
the paths given (a shared file system, or the same paths on every machine).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Sequence

from model.clikit import RuntimeFailure, UsageError

log = logging.getLogger("replay.cluster")

#: How to get the extra, named in the error of ``--scheduler`` without it.
INSTALL_HINT = "pip install 'blower-vibration-monitor[cluster]'"


def _client_class():
    try:
        from distributed import Client
    except ImportError:
        raise UsageError(f"--scheduler needs dask.distributed, the optional [cluster] extra, which is not "
                         f"installed: {INSTALL_HINT}") from None
    return Client


def connect(address: str):
    """A ``distributed.Client`` of the scheduler at ``address`` (``tcp://HOST:8786``).

    :class:`UsageError` (exit 2) without the extra or for an address Dask cannot parse,
    :class:`RuntimeFailure` (exit 1) when nothing answers within Dask's own connect timeout
    (``distributed.comm.timeouts.connect``, 30 s unless the Dask configuration or
    ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT`` says otherwise). The scheduler is probed with one
    connection first: a ``Client`` that fails to connect prints tracebacks from its destructor,
    which a command line must not show."""
    client_class = _client_class()
    import dask.config
    from dask.utils import parse_timedelta
    from distributed.comm import connect as comm_connect

    timeout_s = parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), default="seconds")

    async def probe():
        comm = await comm_connect(address, timeout=timeout_s)
        await comm.close()

    try:
        asyncio.run(probe())
    except ValueError as exc:
        raise UsageError(f"--scheduler {address}: {exc}; give the scheduler's address, e.g. tcp://HOST:8786") from None
    except OSError as exc:
        raise RuntimeFailure(f"--scheduler {address}: no Dask scheduler answers ({exc}); start one with "
                             f"'dask scheduler' and its workers with 'dask worker {address} --nthreads 1'") from None
    return client_class(address, timeout=timeout_s, set_as_default=False)


def worker_slots(client) -> int:
    """Jobs the cluster runs at once: its worker threads in all (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def run_jobs(client, fn: Callable, jobs: Sequence) -> list:
    """``[fn(job) for job in jobs]`` on the cluster, in the order of ``jobs``. The first job that
    raises decides (its exception is re-raised here, as the process pool does) and the rest are
    cancelled."""
    # pure=False: a job's key need not be a hash of its arguments (maps, configurations), which
    # would cost a tokenisation of each and could merge two identical jobs into one
    futures = client.map(fn, list(jobs), pure=False)
    try:
        return client.gather(futures)
    except BaseException:
        client.cancel(futures)
        raise
