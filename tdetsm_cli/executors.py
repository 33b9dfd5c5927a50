"""Where a batch's runs go: this machine's cores, or a Dask cluster.

The runs are dealt out in chunks, in the batch file's order; each chunk is one batch
(``batch.py``) and comes back as its results rows.  The executor changes where a chunk runs,
never its numbers: a run is deterministic, so the same file and seeds give the same rows on
any executor and any number of workers.

- ``local`` (default): the chunks run here on ``workers`` workers, threads or processes as
  ``engines.py`` decides for their runs.
- ``dask-local``: a ``distributed.LocalCluster`` of ``workers`` processes, started here.
- ``dask://HOST:PORT``: an existing Dask scheduler; its workers need tdetsm installed.
"""

from __future__ import annotations

import os
from collections.abc import Iterator

from . import store
from .engines import simulate_batch
from .errors import UserInputError

CHUNK_PER_WORKER = 8  # runs per worker in a local chunk: progress and resume at that grain
DASK_CHUNK = 4  # runs per Dask task


def run_chunk(
    runs: list[tuple], threads: int = 1, keep_results: bool = False, workers: str | None = None
) -> list[tuple]:
    """Run a chunk of ``(Run, validated scenario)`` pairs as one batch: ``(row, result or
    None)`` per run, in order.  ``keep_results`` returns the full results (for saving time
    series), else None; ``workers`` overrides the worker kind the results record."""
    try:
        outcomes = simulate_batch([(sc, r.controller, None) for r, sc in runs], threads=threads)
    except Exception as exc:
        outcomes = [exc] * len(runs)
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


def _chunks(runs: list[tuple], size: int) -> list[list[tuple]]:
    return [runs[i : i + size] for i in range(0, len(runs), size)]


def execute(
    runs: list[tuple],
    executor: str = "local",
    workers: int | None = None,
    keep_results: bool = False,
) -> Iterator[list[tuple]]:
    """Run ``(Run, validated scenario)`` pairs; yield each chunk's ``(row, result)`` pairs as
    soon as it is done."""
    workers = workers or os.cpu_count() or 1
    if not runs:
        return
    if executor == "local":
        for chunk in _chunks(runs, CHUNK_PER_WORKER * workers):
            yield run_chunk(chunk, workers, keep_results)
    else:
        yield from _dask(runs, executor, workers, keep_results)


def _dask(runs, executor, workers, keep_results):
    try:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise UserInputError(
            f'--executor {executor}: needs dask.distributed (pip install "tdetsm[dask]")'
        ) from None
    cluster = None
    try:
        if executor == "dask-local":
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        else:
            address = "tcp://" + executor[len("dask://") :]
            try:
                client = Client(address, timeout=10)
            except OSError as exc:
                raise UserInputError(
                    f"--executor {executor}: no Dask scheduler answers ({exc})"
                ) from None
        with client:
            futures = [
                client.submit(run_chunk, c, 1, keep_results, "dask", pure=False)
                for c in _chunks(runs, DASK_CHUNK)
            ]
            for f in dask_completed(futures):
                yield f.result()
    finally:
        if cluster is not None:
            cluster.close()
