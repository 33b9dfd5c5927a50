"""The league: every law, tuned the same way, on every scenario of a frozen suite, with the
spread over N plants and several metrics.

**Suites** are versioned files (``scenarios/suites/NAME.toml``, ``load_suite``): a list of
entries (a scenario, optional overrides that make it a variant, and the scenario whose
tuned gains its laws run at), the number of plants N, and the box the plants are drawn
from.  A published table names its suite and version.

**Members.**  Every built-in law that can run the scenario, at its tuned gains (the base
scenario's ``[league.NAME]``, written by benchmarks/tune_laws.py with lawtune.py: every gain,
one budget, one optimizer, one set of limits), plus the proposed law (13) at the paper's
gains, the reference every figure is normalized by; and any plug-in given, tuned on the
spot by the same method and budget (``plugins``).  A law without [league.NAME] on a
scenario runs at the scenario's gains and is marked "untuned".  Compiled code given as a
plug-in (an exported law's folder, an FMU: control/foreign.py) has no gains to tune: it runs
at its own, marked "as given", on the entries whose joint count and period it fits.

**Plants.**  Plant k (k = 1..N) of an entry draws every key of the box from k and the key
alone (batchfile's draws: common random numbers), and its sensor seed is k: every law meets
the same N plants.  An entry whose box is empty and whose sensor is noiseless has one plant,
run once.

**Metrics**, per run (``METRICS``): RMS and max |e| per column (the scenario's report unit),
torque RMS and chattering per joint (N m; chattering is SimulationResult.chattering: rms of
the torque's second difference / 4, its content at the sampling rate), and the share of
saturated samples per joint.  Each is normalized on its plant by the reference's (mean over
the columns of the law's / the reference's; the saturated share is not normalized), then
averaged over the plants: a mean and a 95 % confidence interval (Student's t, N - 1
degrees of freedom).

**Ranks.**  The primary metric is the normalized RMS.  On each entry, and overall (per plant
k, the geometric mean over the entries of the normalized value on plant k, then mean and
interval over k), a law's rank is 1 + the number of laws whose interval lies wholly below
its own: laws whose intervals overlap share a rank.  A law that diverged on any plant ranks
after every law that did not, more divergences lower.  Every metric is ranked the same way,
and the Pareto set of the overall normalized RMS against chattering is given.  Each row also
counts the plants on which its run kept the tuner's limits (``within_limits``: finished,
saturated on at most 1 % of the samples, chattering at most twice the reference's on that
plant): the gains were tuned within them on the nominal plant, and the count shows how far
that holds on the others.

Nothing is printed as a verdict that is not fair: every row says its gains ("tuned",
"paper", "untuned", "as given").  The same suite, N and plug-ins give the same report bit
for bit on any number of workers (each run's arithmetic is its own; the plug-ins' tuning is
deterministic).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..control import registry
from ..errors import PluginError, SimulationDiverged, UserInputError
from ..loop.engines import simulate_batch, takes_estimator
from ..loop.executors import CHUNK_PER_WORKER
from ..results.batchfile import _check_random, _draw, scale_base
from ..scenario.paths import printable, read_toml
from ..scenario.scenarios import Scenario, load_scenario
from .lawtune import CHATTER, SATURATED_SHARE
from .metrics import TIMING

REFERENCE = "tsm"  # the proposed law (13) at the scenario's (the paper's) gains
REFERENCE_KEY = "tsm, paper's gains"
SUITES = ("paper", "hardware", "frictionless")
MAX_PLANTS = 64
MAX_CASES = 20_000
CONFIDENCE = 0.95
METRICS = {  # name -> (what it is, unit kind, normalized)
    "rms": ("RMS error per column", "error", True),
    "max": ("max |e| per column", "error", True),
    "tau_rms": ("torque RMS per joint", "N m", True),
    "chattering": ("torque's second difference, rms / 4, per joint", "N m", True),
    "saturated_share": ("share of samples with the torque saturated, per joint", "1", False),
}
PRIMARY = "rms"
SUITE_KEYS = {"name", "version", "description", "plants", "box", "entry"}
ENTRY_KEYS = {"scenario", "label", "set", "box", "gains"}


@dataclass(frozen=True)
class Entry:
    """One scenario of a suite: ``scenario`` with the overrides ``set``, labelled ``label``,
    its laws at the tuned gains of ``gains`` (a scenario name or path), plants drawn from
    ``box``."""

    scenario: str
    label: str
    set: dict
    box: dict
    gains: str


@dataclass(frozen=True)
class Suite:
    name: str
    version: int
    description: str
    plants: int
    entries: tuple[Entry, ...]
    file: Path | None = None


def suite_path(name_or_path: str) -> Path:
    """A shipped suite by name, or a path to a suite file; one line naming it otherwise."""
    from ..scenario.paths import data_dir

    if name_or_path.endswith(".toml"):
        path = Path(name_or_path)
        if not path.is_file():
            raise UserInputError(f"--suite {printable(name_or_path)}: no such suite file")
        return path
    path = data_dir("scenarios") / "suites" / f"{name_or_path}.toml"
    if not path.is_file():
        raise UserInputError(
            f"--suite {printable(name_or_path)}: not a suite (one of {', '.join(SUITES)}, or a "
            ".toml suite file)"
        )
    return path


def load_suite(name_or_path: str, plants: int | None = None) -> Suite:
    """A suite file, every key checked, every entry's scenario loaded with its overrides and
    its box checked: one line naming the file and key, before anything runs."""
    path = suite_path(name_or_path)
    shown = printable(str(path))
    doc = read_toml(path, UserInputError, "suite file")

    def fail(key: str, msg: str) -> UserInputError:
        return UserInputError(f"{shown}: {key}: {msg}")

    for key in doc:
        if key not in SUITE_KEYS:
            raise fail(
                printable(str(key))[:80], f"not a key of a suite ({', '.join(sorted(SUITE_KEYS))})"
            )
    version = doc.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise fail("version", f"must be an integer >= 1, got {version!r}")
    name = doc.get("name", path.stem)
    if not isinstance(name, str):
        raise fail("name", "must be a string")
    n_plants = doc.get("plants", 8) if plants is None else plants
    if (
        isinstance(n_plants, bool)
        or not isinstance(n_plants, int)
        or not 1 <= n_plants <= MAX_PLANTS
    ):
        where = "--plants" if plants is not None else f"{shown}: plants"
        raise UserInputError(f"{where}: must be an integer in [1, {MAX_PLANTS}], got {n_plants!r}")
    box = doc.get("box", {})
    _check_box(path, "box", box)
    raw_entries = doc.get("entry")
    if not isinstance(raw_entries, list) or not raw_entries:
        raise fail("entry", "must be a non-empty list of [[entry]] tables")
    entries = []
    for i, e in enumerate(raw_entries):
        at = f"entry[{i + 1}]"
        if not isinstance(e, dict):
            raise fail(at, "must be a table")
        for key in e:
            if key not in ENTRY_KEYS:
                raise fail(
                    f"{at}.{printable(str(key))[:80]}",
                    f"not a key of an entry ({', '.join(sorted(ENTRY_KEYS))})",
                )
        scenario = e.get("scenario")
        if not isinstance(scenario, str) or not scenario:
            raise fail(f"{at}.scenario", "missing, or not a scenario name or path")
        over = e.get("set", {})
        if not isinstance(over, dict) or not all(isinstance(k, str) for k in over):
            raise fail(f"{at}.set", "must be a table of dotted scenario keys")
        gains = e.get("gains", scenario)
        if not isinstance(gains, str):
            raise fail(f"{at}.gains", "must be a scenario name or path")
        ebox = e.get("box", {})
        _check_box(path, f"{at}.box", ebox)
        label = e.get("label", scenario)
        if not isinstance(label, str):
            raise fail(f"{at}.label", "must be a string")
        scenario_at = _relative(path, scenario)
        gains_at = _relative(path, gains)
        for what, target, over_ in (
            (f"{at}.scenario", scenario_at, over),
            (f"{at}.gains", gains_at, {}),
        ):
            try:
                load_scenario(target, over_)
            except UserInputError as exc:
                raise fail(what, str(exc)) from None
        entries.append(Entry(scenario_at, label, dict(over), {**box, **ebox}, gains_at))
    labels = [e.label for e in entries]
    if len(set(labels)) != len(labels):
        twice = next(x for x in labels if labels.count(x) > 1)
        raise fail("entry", f"two entries are labelled {twice!r}: give each a label")
    description = doc.get("description", "")
    return Suite(name, version, str(description), n_plants, tuple(entries), path)


def _relative(suite: Path, scenario: str) -> str:
    """A scenario path in a suite file is relative to the file; a name stays a name."""
    if scenario.endswith(".toml") and not Path(scenario).is_absolute():
        return str(suite.parent / scenario)
    return scenario


def _check_box(path: Path, where: str, box: Any) -> None:
    if not isinstance(box, dict):
        raise UserInputError(
            f"{printable(str(path))}: {where}: must be a table of key = distribution"
        )
    for key, spec in box.items():
        try:
            _check_random(path, key, spec)
        except UserInputError as exc:
            raise UserInputError(str(exc).replace("batch.random.", f"{where}.")) from None
        if key == "run.seed":
            raise UserInputError(f"{printable(str(path))}: {where}.run.seed: plant k's seed is k")


def adhoc_suite(scenarios: list[str], plants: int | None = None) -> Suite:
    """The paper suite's box and N over the scenarios given (a quick look, not a frozen
    suite: its name is "custom", version 0)."""
    paper = load_suite("paper", plants)
    box = paper.entries[0].box
    for name in scenarios:
        try:
            load_scenario(name)
        except UserInputError as exc:
            raise UserInputError(f"league {printable(name)}: {exc}") from None
    labels = [
        name if scenarios.count(name) == 1 else f"{name} ({i + 1})"
        for i, name in enumerate(scenarios)
    ]
    entries = tuple(
        Entry(s, lab, {}, dict(box), s) for s, lab in zip(scenarios, labels, strict=True)
    )
    return Suite(
        "custom", 0, "the paper suite's box over the scenarios given", paper.plants, entries
    )


@dataclass
class Member:
    """A row: a law, the overrides of its gains on the entry, what they are."""

    controller: str
    key: str
    gains: str  # "tuned", "paper", "untuned", "as given" (compiled code: its own)
    overrides: dict = field(default_factory=dict)


def members(entry: Entry, tuned_plugins: dict[tuple[str, str], dict]) -> list[Member]:
    """The rows of an entry: the reference, every built-in that runs it, then the plug-ins.
    A built-in tuned on the spot (``tuned_plugins``, with an estimator: ``league``) has those
    gains; one that takes no estimator sits out where the entry sets one."""
    base = load_scenario(entry.scenario, entry.set)
    from ..control import foreign
    from ..errors import ScenarioError

    gains = load_scenario(entry.gains)
    out = [Member(REFERENCE, REFERENCE_KEY, "paper")]
    for law in registry.names():
        if law == "tsm-lpf" and base.gains.lpf_cutoff is None:
            continue
        if not base.estimator.is_difference and not takes_estimator(law):
            continue
        if (law, entry.gains) in tuned_plugins:
            out.append(Member(law, law, "tuned", dict(tuned_plugins[law, entry.gains])))
            continue
        tuned = gains.league.get(law)
        out.append(Member(law, law, "tuned" if tuned is not None else "untuned", dict(tuned or {})))
    for (spec, where), over in tuned_plugins.items():
        if where != entry.gains or spec in registry.names():
            continue
        if foreign.kind(spec):  # an exported law or an FMU: where its arm and period fit
            try:
                foreign.fits(spec, base)
            except ScenarioError:
                continue
            out.append(Member(spec, spec, "as given"))
        else:
            out.append(Member(spec, spec, "tuned", dict(over)))
    return out


def plant_overrides(entry: Entry, base: Scenario, k: int) -> dict:
    """Plant k's draws (batchfile's, from k and the key) and its sensor seed."""
    out: dict = {"run.seed": k}
    for key, spec in entry.box.items():
        out[key] = _draw(None, key, spec, k, scale_base(base, key))
    return out


def _t_quantile(df: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.5 + CONFIDENCE / 2, df))


def interval(x: np.ndarray) -> dict:
    """Mean and 95 % interval of per-plant values (inf where any is not finite)."""
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        return {"mean": math.inf, "low": math.inf, "high": math.inf, "n": int(x.size)}
    mean = float(np.mean(x))
    if x.size < 2:
        return {"mean": mean, "low": mean, "high": mean, "n": int(x.size)}
    half = _t_quantile(x.size - 1) * float(np.std(x, ddof=1)) / math.sqrt(x.size)
    return {"mean": mean, "low": mean - half, "high": mean + half, "n": int(x.size)}


def shared_ranks(stats: list[dict], diverged: list[int]) -> list[int]:
    """1 + the number of rows whose interval lies wholly below this one's, among rows with
    as few divergences; rows with more divergences after all with fewer."""
    ranks = []
    for i, s in enumerate(stats):
        better = 0
        for j, o in enumerate(stats):
            if i == j:
                continue
            fewer = diverged[j] < diverged[i]
            below = diverged[j] == diverged[i] == 0 and o["high"] < s["low"]
            worse_alike = diverged[j] == diverged[i] > 0 and o["mean"] < s["mean"]
            better += fewer or below or worse_alike
        ranks.append(1 + better)
    return ranks


def _measure(outcome, scale: np.ndarray) -> dict[str, np.ndarray] | None:
    if isinstance(outcome, Exception):
        return None
    return {
        "rms": np.asarray(outcome.rms(), dtype=float) * scale,
        "max": np.asarray(outcome.max_error(), dtype=float) * scale,
        "tau_rms": np.asarray(outcome.tau_rms(), dtype=float),
        "chattering": np.asarray(outcome.chattering(), dtype=float),
        "saturated_share": np.asarray(outcome.saturated_share(), dtype=float),
    }


def tune_plugins(
    suite: Suite,
    plugins: list[str],
    budget: int,
    tunable: dict | None,
    where: str,
    threads: int,
    overrides: dict | None = None,
) -> tuple[dict, list[dict]]:
    """Each plug-in (or built-in law) tuned by lawtune (the built-ins' method and budget) on
    every scenario whose gains the suite's entries use, with ``overrides`` (an estimator):
    (spec, gains scenario) -> overrides, and the reports."""
    from ..control import foreign
    from .lawtune import tune_law

    out: dict[tuple[str, str], dict] = {}
    reports: list[dict] = []
    for spec in plugins:
        if foreign.kind(spec):  # compiled code: its own gains, nothing to tune (members)
            for gains in dict.fromkeys(e.gains for e in suite.entries):
                out[(spec, gains)] = {}
            continue
        for gains in dict.fromkeys(e.gains for e in suite.entries):
            if spec == "tsm-lpf" and load_scenario(gains).gains.lpf_cutoff is None:
                continue  # it has no cut-off there: it is not in that entry's rows
            rep = tune_law(
                gains,
                spec,
                budget,
                overrides,
                threads=threads,
                tunable=tunable,
                tunable_origin=where,
            )
            out[(spec, gains)] = rep["best"]
            reports.append(
                {
                    k: rep[k]
                    for k in (
                        "scenario",
                        "controller",
                        "budget",
                        "start_cost",
                        "best_cost",
                        "best",
                        "box",
                    )
                }
            )
    return out, reports


def league(
    suite: Suite,
    plugins: list[str] | None = None,
    *,
    budget: int = 64,
    tunable: dict | None = None,
    tunable_origin: str = "",
    threads: int = 2,
    estimator: str | None = None,
) -> dict:
    """The league's report (module docstring): plain values, errors in each entry's unit.
    ``estimator``: every run with that [estimator] kind, and so every built-in law that takes
    one tuned on the spot with it (the plug-ins' method and budget): gains tuned with the
    differences are not its gains; a law that takes none sits out."""
    start = time.perf_counter()
    retune: list[str] = []
    over: dict = {}
    if estimator not in (None, "difference"):
        over = {"estimator.kind": estimator}
        suite = replace(
            suite, entries=tuple(replace(e, set={**e.set, **over}) for e in suite.entries)
        )
        retune = [law for law in registry.names() if takes_estimator(law)]
    tuned, tune_reports = tune_plugins(
        suite, [*retune, *(plugins or [])], budget, tunable, tunable_origin, threads, over
    )
    plan = []  # (entry index, member, plant k, case)
    tables_meta = []
    for i, entry in enumerate(suite.entries):
        base = load_scenario(entry.scenario, entry.set)
        rows = members(entry, tuned)
        one = not entry.box and not base.encoder.noisy
        ks = [1] if one else list(range(1, suite.plants + 1))
        tables_meta.append((entry, base, rows, ks))
        for m, member in enumerate(rows):
            for k in ks:
                plan.append((i, m, k, {**member.overrides, **plant_overrides(entry, base, k)}))
    if len(plan) > MAX_CASES:
        raise UserInputError(f"league: {len(plan):,} runs; at most {MAX_CASES:,} (fewer --plants)")
    # every case loads (a bad [league.NAME] value names the file and key) before any runs
    cases = []
    for i, m, _k, over in plan:
        entry, base, rows, _ = tables_meta[i]
        member = rows[m]
        origin = {key: f"{entry.gains}: league.{member.controller}" for key in member.overrides}
        try:
            sc = base.variant(over, origin)  # entry.set is base's already
        except UserInputError as exc:
            if not member.overrides:
                raise
            where = (
                "its tuning"
                if member.controller not in registry.names()
                else (f"{printable(entry.gains)}: league.{member.controller}")
            )
            raise UserInputError(f"{where}: the tuned gains do not load: {exc}") from None
        cases.append((sc, member.controller, None))
    measured: list[dict | None] = []
    failures: list[str] = []
    size = CHUNK_PER_WORKER * max(1, threads)
    for at in range(0, len(cases), size):
        chunk = cases[at : at + size]
        for (sc, _, _), outcome in zip(chunk, simulate_batch(chunk, threads), strict=True):
            measured.append(_measure(outcome, sc.column_scales))
            failures.append("" if not isinstance(outcome, Exception) else _why(outcome))
    by_row: dict[tuple[int, int], list[tuple[dict | None, str]]] = {}
    for (i, m, _, _), got, why in zip(plan, measured, failures, strict=True):
        by_row.setdefault((i, m), []).append((got, why))
    tables = []
    for i, (entry, base, rows, ks) in enumerate(tables_meta):
        ref = by_row[(i, 0)]
        # where the reference diverged on a plant nothing can be normalized by it: the entry
        # is measured in its own unit (every metric a mean over the columns) and left out of
        # the overall rank
        lost = sum(r is None for r, _ in ref)
        table_rows = []
        for m, member in enumerate(rows):
            table_rows.append(
                _row(member, by_row[(i, m)], None if lost else ref, len(base.output.columns))
            )
        _rank_rows(table_rows)
        tables.append(
            {
                "entry": entry.label,
                "scenario": entry.scenario,
                "set": entry.set,
                "gains_from": entry.gains,
                "unit": base.unit_label,
                "units": base.column_units,
                "columns": list(base.output.columns),
                "plants": len(ks),
                "reference_diverged": lost,
                "normalized": not lost,
                "box": entry.box,
                "rows": table_rows,
            }
        )
    overall = _overall(tables)
    return {
        "suite": {"name": suite.name, "version": suite.version, "plants": suite.plants},
        "estimator": estimator or "difference",
        "reference": REFERENCE_KEY,
        "primary": PRIMARY,
        "metrics": {k: v[0] for k, v in METRICS.items()},
        "confidence": CONFIDENCE,
        "plugins": tune_reports,
        "scenarios": tables,
        "rank": overall,
        "pareto": _pareto(overall),
        TIMING: {"wall_s": {"league": time.perf_counter() - start}, "runs": len(cases)},
    }


def _why(exc: Exception) -> str:
    if isinstance(exc, SimulationDiverged):
        return "diverged"
    if isinstance(exc, PluginError):
        return "failed"
    raise exc


def _row(member: Member, got: list, ref: list | None, ncol: int) -> dict:
    """One law on one entry: per plant, its metrics normalized by the reference's (``ref``
    None: the reference diverged, and each metric is its own mean over the columns)."""
    row: dict[str, Any] = {
        "controller": member.controller,
        "key": member.key,
        "label": _label(member),
        "family": _family(member.controller),
        "gains": member.gains,
        "overrides": member.overrides,
    }
    bad = [k for k, (g, _) in enumerate(got) if g is None]
    row["diverged"] = len(bad)
    refs = [r for r, _ in ref] if ref is not None else [None] * len(got)
    row["within_limits"] = sum(  # the tuner's limits, on each plant (lawtune.LIMITS)
        g is not None
        and r is not None
        and bool(np.all(g["saturated_share"] <= SATURATED_SHARE))
        and bool(np.all(g["chattering"] <= CHATTER * r["chattering"]))
        for (g, _), r in zip(got, refs, strict=True)
    )
    row["status"] = "ok" if not bad else (got[bad[0]][1] or "diverged")
    ok = [g for g, _ in got if g is not None]
    for name, (_, _, normalized) in METRICS.items():
        if ok:
            row[name] = np.mean([g[name] for g in ok], axis=0).tolist()
        else:
            row[name] = None
        per_plant = []
        for (g, _), r in zip(got, refs, strict=True):
            if g is None:
                per_plant.append(math.inf)
            elif r is None:  # not normalized: the reference diverged on this entry
                per_plant.append(float(np.mean(g[name])))
            elif normalized:
                with np.errstate(divide="ignore", invalid="ignore"):
                    q = np.where(r[name] > 0, g[name] / r[name], np.where(g[name] > 0, np.inf, 1.0))
                per_plant.append(float(np.mean(q)))
            else:
                per_plant.append(float(np.max(g[name])))
        row[f"{name}_plants"] = per_plant
        row[f"{name}_norm"] = interval(np.array(per_plant))
    return row


def _label(member: Member) -> str:
    if member.key == REFERENCE_KEY:
        return registry.LABELS[REFERENCE] + ", paper's gains"
    base = registry.LABELS.get(member.controller, member.controller.rpartition(":")[2])
    return base + (f" ({member.gains})" if member.gains in ("untuned", "as given") else "")


def _family(name: str) -> str:
    return registry.family(name) if name in registry.names() else "plug-in"


def _rank_rows(rows: list[dict]) -> None:
    for name in METRICS:
        stats = [r[f"{name}_norm"] for r in rows]
        ranks = shared_ranks(stats, [r["diverged"] for r in rows])
        for r, k in zip(rows, ranks, strict=True):
            r.setdefault("rank", {})[name] = k


def _overall(tables: list[dict]) -> list[dict]:
    """Per law: per plant k, the geometric mean over the entries of its normalized values on
    plant k (an entry with one plant counts its one value for every k); then the interval
    over k and the shared rank, for every metric."""
    keys: list[str] = []
    first: dict[str, dict] = {}
    tables = [t for t in tables if t["normalized"]]
    if not tables:
        raise SimulationDiverged(
            "league: the reference (tsm at the paper's gains) diverged on every entry: "
            "nothing can be normalized",
            t=math.nan,
            joint=None,
        )
    for t in tables:
        for r in t["rows"]:
            if r["key"] not in first:
                keys.append(r["key"])
                first[r["key"]] = r
    n = max(t["plants"] for t in tables)
    out = []
    for key in keys:
        present = [next((r for r in t["rows"] if r["key"] == key), None) for t in tables]
        row: dict[str, Any] = {
            "key": key,
            "controller": first[key]["controller"],
            "label": first[key]["label"],
            "family": first[key]["family"],
            "gains": sorted({r["gains"] for r in present if r is not None}),
            "entries": sum(r is not None for r in present),
            "diverged_on": [
                t["entry"] for t, r in zip(tables, present, strict=True) if r and r["diverged"]
            ],
            "within_limits": sum(r["within_limits"] for r in present if r is not None),
            "plants": sum(t["plants"] for t, r in zip(tables, present, strict=True) if r),
        }
        for name, (_, _, normalized) in METRICS.items():
            per_k = []
            for k in range(n):
                vals = [
                    r[f"{name}_plants"][k % len(r[f"{name}_plants"])]
                    for r in present
                    if r is not None
                ]
                v = np.array(vals, dtype=float)
                if not np.all(np.isfinite(v)):
                    per_k.append(math.inf)
                elif normalized:
                    per_k.append(float(np.exp(np.mean(np.log(np.maximum(v, 1e-300))))))
                else:
                    per_k.append(float(np.max(v)))
            row[name] = interval(np.array(per_k))
        out.append(row)
    for name in METRICS:
        ranks = shared_ranks([r[name] for r in out], [len(r["diverged_on"]) for r in out])
        for r, k in zip(out, ranks, strict=True):
            r.setdefault("rank", {})[name] = k
    out.sort(key=lambda r: (r["rank"][PRIMARY], len(r["diverged_on"]), r[PRIMARY]["mean"]))
    return out


def _pareto(rows: list[dict]) -> list[str]:
    """The rows no other row beats on both the overall normalized RMS and chattering."""
    pts = [
        (r["key"], r["rms"]["mean"], r["chattering"]["mean"]) for r in rows if not r["diverged_on"]
    ]
    return [
        k
        for k, a, b in pts
        if not any((a2 <= a and b2 <= b) and (a2 < a or b2 < b) for _, a2, b2 in pts)
    ]


def _md(x: float | None) -> str:
    return "diverged" if x is None or not math.isfinite(x) else f"{x:.3g}"


def _md_ci(st: dict) -> str:
    """A mean and its interval; a diverged one (inf here, null in --json) says so."""
    if st["mean"] is None or not math.isfinite(st["mean"]):
        return "diverged"
    if st["low"] == st["high"]:
        return _md(st["mean"])
    return f"{_md(st['mean'])} [{_md(st['low'])}, {_md(st['high'])}]"


def pareto_labels(rep: dict) -> str:
    """The Pareto set by the rows' labels, joined by semicolons."""
    label = {r["key"]: r["label"] for r in rep["rank"]}
    return "; ".join(label[k] for k in rep["pareto"])


def markdown(rep: dict) -> str:
    """The league's report as the Markdown tables docs/workbench.md holds (a test keeps the
    two equal): the overall rank, then the normalized RMS per scenario with its rank."""
    s = rep["suite"]
    lines = [
        f"{s['name']} suite, version {s['version']}, {s['plants']} plants per scenario; "
        f"normalized by {rep['reference']}, mean [{100 * rep['confidence']:g} % interval].",
        "",
        "| rank | law | gains | RMS | max \\|e\\| | torque RMS | chattering | ranks (RMS / max / "
        "torque / chattering) | within the limits |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["rank"]:
        ranks = " / ".join(str(r["rank"][k]) for k in ("rms", "max", "tau_rms", "chattering"))
        label = r["label"] + (
            f" (diverged on {', '.join(r['diverged_on'])})" if r["diverged_on"] else ""
        )
        lines.append(
            f"| {r['rank']['rms']} | {label} | {', '.join(r['gains'])} | {_md_ci(r['rms'])} | "
            f"{_md_ci(r['max'])} | {_md_ci(r['tau_rms'])} | {_md_ci(r['chattering'])} | {ranks} | "
            f"{r['within_limits']}/{r['plants']} |"
        )
    lost = [t for t in rep["scenarios"] if not t["normalized"]]
    lines += [
        "",
        "Pareto set of RMS against chattering: " + pareto_labels(rep) + ".",
        "",
        "| law | "
        + " | ".join(t["entry"] + ("*" if t in lost else "") for t in rep["scenarios"])
        + " |",
        "|---|" + "---|" * len(rep["scenarios"]),
    ]
    for r in rep["rank"]:
        cells = []
        for t in rep["scenarios"]:
            row = next((x for x in t["rows"] if x["key"] == r["key"]), None)
            cells.append(
                "" if row is None else f"{_md(row['rms_norm']['mean'])} ({row['rank']['rms']})"
            )
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    if lost:
        lines += ["", unnormalized_note(lost)]
    return "\n".join(lines) + "\n"


def unnormalized_note(lost: list[dict]) -> str:
    """What a table says of its entries on which the reference diverged."""
    return (
        "\\* The reference diverged there (on "
        + ", ".join(f"{t['reference_diverged']} of {t['plants']} plants" for t in lost)
        + "): those cells are the RMS itself, in "
        + ", ".join(sorted({t["unit"] for t in lost}))
        + ", and those entries are not in the overall rank."
    )
