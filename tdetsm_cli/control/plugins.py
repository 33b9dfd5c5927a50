"""Controllers from outside the package: the plug-in protocol, and finding one by its spec.

A controller is any class (or factory) built from keyword arguments and returning an object
with two methods:

    class MyLaw:
        def __init__(self, n, period, k_p, k_d, my_gain=1.0): ...
        def reset(self, y0, tau0): ...              # before the first sample
        def step(self, y, q_d, qd_d, qdd_d, tau_prev):  # once per control period L
            return tau                               # (n,) joint torques, N m

It is handed only what a model-free law may use: the measured joint positions y (rad), the
reference q_d, qd_d, qdd_d at this instant, the torque actually applied over the last period
(after saturation; tau0 at the first sample) and, at construction, the joint count n and the
period L (s).  It never sees the model, the plant or its state.

Construction: each parameter of ``__init__`` is filled by name from the scenario's
``[control.options]`` table, else from ``[control]``'s validated gains (``m_bar``, ``k_p``,
``k_d``, ``beta``, ``gamma``, as (n,) arrays, and ``lpf_cutoff``), else from ``n`` and
``period``; a parameter with a default may stay unfilled.  A key of ``[control.options]``
that the law does not take, or a parameter without a default that nothing fills, is an error
naming it.  Lists of numbers arrive as float arrays.

Estimates: a ``step`` with a parameter ``estimate`` is also handed, each period, the
scenario's estimate of the joints' motion from y (``[estimator]``, control/estimators/):
``estimate = (v, a)``, (n,) arrays of the velocity at this sample, rad/s, and the acceleration
over the last period, qdd_{t-L}, rad/s^2 (by default the backward differences of eq. (14)).
A plug-in without that parameter is called as before; with another estimator than
``difference`` it is refused, since it would not use it.

Attributes ``n_hat``, ``injection``, ``correction`` and ``s`` (the TDE terms of Figs. 3-4)
and ``K`` (an adaptive switching gain) are logged, each one that the law has as n numbers
after every ``step``; a term it lacks at any step, or has at another length, is NaN
throughout.

Specs (``--controller``, ``control.controllers``, a batch file's ``controllers``):

    tsm, hsia, ...          the built-in family (controllers.py)
    NAME                    registered by an installed package under the entry-point group
                            ``tdetsm.controllers`` (``NAME = "package.module:Class"``)
    DIR, DIR/law.c          a law exported as C (``tdetsm export``), compiled with the
                            system's C compiler when it is named (control/foreign.py)
    path/to/law.fmu         an FMI 2.0 co-simulation FMU of a controller (control/foreign.py)
    path/to/file.py:Class   a class in a Python file (the path as given, from the working folder;
                            its folder goes on sys.path, so it imports the modules beside it)
    package.module:Class    a class in an importable module

What trusting a plug-in means.  Running a scenario, a batch file or a saved run that names a
plug-in runs the plug-in's code, as running a script would.  tdetsm runs it only where a run
needs it, and only in worker processes (sandbox.py): the command's own process checks a
spec's form without importing it (``check_spec``: the file is there and defines a class of
that name), and commands that only read (view, plot, summarize, ``batch --dry-run``, list)
never import it.  A spec must name a class, checked before anything of it is called.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.machinery
import importlib.util
import inspect
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PluginError, PluginSpecError, ScenarioError
from . import foreign
from .sandbox import describe

ENTRY_POINT_GROUP = "tdetsm.controllers"
# logged where a controller has them (the C++ driver, Loop.drive, reads this tuple): the TDE
# terms of Figs. 3-4, and K, an adaptive law's switching gain K(t) (asmc)
TERMS = ("n_hat", "injection", "correction", "s", "K")


@dataclass(frozen=True)
class Plugin:
    """A resolved plug-in: its spec as given and the factory (class) it names."""

    spec: str
    factory: Callable


@cache
def entry_points() -> dict[str, str]:
    """Installed plug-ins: name -> "module:Class", from the ``tdetsm.controllers`` group."""
    from importlib.metadata import entry_points as eps

    return {ep.name: ep.value for ep in eps(group=ENTRY_POINT_GROUP)}


def available() -> dict[str, str]:
    """Every controller name the CLI takes without a path: built-ins, then installed plug-ins."""
    from . import registry

    out = {name: registry.summary(name) for name in registry.names()}
    for name, value in sorted(entry_points().items()):
        out.setdefault(name, f"plug-in {value} (entry point {ENTRY_POINT_GROUP})")
    return out


def is_builtin(spec: str) -> bool:
    """A controller tdetsm ships (registry.py): the paper's family or a law after it."""
    return spec in _builtin_names()


def _builtin_names() -> tuple[str, ...]:
    from .registry import names

    return names()


def _form(spec: str) -> tuple[str, str]:
    """(where, Class) of a spec's target, its form checked; PluginError naming the spec."""
    target = entry_points().get(spec, spec)
    if not spec.isprintable():  # it labels the run's row in every table
        raise PluginSpecError(
            f"controller {spec!r}: must be printable text (no control characters)"
        )
    if ":" not in target:
        raise PluginSpecError(
            f"unknown controller {spec!r}: one of {', '.join(_builtin_names())}, an "
            f"installed plug-in ({', '.join(entry_points()) or 'none installed'}), "
            "or a plug-in of your own: path/to/file.py:Class or package.module:Class"
        )
    where, _, attr = target.rpartition(":")
    if not where or not attr.isidentifier() or (":" in where and not where.endswith(".py")):
        raise PluginSpecError(
            f"controller {spec!r}: expected FILE.py:Class or module:Class "
            "(one class name after the last colon)"
        )
    return where, attr


def _is_file(where: str) -> bool:
    return where.endswith(".py") or "/" in where


def check_spec(spec: str) -> str:
    """``spec`` if it names a built-in, or a class that its file defines, found without
    running any of the plug-in's code: the file read and parsed (``ast``), a module's file
    found on sys.path without importing it.  PluginError naming the spec otherwise.

    What cannot be seen this way (a class made at run time, a module that is not a Python
    file) is let through; the worker checks it is a class before calling it."""
    if is_builtin(spec):
        return spec
    if foreign.kind(spec):
        return foreign.check(spec)
    where, attr = _form(spec)
    if _is_file(where):
        path = Path(where)
        if not path.is_file():
            raise PluginSpecError(f"controller {spec!r}: no file {where}")
    else:
        found = _module_file(where)
        if found is None:
            raise PluginSpecError(f"controller {spec!r}: cannot find module {where} on sys.path")
        path = found
    if path.suffix != ".py":
        return spec
    try:
        tree = ast.parse(path.read_bytes(), filename=str(path))
    except (SyntaxError, ValueError, OSError) as exc:
        raise PluginSpecError(
            f"controller {spec!r}: {where} is not Python that parses: {describe(exc)}"
        ) from None
    classes, functions, other = set(), set(), set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            classes.add(node.name)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            functions.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.Import, ast.ImportFrom)):
            other.update(_bound(node))
        elif not isinstance(node, (ast.Expr, ast.Pass)):
            other.add(attr)  # an if, a try, a loop: what it binds is not seen here
    if attr in classes or attr in other:
        return spec
    if attr in functions:
        raise PluginSpecError(f"controller {spec!r}: {attr} in {where} is a function, not a class")
    shown = ", ".join(sorted(c for c in classes if not c.startswith("_"))) or "no classes"
    raise PluginSpecError(f"controller {spec!r}: no {attr} in {where} (it defines: {shown})")


def _bound(node) -> set[str]:
    """The top-level names an assignment or import binds."""
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return {(a.asname or a.name).split(".")[0] for a in node.names}
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    return {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}


def _module_file(dotted: str) -> Path | None:
    """The file of module ``dotted``, found on sys.path the way import would find it, without
    running any package's ``__init__`` (None: not found, or not a file)."""
    path: list[str] | None = None
    spec = None
    for part in dotted.split("."):
        if not part.isidentifier():
            return None
        spec = importlib.machinery.PathFinder.find_spec(part, path)
        if spec is None:
            return None
        path = list(spec.submodule_search_locations or [])
    if spec is None or not spec.origin or spec.origin in ("built-in", "frozen"):
        return Path(dotted) if spec is not None else None  # not a file: left to the worker
    return Path(spec.origin)


def resolve(spec: str) -> Plugin:
    """The plug-in a spec names (not a built-in); PluginError naming the spec otherwise.  A
    relative FILE.py is the working folder's: the folder is part of what is remembered."""
    return _resolve(spec, str(Path.cwd()))


@cache
def _resolve(spec: str, folder: str) -> Plugin:
    if foreign.kind(spec):
        return Plugin(spec, foreign.factory(spec))
    where, attr = _form(spec)
    module = _load_file(spec, where) if _is_file(where) else _import(spec, where)
    factory = getattr(module, attr, None)
    if factory is None:
        classes = sorted(
            k
            for k, v in vars(module).items()
            if inspect.isclass(v)
            and not k.startswith("_")
            and getattr(v, "__module__", None) == module.__name__
        )
        raise PluginSpecError(
            f"controller {spec!r}: no {attr} in {where} "
            f"(it defines: {', '.join(classes) or 'no classes'})"
        )
    if not inspect.isclass(factory):  # checked before anything of it is called
        raise PluginSpecError(
            f"controller {spec!r}: {attr} is a {type(factory).__name__}, not a class"
        )
    check_protocol(factory, repr(spec), attr)
    return Plugin(spec, factory)


def check_protocol(obj, spec: str, what: str):
    """``obj`` if it (a controller or its class) has callable ``reset`` and ``step``, else a
    PluginError naming ``spec`` and ``what`` does not meet the protocol."""
    try:
        missing = [m for m in ("reset", "step") if not callable(getattr(obj, m, None))]
    except Exception as exc:
        raise PluginSpecError(
            f"controller {spec}: {what} cannot be inspected: {describe(exc)}"
        ) from None
    if missing:
        raise PluginSpecError(
            f"controller {spec}: {what} does not meet the controller protocol: "
            f"no method {' or '.join(missing)} (see tdetsm_cli.control.plugins)"
        )
    return obj


def _load_file(spec: str, where: str):
    path = Path(where)
    if not path.is_file():
        raise PluginSpecError(f"controller {spec!r}: no file {where}")
    resolved = path.resolve()
    name = f"tdetsm_plugin_{resolved.stem}_{hashlib.sha1(str(resolved).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    found = importlib.util.spec_from_file_location(name, resolved)
    if found is None or found.loader is None:
        raise PluginSpecError(f"controller {spec!r}: {where} is not a Python file")
    module = importlib.util.module_from_spec(found)
    sys.modules[name] = module  # dataclasses and pickling look the module up by name
    folder = str(resolved.parent)  # its own modules beside it import, as a script's would
    if folder not in sys.path:
        sys.path.insert(0, folder)
    try:
        found.loader.exec_module(module)
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
        del sys.modules[name]
        raise PluginError(f"controller {spec!r}: {where} failed to load: {describe(exc)}") from None
    return module


def _import(spec: str, where: str):
    try:
        return importlib.import_module(where)
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
        raise PluginError(f"controller {spec!r}: cannot import {where}: {describe(exc)}") from None


def signature(factory) -> dict:
    """What a plug-in's constructor takes: (name, kind, has a default) per parameter, and
    whether it takes any keyword.  Pickled by the worker that imports it (sandbox.py)."""
    try:
        params: Mapping[str, inspect.Parameter] = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        params = {}
    return {
        "params": [(k, p.kind.name, p.default is not p.empty) for k, p in params.items()],
        "takes_any": any(p.kind is p.VAR_KEYWORD for p in params.values()),
    }


def info(spec: str) -> dict:
    """A plug-in's ``signature`` and its ``TUNABLE`` declaration, asked of a worker process
    (its code runs there, never here), once per spec and working folder.  PluginError
    naming the spec where it fails to load."""
    return _info(spec, str(Path.cwd()))


@cache
def _info(spec: str, folder: str) -> dict:
    from . import sandbox

    check_spec(spec)
    try:
        status, value = sandbox.call(("inspect", (spec, folder)))
    except sandbox.WorkerDied as exc:
        raise PluginError(f"controller {spec!r}: failed to load: {exc}") from None
    if status != "ok":
        if isinstance(value, (PluginError, PluginSpecError)):
            raise value
        raise PluginError(f"controller {spec!r}: failed to load: {sandbox.describe(value)}")
    return value


def arguments(spec: str, taken: dict, sc) -> dict:
    """The keyword arguments a plug-in is built with on a scenario (module docstring), from
    what it takes (``signature``); ScenarioError naming control.options.KEY otherwise."""
    if foreign.kind(spec):
        foreign.fits(spec, sc)
    gains = sc.gains
    offered = {
        "n": sc.n,
        "period": gains.period,
        "m_bar": gains.m_bar,
        "k_p": gains.k_p,
        "k_d": gains.k_d,
        "beta": gains.beta,
        "gamma": gains.gamma,
        "lpf_cutoff": gains.lpf_cutoff,
    }
    options = {k: _option(v) for k, v in sc.options.items()}
    takes_any = taken["takes_any"]
    named = [
        k for k, kind, _ in taken["params"] if kind in ("POSITIONAL_OR_KEYWORD", "KEYWORD_ONLY")
    ]
    has_default = {k: d for k, _, d in taken["params"]}
    for key in options:
        if key not in named and not takes_any:
            raise ScenarioError(
                f"{sc.path}: control.options.{key}: not an option of controller "
                f"{spec!r} (it takes: {', '.join(named) or 'nothing'})"
            )
    kwargs = dict(options) if takes_any else {}
    for key in named:
        if key in options:
            kwargs[key] = options[key]
        elif key in offered and offered[key] is not None:
            kwargs[key] = offered[key]
        elif not has_default[key]:
            raise ScenarioError(
                f"{sc.path}: control.options.{key}: missing: controller {spec!r} needs it"
            )
    return kwargs


def build(plugin: Plugin, sc) -> Any:
    """The plug-in's controller for a scenario: parameters filled by name (module docstring).
    Called where the plug-in runs (a worker process, or the caller's own object's process)."""
    kwargs = arguments(plugin.spec, signature(plugin.factory), sc)
    try:
        ctrl = plugin.factory(**kwargs)
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
        raise PluginError(
            f"controller {plugin.spec!r}: building it failed: {describe(exc)}"
        ) from None
    return with_estimate(check_protocol(ctrl, repr(plugin.spec), "the object it builds"), sc)


def takes_estimate(ctrl) -> bool:
    """Whether a controller's ``step`` has a parameter ``estimate`` (module docstring)."""
    try:
        return "estimate" in inspect.signature(ctrl.step).parameters
    except (TypeError, ValueError):  # a builtin or an odd callable: the plain protocol
        return False


def with_estimate(ctrl, sc) -> Any:
    """``ctrl`` handed the scenario's estimate each period where its step takes one; as it is
    otherwise, or refused where the scenario asks for another estimator than ``difference``."""
    from ..errors import ScenarioError
    from .estimators import Maker

    if takes_estimate(ctrl):
        return Estimated(ctrl, Maker.of(sc))
    if getattr(ctrl, "estimates_itself", False):  # an exported law, an FMU: inside its code
        return ctrl
    if not sc.estimator.is_difference:
        raise ScenarioError(
            f"{sc.file}: estimator.kind = {sc.estimator.kind!r}: the controller's "
            "step takes no estimate (add a parameter estimate=None to use it: "
            "docs/plugins.md)"
        )
    return ctrl


class Estimated:
    """A controller whose step takes ``estimate``, with the estimator in front of it: the
    protocol's object, its logged terms read through from the controller."""

    def __init__(self, ctrl, maker):
        self._ctrl, self._maker = ctrl, maker

    def __getattr__(self, name: str):
        return getattr(self._ctrl, name)

    def reset(self, y0, tau0=None):
        self._estimator = self._maker(np.asarray(y0, dtype=float).tolist())
        n = self._maker.n
        self._tau0 = [0.0] * n if tau0 is None else np.asarray(tau0, dtype=float).tolist()
        return self._ctrl.reset(y0, tau0)

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        tp = self._tau0 if tau_prev is None else np.asarray(tau_prev, dtype=float).tolist()
        v, a = self._estimator.update(np.asarray(y, dtype=float).tolist(), tp)
        estimate = (np.array(v), np.array(a))
        return self._ctrl.step(y, q_d, qd_d, qdd_d, tau_prev, estimate=estimate)


def _option(value):
    if (
        isinstance(value, list)
        and value
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    ):
        return np.array(value, dtype=float)
    return value
