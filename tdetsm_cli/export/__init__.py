"""Export a law of the compiled family as dependency-free C99, for a computer, an Arm
Cortex-M microcontroller (run under emulation) or an FMI 2.0 co-simulation FMU.

The law's code is not generated: td_law.h and td_law.c are copied from the package
(core/law/), the very files the simulator's core compiles and runs for hsia, jin, smc, tsm
and tsm-lpf.  What is generated is the configuration (joint count, precision), the gains and
period of the scenario as constants, the API around them (csource.py), the build, and golden
vectors from a run for replaying the law open loop (golden.py).

    export_law(sc, "tsm", "DIR", target="c99") -> Exported

``tdetsm export`` is the CLI of it; docs/export.md the user's guide.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import UserInputError
from ..scenario.paths import printable
from .targets import TARGETS

if TYPE_CHECKING:
    from ..scenario.scenarios import Scenario

PACKAGE_C = Path(__file__).parent / "c"
LAW_SOURCES = Path(__file__).parent.parent / "core" / "law"
COPIED = ("td_law.h", "td_law.c")  # the law, as the simulator compiles it


@dataclass(frozen=True)
class Exported:
    """What an export wrote: its folder, target, law, precision, files and golden vectors."""

    folder: Path
    target: str
    controller: str
    precision: str
    n: int
    period: float
    files: tuple[str, ...]
    samples: int
    source: str  # where the golden vectors come from: "a run of SCENARIO" or a saved run


def exportable() -> tuple[str, ...]:
    """The laws an export takes: the compiled family (controllers.py)."""
    from ..control.controllers import CONTROLLERS

    return tuple(CONTROLLERS)


def check_exportable(spec: str) -> str:
    """``spec`` if it can be exported, else a UserInputError naming it and what can."""
    from ..control import registry
    from ..control.plugins import is_builtin

    names = ", ".join(exportable())
    if spec in exportable():
        return spec
    if is_builtin(spec):
        why = (
            "it is model-based (it runs a nominal model of the arm, which is no part of a "
            "model-free law's code)"
            if registry.family(spec) == "model-based"
            else "it runs in Python, not in the compiled core"
        )
        raise UserInputError(f"--controller: {spec} cannot be exported: {why}; one of {names}")
    raise UserInputError(
        f"--controller: {printable(spec)} cannot be exported: only the compiled family can "
        f"be written as C (a plug-in's code is its own); one of {names}"
    )


def check_folder(folder: str | Path, force: bool) -> Path:
    """The output folder, if it may be written: new, empty, or (with ``force``) replaced."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise UserInputError(f"-o: {printable(str(path))}: exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise UserInputError(
            f"-o: {printable(str(path))}: exists and is not empty: give a new or empty folder, "
            "or --force to replace what it holds"
        )
    return path


def export_law(
    sc: Scenario | None,
    controller: str | None,
    folder: str | Path,
    *,
    target: str = "c99",
    precision: str = "double",
    run: str | Path | None = None,
    force: bool = False,
) -> Exported:
    """Export ``controller`` of the compiled family at scenario ``sc``'s gains and period to
    ``folder`` for ``target`` (targets.py), in ``precision`` ("double" or "float"), with
    golden vectors from the saved run folder ``run`` or from a run of ``sc`` made here.
    With ``run``, ``sc`` and ``controller`` may be None: the run's own.  Every file is made
    before any is written; the folder is written whole or not at all (``force`` replaces what
    it held)."""
    if run is not None:
        from ..results.saved import load_saved

        meta, _, run_sc = load_saved(run)
        sc = run_sc if sc is None else sc
        controller = meta["controller"] if controller is None else controller
    if sc is None or controller is None:
        raise TypeError("export: a scenario and a controller, or a saved run")
    if target not in TARGETS:
        raise UserInputError(f"--target: {target!r}: one of {', '.join(TARGETS)}")
    from . import csource, golden

    if precision not in csource.PRECISIONS:
        raise UserInputError(f"precision {precision!r}: one of {', '.join(csource.PRECISIONS)}")
    check_exportable(controller)
    out = check_folder(folder, force)
    fields = _fields(sc, controller)
    why = golden.float_unbounded(fields) if precision == "float" else None
    if why:
        raise UserInputError(f"--float: {why}; export it in double")
    if target == "fmu":
        from . import fmu

        fmu.platform_folder()  # a computer it can build the binary for, before the run
    records, source = _records(sc, controller, run)
    files = law_files(sc, controller, fields, precision, TARGETS[target].name)
    tol_d, tol_f = golden.tolerances(fields, records["y"], records["tau"])
    files["golden.bin"] = golden.encode(records, tol_d, tol_f)
    if target == "fmu":
        files = fmu.package(files, sc, controller, header_lines(sc, controller, precision))
    files["law.json"] = _manifest(sc, controller, target, precision, fields, records, source, files)
    _write_folder(out, files)
    return Exported(
        folder=out,
        target=target,
        controller=controller,
        precision=precision,
        n=sc.n,
        period=float(sc.gains.period),
        files=tuple(sorted(files)),
        samples=len(records["y"]),
        source=source,
    )


def _fields(sc, controller: str) -> dict:
    from ..loop.engines import family_gains
    from ..plant import compiled

    return compiled.law_fields(family_gains(sc, controller))


def header_lines(sc, controller: str, precision: str) -> list[str]:
    """The lines that open every generated file: what it is and where it comes from."""
    from .. import __version__
    from ..control.controllers import CONTROLLERS

    return [
        f"Generated by tdetsm {__version__} export: {controller},",
        f"{CONTROLLERS[controller]},",
        f"at the gains and period of scenario {sc.name} ({sc.n} joints, L = {sc.gains.period!r}"
        f" s), in {precision}.",
        "Edit the scenario and export again rather than this file.",
    ]


def law_files(sc, controller: str, fields: dict, precision: str, target: str) -> dict:
    """name -> bytes of the C an export writes for ``target``: the law, its API, its test."""
    from . import csource

    lines = header_lines(sc, controller, precision)
    c_head = "/* " + "\n   ".join(lines) + " */"
    make_head = "\n".join("# " + line for line in lines)
    files = {name: (LAW_SOURCES / name).read_bytes() for name in COPIED}
    files["td_config.h"] = csource.config_h(sc.n, precision).encode()
    files["law.h"] = csource.law_h(c_head, sc.n, float(sc.gains.period), precision).encode()
    files["law.c"] = csource.law_c(c_head, fields, precision).encode()
    files["test_law.c"] = (PACKAGE_C / "test_law.c").read_bytes()
    spec = TARGETS[target]
    for name in spec.files:
        files[name] = (PACKAGE_C / name).read_bytes()
    files["Makefile"] = csource.makefile(make_head, spec).encode()
    return files


def _records(sc, controller: str, run) -> tuple[dict, str]:
    """The golden vectors' fields (golden.FIELDS -> (K, n)) and where they come from."""
    import numpy as np

    from ..loop.engines import family_gains
    from ..plant import compiled

    if run is None:
        from ..loop.engines import simulate

        res = simulate(sc, controller)
        a = {k: getattr(res, k) for k in ("y", "q_des", "qd_des", "qdd_des", "tau", "tau_cmd")}
        source = f"a run of scenario {sc.name} made by the export"
        what = "the run"
    else:
        from ..results.saved import load_saved

        meta, a, _ = load_saved(run)
        if meta["controller"] != controller:
            raise UserInputError(
                f"--from: {printable(str(run))}: a run of controller {meta['controller']!r}, "
                f"not {controller!r}"
            )
        source = f"the saved run {run}"
        what = f"--from: {printable(str(run))}"
    tau_applied = np.asarray(a["tau"], dtype=float)
    tau, _, _ = compiled.controller_steps(
        family_gains(sc, controller), a["y"], a["q_des"], a["qd_des"], a["qdd_des"], tau_applied
    )
    if not np.array_equal(tau, a["tau_cmd"]):  # the law replayed is not the run's law
        raise UserInputError(
            f"{what}: the law at these gains does not give the run's torques (a run of other "
            "gains, or of another version of tdetsm): export from the run's own scenario"
        )
    n = tau.shape[1]
    tau_prev = np.vstack([np.zeros((1, n)), tau_applied[:-1]])  # tau0 first: a cold start
    return {
        "y": a["y"],
        "q_d": a["q_des"],
        "qd_d": a["qd_des"],
        "qdd_d": a["qdd_des"],
        "tau_prev": tau_prev,
        "tau": tau,
    }, source


def _manifest(sc, controller, target, precision, fields, records, source, files) -> bytes:
    import numpy as np

    from .. import __version__

    plain = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in fields.items()}
    doc = {
        "tdetsm": __version__,
        "controller": controller,
        "scenario": sc.name,
        "target": target,
        "precision": precision,
        "n": sc.n,
        "period": float(sc.gains.period),
        "joints": list(sc.robot.joint_names),
        "law": plain,
        "golden": {"file": "golden.bin", "samples": len(records["y"]), "source": source},
        "sha256": {k: hashlib.sha256(v).hexdigest() for k, v in sorted(files.items())},
    }
    return (json.dumps(doc, indent=2) + "\n").encode()


def _write_folder(out: Path, files: dict) -> None:
    """Write ``files`` as the folder ``out``, whole: into a new folder beside it, then moved
    in place (the old one, if any, moved aside first and removed after)."""
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=parent))
            os.replace(out, old / "was")
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise UserInputError(f"-o: {printable(str(out))}: cannot write: {exc.strerror}") from None
