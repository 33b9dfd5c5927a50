"""Controllers in compiled code: a law exported as C (``tdetsm export``), or an FMI 2.0
co-simulation FMU from any tool.  Each becomes a controller of the plug-in protocol
(plugins.py), run over tdetsm's plant like a plug-in; neither is given the model.

    DIR, DIR/law.c    an export's folder (or its law.c): its law.c and td_law.c compiled,
                      when the spec is checked, with the system's C compiler ($CC, else cc)
                      and the core's flags (-std=c99 -O2 -ffp-contract=off), into a shared
                      library kept under the temporary folder, keyed by the sources' bytes
                      and the command; the joint count, period and precision are the law's
                      own (LAW_N, LAW_PERIOD, TD_FLOAT) and must be the scenario's
    FILE.fmu          an FMU whose inputs are named after step's arguments, one per joint,
                      ``y[1]`` .. ``y[n]`` (``y`` required; ``q_d``, ``qd_d``, ``qdd_d``,
                      ``tau_prev`` where it takes them) and whose outputs include the torques
                      ``tau[1]`` .. ``tau[n]``, all Real; run through fmpy: each period the
                      inputs set, ``doStep(t, L)``, the torques read.  Its initialization
                      sees y0 and tau0 as the inputs.

Both carry their own estimator (an exported law the one it was exported with), so the
scenario's ``[estimator]`` is not put in front of them (``estimates_itself``).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
import weakref
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import PluginSpecError
from ..scenario.paths import printable
from .protocol import STEP_INPUTS

C_SOURCES = ("law.c", "td_law.c")
C_HEADERS = ("law.h", "td_law.h", "td_config.h")
SHIM = Path(__file__).parent.parent / "export" / "c" / "shim.c"
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared")  # the core's


def kind(spec: str) -> str | None:
    """ "c" for an exported law's folder or law.c, "fmu" for an FMU, None otherwise."""
    if spec.endswith(".fmu"):
        return "fmu"
    if spec.endswith(".c") or (":" not in spec and Path(spec, "law.c").is_file()):
        return "c"
    return None


def check(spec: str) -> str:
    """``spec`` once its law is ready to run: the C compiled (``library``), the FMU's
    variables read and matched to the protocol (``fmu_ports``).  PluginSpecError naming the
    spec otherwise."""
    if kind(spec) == "c":
        library(_folder(spec))
    else:
        fmu_ports(spec)
    return spec


def fits(spec: str, sc) -> None:
    """A ScenarioError unless the law's joint count and period are the scenario's, read from
    its files (law.h, td_config.h; the FMU's description) without running any of its code."""
    from ..errors import ScenarioError

    if kind(spec) == "c":
        n, period, single = c_shape(_folder(spec))
        what = "exported"
    else:
        ports = fmu_ports(spec)
        n, period, single = ports[0], ports[5], False
        what = "the FMU is made"
    if n != sc.n:
        raise ScenarioError(
            f"{sc.file}: controller {printable(spec)}: {what} for {n} joints; the scenario has "
            f"{sc.n}"
        )
    wanted = float(np.float32(sc.gains.period)) if single else float(sc.gains.period)
    if period is not None and period != wanted:
        raise ScenarioError(
            f"{sc.file}: control.period = {sc.gains.period!r} s: controller {printable(spec)} "
            f"is {what} for a period of {period!r} s"
        )


def factory(spec: str) -> type:
    """The class a run builds its controller from: ``Class(n, period)``."""
    if kind(spec) == "c":
        folder = _folder(spec)
        lib = str(library(folder))
        shape = c_shape(folder)
        return type("ExportedLaw", (ExportedLaw,), {"SPEC": spec, "LIBRARY": lib, "SHAPE": shape})
    return type("FmuLaw", (FmuLaw,), {"SPEC": spec, "PORTS": fmu_ports(spec)})


# ---- an exported law's C ---------------------------------------------------------------


def _folder(spec: str) -> Path:
    path = Path(spec)
    folder = path.parent if spec.endswith(".c") else path
    if spec.endswith(".c") and not path.is_file():
        raise PluginSpecError(f"controller {spec!r}: no file {printable(spec)}")
    missing = [n for n in (*C_SOURCES, *C_HEADERS) if not (folder / n).is_file()]
    if missing:
        raise PluginSpecError(
            f"controller {spec!r}: {printable(str(folder))} is not an exported law (no "
            f"{', '.join(missing)}: the folder `tdetsm export` writes)"
        )
    return folder


def c_shape(folder: Path) -> tuple[int, float, bool]:
    """(LAW_N, LAW_PERIOD, whether TD_FLOAT) of an exported law, read from law.h and
    td_config.h as export writes them."""
    import re

    law_h = (folder / "law.h").read_text(encoding="utf-8", errors="replace")
    config = (folder / "td_config.h").read_text(encoding="utf-8", errors="replace")
    found = {}
    for name, text, pattern in (
        ("LAW_N", law_h, r"([0-9]+)"),
        ("LAW_PERIOD", law_h, r"([0-9.eE+-]+)f?"),
        ("TD_FLOAT", config, r"([01])"),
    ):
        m = re.search(rf"^#define {name} {pattern}\b", text, re.MULTILINE)
        if m is None:
            raise PluginSpecError(
                f"controller {printable(str(folder))}: {name}: not defined as a number (in "
                f"{'td_config.h' if name == 'TD_FLOAT' else 'law.h'}, as export writes it)"
            )
        found[name] = m.group(1)
    single = found["TD_FLOAT"] == "1"
    period = float(found["LAW_PERIOD"])
    return int(found["LAW_N"]), float(np.float32(period)) if single else period, single


def compiler() -> list[str]:
    """The system's C compiler: $CC (split as a shell would), else cc."""
    return shlex.split(os.environ.get("CC") or "cc")


@cache
def library(folder: Path) -> Path:
    """The shared library of the exported law in ``folder``, compiled if it is not already
    (its key: the sources' bytes and the command).  PluginSpecError where it cannot be."""
    cc = compiler()
    files = [folder / n for n in (*C_SOURCES, *C_HEADERS)]
    key = hashlib.sha256(" ".join([*cc, *CFLAGS]).encode())
    for f in [*files, SHIM]:
        key.update(f.name.encode() + b"\0" + f.read_bytes())
    cache_dir = Path(tempfile.gettempdir()) / f"tdetsm-laws-{os.getuid()}"
    out = cache_dir / f"{key.hexdigest()[:24]}.so"
    if out.is_file():
        return out
    cache_dir.mkdir(mode=0o700, exist_ok=True)
    tmp = cache_dir / f".{out.name}.{os.getpid()}"
    sources = [folder / n for n in C_SOURCES] + [SHIM]
    failed = compile_shared(sources, folder, tmp, CFLAGS)
    if failed:
        raise PluginSpecError(f"controller {printable(str(folder))}: {failed}")
    os.replace(tmp, out)
    return out


def compile_shared(sources: list[Path], include: Path, out: Path, flags) -> str | None:
    """Compile ``sources`` (with ``include`` on the header path) into the shared library
    ``out`` with the system's compiler and ``flags``; None, or what went wrong in one line
    (the compiler's first error).  Exported laws here and the FMU's binary (export/fmu.py)."""
    cc = compiler()
    command = [*cc, *flags, "-I", str(include), "-o", str(out), *map(str, sources), "-lm"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        reason = getattr(exc, "strerror", None) or exc
        return f"cannot run the C compiler {printable(cc[0])} ($CC or cc): {reason}"
    if done.returncode != 0:
        out.unlink(missing_ok=True)
        first = next((ln for ln in done.stderr.splitlines() if "error" in ln), done.stderr)
        return f"does not compile: {printable(first.strip())}"
    return None


class ExportedLaw:
    """An exported law's shared library as a controller (module docstring)."""

    SPEC = ""
    LIBRARY = ""
    SHAPE: tuple = ()  # c_shape: (LAW_N, LAW_PERIOD, TD_FLOAT), checked by fits() before
    estimates_itself = True

    def __init__(self, n: int, period: float):
        lib = ctypes.CDLL(self.LIBRARY)
        lib.td_shim_size.restype = ctypes.c_size_t
        self.dtype = np.float32 if self.SHAPE[2] else np.float64
        self.n, self._lib = n, lib
        self._state = ctypes.create_string_buffer(lib.td_shim_size())
        self._in = np.zeros((5, n), dtype=self.dtype)
        self._tau = np.zeros(n, dtype=self.dtype)
        self._p = [ctypes.c_void_p(row.ctypes.data) for row in self._in]
        self._tau_p = ctypes.c_void_p(self._tau.ctypes.data)

    def reset(self, y0, tau0=None):
        self._in[0] = y0
        self._in[4] = 0.0 if tau0 is None else tau0
        self._lib.law_init(self._state)
        self._lib.law_reset(self._state, self._p[0], self._p[4])

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        inputs = self._in
        inputs[0], inputs[1], inputs[2], inputs[3] = y, q_d, qd_d, qdd_d
        if tau_prev is not None:
            inputs[4] = tau_prev
        p = self._p
        self._lib.law_step(
            self._state, p[0], p[1], p[2], p[3], None if tau_prev is None else p[4], self._tau_p
        )
        return self._tau.astype(np.float64)


# ---- an FMU ----------------------------------------------------------------------------


def _fmpy():
    try:
        import fmpy
    except ImportError:
        raise PluginSpecError(
            "an FMU controller needs fmpy: pip install 'tdetsm[fmi]' (or pip install fmpy)"
        ) from None
    return fmpy


@cache
def fmu_ports(spec: str) -> tuple:
    """(n, {input name: value references per joint}, torque value references, GUID, model
    identifier, its DefaultExperiment's stepSize or None) of an FMU, its variables matched
    to the protocol (module docstring)."""
    path = Path(spec)
    if not path.is_file():
        raise PluginSpecError(f"controller {spec!r}: no file {printable(spec)}")
    fmpy = _fmpy()
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:
        raise PluginSpecError(
            f"controller {spec!r}: not an FMU whose model description reads: {exc}"
        ) from None
    if md.coSimulation is None:
        raise PluginSpecError(
            f"controller {spec!r}: not a co-simulation FMU (FMI {md.fmiVersion}): tdetsm "
            "steps a controller FMU with doStep"
        )
    if md.fmiVersion != "2.0":
        raise PluginSpecError(f"controller {spec!r}: FMI {md.fmiVersion}: FMI 2.0 is taken")
    found: dict[str, dict[int, int]] = {}
    for v in md.modelVariables:
        if v.causality not in ("input", "output"):
            continue
        name, index = _indexed(v.name)
        allowed = STEP_INPUTS if v.causality == "input" else ("tau",)
        if v.causality == "output" and name != "tau":
            continue  # other outputs (logged terms of its own) are not read
        if name not in allowed or index is None or v.type != "Real":
            raise PluginSpecError(
                f"controller {spec!r}: {v.causality} {printable(v.name)}: a controller FMU's "
                f"inputs are Real NAME[j], NAME one of {', '.join(STEP_INPUTS)}, j = 1..n, "
                "and its outputs tau[1] .. tau[n]"
            )
        found.setdefault(name, {})[index] = int(v.valueReference)
    if "tau" not in found or "y" not in found:
        need = "outputs tau[1] .. tau[n]" if "tau" not in found else "inputs y[1] .. y[n]"
        raise PluginSpecError(f"controller {spec!r}: no {need}")
    n = len(found["tau"])
    for name, per_joint in found.items():
        if sorted(per_joint) != list(range(1, n + 1)):
            raise PluginSpecError(
                f"controller {spec!r}: {name}[j] for j = {sorted(per_joint)}: expected "
                f"j = 1 .. {n}, one for each of the {n} torques"
            )
    refs = {name: [found[name][j] for j in range(1, n + 1)] for name in found}
    tau = refs.pop("tau")
    step = md.defaultExperiment.stepSize if md.defaultExperiment else None
    period = None if step is None else float(step)
    return n, refs, tau, md.guid, md.coSimulation.modelIdentifier, period


def _indexed(name: str) -> tuple[str, int | None]:
    base, bracket, rest = name.partition("[")
    if not bracket or not rest.endswith("]") or not rest[:-1].isdigit():
        return name, None
    return base, int(rest[:-1])


class FmuLaw:
    """An FMU as a controller (module docstring), stepped through fmpy's FMU2Slave."""

    SPEC = ""
    PORTS: tuple = ()
    estimates_itself = True

    def __init__(self, n: int, period: float):
        fmpy = _fmpy()
        from fmpy.fmi2 import FMU2Slave

        _, self._refs, self._tau_refs, guid, identifier, _ = self.PORTS  # fits() checked n
        self.n, self.period = n, float(period)
        self._dir = fmpy.extract(self.SPEC)
        self._fmu = FMU2Slave(
            guid=guid, unzipDirectory=self._dir, modelIdentifier=identifier, instanceName="law"
        )
        self._fmu.instantiate()
        weakref.finalize(self, _close, self._fmu, self._dir)
        self._k, self._initialized = 0, False

    def _set(self, name: str, values) -> None:
        if name in self._refs and values is not None:
            self._fmu.setReal(self._refs[name], [float(x) for x in values])

    def reset(self, y0, tau0=None):
        fmu = self._fmu
        if self._initialized:
            fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        self._set("y", y0)
        self._set("tau_prev", np.zeros(self.n) if tau0 is None else tau0)
        fmu.exitInitializationMode()
        self._initialized, self._k = True, 0

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        for name, values in zip(STEP_INPUTS, (y, q_d, qd_d, qdd_d, tau_prev), strict=True):
            self._set(name, values)
        self._fmu.doStep(
            currentCommunicationPoint=self._k * self.period, communicationStepSize=self.period
        )
        self._k += 1
        return np.array(self._fmu.getReal(self._tau_refs), dtype=np.float64)


def _close(fmu, folder: str) -> None:
    for end in (fmu.terminate, fmu.freeInstance):
        with contextlib.suppress(Exception):  # one that fails to close goes with the process
            end()
    shutil.rmtree(folder, ignore_errors=True)
