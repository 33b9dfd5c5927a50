"""The paper's design guideline (Section 4.4) as a procedure that never looks at the model.

1. K_P = wn^2, K_D = 2 zeta wn (the target error dynamics).
2. L is the scenario's sampling period.
3. M_bar, "increased from small positive values": all joints' M_bar double together from
   M_START while they stay quiet.  When a trial turns noisy, each joint still rising is
   probed, doubled alone from the last quiet M_bar; those whose probe is noisy keep their
   last quiet value and stop rising (the noisiest joint of the trial, if no probe is), and
   the others go on, until every joint has stopped.  (Joints couple: a trial that doubled
   six joints may be noisy on a wrist because of the shoulder, so the torques alone do not
   say whose step it was.)  A joint already noisy at M_START (a light wrist) is halved first
   until the start is quiet.  (Raising one joint while the others stay at M_START fails on
   heavy arms: at M_START the rest of the arm cannot hold itself up, and the trial means
   nothing.)
4. beta and gamma: a grid search of the proposed control on the RMS error, each joint's RMS
   divided by Hsia's law's with the same M_bar, K_P, K_D (so every joint counts alike).  Where
   no pair of the grid is quiet, converging and better than Hsia's law, beta = 0 (Hsia's law)
   is what the guideline gives, and the report says so (``tsm_helped``).

The guard (``guard = True``, ``tdetsm tune --guard``; off by default): a trial whose M_bar
breaks the paper's Lemma 2, ||I - M(q)^-1 M_bar|| < 1, anywhere along the trajectory counts
as noisy too, so M_bar stops rising at the condition.  The condition needs the plant's M,
which a real tuner does not have; tdetsm's plant side evaluates it (condition.py), and the
controller never sees it.  It is sufficient, not necessary: M_bar past it often stays stable
and quiet.  Where it can be kept, the TSM term gains much (on `track`, guarded, the proposed
law's RMS is 4 to 26 times smaller on planar_2dof, puma3 and scara); on coupled arms with
light distal links it can only be kept with an M_bar too small to hold the arm up (panda,
kinova, z1: Hsia's law then diverges, and the tuning fails), which is why it is not the
default (docs/experiments.md).  Every tuning reports the condition of its result
(``tde_condition``).

"Noisy" is measured on the controller's own torque: its content at the sampling rate,
rms(tau_k - 2 tau_{k-1} + tau_{k-2}) / 4, above NOISY of the joint's effort limit.  A smooth
torque's second difference is (omega L)^2, about 1e-4, of its size; quantization noise through
the TDE adds M_bar r / L^2 per count; when M_bar passes the joint's stability limit the torque
jumps at the sampling rate by tens of per cent of the limit (UR5, wrist 3: 0.01 % at
M_bar = 0.016, 3.5 % at 0.032).  Tuning runs use the whole trajectory (the inertia, hence the
largest stable M_bar, changes with the pose) with the divergence stop lifted (a slow loop at a
small M_bar must not end the search).  Only the torque, the errors of the measured runs and
the actuators' effort limits are used: no inertia, no model.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import SimulationDiverged, UserInputError
from ..loop.engines import simulate_batch
from ..model.condition import lemma2_norms, tde_condition, trajectory_poses
from ..scenario.paths import printable, toml_string
from ..scenario.scenarios import load_scenario

M_START = 1e-3  # kg m^2 (kg for a prismatic joint): the small positive start
DOUBLINGS = 14  # M_START x 2^14 = 16.4 kg m^2 at most
HALVINGS = 8  # M_START / 2^8 = 3.9e-6 at least, for a light joint already noisy at M_START
NOISY = 0.01  # of the effort limit: the torque's sampling-rate content that counts as noisy
GAMMAS = (0.2, 0.4, 0.6, 0.8)
BETAS = (2.5, 5.0, 10.0, 20.0, 40.0)


def jitter(result) -> np.ndarray:
    """rms(tau_k - 2 tau_{k-1} + tau_{k-2}) / 4 per joint over the trajectory, N m
    (SimulationResult.chattering)."""
    return result.chattering()


def _noise(result, limit: np.ndarray) -> np.ndarray:
    """Jitter as a fraction of the effort limit (1 for a run that diverged)."""
    if isinstance(result, SimulationDiverged):
        return np.ones_like(limit)
    return jitter(result) / limit


def _worst(out, limit: np.ndarray, frozen: np.ndarray) -> int:
    """The joint a noisy run is due to: the one a diverged run names, else the noisiest by its
    own torque, among those not frozen."""
    if isinstance(out, SimulationDiverged) and out.joint is not None and not frozen[out.joint]:
        return int(out.joint)
    return int(np.argmax(np.where(frozen, -np.inf, _noise(out, limit))))


def tune(
    scenario: str,
    overrides: dict | None = None,
    origin: dict | None = None,
    *,
    wn: float = 10.0,
    zeta: float = 1.0,
    threads: int = 2,
    guard: bool = False,
) -> dict:
    """Gains for a scenario by the guideline (module docstring); plain dicts, SI units.
    ``guard``: M_bar also stops rising where it would break Lemma 2 (module docstring)."""
    if not (wn > 0 and zeta > 0):
        raise UserInputError(f"--wn {wn:g} --zeta {zeta:g}: both must be > 0")
    over = dict(overrides or {})
    # the gains under test replace the scenario's (which may be "tuned": this robot's old ones)
    over.update(
        {
            "control.k_p": wn * wn,
            "control.k_d": 2.0 * zeta * wn,
            "control.m_bar": M_START,
            "control.beta": 0.0,
            "control.gamma": 1.0,
        }
    )
    base = load_scenario(scenario, over, origin)
    n = base.n
    limit = np.where(np.isfinite(base.torque_limit), base.torque_limit, base.robot.effort_limit)
    if not np.all(np.isfinite(limit) & (limit > 0)):
        raise UserInputError(
            f"{base.path}: tuning needs every joint's effort or torque limit "
            "(it measures noise against it)"
        )
    searching = base.variant({"report.divergence_error": 1e6})  # no divergence stop
    poses = trajectory_poses(base)  # where Lemma 2 is evaluated (the plant side)

    def lemma2(m) -> float:
        return float(lemma2_norms(base, poses, m).max())

    def runs(m_bars, controller="hsia", extras=({},), full=False):
        """One batch: every M_bar of m_bars with every override set of extras."""
        cases = []
        for m in m_bars:
            for extra in extras:
                o = dict({"control.m_bar": [float(x) for x in m]}, **extra)
                cases.append(((base if full else searching).variant(o), controller, None))
        return simulate_batch(cases, threads=threads)

    # 3. M_bar (module docstring): halve the start until quiet, then double together, with
    # one-joint probes to find which joint a failed trial is due to
    m_bar = np.full(n, M_START)
    frozen = np.zeros(n, dtype=bool)
    floor, cap = M_START / 2.0**HALVINGS, M_START * 2.0**DOUBLINGS
    steps = []

    def trial(m_bars, stage):
        outs = runs(m_bars)
        quiet = []
        for m, out in zip(m_bars, outs, strict=True):
            noise = _noise(out, limit)
            q = not isinstance(out, SimulationDiverged) and not np.any(noise > NOISY)
            norm = lemma2(m) if guard else None
            q = q and not (norm is not None and norm >= 1.0)
            steps.append(
                {
                    "stage": stage,
                    "m_bar": [float(x) for x in m],
                    "noise": noise.tolist(),
                    "lemma2": norm,
                    "quiet": q,
                }
            )
            quiet.append(q)
        return outs, quiet

    # a light joint may be noisy at M_START already: halve the noisiest (by its own torque, or
    # the one a diverged run names) until the start is quiet; it then keeps its quiet value
    for _ in range(n * HALVINGS):
        (out,), (quiet,) = trial([m_bar], "start")
        if quiet:
            break
        worst = _worst(out, limit, frozen=np.zeros(n, dtype=bool))
        if steps[-1]["noise"] and max(steps[-1]["noise"]) <= NOISY:  # quiet, but guarded:
            # the joint whose halving lowers Lemma 2's norm the most
            halved = [np.where(np.arange(n) == j, m_bar / 2.0, m_bar) for j in range(n)]
            worst = int(np.argmin([lemma2(m) for m in halved]))
        if m_bar[worst] <= floor:
            break
        m_bar[worst] /= 2.0
        frozen[worst] = True
    # then every joint not yet stopped doubles together; a trial that turns noisy stops the
    # joints that are noisy when doubled alone (the noisiest of the trial if none is alone)
    for _ in range(DOUBLINGS + n):
        if frozen.all():
            break
        up = np.where(frozen, m_bar, 2.0 * m_bar)
        (out,), (quiet,) = trial([up], "double")
        if quiet:
            m_bar = up
            frozen |= m_bar >= cap
            continue
        rising = [j for j in range(n) if not frozen[j]]
        bad = rising
        if len(rising) > 1:  # probes: each rising joint doubled alone
            _, quiet = trial(
                [np.where(np.arange(n) == j, 2.0 * m_bar, m_bar) for j in rising], "probe"
            )
            bad = [j for j, q in zip(rising, quiet, strict=True) if not q] or [
                _worst(out, limit, frozen)
            ]
        frozen[bad] = True
    # 4. beta and gamma: the proposed control on the whole trajectory
    (hsia,) = runs([m_bar], full=True)
    if isinstance(hsia, SimulationDiverged):
        raise UserInputError(f"{base.path}: Hsia's law diverges at the tuned M_bar: {hsia}")
    ref = hsia.rms()
    grid = [(g, b) for g in GAMMAS for b in BETAS]
    outs = runs(
        [m_bar], "tsm", [{"control.gamma": g, "control.beta": b} for g, b in grid], full=True
    )
    scores = []
    for (_g, _b), out in zip(grid, outs, strict=True):
        if isinstance(out, SimulationDiverged) or np.any(jitter(out) / limit > NOISY):
            scores.append(math.inf)
        else:
            scores.append(float(np.mean(out.rms() / np.maximum(ref, 1e-300))))
    best = int(np.argmin(scores))
    helped = math.isfinite(scores[best]) and scores[best] < 1.0
    if helped:
        gamma, beta = grid[best]
        tsm = outs[best]
    else:  # no pair of the grid is quiet, converging and better than no TSM term at all
        gamma, beta, tsm = 1.0, 0.0, hsia
    return {
        "scenario": base.name,
        "robot": base.robot.name,
        "joints": list(base.robot.joint_names),
        "wn": wn,
        "zeta": zeta,
        "k_p": wn * wn,
        "k_d": 2.0 * zeta * wn,
        "m_bar": m_bar.tolist(),
        "beta": beta,
        "gamma": gamma,
        "period": base.gains.period,
        "tsm_helped": helped,
        "guard": guard,
        "tde_condition": tde_condition(base, m_bar),
        "noisy_fraction": NOISY,
        "m_bar_steps": steps,
        "grid": [
            {"gamma": g, "beta": b, "score": s} for (g, b), s in zip(grid, scores, strict=True)
        ],
        "rms_hsia": ref.tolist(),
        "rms_tsm": tsm.rms().tolist(),
        "unit": "rad" if base.output.space == "joint" else "m",
        "columns": list(base.output.columns),
        "scenario_file": str(base.path),
        "overrides": dict(overrides or {}),
    }


def toml_snippet(rep: dict) -> str:
    """The tuned gains as a [control] table a scenario can paste."""
    m = ", ".join(f"{x:.6g}" for x in rep["m_bar"])
    return (
        f"[control]  # tdetsm tune: wn = {rep['wn']:g}, zeta = {rep['zeta']:g}\n"
        f"m_bar = [{m}]\nk_p = {rep['k_p']:.6g}\nk_d = {rep['k_d']:.6g}\n"
        f"beta = {rep['beta']:g}\ngamma = {rep['gamma']:g}\n"
    )


def extends_target(path: str) -> str:
    """What a written scenario extends: a shipped scenario by its name (a path into the
    installed package would not travel to another machine or environment), any other file by
    its absolute path."""
    from ..scenario.paths import data_dir

    file = Path(path).resolve()
    shipped = data_dir("scenarios").resolve()
    return file.stem if file.parent == shipped else str(file)


def lemma2_note(rep: dict) -> str | None:
    """One line where the tuned M_bar breaks Lemma 2 on part of the trajectory (None where
    it holds throughout): the gains run, but the paper's guarantee does not cover them."""
    cond = rep["tde_condition"]
    if cond["max"] < 1.0:
        return None
    return (
        f"the tuned M_bar keeps the TDE condition (Lemma 2) on {100 * cond['share_below_1']:.0f} "
        f"% of the trajectory only (max ||I - M^-1 M_bar|| = {cond['max']:.3g}); --guard keeps "
        "it throughout where it can"
    )


def scenario_text(rep: dict) -> str:
    """A scenario file: the tuned one, extended with the tuned gains."""
    lines = [
        f"# Made by `tdetsm tune`: the scenario {printable(rep['scenario_file'])}",
        f"# with the gains of the guideline (Section 4.4) for {rep['robot']}.",
        f"extends = {toml_string(extends_target(rep['scenario_file']))}",
        f"name = {toml_string(rep['scenario'] + '-' + rep['robot'] + '-tuned')}",
        "",
    ]
    robot_over = {
        k.split(".", 1)[1]: v for k, v in rep["overrides"].items() if k.startswith("robot.")
    }
    if robot_over:
        lines.append("[robot]")
        for k, v in robot_over.items():
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    lines.append(toml_snippet(rep))
    return "\n".join(lines)


def _toml_value(v) -> str:
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)
