"""The paper's design guideline as `tdetsm tune` (Section 4.4), and `track` on every robot."""

import ast
import json
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.loop.simulation import SimulationResult
from tdetsm_cli.model.robots import known_robots
from tdetsm_cli.studies import tune as tuning

PANDA = {"robot.urdf": "panda", "robot.lock": ["panda_finger_joint1", "panda_finger_joint2"]}
# a tuning is some 40 runs per robot: minutes with the compiled core, an hour without it
needs_core = pytest.mark.skipif(
    os.environ.get("TDETSM_ENGINE", "").lower() == "python",
    reason="tuning runs need the compiled core (too slow in Python)",
)


@pytest.fixture(scope="module")
def tuned():
    return {
        "puma": tuning.tune("puma"),
        "ur5": tuning.tune("track", {"robot.urdf": "ur5"}),
        "panda": tuning.tune("track", PANDA),
    }


def test_tuning_never_looks_at_the_model():
    """The boundary: the tuner imports no dynamics library and reads no inertia; it sees the
    runs' torques and errors and the actuators' effort limits, and, for its guard, Lemma 2's
    norm from condition.py (the plant side; test_the_guard_is_the_only_use_of_the_model)."""
    tree = ast.parse(Path(tuning.__file__).read_text())
    imported = {
        a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names
    }
    imported |= {
        n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module
    }
    assert "pinocchio" not in imported
    attrs = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert not attrs & {"model", "inertias", "crba", "mass_matrix", "armature"}


def test_jitter_is_the_torque_content_at_the_sampling_rate():
    t = np.arange(2000) * 1e-3
    smooth = SimulationResult.__new__(SimulationResult)
    smooth.t, smooth.tau = t, np.sin(2 * np.pi * t)[:, None]
    assert tuning.jitter(smooth)[0] < 1e-4  # (omega L)^2 / 4 of the amplitude
    chatter = SimulationResult.__new__(SimulationResult)
    chatter.t, chatter.tau = t, 0.3 * (-1.0) ** np.arange(2000)[:, None]
    assert tuning.jitter(chatter)[0] == pytest.approx(0.3)  # a Nyquist oscillation: its amplitude


@needs_core
def test_the_guard_keeps_lemma2_where_the_guideline_alone_breaks_it():
    """track on planar_2dof: the guideline alone stops M_bar at [1.024, 0.256], where Lemma 2
    fails on about half the trajectory (max 2.07); guarded, it stops inside the condition, at
    or below the guideline's values, and the proposed law's RMS is several times smaller
    (measured: 0.90, 1.98 against 0.21, 0.29 1e-3 rad)."""
    alone = tuning.tune("track", {"robot.urdf": "planar_2dof"})
    guarded = tuning.tune("track", {"robot.urdf": "planar_2dof"}, guard=True)
    assert alone["tde_condition"]["max"] > 1.0 and not alone["guard"]
    assert guarded["tde_condition"]["max"] < 1.0 and guarded["guard"]
    assert guarded["tde_condition"]["share_below_1"] == 1.0
    assert np.all(np.array(guarded["m_bar"]) <= np.array(alone["m_bar"]))
    assert np.all(np.array(guarded["rms_tsm"]) < 0.5 * np.array(alone["rms_tsm"]))


@needs_core
def test_the_guard_is_the_only_use_of_the_model(monkeypatch):
    """With the guard off (the default), the search does not depend on Lemma 2 at all: a
    norm that fails past M_bar = 0.1 leaves its M_bar as they were (1.024 on single_arm);
    with the guard on, the same norm stops M_bar below 0.1."""
    over = {"robot.urdf": "single_arm"}
    alone = tuning.tune("track", over)["m_bar"]

    def fails_past(sc, q, m=None):
        return np.full(len(q), 5.0 if np.max(m) > 0.1 else 0.5)

    monkeypatch.setattr(tuning, "lemma2_norms", fails_past)
    assert tuning.tune("track", over)["m_bar"] == alone
    guarded = tuning.tune("track", over, guard=True)["m_bar"]
    assert alone[0] > 1.0 and guarded[0] <= 0.1


@needs_core
def test_puma_tuned_gains_are_of_the_order_of_the_papers(tuned):
    rep = tuned["puma"]
    paper_m_bar = np.array([0.764, 0.560, 0.229])  # scenarios/puma.toml (the paper's)
    ratio = np.array(rep["m_bar"]) / paper_m_bar
    assert np.all((ratio > 0.1) & (ratio < 10))
    paper_rms = simulate(load_scenario("puma"), "tsm").rms()
    ratio = np.array(rep["rms_tsm"]) / paper_rms
    assert np.all((ratio > 0.2) & (ratio < 5)), ratio


@needs_core
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_tuned_proposed_control_beats_hsia_with_the_same_gains(tuned, robot):
    """On every machine: panda's once turned on a friction step that round-off made
    inconsistent on some CPUs (glibc's non-FMA exp), where the run stopped, the M_bar
    search ended elsewhere and no pair of the grid helped (friction.CONVEX_TOLERANCE).
    .ci/run runs this file again with glibc's FMA kernels switched off."""
    rep = tuned[robot]
    assert rep["tsm_helped"]
    assert np.all(np.array(rep["rms_tsm"]) < np.array(rep["rms_hsia"]))
    assert rep["k_p"] == 100.0 and rep["k_d"] == 20.0  # wn = 10, zeta = 1


@needs_core
def test_tune_command_prints_gains_and_writes_a_scenario(tmp_path):
    out = tdetsm(
        "tune",
        "puma",
        "--wn",
        "12",
        "--zeta",
        "0.9",
        "--write",
        str(tmp_path / "p.toml"),
        "--json",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert rep["k_p"] == pytest.approx(144.0) and rep["k_d"] == pytest.approx(21.6)
    sc = load_scenario(tmp_path / "p.toml")
    np.testing.assert_allclose(sc.gains.m_bar, rep["m_bar"], rtol=1e-5)
    assert sc.gains.beta[0] == rep["beta"] and sc.gains.gamma[0] == rep["gamma"]
    np.testing.assert_allclose(simulate(sc, "tsm").rms(), rep["rms_tsm"], rtol=1e-4)
    text = tdetsm("tune", "puma", cwd=tmp_path).stdout
    assert "[control]" in text and "m_bar = [" in text
    bad = tdetsm("tune", "puma", "--wn", "-1", cwd=tmp_path)
    assert bad.returncode == 2 and "--wn" in bad.stderr


GAINS = Path(__file__).parent.parent / "scenarios" / "gains" / "track.toml"
TUNED = sorted(tomllib.loads(GAINS.read_text()))  # the robots with an entry


def test_every_robot_has_tuned_gains():
    """The gains table covers every robot `tdetsm robots` lists (benchmarks/tune_all.py
    writes it; a robot whose tuning failed would get a comment with the reason instead)."""
    assert set(known_robots()) <= set(TUNED), sorted(set(known_robots()) - set(TUNED))


@pytest.mark.parametrize("robot", known_robots())
def test_one_second_of_track_on_every_robot(robot):
    """Every robot `tdetsm robots` lists runs a second of `track` (after its 0.5 s hold) with
    the proposed control and its gains from scenarios/gains/track.toml, without diverging,
    and the tracking error stays below 5 deg: the arm follows the moves, it does not fall."""
    sc = load_scenario("track", {"robot.urdf": robot, "run.duration": 1.0})
    res = simulate(sc, "tsm")
    assert np.all(np.isfinite(res.q)) and np.abs(res.e).max() < np.radians(5.0)


@needs_core
def test_a_robot_without_tuned_gains_is_told_to_tune(tmp_path):
    from test_robots import JOINT, LINK, _urdf

    path = tmp_path / "arm.urdf"
    path.write_text(_urdf(LINK.format(m=1.0, i=0.01) + JOINT.format(t="revolute")))
    out = tdetsm("run", "track", "--robot", str(path), cwd=tmp_path)
    assert out.returncode == 2 and "control.m_bar" in out.stderr and "tdetsm tune" in out.stderr
    # and tuning it works from the generic scenario: the start gains stand in for "tuned"
    rep = tuning.tune("track", {"robot.urdf": str(path)})
    assert len(rep["m_bar"]) == 1 and rep["m_bar"][0] >= tuning.M_START


def test_tune_refuses_a_write_it_could_not_do_before_tuning(tmp_path):
    """--write into a folder that does not exist is one line and exit 2, at once (the tuning
    would take minutes first), and nothing is written."""
    out = tdetsm(
        "tune", "single_arm", "--write", str(tmp_path / "missing" / "x.toml"), cwd=tmp_path
    )
    assert out.returncode == 2 and "--write" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "missing").exists()
    out = tdetsm("tune", "ur55", cwd=tmp_path)
    assert out.returncode == 2 and "neither a scenario" in out.stderr and "ur5" in out.stderr


def test_guard_is_the_guidelines_only(tmp_path):
    """--guard caps the guideline's M_bar search; a law tuned with --controller has no such
    search: one line, exit 2, nothing run."""
    out = tdetsm("tune", "puma", "--controller", "ntsm", "--guard", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "--guard" in out.stderr
