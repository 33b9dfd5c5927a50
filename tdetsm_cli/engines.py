"""The one place that decides which engine runs a case, and on which workers.

Engines (``result.engine``):

- ``compiled``: the whole loop in the compiled core, plant and controller (a built-in
  controller's ``_core.ClosedLoop``).
- ``compiled-plant``: any other controller (a plug-in, or an object) stepped by the Python
  driver (``simulation.drive``) over the compiled loop and plant, one period at a time.
- ``python``: the Python implementation throughout (``simulation.PyLoop``, ``eventplant.py``),
  the reference; it runs where the compiled plant cannot (``plant.integrator = "moreau"``, a
  joint type or joint count the core does not take) or when asked for.

Workers (``result.workers``): ``main`` (this thread), ``threads`` (compiled runs, the GIL
released, each thread taking the next run), ``processes`` (the worker processes of
sandbox.py, which receive the validated scenarios: every plug-in's run, whatever the worker
count, and the other runs that hold the GIL, the Python driver or engine, when there are
several and more than one worker).  A run's numbers never depend on the workers: each run's
arithmetic is its own.
"""

from __future__ import annotations

import concurrent.futures
import os
import sys
import time
from pathlib import Path

from . import compiled
from .errors import PluginError, UserInputError

ENGINES = ("auto", "compiled", "compiled-plant", "python")
_noted: set = set()


def why_not_compiled(sc) -> str | None:
    """Why the compiled plant cannot run this scenario (None when it can)."""
    if sc.integrator != "rk4-events":
        return f"plant.integrator = {sc.integrator!r}"
    return compiled.supports(sc.robot)


def choose(sc, builtin: bool, requested: str = "auto") -> str:
    """The engine of one case: a built-in controller (``builtin``) or not, on a scenario."""
    if requested not in ENGINES:
        raise UserInputError(f"engine {requested!r}: one of {', '.join(ENGINES)}")
    if requested == "auto" and os.environ.get("TDETSM_ENGINE", "").lower() == "python":
        requested = "python"  # the whole suite or a session on the Python reference
    if requested == "python":
        return "python"
    why = why_not_compiled(sc)
    if why is not None:
        if requested != "auto":
            raise UserInputError(
                f"engine {requested!r}: the compiled plant cannot run {sc.name} ({why})"
            )
        if why not in _noted:  # once per reason and process
            _noted.add(why)
            print(
                f"tdetsm: note: running the Python implementation ({why}); it is about 30 "
                "times slower than the compiled core",
                file=sys.stderr,
            )
        return "python"
    if requested == "compiled" and not builtin:
        raise UserInputError(
            "engine 'compiled': only the paper's family (hsia, jin, smc, tsm, tsm-lpf) is "
            "compiled; any other controller runs on 'compiled-plant'"
        )
    if requested == "compiled-plant" or not builtin:
        return "compiled-plant"
    return "compiled"


def simulate_batch(
    cases: list[tuple], threads: int = 1, *, profile: bool = False, engine: str = "auto"
) -> list:
    """Run ``(scenario, controller, seed)`` cases on ``threads`` workers; one result (or the
    run's ``SimulationDiverged`` / ``PluginError``) per case, in order.  Seed None means the
    scenario's ``run.seed``.  Every case is validated before anything runs (a plug-in's
    options against what it takes: a ScenarioError); a plug-in that fails to load is its
    cases' PluginError.

    Compiled runs go to ``threads`` threads in the core.  A plug-in (a spec, not an object)
    runs only in worker processes (sandbox.py), whatever it does there failing its own run
    alone; the other runs that hold the GIL run here one after another or, when there are
    several and ``threads`` > 1, in worker processes too.
    """
    from . import plugins, sandbox
    from .simulation import Prepared

    start = time.perf_counter()
    out: list = [None] * len(cases)
    guest = [
        i for i, (_, c, _) in enumerate(cases) if isinstance(c, str) and not plugins.is_builtin(c)
    ]
    for i in guest:  # checked here, its code run only in a worker
        sc, spec, _ = cases[i]
        choose(sc, False, engine)
        try:
            plugins.arguments(spec, plugins.info(spec), sc)
        except PluginError as exc:
            out[i] = exc
    own = sorted(set(range(len(cases))) - set(guest))
    prepared = {}
    for i in own:
        sc, controller, seed = cases[i]
        prepared[i] = Prepared(sc, controller, seed, profile, engine)
    fast = [i for i in own if prepared[i].engine == "compiled"]
    slow = [i for i in own if prepared[i].engine != "compiled"]
    if fast:
        kind = "threads" if threads > 1 and len(fast) > 1 else "main"
        results = list(_compiled_runs([prepared[i] for i in fast], threads))
        for i, result in zip(fast, results, strict=True):
            out[i] = _stamp(result, "compiled", kind)
    away = [i for i in guest if out[i] is None]
    if threads > 1 and len(slow) > 1 and all(isinstance(cases[i][1], str) for i in slow):
        away, slow = sorted(away + slow), []
    if away:
        folder, filters = str(Path.cwd()), sandbox.warning_filters()
        replies = sandbox.run_all(
            [("run", (*cases[i], profile, engine, folder, filters)) for i in away], threads
        )
        for i, reply in zip(away, replies, strict=True):
            out[i] = _received(cases[i][1], reply)
    for i in slow:
        out[i] = _stamp(_outcome(prepared[i]), prepared[i].engine, "main")
    wall = (time.perf_counter() - start) / max(len(out), 1)
    for r in out:
        if hasattr(r, "wall_time") and len(out) > 1:
            r.wall_time = wall
    return out


def _compiled_runs(runs: list, threads: int):
    """The results of prepared all-compiled runs, in order, on ``threads`` threads.  Each
    thread takes the next run and makes its inputs, runs it in the core with the GIL released
    and builds its result, so that one run's Python (its reference samples, its result)
    overlaps another's compiled loop."""

    def one(p):
        closed = p.closed_loop()
        compiled._core.run_batch([closed], 1)
        return p.finish(closed)

    if threads <= 1 or len(runs) <= 1:
        yield from map(one, runs)
        return
    with concurrent.futures.ThreadPoolExecutor(max_workers=threads) as pool:
        yield from pool.map(one, runs)


def _received(spec: str, reply):
    """A worker's reply to a run: its outcome; a worker that died or overran is the run's
    PluginError, naming what happened."""
    from . import sandbox

    if isinstance(reply, sandbox.WorkerDied):
        return PluginError(f"controller {spec!r}: {reply}")
    status, value = reply
    if status == "ok":
        return value
    if isinstance(value, UserInputError):
        raise value  # a scenario the worker refused: the command's error, as here
    return PluginError(f"controller {spec!r}: {sandbox.describe(value)}")


def _outcome(p):
    try:
        return p.run()
    except PluginError as exc:  # a plug-in failing inside its run stops that run only
        return exc


def _stamp(result, engine: str, workers: str):
    if hasattr(result, "engine"):
        result.engine, result.workers = engine, workers
    return result
