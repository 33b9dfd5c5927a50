"""Saved runs: a folder per run that numpy, pandas and a rerun read without tdetsm's help.

    DIR/run.npz       the time series, SI units, one array each (np.load(DIR/"run.npz")):
                      t (K,); q, qd, q_des, qd_des, qdd_des, y, tau_cmd, tau, n_hat, injection,
                      correction, s, soft, hard, tde_error_soft, tde_error_hard (K, n);
                      saturated (K, n) bool; error (K, m), the report's error (rad or m);
                      joint_names (n,) and columns (m,) as strings
    DIR/summary.csv   one row: the batch results columns (``store.py``)
    DIR/run.json      how to run it again: the scenario file and overrides, the fully
                      resolved scenario tables, controller, seed, and the versions of tdetsm,
                      Pinocchio, NumPy and Python, and the engine and the kind of worker
                      that ran it (``engines.py``)

``rerun(DIR)`` builds the scenario from the resolved tables (not from the file, which may
have changed since), runs it again and compares every array bit for bit.
"""

from __future__ import annotations

import csv
import json
import platform
from importlib import metadata
from pathlib import Path

import numpy as np

from . import store
from .batchfile import Run
from .errors import UserInputError
from .scenarios import Scenario, scenario_from_raw
from .simulation import SimulationResult, simulate

SERIES = (
    "t",
    "q",
    "qd",
    "q_des",
    "qd_des",
    "qdd_des",
    "y",
    "tau_cmd",
    "tau",
    "n_hat",
    "injection",
    "correction",
    "s",
    "soft",
    "hard",
    "tde_error_soft",
    "tde_error_hard",
    "saturated",
    "error",
)


def versions() -> dict:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for dist in ("tdetsm", "pin", "numpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def save_run(folder: str | Path, sc: Scenario, result: SimulationResult, run: Run) -> Path:
    """Write a run's folder (module docstring); returns it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    arrays = {name: getattr(result, name) for name in SERIES}
    arrays["joint_names"] = np.array(result.joint_names)
    arrays["columns"] = np.array(result.columns)
    tmp = folder / "run.tmp.npz"
    np.savez_compressed(tmp, **arrays)
    tmp.replace(folder / "run.npz")
    rec = store.row(run, sc, result, result.wall_time)
    with open(folder / "summary.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rec))
        writer.writeheader()
        writer.writerow(rec)
    meta = {
        "scenario": run.scenario,
        "scenario_file": run.path,
        "overrides": run.overrides,
        "controller": run.controller,
        "seed": run.seed,
        "params": run.params,
        "run_id": run.run_id,
        "unit": sc.unit,
        "space": sc.output.space,
        "columns": list(sc.output.columns),
        "joints": list(sc.robot.joint_names),
        "resolved": sc.raw,
        "engine": result.engine,
        "workers": result.workers,
        "versions": versions(),
    }
    (folder / "run.json").write_text(json.dumps(meta, indent=1, default=_plain) + "\n")
    return folder


def _plain(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"cannot save {type(x).__name__}")


def load_run(folder: str | Path) -> tuple[dict, dict]:
    """(run.json as a dict, the arrays of run.npz) of a saved run folder."""
    folder = Path(folder)
    try:
        meta = json.loads((folder / "run.json").read_text())
        with np.load(folder / "run.npz") as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{folder}: not a saved run (run.json and run.npz): {exc}") from None
    return meta, arrays


def rerun(folder: str | Path) -> dict:
    """Run a saved run again; {"identical": bool, "max_difference": {array: float}}."""
    meta, arrays = load_run(folder)
    sc = scenario_from_raw(meta["scenario_file"], meta["resolved"])
    result = simulate(
        sc, meta["controller"], seed=meta["seed"], engine=meta.get("engine") or "auto"
    )
    diff = {}
    for name in SERIES:
        a, b = arrays[name], getattr(result, name)
        diff[name] = (
            0.0
            if np.array_equal(a, b)
            else float(np.max(np.abs(a.astype(float) - b.astype(float))))
        )
    return {
        "folder": str(folder),
        "identical": all(v == 0.0 for v in diff.values()),
        "max_difference": diff,
        "engine": result.engine,
        "workers": result.workers,
        "saved_with": meta["versions"],
        "now": versions(),
    }
