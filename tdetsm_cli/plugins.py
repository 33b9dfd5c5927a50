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

Attributes ``n_hat``, ``injection``, ``correction`` and ``s`` (the TDE terms of Figs. 3-4)
and ``K`` (an adaptive switching gain) are logged, each one that the law has as n numbers
after every ``step``; a term it lacks at any step, or has at another length, is NaN
throughout.

Specs (``--controller``, ``control.controllers``, a batch file's ``controllers``):

    tsm, hsia, ...          the built-in family (controllers.py)
    NAME                    registered by an installed package under the entry-point group
                            ``tdetsm.controllers`` (``NAME = "package.module:Class"``)
    path/to/file.py:Class   a class in a Python file (the path as given, from the working folder)
    package.module:Class    a class in an importable module
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PluginError, ScenarioError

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


def resolve(spec: str) -> Plugin:
    """The plug-in a spec names (not a built-in); PluginError naming the spec otherwise.  A
    relative FILE.py is the working folder's: the folder is part of what is remembered."""
    return _resolve(spec, str(Path.cwd()))


@cache
def _resolve(spec: str, folder: str) -> Plugin:
    target = entry_points().get(spec, spec)
    if not spec.isprintable():  # it labels the run's row in every table
        raise PluginError(f"controller {spec!r}: must be printable text (no control characters)")
    if ":" not in target:
        raise PluginError(
            f"unknown controller {spec!r}: one of {', '.join(_builtin_names())}, an "
            f"installed plug-in ({', '.join(entry_points()) or 'none installed'}), "
            "or a plug-in of your own: path/to/file.py:Class or package.module:Class"
        )
    where, _, attr = target.rpartition(":")
    if not where or not attr.isidentifier() or (":" in where and not where.endswith(".py")):
        raise PluginError(
            f"controller {spec!r}: expected FILE.py:Class or module:Class "
            "(one class name after the last colon)"
        )
    module = (
        _load_file(spec, where) if where.endswith(".py") or "/" in where else _import(spec, where)
    )
    factory = getattr(module, attr, None)
    if factory is None:
        classes = sorted(
            k
            for k, v in vars(module).items()
            if inspect.isclass(v)
            and not k.startswith("_")
            and getattr(v, "__module__", None) == module.__name__
        )
        raise PluginError(
            f"controller {spec!r}: no {attr} in {where} "
            f"(it defines: {', '.join(classes) or 'no classes'})"
        )
    if not callable(factory):
        raise PluginError(f"controller {spec!r}: {attr} is not a class")
    if inspect.isclass(factory):
        check_protocol(factory, repr(spec), attr)
    return Plugin(spec, factory)


def check_protocol(obj, spec: str, what: str):
    """``obj`` if it (a controller or its class) has callable ``reset`` and ``step``, else a
    PluginError naming ``spec`` and ``what`` does not meet the protocol."""
    try:
        missing = [m for m in ("reset", "step") if not callable(getattr(obj, m, None))]
    except Exception as exc:
        raise PluginError(
            f"controller {spec}: {what} cannot be inspected: {type(exc).__name__}: {exc}"
        ) from None
    if missing:
        raise PluginError(
            f"controller {spec}: {what} does not meet the controller protocol: "
            f"no method {' or '.join(missing)} (see tdetsm_cli.plugins)"
        )
    return obj


def _load_file(spec: str, where: str):
    path = Path(where)
    if not path.is_file():
        raise PluginError(f"controller {spec!r}: no file {where}")
    resolved = path.resolve()
    name = f"tdetsm_plugin_{resolved.stem}_{hashlib.sha1(str(resolved).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    found = importlib.util.spec_from_file_location(name, resolved)
    if found is None or found.loader is None:
        raise PluginError(f"controller {spec!r}: {where} is not a Python file")
    module = importlib.util.module_from_spec(found)
    sys.modules[name] = module  # dataclasses and pickling look the module up by name
    try:
        found.loader.exec_module(module)
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
        del sys.modules[name]
        raise PluginError(
            f"controller {spec!r}: {where} failed to load: {type(exc).__name__}: {exc}"
        ) from None
    return module


def _import(spec: str, where: str):
    try:
        return importlib.import_module(where)
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
        raise PluginError(
            f"controller {spec!r}: cannot import {where}: {type(exc).__name__}: {exc}"
        ) from None


def build(plugin: Plugin, sc) -> Any:
    """The plug-in's controller for a scenario: parameters filled by name (module docstring)."""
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
    try:
        params: Mapping[str, inspect.Parameter] = inspect.signature(plugin.factory).parameters
    except (TypeError, ValueError):
        params = {}
    takes_any = any(p.kind is p.VAR_KEYWORD for p in params.values())
    named = [k for k, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    for key in options:
        if key not in named and not takes_any:
            raise ScenarioError(
                f"{sc.path}: control.options.{key}: not an option of controller "
                f"{plugin.spec!r} (it takes: {', '.join(named) or 'nothing'})"
            )
    kwargs = dict(options) if takes_any else {}
    for key in named:
        if key in options:
            kwargs[key] = options[key]
        elif key in offered and offered[key] is not None:
            kwargs[key] = offered[key]
        elif params[key].default is inspect.Parameter.empty:
            raise ScenarioError(
                f"{sc.path}: control.options.{key}: missing: controller {plugin.spec!r} needs it"
            )
    try:
        ctrl = plugin.factory(**kwargs)
    except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
        raise PluginError(
            f"controller {plugin.spec!r}: building it failed: {type(exc).__name__}: {exc}"
        ) from None
    return check_protocol(ctrl, repr(plugin.spec), "the object it builds")


def _option(value):
    if (
        isinstance(value, list)
        and value
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    ):
        return np.array(value, dtype=float)
    return value
