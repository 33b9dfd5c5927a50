"""The benchmark behind ``tdetsm bench``: real-time factors, where the time goes, batches.

Every figure is measured on the machine it runs on, in one process, so that ratios between
cases of one run are fair on a shared machine.  A single case is timed three times and the
median kept (one run where the Python implementation runs).  A batch case is a gamma x beta x
seed study: run i has gamma = 0.1 + 0.1 (i mod 10), beta = the scenario's x (1 + (i div 10)
mod 10) and seed i + 1, run as batches of at most ``CHUNK`` runs (the logs of a
100-run chunk of ``puma`` take about 0.5 GB) on ``workers`` threads; its wall time includes
loading the scenarios and building the results.
"""

from __future__ import annotations

import statistics
import time

from ..control import plugins, registry
from ..control.estimators import KINDS
from ..loop import engines
from ..loop.engines import simulate, simulate_batch
from ..plant import compiled
from ..scenario.scenarios import load_scenario

CHUNK = 100


def engine() -> dict:
    """The compiled core of this installation and what importing it cost in this process, s
    (it is built at install: nothing compiles at run time)."""
    import sys

    t0 = time.perf_counter()
    loaded = "tdetsm_cli._core" in sys.modules
    from ..plant import compiled

    return {
        "engine": "compiled",
        "extension": compiled._core.__file__,
        "load_seconds": 0.0 if loaded else time.perf_counter() - t0,
    }


# the estimators --estimators times, each at its declared default (the estimator study's best
# on puma: docs/experiments.md#estimators)
ESTIMATORS = {kind: {"estimator.kind": kind} for kind in KINDS if kind != "difference"}


def _values(duration: float | None) -> tuple[dict, dict]:
    values = {"run.duration": duration} if duration else {}
    return values, {"run.duration": "--duration"}


def _timed(sc, controller, engine: str, repeats: int):
    walls, res = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate(sc, controller, engine=engine)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), res


def single_case(
    name: str, controller: str, duration: float | None = None, estimator: dict | None = None
) -> dict:
    """One run's real-time factor, its controller's cost per step and the shares of its time;
    ``estimator``: [estimator] keys (``ESTIMATORS``) the run takes."""
    values, origin = _values(duration)
    sc = load_scenario(name, {**values, **(estimator or {})}, origin)
    fast = engines.why_not_compiled(sc) is None
    wall, res = _timed(sc, controller, "auto", 3 if fast else 1)
    prof = simulate(sc, controller, profile=True)
    total = sum(prof.timings.values()) or 1.0
    periods = len(res.t)
    if fast and plugins.is_builtin(controller) and not registry.is_law(controller):
        # the compiled controller alone, over this
        # run's measurements (a law after the paper is Python: its time in step is measured)
        g = engines.family_gains(sc, controller)
        per_step = compiled.controller_steps(g, res.y, res.q_des, res.qd_des, res.qdd_des, res.tau)[
            2
        ]
    else:
        per_step = prof.timings["controller"] / periods
    simulated = sc.hold + sc.duration
    return {
        "name": sc.name,
        "controller": controller
        + ("" if sc.estimator.is_difference else f" ({sc.estimator.kind})"),
        "engine": res.engine,
        "integrator": sc.integrator,
        "plant_step": sc.plant_step,
        "plant_steps": int(round(simulated / sc.plant_step)),
        "sim_seconds": simulated,
        "wall_seconds": wall,
        "realtime_factor": simulated / wall,
        "controller_us_per_step": 1e6 * per_step,
        "shares": {k: v / total for k, v in prof.timings.items()},
    }


def plugin_case(name: str, controller: str, duration: float | None = None, rounds: int = 5) -> dict:
    """The Python controller as a plug-in over the compiled plant against the Python engine
    and the all-compiled run, in this process: wall time per control period of each and the
    ratios, each the median over ``rounds`` rounds that run the three one after the other (so
    that a slow spell of a shared machine falls on all three of a round, not on one case); and
    how far the plug-in run's positions are from the Python engine's."""
    import numpy as np

    values, origin = _values(duration)
    sc = load_scenario(name, values, origin)
    walls: dict[str, list[float]] = {"python": [], "compiled-plant": [], "compiled": []}
    results = {}
    for _ in range(rounds):
        for engine_name, wall in walls.items():
            t0 = time.perf_counter()
            results[engine_name] = simulate(sc, controller, engine=engine_name)
            wall.append(time.perf_counter() - t0)
    python, plugin, whole = (np.array(w) for w in walls.values())
    periods = len(results["python"].t)
    return {
        "name": sc.name,
        "controller": controller,
        "case": "plug-in",
        "periods": periods,
        "rounds": rounds,
        "python_us_per_period": 1e6 * float(np.median(python)) / periods,
        "plugin_us_per_period": 1e6 * float(np.median(plugin)) / periods,
        "compiled_us_per_period": 1e6 * float(np.median(whole)) / periods,
        "plugin_speedup_over_python": float(np.median(python / plugin)),
        "plugin_speedup_range": [float(np.min(python / plugin)), float(np.max(python / plugin))],
        "compiled_speedup_over_plugin": float(np.median(plugin / whole)),
        "max_q_difference_rad": float(
            np.max(np.abs(results["compiled-plant"].q - results["python"].q))
        ),
    }


def study_overrides(sc, i: int) -> dict:
    """Run i of the benchmark's gamma x beta x seed study (module docstring)."""
    return {
        "run.seed": i + 1,
        "control.gamma": round(0.1 + 0.1 * (i % 10), 12),
        "control.beta": (sc.gains.beta * (1 + (i // 10) % 10)).tolist(),
    }


def batch_case(
    name: str, controller: str, runs: int, workers: int, duration: float | None = None
) -> dict:
    """Aggregate simulated seconds per wall second of a ``runs``-run study on ``workers``."""
    values, origin = _values(duration)
    base = load_scenario(name, values, origin)
    finished = 0
    build = own = 0.0  # s making the runs' scenarios; the runs' own wall times, summed
    t0 = time.perf_counter()
    for first in range(0, runs, CHUNK):
        t1 = time.perf_counter()
        cases = [
            (base.variant(study_overrides(base, i)), controller, None)
            for i in range(first, min(runs, first + CHUNK))
        ]
        build += time.perf_counter() - t1
        outcomes = simulate_batch(cases, threads=workers)
        finished += sum(1 for o in outcomes if not isinstance(o, Exception))
        own += sum(getattr(o, "wall_time", 0.0) for o in outcomes)
        del outcomes, cases
    wall = time.perf_counter() - t0
    simulated = base.hold + base.duration
    return {
        "name": base.name,
        "controller": controller,
        "integrator": base.integrator,
        "plant_step": base.plant_step,
        "runs": runs,
        "workers": workers,
        "finished": finished,
        "sim_seconds": simulated * runs,
        "wall_seconds": wall,
        "realtime_factor": simulated * runs / wall,
        "runs_per_second": runs / wall,
        # where the wall time goes: a run's own time (its set-up, its loop, its result), the
        # share of the workers' time the runs filled, the share spent making scenarios
        "mean_run_seconds": own / max(finished, 1),
        "worker_use": own / (wall * workers),
        "build_share": build / wall,
    }


def scaling_cases(
    name: str,
    controller: str,
    sizes=(1, 10, 100, 1000),
    workers=(1, 2),
    duration: float | None = None,
) -> list[dict]:
    """The batch cases of every size on every worker count."""
    return [batch_case(name, controller, n, w, duration) for n in sizes for w in workers]
