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

``load_run(DIR)`` (``rerun`` and ``plot`` read through it) checks every field before it
returns: run.json is UTF-8 JSON of at most ``MAX_JSON_BYTES`` and has each field with its type
(engine and workers, where it ran, may be null or left out);
run.npz is a zip of every array above, each header checked against the bytes it holds before
it is read (at most ``MAX_ARRAY_BYTES`` in all, no pickles), with the shapes and types its
joints and columns call for; the resolved tables build a scenario (its time grid checked
against ``t`` first) whose joints, columns, unit, space, seed and instants are the run's.  An
error names the file and the field, and comes before anything is simulated.

``rerun(DIR)`` builds the scenario from the resolved tables (not from the file, which may
have changed since), runs it again and compares every array bit for bit (NaN equal to NaN:
a plug-in's missing terms).
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
import re
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from ..control.controllers import CONTROLLERS
from ..control.plugins import is_builtin
from ..errors import UserInputError
from ..loop.engines import ENGINES, choose, simulate
from ..loop.simulation import SimulationResult
from ..scenario import paths
from ..scenario.paths import printable
from ..scenario.scenarios import LENGTH_UNITS, UNITS, Scenario, scenario_from_raw
from . import store
from .batchfile import Run

_MISSING = object()

VERSION_KEYS = ("python", "tdetsm", "pin", "numpy")  # run.json's versions (versions())
ADDED = "K"  # a series saved runs gained (2026-12-16): one without it reads as all NaN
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
    "K",
    "soft",
    "hard",
    "tde_error_soft",
    "tde_error_hard",
    "saturated",
    "error",
)


def versions() -> dict:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for dist in VERSION_KEYS[1:]:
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
    rec = store.row(run, sc, result, result.wall_time)
    summary = io.StringIO()
    writer = csv.DictWriter(summary, fieldnames=list(rec), lineterminator="\r\n")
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
    # all three to temporary files first, then renamed: a failure (a full disk, a file that
    # cannot be replaced) leaves the run saved there before whole, and no temporary behind
    files = {
        "run.npz": "run.tmp.npz",
        "summary.csv": ".summary.csv.tmp",
        "run.json": ".run.json.tmp",
    }
    try:
        with paths.writing(folder / "run.npz"):
            np.savez_compressed(folder / files["run.npz"], **arrays)
        with paths.writing(folder / "summary.csv"):
            (folder / files["summary.csv"]).write_text(summary.getvalue(), newline="")
        text = json.dumps(meta, indent=1, default=_plain) + "\n"
        with paths.writing(folder / "run.json"):
            (folder / files["run.json"]).write_text(text)
        for name, tmp in files.items():
            with paths.writing(folder / name):
                (folder / tmp).replace(folder / name)
    finally:
        for tmp in files.values():
            (folder / tmp).unlink(missing_ok=True)
    return folder


def _plain(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(f"cannot save {type(x).__name__}")


MAX_JSON_BYTES = 16 * 2**20  # run.json: the resolved tables are a few kB
MAX_ARRAY_BYTES = 4 * 2**30  # run.npz, its arrays uncompressed (checked before they are read)
WORKER_KINDS = ("", "main", "threads", "processes", "dask")
OPTIONAL = ("engine", "workers")  # where it ran: null when not told (rerun picks the engine)
_JOINT_SERIES = tuple(s for s in SERIES if s not in ("t", "saturated", "error"))
# the series that are numbers throughout a finished run (the TDE terms are NaN where a law
# has none)
FINITE = ("q", "qd", "q_des", "qd_des", "qdd_des", "y", "tau_cmd", "tau", "error")


def _fail(path: Path, field: str, what: str, value=_MISSING) -> UserInputError:
    got = "" if value is _MISSING else f", got {_show(value)}"
    return UserInputError(f"{path}: {field}: {what}{got}")


def _show(value) -> str:
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _names(value) -> bool:
    return (
        isinstance(value, list)
        and len(value) > 0
        and all(isinstance(v, str) and v for v in value)
        and len(set(value)) == len(value)
    )


def _scalar(v) -> bool:
    return v is None or isinstance(v, (str, int, float))


def _params(v) -> bool:
    """A run's parameters: name -> a number, a name, or a list of them."""
    return isinstance(v, dict) and all(
        _scalar(x) or (isinstance(x, list) and all(_scalar(y) for y in x)) for x in v.values()
    )


_DOTTED = re.compile(r"[A-Za-z_][\w-]*(\.[A-Za-z_][\w-]*)+")


def _check_meta(path: Path, meta) -> dict:
    """run.json's fields, each of the type it must have; the first that is not, named."""
    if not isinstance(meta, dict):
        raise UserInputError(f"{path}: must be a JSON object, not {type(meta).__name__}")
    text = (lambda v: isinstance(v, str) and v != "", "must be non-empty text")
    table = (lambda v: isinstance(v, dict), "must be a table (a JSON object)")
    fields = {
        "scenario": text,
        "scenario_file": (
            lambda v: isinstance(v, str) and 0 < len(v) <= 4096 and "\0" not in v,
            "must be a file path (text of at most 4096 characters, no NUL)",
        ),
        "overrides": (
            lambda v: isinstance(v, dict) and all(_DOTTED.fullmatch(k) for k in v),
            "must be a table of dotted scenario keys (table.key = value)",
        ),
        "controller": (
            lambda v: isinstance(v, str) and v != "" and v == v.strip() and v.isprintable(),
            "must be a controller's name or spec (printable text, no surrounding spaces)",
        ),
        "seed": (
            lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**63,
            "must be a whole number from 0 to 2**63 - 1",
        ),
        "params": (_params, "must be a table of numbers, names or lists of them"),
        "run_id": text,
        "unit": (lambda v: isinstance(v, str) and v in UNITS, f"must be one of {', '.join(UNITS)}"),
        "space": (
            lambda v: isinstance(v, str) and v in ("joint", "cartesian"),
            "must be joint or cartesian",
        ),
        "columns": (_names, "must be a non-empty list of distinct names"),
        "joints": (_names, "must be a non-empty list of distinct names"),
        "resolved": table,
        "engine": (
            lambda v: v is None or (isinstance(v, str) and v in ENGINES),
            f"must be one of {', '.join(ENGINES)} (or null)",
        ),
        "workers": (
            lambda v: v is None or (isinstance(v, str) and v in WORKER_KINDS),
            f"must be one of {', '.join(w for w in WORKER_KINDS if w)} (or null)",
        ),
        "versions": (
            lambda v: (
                isinstance(v, dict)
                and set(v) == set(VERSION_KEYS)
                and isinstance(v["python"], str)
                and all(isinstance(x, str) or x is None for x in v.values())
            ),
            f"must be a table of the versions of {', '.join(VERSION_KEYS)} (text, or null "
            "for a package that was not installed)",
        ),
    }
    for name, (ok, what) in fields.items():
        if name in OPTIONAL and name not in meta:
            continue
        if name not in meta:
            raise _fail(path, name, "missing (every saved run has it)")
        if not ok(meta[name]):
            raise _fail(path, name, what, meta[name])
    if (meta["space"] == "cartesian") != (meta["unit"] in LENGTH_UNITS):
        raise _fail(path, "unit", f"is not a unit of {meta['space']} errors", meta["unit"])
    return meta


def _read_json(path: Path) -> dict:
    text = store.read_text(path, MAX_JSON_BYTES)
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise UserInputError(f"{path}: not valid JSON ({str(exc)[:100]})") from None
    return _check_meta(path, meta)


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """run.npz's arrays: a zip of .npy files, each header checked against the bytes it holds
    before the array is read (no allocation a damaged header asks for)."""
    import zipfile

    wanted: tuple[str, ...] = (*SERIES, "joint_names", "columns")
    arrays: dict[str, np.ndarray] = {}
    if path.exists() and not path.is_file():  # a FIFO would block, a folder is no zip
        raise UserInputError(f"{path}: not a regular file")
    try:
        with zipfile.ZipFile(path) as zf:
            members = {i.filename: i for i in zf.infolist()}
            if f"{ADDED}.npy" not in members:  # saved before K was logged: NaN, as it was
                wanted = tuple(n for n in wanted if n != ADDED)
            for name in wanted:
                if f"{name}.npy" not in members:
                    raise UserInputError(f"{path}: no array {name!r} (every saved run has it)")
            total = sum(members[f"{n}.npy"].file_size for n in wanted)
            if total > MAX_ARRAY_BYTES:
                raise UserInputError(
                    f"{path}: its arrays take {total} bytes, more than the {MAX_ARRAY_BYTES} "
                    "a saved run may have"
                )
            for name in wanted:
                info = members[f"{name}.npy"]
                with zf.open(info) as fp:
                    version = np.lib.format.read_magic(fp)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(fp)
                    elif version == (2, 0):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(fp)
                    else:
                        raise ValueError(f"npy format {version}")
                    if dtype.hasobject:
                        raise UserInputError(f"{path}: array {name!r} holds Python objects")
                    size = math.prod(shape) * dtype.itemsize
                    if size != info.file_size - fp.tell():
                        raise UserInputError(
                            f"{path}: array {name!r}: its header says {size} bytes, the file "
                            f"holds {info.file_size - fp.tell()}"
                        )
                with zf.open(info) as fp:
                    arrays[name] = np.lib.format.read_array(fp, allow_pickle=False)
    except UserInputError:
        raise
    except FileNotFoundError:
        raise UserInputError(f"{path}: no such file (a saved run has run.npz)") from None
    except (OSError, ValueError, EOFError, RuntimeError, zipfile.BadZipFile) as exc:
        raise UserInputError(
            f"{path}: not a readable .npz ({type(exc).__name__}: {str(exc)[:100]})"
        ) from None
    except Exception as exc:  # zlib.error and the like: the bytes are damaged
        raise UserInputError(f"{path}: damaged ({type(exc).__name__}: {str(exc)[:100]})") from None
    if ADDED not in arrays and "q" in arrays:
        arrays[ADDED] = np.full(arrays["q"].shape, np.nan)
    return arrays


def _check_arrays(path: Path, meta: dict, a: dict[str, np.ndarray]) -> None:
    """The arrays' shapes and types against run.json's joints and columns."""

    def fail(name: str, what: str) -> UserInputError:
        return UserInputError(f"{path}: array {name!r} {what}")

    t = a["t"]
    if t.ndim != 1 or t.dtype != np.float64 or len(t) < 1:
        raise fail("t", f"must be K float64 instants, is {t.dtype} of shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise fail("t", "must be finite and increasing")
    K, n, m = len(t), len(meta["joints"]), len(meta["columns"])
    for name in _JOINT_SERIES:
        x = a[name]
        if x.dtype.kind != "f" or x.shape != (K, n):
            raise fail(name, f"must be {K} x {n} floats, is {x.dtype} of shape {x.shape}")
    if a["saturated"].dtype != np.bool_ or a["saturated"].shape != (K, n):
        x = a["saturated"]
        raise fail("saturated", f"must be {K} x {n} booleans, is {x.dtype} of shape {x.shape}")
    if a["error"].dtype.kind != "f" or a["error"].shape != (K, m):
        x = a["error"]
        raise fail("error", f"must be {K} x {m} floats, is {x.dtype} of shape {x.shape}")
    for name in FINITE:  # a saved run finished: its state, reference and torques are numbers
        if not np.all(np.isfinite(a[name])):
            raise fail(name, "must be finite (a saved run ran to its end)")
    for name, key in (("joint_names", "joints"), ("columns", "columns")):
        x = a[name]
        if x.dtype.kind != "U" or x.ndim != 1 or x.tolist() != meta[key]:
            raise fail(name, f"must be run.json's {key} ({', '.join(meta[key])})")


def _grid_size(resolved: dict) -> int | None:
    """The number of instants the resolved tables ask for (None: not told by numbers)."""

    def number(table: str, key: str, default=None):
        v = resolved.get(table, {})
        v = v.get(key, default) if isinstance(v, dict) else None
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
        return None

    period, hold = number("control", "period"), number("startup", "hold", 0.0)
    duration = number("run", "duration")
    if period is None or hold is None or duration is None or period <= 0:
        return None
    k = (hold + duration) / period
    return int(round(k)) + 1 if math.isfinite(k) and abs(k) < 2**62 else -1


def _build(path: Path, meta: dict, t: np.ndarray) -> Scenario:
    """The scenario of run.json's resolved tables, and its checks against run.json and the
    saved instants, before anything is simulated."""
    from ..loop.simulation import control_instants

    want = _grid_size(meta["resolved"])
    if want is not None and want != len(t):  # before the build, which samples the trajectory
        raise _fail(
            path,
            "resolved",
            f"control.period, startup.hold and run.duration give {want} instants, "
            f"run.npz holds {len(t)}",
        )
    try:
        sc = scenario_from_raw(meta["scenario_file"], meta["resolved"])
    except UserInputError as exc:
        raise _fail(path, "resolved", str(exc)) from None
    except (TypeError, ValueError, KeyError, IndexError, AttributeError, ArithmeticError) as exc:
        raise _fail(
            path, "resolved", f"not a scenario ({type(exc).__name__}: {str(exc)[:100]})"
        ) from None
    except RecursionError:
        raise _fail(path, "resolved", "nested too deep to be a scenario") from None
    checks = (
        ("joints", list(sc.robot.joint_names)),
        ("columns", list(sc.output.columns)),
        ("unit", sc.unit),
        ("space", sc.output.space),
        ("seed", sc.seed),
    )
    for name, value in checks:
        if meta[name] != value:
            raise _fail(path, name, f"is not its resolved scenario's ({_show(value)})", meta[name])
    if int(round((sc.hold + sc.duration) / sc.gains.period)) + 1 != len(t) or not np.array_equal(
        control_instants(sc), t
    ):
        raise UserInputError(
            f"{path.with_name('run.npz')}: array 't' is not the time grid of run.json's "
            "resolved scenario"
        )
    return sc


def load_saved(folder: str | Path) -> tuple[dict, dict, Scenario]:
    """(run.json, the arrays of run.npz, the scenario it ran) of a saved run folder, every
    field checked: run.json's types, the arrays' presence, shapes and types against its
    joints and columns, the resolved tables built into a scenario that agrees with both."""
    folder = Path(folder)
    if not folder.is_dir():
        raise UserInputError(f"{folder}: no such folder (a saved run)")
    meta = _read_json(folder / "run.json")
    arrays = _read_npz(folder / "run.npz")
    _check_arrays(folder / "run.npz", meta, arrays)
    sc = _build(folder / "run.json", meta, arrays["t"])
    return meta, arrays, sc


def load_run(folder: str | Path) -> tuple[dict, dict]:
    """(run.json as a dict, the arrays of run.npz) of a saved run folder, checked
    (``load_saved``)."""
    meta, arrays, _ = load_saved(folder)
    return meta, arrays


def rerun(folder: str | Path) -> dict:
    """Run a saved run again; {"identical": bool, "max_difference": {array: float}}.  The
    saved run is checked whole (``load_saved``) before anything is simulated."""
    meta, arrays, sc = load_saved(folder)
    engine = meta.get("engine") or "auto"
    spec = meta["controller"]
    _check_controller(Path(folder) / "run.json", spec, sc, engine)
    if not is_builtin(spec):  # its code is about to run, as a script's would: say whose
        print(
            f"tdetsm: rerun: running the plug-in {printable(spec)} that "
            f"{printable(str(Path(folder) / 'run.json'))} names (its code runs, in a worker "
            "process)",
            file=sys.stderr,
        )
    result = simulate(sc, spec, seed=meta["seed"], engine=engine)
    diff = {}
    for name in SERIES:
        a, b = arrays[name], getattr(result, name)
        floats = a.dtype.kind == "f"
        same = a.shape == b.shape and np.array_equal(a, b, equal_nan=floats)
        diff[name] = 0.0 if same else _difference(a, b)
    return {
        "folder": str(folder),
        "identical": all(v == 0.0 for v in diff.values()),
        "max_difference": diff,
        "engine": result.engine,
        "workers": result.workers,
        "saved_with": meta["versions"],
        "now": versions(),
    }


def _check_controller(path: Path, spec: str, sc: Scenario, engine: str) -> None:
    """The saved engine able to run the saved controller on its scenario, then the
    controller found (a plug-in's form checked, none of its code run), before anything is
    simulated."""
    from ..control.plugins import check_spec, is_builtin

    try:
        choose(sc, spec in CONTROLLERS, engine)  # the compiled controllers: the paper's family
    except UserInputError as exc:
        raise _fail(path, "engine", str(exc)) from None
    if not is_builtin(spec):
        try:
            check_spec(spec)
        except UserInputError as exc:
            raise _fail(path, "controller", str(exc)) from None


def _difference(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference of two arrays (inf when their shapes or NaNs differ)."""
    if a.shape != b.shape:
        return math.inf
    d = np.abs(a.astype(float) - b.astype(float))
    d[np.isnan(a.astype(float)) & np.isnan(b.astype(float))] = 0.0
    d[np.isnan(d)] = math.inf
    return float(np.max(d)) if d.size else 0.0
