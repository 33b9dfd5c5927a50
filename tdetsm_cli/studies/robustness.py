"""Robustness: the controllers on N plants drawn from a box, on the batch machinery.

    tdetsm robustness puma --controllers hsia,jin,tsm --runs 32 --friction 0.5:1.5

The box is a ``[batch.random]`` table (batchfile.py's grammar: ``uniform``, ``scale``,
``normal``, ``choice`` on any scenario key), built from the range options, a box file, or
both; without either, ``DEFAULT_BOX``.  Run k (seed k, 1..N) draws every key of the box from
the seed and the key alone, so that seed k is the same plant, with the same sensor noise,
for every controller (common random numbers: a difference between two controllers on one
seed is theirs, not the draws').

Per controller the study gives the share of runs that stay bounded (the run finished: its
state stayed finite and its error under ``report.divergence_error`` on every joint, for the
whole run), and over the bounded runs the median and the worst RMS error per output column,
and the worst run (the bounded run with the largest mean over the columns of RMS / the
column's median) with its drawn values and the overrides that load its plant again:
``load_scenario(scenario, overrides)`` with ``simulate(sc, controller)`` reruns it bit for
bit.  A diverged run is a result (not bounded), not an error.  The numbers are the same on
any number of workers: each run's arithmetic is its own (engines.py).

Errors are SI in the result objects and in the scenario's report unit in ``report()``, the
``--json`` shape.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PluginError, SimulationDiverged, UserInputError
from ..loop.engines import simulate_batch
from ..loop.executors import CHUNK_PER_WORKER
from ..results.batchfile import ALIASES, MAX_RUNS, Batch, expand_batch, scale_base
from ..scenario.paths import printable, read_toml
from ..scenario.scenarios import Scenario, load_scenario
from . import metrics

# The range options: flag -> (dotted key, distribution).  A uniform range is the key's own
# value (--friction: one factor on every friction level, viscous, Coulomb and static); a
# scale range multiplies the scenario's value, per element.  Their help is cli.RANGES'.
RANGE_OPTIONS: dict[str, tuple[str, str]] = {
    "--payload": ("robot.payload", "uniform"),  # kg
    "--friction": ("friction.scale", "uniform"),
    "--m-bar": ("control.m_bar", "scale"),  # per joint
    "--delay": ("actuator.delay", "uniform"),  # s, in [0, 2 L]
    "--stiffness": ("drive.stiffness", "scale"),  # per joint, a scenario with [drive]
}
# The box without options or a box file: friction and the controller's inertia guess, each
# from half to one and a half times the scenario's.
DEFAULT_BOX: dict[str, dict] = {
    "friction.scale": {"uniform": [0.5, 1.5]},
    "control.m_bar": {"scale": [0.5, 1.5]},
}
DEFAULT_ORIGIN = "the default box"
OTHER_METRICS = ("max", "tau_rms", "chattering", "saturated_share")  # beside the RMS
BOX_TABLES = ("random", "set")  # a box file's [batch.random] and [batch.set]
LABEL = Path("robustness")  # names the in-memory batch where no box file does


@dataclass(frozen=True)
class Box:
    """What is drawn (``random``: key -> distribution, a [batch.random] table) and what is
    set for every run (``fixed``: key -> value, a [batch.set] table), with where each key
    came from (``origin``: key -> "--friction 0.5:1.5", "box.toml" or the default box)."""

    random: dict[str, dict]
    fixed: dict[str, Any] = field(default_factory=dict)
    origin: dict[str, str] = field(default_factory=dict)
    file: Path | None = None  # the box file, if one was given

    def describe(self) -> list[str]:
        """One phrase per drawn key: ``friction.scale ~ U(0.5, 1.5) (--friction)``."""
        out = []
        for key, spec in self.random.items():
            kind, args = next(iter(spec.items()))
            if kind == "uniform":
                what = f"{key} ~ U({args[0]:g}, {args[1]:g})"
            elif kind == "scale":
                what = f"{key} x U({args[0]:g}, {args[1]:g}) per element"
            elif kind == "normal":
                what = f"{key} ~ N({args[0]:g}, {args[1]:g}^2)"
            else:
                what = f"{key} one of {len(args)} values"
            out.append(f"{what} ({self.origin.get(key, '')})")
        return out


def _plain(a) -> list[float] | None:
    return None if a is None else [float(x) for x in a]


def parse_range(text: str, option: str) -> tuple[float, float]:
    """``"0.5:1.5"`` -> (0.5, 1.5): two finite numbers, LO <= HI; else one line naming the
    option."""
    shown = repr(text if len(text) <= 60 else text[:57] + "...")
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise UserInputError(
            f"{option} {shown}: not a range LO:HI of two numbers, like 0.5:1.5"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise UserInputError(f"{option} {shown}: LO and HI must be finite numbers")
    if not lo <= hi:
        raise UserInputError(f"{option} {shown}: needs LO <= HI")
    return lo, hi


def _canonical(key: str) -> str:
    return ALIASES.get(key, key)


def read_box(path: str | Path) -> tuple[dict, dict]:
    """A box file's ``[batch.random]`` and ``[batch.set]`` tables (the grammar of a batch
    file's); anything else in it is refused, naming the key.  The tables' values are checked
    where the batch checks them (expand_batch), in this file's name."""
    file = Path(path)
    doc = read_toml(file, UserInputError, "box file")
    shown = printable(str(file))
    extra = sorted(set(doc) - {"batch"})
    if extra or not isinstance(doc.get("batch"), dict):
        raise UserInputError(
            f"{shown}: a box file has a [batch.random] table (and [batch.set]) and nothing else"
            + (f" (found {printable(', '.join(extra))[:200]})" if extra else "")
        )
    b = doc["batch"]
    for key in b:
        if key not in BOX_TABLES:
            raise UserInputError(
                f"{shown}: batch.{printable(str(key))[:80]}: not a key of a box file (allowed: "
                "batch.random, batch.set); the scenario, controllers and seeds are the "
                "command's SCENARIO, --controllers and --runs"
            )
    tables = []
    for name in BOX_TABLES:
        table = b.get(name, {})
        if not isinstance(table, dict):
            raise UserInputError(f"{shown}: batch.{name}: must be a table of key = value")
        tables.append(table)
    for key, value in tables[1].items():  # loaded before the batch checks them: checked here
        if not _is_value(value):
            text = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
            raise UserInputError(
                f"{shown}: batch.set.{printable(str(key))[:80]}: must be a number, a string "
                f"or a list of numbers, got {printable(text)}"
            )
    return tables[0], tables[1]


def _is_value(v: Any) -> bool:
    """A [batch.set] value: a number, a string or a list of numbers."""
    number = (int, float)
    if isinstance(v, bool):
        return False
    if isinstance(v, (*number, str)):
        return True
    return isinstance(v, list) and all(isinstance(x, number) and not isinstance(x, bool) for x in v)


def make_box(
    ranges: dict[str, str | None] | None = None,
    box_file: str | Path | None = None,
    fixed: dict[str, Any] | None = None,
    fixed_origin: dict[str, str] | None = None,
) -> Box:
    """The box of a study: the range options given (``ranges``: flag -> "LO:HI" or None), the
    box file's tables, and ``fixed`` overrides (``--duration``: key -> value, with the flag
    in ``fixed_origin``).  A scenario key given twice is refused naming both places.  With
    no range and no box file, ``DEFAULT_BOX``."""
    random: dict[str, dict] = {}
    origin: dict[str, str] = {}
    seen: dict[str, str] = {}  # dotted key -> where it was given, for the refusal

    def take(key: str, where: str) -> None:
        dotted = _canonical(key)
        if dotted == "run.seed":
            raise UserInputError(f"{where}: the seeds are --runs': run k is seed k, 1..N")
        if dotted in seen:
            raise UserInputError(f"{where}: sets {dotted}, which {seen[dotted]} sets already")
        seen[dotted] = where

    for flag, text in (ranges or {}).items():
        if text is None:
            continue
        if flag not in RANGE_OPTIONS:
            raise UserInputError(f"{flag}: not a range option ({', '.join(RANGE_OPTIONS)})")
        key, kind = RANGE_OPTIONS[flag]
        lo, hi = parse_range(text, flag)
        take(key, flag)
        random[key] = {kind: [lo, hi]}
        origin[key] = f"{flag} {text}"
    out_fixed = dict(fixed or {})
    for key in out_fixed:
        where = (fixed_origin or {}).get(key, key)
        take(key, where)
        origin[key] = where
    file = None
    if box_file is not None:
        file = Path(box_file)
        file_random, file_fixed = read_box(file)
        shown = printable(str(file))
        for name, table in (("random", file_random), ("set", file_fixed)):
            for key in table:
                take(key, f"{shown}: batch.{name}.{printable(str(key))[:80]}")
                origin[key] = shown
        random.update(file_random)
        out_fixed.update(file_fixed)
        if not random:
            raise UserInputError(
                f"{shown}: batch.random: missing or empty, and no range option given: the box "
                "draws nothing (give [batch.random] or --payload, --friction, --m-bar, --delay, "
                "--stiffness)"
            )
    if not random and file is None:
        random = {k: dict(v) for k, v in DEFAULT_BOX.items()}
        origin.update(dict.fromkeys(random, DEFAULT_ORIGIN))
    return Box(random=random, fixed=out_fixed, origin=origin, file=file)


def _check_ranges(scenario: str, box: Box, base: Scenario, fixed: dict) -> None:
    """Each range option's bounds load as its key's value (a delay past 2 L, a negative
    payload or friction factor, an M_bar scaled to 0): one line naming the option, before
    anything runs.  A draw lies between its bounds, and each key's check is a range."""
    for key, spec in box.random.items():
        where = box.origin.get(key, "")
        if not where.startswith("--"):
            continue
        kind, (lo, hi) = next(iter(spec.items()))
        for bound in (lo, hi):
            if kind == "scale":
                value = scale_base(base, key)
                if value is None:
                    raise UserInputError(f"{where}: {base.name} has no {key} to scale")
                if isinstance(value, bool) or not isinstance(value, (int, float, list)):
                    raise UserInputError(f"{where}: {key} of {base.name} is not a number")
                value = (
                    [float(x) * bound for x in value]
                    if isinstance(value, list)
                    else float(value) * bound
                )
            else:
                value = bound
            base.variant({key: value}, {key: where})  # base has the fixed keys already


@dataclass(frozen=True)
class Draw:
    """One plant of the box: its seed, the values drawn (by the box's keys) and the dotted
    overrides that load it (``run.seed`` and the fixed ones included)."""

    seed: int
    params: dict
    overrides: dict


@dataclass(frozen=True)
class ControllerRuns:
    """One controller's runs, one per draw, in the draws' order."""

    controller: str
    rms: np.ndarray  # (runs, columns), SI; NaN in a row that is not bounded
    status: tuple[str, ...]  # per run: "bounded", "diverged" or "failed" (a plug-in's error)
    reasons: tuple[str, ...]  # per run: why it is not bounded ("" where it is)
    # the other metrics per run (metrics.METRIC_NAMES): "max" (runs, columns) SI, "tau_rms",
    # "chattering" (runs, joints) N m, "saturated_share" (runs, joints); NaN where not bounded
    other: dict[str, np.ndarray] = field(default_factory=dict)

    def median_of(self, name: str) -> np.ndarray | None:
        """Per column or joint, the median of another metric over the bounded runs."""
        ok = self.other[name][self.bounded]
        return np.median(ok, axis=0) if len(ok) else None

    @property
    def bounded(self) -> np.ndarray:
        return np.array([s == "bounded" for s in self.status], dtype=bool)

    @property
    def share(self) -> float:
        """The share of runs that stayed bounded, in [0, 1]."""
        return float(self.bounded.mean())

    def count(self, status: str) -> int:
        return sum(s == status for s in self.status)

    @property
    def median(self) -> np.ndarray | None:
        """Per column, the median RMS over the bounded runs (None: none is bounded)."""
        ok = self.rms[self.bounded]
        return np.median(ok, axis=0) if len(ok) else None

    @property
    def worst(self) -> np.ndarray | None:
        """Per column, the largest RMS of a bounded run (None: none is bounded)."""
        ok = self.rms[self.bounded]
        return ok.max(axis=0) if len(ok) else None

    @property
    def worst_per_column(self) -> list[int] | None:
        """Per column, the index of the run whose RMS is the worst (the first, on a tie)."""
        if not self.bounded.any():
            return None
        masked = np.where(self.bounded[:, None], self.rms, -np.inf)
        return [int(i) for i in np.argmax(masked, axis=0)]

    @property
    def worst_run(self) -> int | None:
        """The index of the worst bounded run: the largest mean over the columns of RMS /
        the column's median (the first, on a tie; None: none is bounded)."""
        median = self.median
        if median is None:
            return None
        scale = np.where(median > 0, median, 1.0)
        score = np.where(self.bounded, (self.rms / scale).mean(axis=1), -np.inf)
        return int(np.argmax(score))


@dataclass(frozen=True)
class Robustness:
    """A robustness study: the scenario, the box, the draws and each controller's runs."""

    scenario: Scenario  # as the fixed overrides set it (units, columns, name)
    box: Box
    draws: tuple[Draw, ...]
    controllers: tuple[ControllerRuns, ...]
    wall: float  # s, the whole study's (its runs share the workers)

    def report(self) -> dict:
        """The ``--json`` shape: plain values, errors in the scenario's report unit."""
        sc = self.scenario
        k = sc.column_scales

        def scaled(a) -> list[float] | None:
            return None if a is None else [float(x) * float(s) for x, s in zip(a, k, strict=True)]

        def draw(i: int) -> dict:
            d = self.draws[i]
            return {"seed": d.seed, "params": d.params, "overrides": d.overrides}

        rows = []
        for c in self.controllers:
            worst = c.worst_run
            per_col = c.worst_per_column
            rows.append(
                {
                    "controller": c.controller,
                    "label": metrics.controller_label(
                        c.controller, [d.controller for d in self.controllers]
                    ),
                    "runs": len(c.status),
                    "bounded": c.count("bounded"),
                    "diverged": c.count("diverged"),
                    "failed": c.count("failed"),
                    "bounded_share": c.share,
                    "median_rms": scaled(c.median),
                    "median_max": scaled(c.median_of("max")),
                    "median_tau_rms": _plain(c.median_of("tau_rms")),
                    "median_chattering": _plain(c.median_of("chattering")),
                    "median_saturated_share": _plain(c.median_of("saturated_share")),
                    "worst_rms": scaled(c.worst),
                    "worst_seed": None
                    if per_col is None
                    else [self.draws[i].seed for i in per_col],
                    "worst_run": None
                    if worst is None
                    else dict(draw(worst), rms=scaled(c.rms[worst])),
                    "rms": [
                        scaled(c.rms[i]) if s == "bounded" else None for i, s in enumerate(c.status)
                    ],
                    "status": list(c.status),
                    "not_bounded": [
                        {"seed": self.draws[i].seed, "status": s, "reason": c.reasons[i]}
                        for i, s in enumerate(c.status)
                        if s != "bounded"
                    ],
                }
            )
        return {
            "scenario": sc.name,
            "unit": sc.unit_label,
            "units": sc.column_units,
            "joints": list(sc.robot.joint_names),
            "effort_units": sc.effort_units,
            "columns": list(sc.output.columns),
            "error": metrics.ERROR_DEFINITION[sc.output.space],
            "divergence_error": sc.divergence_error,
            "runs": len(self.draws),
            "box": [
                {"key": key, "distribution": spec, "from": self.box.origin.get(key, "")}
                for key, spec in self.box.random.items()
            ],
            "set": dict(self.box.fixed),
            "box_description": self.box.describe(),
            "draws": [draw(i) for i in range(len(self.draws))],
            "controllers": rows,
            metrics.TIMING: {
                "wall_s": {"robustness": self.wall},
                "runs": len(self.draws) * len(rows),
            },
        }


@dataclass(frozen=True)
class Plan:
    """A study checked and expanded, nothing run yet."""

    scenario: Scenario  # as the box's fixed keys set it
    box: Box
    batch: Batch  # controllers x seeds 1..runs, each run's scenario validated
    controllers: tuple[str, ...]
    runs: int


def plan(scenario: str, box: Box, runs: int, controllers: list[str] | None = None) -> Plan:
    """Every check, then the batch of the study; nothing runs.  A user error is one line
    naming the option, the box file's key or the scenario's."""
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise UserInputError(f"--runs {runs}: must be an integer >= 1")
    fixed = {_canonical(k): v for k, v in box.fixed.items()}
    origin = {_canonical(k): w for k, w in box.origin.items() if _canonical(k) in fixed}
    base = load_scenario(scenario, fixed, origin)  # a bad --duration names the option
    names = list(controllers) if controllers else list(base.controllers)
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise UserInputError(f"--controllers: {twice} is listed twice")
    total = runs * len(names)
    if total > MAX_RUNS:
        raise UserInputError(
            f"--runs {runs:,}: {runs:,} plants x {len(names):,} controller"
            f"{'s' if len(names) > 1 else ''} = {total:,} runs; at most {MAX_RUNS:,} runs per "
            "study (batchfile.MAX_RUNS)"
        )
    if "tsm-lpf" in names and base.gains.lpf_cutoff is None:
        raise UserInputError(f"--controllers: tsm-lpf needs control.lpf_cutoff in {base.name}")
    _check_ranges(scenario, box, base, fixed)
    where = scenario if not scenario.endswith(".toml") else str(Path(scenario).absolute())
    doc: dict = {
        "batch": {
            "scenario": where,
            "controllers": names,
            "seeds": runs,
            "set": dict(box.fixed),
            "random": {k: dict(v) for k, v in box.random.items()},
        }
    }
    # the box file's keys are checked there, in its name (an option's were checked above)
    batch = expand_batch(box.file or LABEL, doc)
    return Plan(base, box, batch, tuple(names), runs)


def run(
    scenario: str,
    box: Box,
    runs: int,
    controllers: list[str] | None = None,
    workers: int = 1,
) -> Robustness:
    """The study of the module docstring: ``plan``, then ``run_plan``."""
    return run_plan(plan(scenario, box, runs, controllers), workers)


def run_plan(
    p: Plan, workers: int = 1, progress: Callable[[int], None] | None = None
) -> Robustness:
    """The runs of a plan, in chunks of ``CHUNK_PER_WORKER`` x ``workers`` on ``workers``
    workers (threads of the compiled core, else processes: engines.py), each chunk reduced
    to its RMS figures as soon as it is done; ``progress(k)`` is told of each chunk's k runs.
    A divergence is the run's status; a plug-in failing in its run too ("failed")."""
    start = time.perf_counter()
    batch, names = p.batch, p.controllers
    ncol = len(p.scenario.output.columns)
    seeds = list(range(1, p.runs + 1))
    index = {(r.controller, r.seed): i for i, r in enumerate(batch.runs)}
    first = {r.seed: r for r in batch.runs if r.controller == names[0]}  # a seed's plant is
    # every controller's (the draws depend on the seed and the key only)
    draws = tuple(
        Draw(
            seed=s,
            params={k: first[s].params[k] for k in batch.random},
            overrides=dict(first[s].overrides),
        )
        for s in seeds
    )
    rms = np.full((len(batch.runs), ncol), np.nan)
    nj = p.scenario.n
    other = {
        name: np.full((len(batch.runs), ncol if name == "max" else nj), np.nan)
        for name in OTHER_METRICS
    }
    status = ["bounded"] * len(batch.runs)
    reasons = [""] * len(batch.runs)
    threads = max(1, workers)
    size = CHUNK_PER_WORKER * threads
    for at in range(0, len(batch.runs), size):
        chunk = batch.runs[at : at + size]
        cases = [(batch.scenarios[r.run_id], r.controller, None) for r in chunk]
        for j, outcome in enumerate(simulate_batch(cases, threads=threads)):
            i = at + j
            if isinstance(outcome, SimulationDiverged):
                status[i], reasons[i] = "diverged", str(outcome)
            elif isinstance(outcome, PluginError):
                status[i], reasons[i] = "failed", str(outcome)
            elif isinstance(outcome, Exception):  # nothing else comes back as a run's outcome
                raise outcome
            else:
                rms[i] = np.asarray(outcome.rms(), dtype=float)
                other["max"][i] = outcome.max_error()
                other["tau_rms"][i] = outcome.tau_rms()
                other["chattering"][i] = outcome.chattering()
                other["saturated_share"][i] = outcome.saturated_share()
        if progress is not None:
            progress(len(chunk))
    per = []
    for name in names:
        rows = [index[(name, s)] for s in seeds]
        per.append(
            ControllerRuns(
                controller=name,
                rms=rms[rows],
                status=tuple(status[i] for i in rows),
                reasons=tuple(reasons[i] for i in rows),
                other={name: values[rows] for name, values in other.items()},
            )
        )
    return Robustness(
        scenario=p.scenario,
        box=p.box,
        draws=draws,
        controllers=tuple(per),
        wall=time.perf_counter() - start,
    )
