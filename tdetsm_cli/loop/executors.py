"""Where a batch's runs go: this machine's cores, or a Dask cluster.

The runs are dealt out in chunks, in the batch file's order; each chunk is one batch
(``batch.py``) and comes back as its results rows.  The executor changes where a chunk runs,
never its numbers: a run is deterministic, so the same file and seeds give the same rows on
any executor and any number of workers.

- ``local`` (default): the chunks run here on ``workers`` workers, threads or processes as
  ``engines.py`` decides for their runs.
- ``dask-local``: a ``distributed.LocalCluster`` of ``workers`` processes, started here.
- ``dask://HOST:PORT``: an existing Dask scheduler; its workers need tdetsm installed.

The connection is made before the batch writes anything (``Executor`` is a context manager:
a scheduler that does not answer within ``min(10 s, worker_timeout)`` is refused then).  On
Dask, a batch that has had no worker connected for ``worker_timeout`` seconds stops
(``WorkersLost``); the rows written stay, and running the batch again resumes.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Iterator
from typing import Any

from ..errors import TdetsmError, UserInputError
from ..results import store
from .engines import simulate_batch

CHUNK_PER_WORKER = 8  # runs per worker in a local chunk: progress and resume at that grain
DASK_CHUNK = 4  # runs per Dask task
CONNECT_TIMEOUT = 10.0  # s, the longest wait for a Dask scheduler to answer
POLL = 0.5  # s, how often a Dask batch looks for its workers while it waits
QUIET = ("distributed", "distributed.client", "distributed.scheduler", "distributed.worker")


def run_chunk(
    runs: list[tuple], threads: int = 1, keep_results: bool = False, workers: str | None = None
) -> list[tuple]:
    """Run a chunk of ``(Run, validated scenario)`` pairs as one batch: ``(row, result or
    None)`` per run, in order.  ``keep_results`` returns the full results (for saving time
    series), else None; ``workers`` overrides the worker kind the results record."""
    # a run's failure is its own outcome (engines.py, sandbox.py): anything raised here is
    # tdetsm's, and stops the batch with the rows written so far kept (a resume redoes these)
    outcomes = simulate_batch([(sc, r.controller, None) for r, sc in runs], threads=threads)
    out = []
    for (r, sc), o in zip(runs, outcomes, strict=True):
        if workers and hasattr(o, "workers"):
            o.workers = workers
        wall = getattr(o, "wall_time", 0.0)
        finished = not isinstance(o, Exception)
        out.append((store.row(r, sc, o, wall), o if (keep_results and finished) else None))
    return out


def parse_executor(text: str) -> str:
    if text in ("local", "dask-local") or (text.startswith("dask://") and ":" in text[7:]):
        return text
    raise UserInputError(f"--executor {text!r}: one of local, dask-local, dask://HOST:PORT")


def parse_worker_timeout(value: float) -> float:
    """``--worker-timeout``: seconds > 0 (``inf``: wait for a worker forever)."""
    if not value > 0:  # NaN too
        raise UserInputError(
            f"--worker-timeout {value:g}: must be a number of seconds > 0 (inf: wait forever)"
        )
    return value


class WorkersLost(TdetsmError):
    """Dask has had no worker for ``--worker-timeout`` seconds, or lost a chunk's task: the
    batch stops (exit status 1); the rows written stay, and running it again resumes."""


def _chunks(runs: list[tuple], size: int) -> list[list[tuple]]:
    return [runs[i : i + size] for i in range(0, len(runs), size)]


class Executor:
    """Where the runs go, connected before anything is written (``with Executor(...) as ex``:
    a Dask scheduler that does not answer is a ``UserInputError`` then, not after the results
    file was begun); ``ex.run(runs)`` yields each chunk's ``(row, result)`` pairs as soon as
    it is done.

    ``worker_timeout``: on Dask, how long the batch waits while no worker is connected before
    it stops (``WorkersLost``); also the longest wait for the scheduler to answer (at most
    ``CONNECT_TIMEOUT``)."""

    def __init__(
        self, executor: str = "local", workers: int | None = None, worker_timeout: float = 60.0
    ):
        self.executor = parse_executor(executor)
        self.workers = workers or os.cpu_count() or 1
        self.worker_timeout = parse_worker_timeout(worker_timeout)
        self.client: Any = None  # distributed's Client and LocalCluster, once connected
        self.cluster: Any = None
        self._log_levels: dict[str, int] = {}

    def __enter__(self) -> Executor:
        if self.executor != "local":
            try:
                self._connect()
            except BaseException:
                self.close()
                raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _connect(self) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise UserInputError(
                f'--executor {self.executor}: needs dask.distributed (pip install "tdetsm[dask]")'
            ) from None
        # distributed logs what goes wrong at length (tracebacks of lost connections): the
        # batch says it in one line instead; its level is restored on close
        for name in QUIET:
            log = logging.getLogger(name)
            self._log_levels[name] = log.level
            log.setLevel(logging.CRITICAL)
        if self.executor == "dask-local":
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            self.client = Client(self.cluster)
            return
        address = "tcp://" + self.executor[len("dask://") :]
        try:
            self.client = Client(address, timeout=min(CONNECT_TIMEOUT, self.worker_timeout))
        except (OSError, ValueError, TypeError) as exc:
            raise UserInputError(
                f"--executor {self.executor}: no Dask scheduler answers ({exc})"
            ) from None

    def close(self) -> None:
        if self.client is not None:
            with contextlib.suppress(Exception):  # a scheduler already gone
                self.client.close()
            self.client = None
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()
            self.cluster = None
        for name, level in self._log_levels.items():
            logging.getLogger(name).setLevel(level)
        self._log_levels.clear()

    def run(self, runs: list[tuple], keep_results: bool = False) -> Iterator[list[tuple]]:
        """Run ``(Run, validated scenario)`` pairs; yield each chunk's ``(row, result)`` pairs
        as soon as it is done."""
        if not runs:
            return
        if self.executor == "local":
            for chunk in _chunks(runs, CHUNK_PER_WORKER * self.workers):
                yield run_chunk(chunk, self.workers, keep_results)
        else:
            yield from self._dask(runs, keep_results)

    def _workers(self) -> int:
        """Workers connected to the scheduler now (0 when it does not answer)."""
        client = self.client
        assert client is not None
        try:
            return len(client.sync(client.scheduler.ncores, callback_timeout=POLL * 4))
        except Exception:  # the scheduler is gone or slow: no worker we can count on
            return 0

    def _lost(self, exc: Exception) -> WorkersLost:
        why = " ".join(str(exc).split())  # Dask's messages span lines: one here
        return WorkersLost(
            f"--executor {self.executor}: Dask lost runs ({type(exc).__name__}: {why[:160]})"
        )

    def _dask(self, runs: list[tuple], keep_results: bool) -> Iterator[list[tuple]]:
        from distributed import wait

        client = self.client
        assert client is not None
        futures = [
            client.submit(run_chunk, c, 1, keep_results, "dask", pure=False)
            for c in _chunks(runs, DASK_CHUNK)
        ]
        pending = set(futures)
        alone_since: float | None = None  # when the last worker left (None: one is there)
        try:
            while pending:
                try:
                    done = wait(list(pending), timeout=POLL, return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    done = set()
                except Exception as exc:  # the scheduler is gone: the futures are cancelled
                    raise self._lost(exc) from None
                for f in [f for f in futures if f in done]:  # in the batch's order
                    pending.discard(f)
                    try:
                        rows = f.result()
                    except Exception as exc:  # a worker died running it, the scheduler left
                        raise self._lost(exc) from None
                    yield rows
                if not pending:
                    break
                if self._workers():
                    alone_since = None
                    continue
                now = time.monotonic()
                alone_since = now if alone_since is None else alone_since
                if now - alone_since >= self.worker_timeout:
                    raise WorkersLost(
                        f"--executor {self.executor}: no Dask worker has been connected for "
                        f"{self.worker_timeout:g} s (--worker-timeout): stopped"
                    )
        finally:
            if pending:
                with contextlib.suppress(Exception):
                    client.cancel(list(pending))


def execute(
    runs: list[tuple],
    executor: str = "local",
    workers: int | None = None,
    keep_results: bool = False,
    worker_timeout: float = 60.0,
) -> Iterator[list[tuple]]:
    """Run ``(Run, validated scenario)`` pairs; yield each chunk's ``(row, result)`` pairs as
    soon as it is done (``Executor``, connected when the first chunk is asked for)."""
    if not runs:
        return
    with Executor(executor, workers, worker_timeout) as ex:
        yield from ex.run(runs, keep_results)
