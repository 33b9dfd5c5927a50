"""Batches: N runs in one call of the compiled core, on one or more threads.

Each thread takes the next run not yet started and steps it to its end (sensor, controller,
plant, period by period).  An earlier version stepped all runs together period by period
(lockstep); with a compiled loop that only made threads wait for each other's slowest run
(runs of other gains cost up to five times as much), so each run now goes on its own.  The
runs may differ in anything: controller, gains, seed, sensor, friction, payload (each run has
its own model), even robot or time grid.

Each run's arithmetic is its own and is the same code as a run alone, so a run in a batch
gives the same numbers as the same run alone, bit for bit, whatever the batch and the number
of threads (tests/test_batch.py).  A run that diverges is reported as such and stops; the
others go on.  Runs the compiled core does not take (``plant.integrator = "moreau"``, or no
compiler on the machine) run one after another in Python.
"""

from __future__ import annotations

import time

from . import compiled
from .scenarios import Scenario
from .simulation import Prepared, run_python


def simulate_batch(cases: list[tuple[Scenario, str, int | None]], threads: int = 1) -> list:
    """Run ``(scenario, controller, seed)`` cases on ``threads`` threads; one result
    (or the run's ``SimulationDiverged``) per case, in order.  Seed None means the scenario's
    ``run.seed``.  Every case is validated before anything runs."""
    start = time.perf_counter()
    prepared = [Prepared(sc, controller, seed) for sc, controller, seed in cases]
    fast = [p.core for p in prepared if p.compiled]
    if fast:
        compiled.run(fast, threads)
    out = [p.finish() if p.compiled else run_python(p, False) for p in prepared]
    wall = (time.perf_counter() - start) / max(len(out), 1)
    for r in out:
        if hasattr(r, "wall_time"):
            r.wall_time = wall
    return out
