"""The results table of a batch: rows grouped, mean and spread over the seeds.

``summarize(folder, by)`` groups the finished rows of ``results.csv`` by scenario, controller
and the parameters ``by`` (default: every batch parameter, so that each group is one point of
the grid and the statistics run over the seeds), and gives per error column the mean and the
sample standard deviation of the RMS, in the scenario's report unit.

The folder is read through ``store.read_results``, which checks batch.json and every field of
results.csv first (one error naming the file, the line and the column), so that a summary,
and the ``plot`` of a batch built on it, is never made of a damaged row.
"""

from __future__ import annotations

import json
import statistics

from ..errors import UserInputError
from ..scenario.scenarios import LENGTH_UNITS, UNIT_LABELS, UNITS
from .store import read_results


def parameters(head: list[str]) -> list[str]:
    """The batch parameter columns of a results header."""
    end = head.index("status")
    return head[4:end]


def summarize(folder, by: list[str] | None = None) -> dict:
    head, rows = read_results(folder)
    params = parameters(head)
    by = params if by is None else list(by)
    bad = [b for b in by if b not in params and b != "seed"]
    if bad:
        raise UserInputError(
            f"--by {bad[0]}: not a parameter of {folder}; one of "
            f"{', '.join([*params, 'seed']) or 'seed'}"
        )
    metrics = [c for c in head if c.startswith("rms_")]
    groups: dict[tuple, dict] = {}
    for r in rows:
        key = (r["scenario"], r["controller"], *(r[b] for b in by))
        g = groups.setdefault(key, {"rows": [], "failed": 0})
        if r["status"] == "finished":
            g["rows"].append(r)
        else:
            g["failed"] += 1
    out = []
    for key, g in groups.items():
        rec = {"scenario": key[0], "controller": key[1]}
        rec.update({b: _parse(v) for b, v in zip(by, key[2:], strict=True)})
        rec["runs"] = len(g["rows"])
        rec["failed"] = g["failed"]
        units = {r["report_unit"] for r in g["rows"]}
        unit = units.pop() if len(units) == 1 else None
        stats = {}
        lengths = []  # a joint-space group's prismatic columns: lengths, in JOINT_LENGTH_UNIT
        for m in metrics:
            scale = _scale(m, unit)
            vals = [float(r[m]) * scale for r in g["rows"] if r.get(m, "") != ""]
            if not vals:
                continue
            if unit is not None and unit not in LENGTH_UNITS and m.endswith("_m"):
                lengths.append(_column(m))
            # exact for equal values (statistics works in fractions): no 1e-16 spreads
            sd = statistics.stdev(vals) if len(vals) > 1 else 0.0
            stats[_column(m)] = {"mean": statistics.fmean(vals), "std": sd}
        rec["rms"] = stats
        rec["unit"] = UNIT_LABELS[unit] if unit else None
        if lengths and rec["unit"]:
            rec["unit"] += f"; {UNIT_LABELS[JOINT_LENGTH_UNIT]} for {', '.join(lengths)}"
        out.append(rec)
    return {
        "folder": str(folder),
        "group_by": ["scenario", "controller", *by],
        "parameters": params,
        "runs": len(rows),
        "groups": out,
    }


def columns_and_unit(rep: dict) -> tuple[list[str], str | None]:
    """The error columns of a summary's groups, in order of appearance, and their common unit
    label (None when the groups' units differ)."""
    cols = list(dict.fromkeys(c for g in rep["groups"] for c in g["rms"]))
    units = {g["unit"] for g in rep["groups"] if g["unit"]}
    return cols, units.pop() if len(units) == 1 else None


# a prismatic joint's column in a joint-space batch (its rows hold the angle unit only): the
# default of report.length_unit
JOINT_LENGTH_UNIT = "mm"


def _scale(metric: str, unit: str | None) -> float:
    """From a results column's SI value (its name ends in _rad or _m) to the row's unit: a
    length in a joint-space row (a prismatic joint) in JOINT_LENGTH_UNIT."""
    if unit is None:
        return 1.0
    if metric.endswith("_m") and unit not in LENGTH_UNITS:
        return UNITS[JOINT_LENGTH_UNIT]
    return UNITS[unit]


def _column(metric: str) -> str:
    """rms_q1_rad -> q1."""
    return metric[len("rms_") :].rsplit("_", 1)[0]


def _parse(v: str):
    try:
        return json.loads(v)
    except ValueError:
        return v


def to_csv_rows(rep: dict) -> tuple[list[str], list[list]]:
    cols = sorted({c for g in rep["groups"] for c in g["rms"]})
    keys = rep["group_by"]
    head = keys + ["runs", "failed", "unit"] + [f"{c}_{s}" for c in cols for s in ("mean", "std")]
    body = []
    for g in rep["groups"]:
        line = [json.dumps(g[k]) if isinstance(g[k], list) else g[k] for k in keys]
        line += [g["runs"], g["failed"], g["unit"] or ""]
        for c in cols:
            st = g["rms"].get(c)
            line += [repr(st["mean"]), repr(st["std"])] if st else ["", ""]
        body.append(line)
    return head, body
