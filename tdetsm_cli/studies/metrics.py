"""Metrics: RMS and max tracking errors in the report's unit, and the comparison table.

Everything here returns plain dicts and lists, the shape ``--json`` prints:

    {"scenario": ..., "unit": ..., "columns": [...],
     "rows": [{"controller": ..., "rms": [...], "max": [...], ...}, ...], ...}

Every row carries the metrics ``METRIC_NAMES`` names: RMS and max |e| per column (the
report's unit), torque RMS and chattering per joint (N m; SimulationResult.chattering: the
rms of the torque's second difference / 4, its content at the sampling rate), and the share
of the samples in which each joint's torque saturated.

Errors are the true joint errors q_d - q at the control instants.  ``rms`` counts the whole
trajectory (t >= 0; a start-up hold before t = 0 is not counted), ``rms_after_startup``
counts t >= the scenario's ``report.settle_time``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..errors import SimulationDiverged
from ..loop.simulation import SimulationResult
from ..model.condition import tde_condition
from ..scenario.scenarios import Scenario

ERROR_DEFINITION = {
    "joint": "true joint error q_d - q at the control instants "
    "(plant position, not the measurement)",
    "cartesian": "true end-effector error: forward kinematics of q_d minus that of the plant's q, "
    "at the control instants",
}


def _scaled(values, scale) -> list[float | None]:
    """Values times scale (a number, or one per value), as JSON-able floats (None for NaN:
    an empty window)."""
    k = np.broadcast_to(np.asarray(scale, dtype=float), np.shape(values))
    return [None if math.isnan(x) else float(x) * float(s) for x, s in zip(values, k, strict=True)]


METRIC_NAMES = {  # a row's key -> what the tables call it
    "rms": "RMS error",
    "max": "max |e|",
    "tau_rms": "torque RMS (N m)",
    "chattering": "chattering (N m)",
    "saturated_share": "saturated share",
}
TIMING = "timing"  # the one key of a --json output that differs between identical runs


def result_row(result: SimulationResult, scales) -> dict:
    """One controller's figures, errors per column in the report's units (``scales``: the
    scenario's column_scales, from SI)."""
    k = scales
    return {
        "controller": result.controller,
        "status": "ok",
        "rms": _scaled(result.rms(), k),
        "rms_after_startup": _scaled(result.rms(result.settle_time), k),
        "max": _scaled(result.max_error(), k),
        "tau_rms": _scaled(result.tau_rms(), 1.0),
        "chattering": _scaled(result.chattering(), 1.0),
        "saturated_share": _scaled(result.saturated_share(), 1.0),
        "saturation_count": [int(x) for x in result.saturation_count()],
        "engine": result.engine,
        "workers": result.workers,
    }


def diverged_row(name: str, exc: Exception) -> dict:
    """The row of a run that stopped: diverged (SimulationDiverged), or failed (a plug-in's
    PluginError)."""
    return {
        "controller": name,
        "status": "diverged" if isinstance(exc, SimulationDiverged) else "failed",
        "message": str(exc),
        "t": getattr(exc, "t", None),
        "rms": None,
        "rms_after_startup": None,
        "max": None,
        "tau_rms": None,
        "chattering": None,
        "saturated_share": None,
    }


def paper_values(scenario: Scenario, controller: str, payload: float) -> list[float] | None:
    """The paper's RMS for this controller at this payload: its payload table (Table 5: the
    proposed control with ``paper.payload.mass``) where the mass is that one, its main table
    (``paper.rms``, made without payload) at 0 kg, else none (the paper has no such run)."""
    paper = scenario.paper
    table = paper.get("payload", {})
    if table and payload == table["mass"]:
        return table["rms"] if controller == scenario.proposed else None
    return paper.get("rms", {}).get(controller) if payload == 0.0 else None


def comparison(
    scenario: Scenario, outcomes: dict[str, SimulationResult | SimulationDiverged]
) -> dict:
    """The comparison of ``outcomes`` (controller name -> result or divergence)."""
    rows = []
    for key, o in outcomes.items():
        name, _, mass = key.partition("@")
        row = (
            result_row(o, scenario.column_scales)
            if isinstance(o, SimulationResult)
            else diverged_row(name, o)
        )
        row["controller"] = name
        row["payload"] = float(mass) if mass else scenario.payload
        rows.append(row)
    base = scenario.payload
    ref = next(
        (
            r
            for r in rows
            if r["controller"] == scenario.proposed and r["rms"] and r["payload"] == base
        ),
        None,
    )
    paper_ref = paper_values(scenario, scenario.proposed, base)
    for row in rows:
        name = row["controller"]
        row["label"] = controller_label(name, [r["controller"] for r in rows])
        if row["payload"] != base:
            row["label"] += f", {row['payload']:g} kg payload"
        row["ratio"] = _ratio(row["rms"], ref["rms"] if ref else None)
        row["paper_rms"] = paper_values(scenario, name, row["payload"])
        row["paper_ratio"] = _ratio(row["paper_rms"], paper_ref)
    out = {
        "scenario": scenario.name,
        "unit": scenario.unit_label,
        "units": scenario.column_units,
        "effort_units": scenario.effort_units,
        "columns": list(scenario.output.columns),
        "joints": list(scenario.robot.joint_names),
        "rows": rows,
        "proposed": scenario.proposed,
        "settle_time": scenario.settle_time,
        "error": ERROR_DEFINITION[scenario.output.space],
        "seed": scenario.seed,
        # Lemma 2, from the plant side (condition.py): of the scenario as run, its M_bar
        "tde_condition": tde_condition(scenario),
        # how long each run took, s, keyed as ``outcomes`` (controller, or controller@kg):
        # apart from the results, so that two runs' results compare equal without it
        TIMING: {
            "wall_s": {
                key: o.wall_time for key, o in outcomes.items() if isinstance(o, SimulationResult)
            }
        },
    }
    order = scenario.paper.get("order")
    if order:
        out["paper_order"] = order
        out["order_reproduced"] = order_reproduced(rows, order)
    return out


def _ratio(values, ref) -> list[float | None] | None:
    if not values or not ref:
        return None
    return [a / b if (a is not None and b) else None for a, b in zip(values, ref, strict=True)]


def order_reproduced(rows: list[dict], order: list[str]) -> bool | None:
    """True when, on every column, the RMS falls strictly in the paper's order (largest first)."""
    by_name = {
        r["controller"]: r["rms"]
        for r in rows
        if r.get("payload", 0.0) == rows[0].get("payload", 0.0)
    }
    if any(by_name.get(name) is None for name in order):
        return None
    ncol = len(by_name[order[0]])
    return all(
        by_name[a][j] > by_name[b][j] for a, b in itertools.pairwise(order) for j in range(ncol)
    )


def controller_label(name: str, among: list[str] | None = None) -> str:
    """A controller's label: a built-in's name from registry.LABELS, a plug-in by its class
    name, or by its whole spec where another of ``among`` has that class name too."""
    from ..control.registry import LABELS

    if name in LABELS:
        return LABELS[name]
    short = name.rpartition(":")[2]
    others = [c for c in dict.fromkeys(among or []) if c != name and c not in LABELS]
    return name if any(c.rpartition(":")[2] == short for c in others) else short
