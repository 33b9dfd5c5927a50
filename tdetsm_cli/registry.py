"""Every built-in controller in one place: its name, its one line, its family, its own gains,
and how a scenario builds it.

    paper         eq. (13) and its special cases (controllers.py), compiled in the core:
                  hsia, jin, smc, tsm, tsm-lpf
    tde           TDE laws that followed the paper (laws/), model-free: ntsm, sta, asmc
    baseline      outside the TDE family, model-free (laws/): pid, adrc
    model-based   loads its own nominal model (baselines/): ctc, slotine-li

The laws after the paper and the baselines are Python objects of the plug-in protocol
(plugins.py), run over the compiled plant like a plug-in; their own gains live in the
scenario's ``[control.NAME]`` table (``[control.ntsm] p = 5``), read and resolved when the
scenario loads (``resolve``), so a bad gain is refused before anything runs.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np

from .baselines import BASELINES
from .controllers import CONTROLLERS
from .errors import ScenarioError
from .laws import LAWS
from .laws.spec import INF, Gain, GainError, check

SHARED_GAINS = ("m_bar", "k_p", "k_d", "beta", "gamma")  # [control]'s, as Gains has them
LABELS = {  # how tables name each row: the paper's equation, or the law and its family
    "hsia": "Hsia (31)",
    "jin": "Jin (32)",
    "smc": "sliding mode (33)",
    "tsm": "proposed (13)",
    "tsm-lpf": "proposed + LPF (35)",
    "ntsm": "TDE + NTSM",
    "sta": "TDE + super-twisting",
    "asmc": "TDE + adaptive SMC",
    "pid": "PID (baseline)",
    "adrc": "ADRC (model-free)",
    "ctc": "computed torque (model-based)",
    "slotine-li": "Slotine-Li adaptive (model-based)",
}
FAMILIES = {"paper": "the paper's family", "tde": "after the paper", "baseline": "baseline"}
FAMILIES["model-based"] = "model-based baseline"


def _modules() -> dict[str, ModuleType]:
    """The laws beyond the paper's family, by name: laws/ then baselines/ (ctc imports
    Pinocchio only when it builds its model)."""
    return {**LAWS, **BASELINES}


def names() -> tuple[str, ...]:
    """Every built-in controller name, the paper's family first."""
    return (*CONTROLLERS, *_modules())


def summary(name: str) -> str:
    """The one line ``tdetsm list`` prints for a built-in."""
    if name in CONTROLLERS:
        return CONTROLLERS[name]
    module = _modules()[name]
    return f"{module.SUMMARY} [{FAMILIES[module.FAMILY]}]"


def family(name: str) -> str:
    return "paper" if name in CONTROLLERS else _modules()[name].FAMILY


def is_law(name: str) -> bool:
    """A built-in that is not the paper's family: a module of laws/ or baselines/."""
    return name in _modules()


def gains_of(name: str) -> tuple[Gain, ...]:
    """A law's own gains (its ``[control.NAME]`` table); () for the paper's family."""
    return () if name in CONTROLLERS else tuple(_modules()[name].GAINS)


def shared_of(name: str) -> tuple[str, ...]:
    """The [control] gains a law uses (the paper's family: all of them)."""
    return SHARED_GAINS if name in CONTROLLERS else tuple(_modules()[name].SHARED)


# the paper's family: what ``tdetsm tune --budget`` searches around the paper's values
_BETA = Gain(
    "beta",
    "(rad/s^2)/(rad/s)^gamma",
    "TSM gain beta, >= 0",
    None,
    (0.0, False, INF, True),
    search=("scale", 0.1, 10.0),
)
_GAMMA = Gain(
    "gamma",
    "1",
    "TSM power gamma in [0, 1]",
    None,
    (0.0, False, 1.0, False),
    search=("range", 0.1, 0.9),
)
_CUTOFF = Gain(
    "lpf_cutoff",
    "rad/s",
    "low-pass cut-off, > 0",
    None,
    (0.0, True, INF, True),
    per_joint=False,
    search=("scale", 0.25, 4.0),
)
FAMILY_FREE = {
    "hsia": (),
    "jin": (_BETA,),
    "smc": (_BETA,),
    "tsm": (_BETA, _GAMMA),
    "tsm-lpf": (_BETA, _GAMMA, _CUTOFF),
}


def searched_shared(name: str) -> tuple[str, ...]:
    """The [control] gains a law's equations use, which the tuner searches with the law's own
    (lawtune.py): for the paper's family M_bar, K_P, K_D and its free beta, gamma; for a law,
    its module's ``TUNED_SHARED`` where a shared gain only sets the defaults of its own ones
    (ntsm's K_P sets b and k), else its ``SHARED``."""
    if name in FAMILY_FREE:
        return (
            "m_bar",
            "k_p",
            "k_d",
            *(g.name for g in FAMILY_FREE[name] if g.name in SHARED_GAINS),
        )
    module = _modules()[name]
    return tuple(getattr(module, "TUNED_SHARED", module.SHARED))


def free_gains(name: str) -> tuple[Gain, ...]:
    """A built-in's own gains that ``tdetsm tune`` searches (lawtune.py); for the paper's
    family its beta, gamma (and lpf_cutoff)."""
    if name in FAMILY_FREE:
        return FAMILY_FREE[name]
    return tuple(g for g in gains_of(name) if g.search is not None)


def tuned_keys(name: str) -> set[str]:
    """The dotted scenario keys a tuning of the law sets (lawtune.py; [league.NAME])."""
    shared = set(searched_shared(name))
    prefix = f"control.{name}." if is_law(name) else "control."
    own = {prefix + g.name for g in free_gains(name) if g.name not in shared}
    return {f"control.{k}" for k in shared} | own


def resolve(name: str, n: int, shared: dict[str, np.ndarray], table: dict) -> dict[str, Any]:
    """A law's own gains from its ``[control.NAME]`` table: checked against its ``GAINS``,
    defaults filled, constraints across gains checked (GainError naming the gain)."""
    module = _modules()[name]
    own = check(module.GAINS, n, table)
    return module.resolve(n, {k: shared[k] for k in module.SHARED}, own)


def _nominal(sc):
    """The friction a model-based baseline knows: the scenario's table, before
    friction.scale (the plant's own departure from it)."""
    return sc.friction_table if sc.friction_table is not None else sc.friction


def build(name: str, sc) -> Any:
    """The law's controller for a scenario, from its resolved gains (``Scenario.laws``) and,
    for pid, the actuator's torque limit, for ctc the URDF file, armature, gravity, locked
    joints, torque limit and friction levels, for slotine-li the same but the torque limit:
    plain values, never the plant's model object."""
    module, gains = _modules()[name], sc.laws[name]
    n, period = sc.n, sc.gains.period
    if name == "pid":
        return module.Law(n, period, tau_max=sc.torque_limit.copy(), **gains)
    if name == "ctc":
        return module.CTC(
            n,
            period,
            sc.gains.k_p,
            sc.gains.k_d,
            urdf=sc.robot.urdf,
            armature=np.array(sc.robot.model.armature, dtype=float),
            gravity=float(-sc.robot.model.gravity.linear[2]),
            lock=sc.robot.locked,
            tau_max=sc.torque_limit.copy(),
            viscous=_nominal(sc).viscous.copy(),
            coulomb=_nominal(sc).coulomb.copy(),
            **gains,
        )
    if name == "slotine-li":
        if not np.all(sc.gains.k_d > 0.0):  # checked here, not at load: other laws may run
            raise ScenarioError(
                f"{sc.path}: control.k_d: slotine-li needs K_D > 0 on every joint "
                f"(Lambda = K_P / K_D), got {sc.gains.k_d.tolist()}"
            )
        return module.SlotineLi(
            n,
            period,
            sc.gains.m_bar,
            sc.gains.k_p,
            sc.gains.k_d,
            urdf=sc.robot.urdf,
            armature=np.array(sc.robot.model.armature, dtype=float),
            gravity=float(-sc.robot.model.gravity.linear[2]),
            lock=sc.robot.locked,
            viscous=_nominal(sc).viscous.copy(),
            coulomb=_nominal(sc).coulomb.copy(),
            **gains,
        )
    return module.Law(n, period, **gains)


__all__ = ["GainError", "build", "family", "gains_of", "is_law", "names", "resolve", "summary"]
