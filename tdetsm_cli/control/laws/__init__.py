"""Controller laws beyond the paper's family, as plain modules of the plug-in protocol.

Each module here is model-free: it imports numpy, math, dataclasses and ``.spec`` only
(never pinocchio, the plant, the robots or the scenarios), and its ``Law`` is handed what
``tdetsm_cli.control.plugins`` hands a plug-in and nothing else.  A module exposes:

    NAME: str           the name in ``[control.NAME]`` and on the command line ("ntsm", ...)
    SUMMARY: str        one line for ``tdetsm list``
    FAMILY: str         "tde" (model-free, TDE-based) or "baseline" (outside the TDE family)
    SHARED: tuple[str, ...]
                        the scenario's common [control] gains it uses, from ("m_bar", "k_p",
                        "k_d", "beta", "gamma"): M_bar kg m^2, K_P 1/s^2, K_D 1/s, as (n,)
                        arrays
    TUNED_SHARED: tuple[str, ...]  (optional; default SHARED)
                        the shared gains its equations use, which the tuner (lawtune.py)
                        searches; a shared gain that only sets the defaults of its own gains
                        (ntsm's K_P sets b and k) is left out
    GAINS: tuple[spec.Gain, ...]
                        its own gains, given in the scenario's table [control.NAME]
                        (e.g. ``[control.ntsm] p = 5, q = 3``); ``spec.check`` checks a table
                        against them (unknown key, length, bounds)
    resolve(n, shared: dict[str, np.ndarray], own: dict[str, np.ndarray]) -> dict[str, np.ndarray]
                        given the shared gains and the own gains already checked against their
                        bounds (a missing one absent), fills the defaults (derived ones too),
                        checks the constraints across gains, raising ``spec.GainError(key,
                        message)`` naming an own gain, and returns ``Law``'s keyword arguments
                        besides n and period
    class Law:
        __init__(self, n, period, **resolved)      (pid also takes tau_max, N m, default inf)
        reset(self, y0, tau0=None)                 before the first sample
        step(self, y, q_d, qd_d, qdd_d, tau_prev) -> np.ndarray (n,), N m
                        tau_prev is the torque applied over the last period after saturation;
                        at the first sample it is tau0 (the driver's convention) or None (the
                        built-in TDEController's), both meaning the start-up torque tau0

After each ``step`` a Law has, as n floats, those of ``n_hat`` (the TDE estimate
tau_{t-L} - M_bar qdd_{t-L}; adrc: its observer's -M_bar z3 in that place), ``injection``,
``correction`` and ``s`` (its sliding variable) that mean something for it, and its own (asmc:
``K``; sta: ``w``; pid: ``i_term``; adrc: ``z1``, ``z2``, ``z3``).

Conventions (those of TDEController, controllers.py): e = q_d - y; e_dot = qd_d -
(y_t - y_{t-L}) / L; qdd_{t-L} = (y_t - 2 y_{t-L} + y_{t-2L}) / L^2 (14); before the first
sample the arm is at rest at y_0 (y_{t-L} = y_{t-2L} = y_0) and tau_{t-L} = tau0; everything
is diagonal, computed joint by joint on Python floats.  sig(x)^a = |x|^a sgn(x) with
sgn(0) = 0, so sig(0)^a = 0 for every a >= 0, and nothing is divided.

A module declares, besides, how the faces show it and where it ranks:

    LABEL: str          how tables name its row ("TDE + NTSM")
    COLOUR: str         its colour in every figure, the report page and the replay (#RRGGBB)
    RANK: int           its place among the laws (tables, the league, ``tdetsm list``); a module
                        without one comes after those with one, by name
    NEEDS: tuple[str, ...]  (optional)
                        plain values of the scenario its ``Law`` takes besides its gains, by
                        name (registry.PROVIDED: "tau_max", for a model-based law "urdf" ...)

Nothing else names a law: registry.py, style.py, the tuner, the league, the docs and
``tdetsm list`` read these declarations, so a new module dropped here is found by all of them
(``laws_in``).

``LAWS`` maps each NAME to its module, in RANK order (ntsm, sta, asmc, pid, adrc).
"""

from __future__ import annotations

import importlib
import math
import pkgutil
from types import ModuleType


def laws_in(package: str, path) -> dict[str, ModuleType]:
    """The law modules of a package (each module of ``path`` that declares a NAME), by NAME,
    in RANK order."""
    found = []
    for info in pkgutil.iter_modules(path):
        module = importlib.import_module(f"{package}.{info.name}")
        if isinstance(getattr(module, "NAME", None), str):
            found.append(module)
    found.sort(key=lambda m: (getattr(m, "RANK", math.inf), m.NAME))
    return {m.NAME: m for m in found}


LAWS = laws_in(__name__, __path__)
