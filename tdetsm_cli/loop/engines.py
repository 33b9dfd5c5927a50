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
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..control import plugins, registry, sandbox
from ..control.controllers import CONTROLLERS, gains_for
from ..errors import PluginError, ScenarioError, SimulationDiverged, UserInputError
from ..plant import compiled
from ..scenario.scenarios import Scenario
from .simulation import Prepared, SimulationResult

ENGINES = ("auto", "compiled", "compiled-plant", "python")
_noted: set = set()


def family_gains(sc, controller: str):
    """The gains a member of the paper's family runs with on ``sc``: its own special case of
    the scenario's (controllers.gains_for) and the scenario's estimator.  The compiled run,
    bench and ``tdetsm export`` take them from here."""
    if controller == "tsm-lpf" and sc.gains.lpf_cutoff is None:
        raise ScenarioError(
            f"{sc.path}: control.lpf_cutoff: missing: the tsm-lpf controller needs it"
        )
    return replace(gains_for(controller, sc.gains), estimator=sc.estimator)


def why_not_compiled(sc) -> str | None:
    """Why the compiled plant cannot run this scenario (None when it can)."""
    if sc.integrator != "rk4-events":
        return f"plant.integrator = {sc.integrator!r}"
    return compiled.supports(sc.robot)


def choose(sc, compiled_law: bool, requested: str = "auto") -> str:
    """The engine of one case on a scenario: its controller is a law the core has compiled
    (``compiled_law``: the paper's family) or any other."""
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
    if requested == "compiled" and not compiled_law:
        raise UserInputError(
            "engine 'compiled': only the paper's family (hsia, jin, smc, tsm, tsm-lpf) is "
            "compiled; any other controller runs on 'compiled-plant'"
        )
    if requested == "compiled-plant" or not compiled_law:
        return "compiled-plant"
    return "compiled"


def takes_estimator(controller) -> bool:
    """Whether a built-in controller is built with the scenario's [estimator]: the paper's
    family and every law whose module NEEDS it (not adrc, whose observer is its own)."""
    if not isinstance(controller, str) or controller not in registry.names():
        return True  # a plug-in, or an object: plugins.with_estimate decides where it is built
    return controller in CONTROLLERS or "estimator" in registry.needs(controller)


def prepare(
    sc: Scenario,
    controller: str | Any,
    seed: int | None = None,
    profile: bool = False,
    engine: str = "auto",
) -> Prepared:
    """One case set up: which controller it is and which engine runs it.  A name of the
    paper's family is the core's compiled law (its gains); a law after the paper (registry)
    or a plug-in spec is built into its object here (a plug-in's options checked before
    anything runs); an object is checked against the controller protocol."""
    gains = instance = spec = None  # spec: what errors name, a plug-in (a shipped law: none)
    if not sc.estimator.is_difference and not takes_estimator(controller):
        raise ScenarioError(
            f"{sc.file}: estimator.kind = {sc.estimator.kind!r}: {controller} takes "
            "no estimator (its own observer is its estimate)"
        )
    if isinstance(controller, str):
        label = controller
        if registry.is_law(controller):  # a Python law of the plug-in protocol
            instance = registry.build(controller, sc)
        elif controller in CONTROLLERS:  # the paper's family: compiled in the core
            gains = family_gains(sc, controller)
        else:
            instance, spec = plugins.build(plugins.resolve(controller), sc), label
    else:
        label = str(getattr(controller, "name", type(controller).__name__))
        instance = plugins.with_estimate(
            plugins.check_protocol(controller, repr(controller), "it"), sc
        )
        spec = label
    return Prepared(
        sc, label, gains, instance, spec, seed, choose(sc, gains is not None, engine), profile
    )


def simulate(
    scenario: Scenario,
    controller: str | Any = "tsm",
    *,
    seed: int | None = None,
    profile: bool = False,
    engine: str = "auto",
) -> SimulationResult:
    """Run one scenario with one controller.

    ``controller`` is a name of the built-in family (``"tsm"``, ``"hsia"``, ...), a plug-in
    spec (``"my_law.py:MyLaw"``, ``"package.module:Class"`` or an installed plug-in's name,
    see ``plugins.py``), or any object with the controller protocol's ``reset`` and ``step``.

    ``seed`` (default: the scenario's ``run.seed``) seeds the sensor noise: the same scenario,
    controller and seed give the same arrays, bit for bit.  ``profile`` records where the
    wall time goes (``result.timings``: dynamics, friction events, controller, sensor,
    bookkeeping, in s), at some cost in speed.

    ``engine`` (decided here, ``choose``): "auto" runs a built-in controller wholly in the
    compiled core and any other controller in the Python driver over the compiled plant;
    "compiled-plant" runs the built-ins' Python controller over the compiled plant too;
    "python" runs the Python implementation throughout (the reference).  Where the compiled
    plant cannot go (``plant.integrator = "moreau"``, a joint type it does not take), the
    Python implementation runs.  ``result.engine`` says which ran.

    Raises ``SimulationDiverged`` when the state turns non-finite or the error passes the
    scenario's ``report.divergence_error``, and ``PluginError`` when a plug-in fails.
    """
    outcome = simulate_batch([(scenario, controller, seed)], 1, profile=profile, engine=engine)[0]
    if isinstance(outcome, Exception):
        raise outcome
    return outcome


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
        prepared[i] = prepare(sc, controller, seed, profile, engine)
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
    return out


def _compiled_runs(runs: list, threads: int):
    """The results of prepared all-compiled runs, in order, on ``threads`` threads.  Each
    thread takes the next run and makes its inputs, runs it in the core with the GIL released
    and builds its result, so that one run's Python (its reference samples, its result)
    overlaps another's compiled loop."""

    def one(p):
        p.start = time.perf_counter()  # its own wall time, from here to its result
        closed = p.closed_loop()
        closed.run()
        return p.finish(closed)

    if threads <= 1 or len(runs) <= 1:
        yield from map(one, runs)
        return
    with concurrent.futures.ThreadPoolExecutor(max_workers=threads) as pool:
        yield from pool.map(one, runs)


def _received(spec: str, reply):
    """A worker's reply to a run: its outcome; a worker that died or overran is the run's
    PluginError, naming what happened."""
    if isinstance(reply, sandbox.WorkerDied):
        return PluginError(f"controller {spec!r}: {reply}")
    status, value = reply
    if status == "ok":
        return value
    if isinstance(value, UserInputError):
        raise value  # a scenario the worker refused: the command's error, as here
    return PluginError(f"controller {spec!r}: {sandbox.describe(value)}")


def _outcome(p):
    p.start = time.perf_counter()  # its own wall time, not its wait behind the others
    try:
        return p.run()
    except PluginError as exc:  # a plug-in failing inside its run stops that run only
        return exc


def _stamp(result, engine: str, workers: str):
    if hasattr(result, "engine"):
        result.engine, result.workers = engine, workers
    return result


def run_controllers(
    scenario: Scenario, controllers: list[str] | None = None, *, seed: int | None = None
) -> dict[str, SimulationResult | SimulationDiverged]:
    """Run several controllers on the same plant and noise; a divergence is kept, not raised."""
    outcomes: dict[str, SimulationResult | SimulationDiverged] = {}
    for name in controllers or scenario.controllers:
        try:
            outcomes[name] = simulate(scenario, name, seed=seed)
        except SimulationDiverged as exc:
            outcomes[name] = exc
    return outcomes
