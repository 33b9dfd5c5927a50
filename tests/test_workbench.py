"""The controller workbench: every built-in law (registry.py) wherever a controller name goes,
its own gains read from the scenario's [control.NAME] and refused in one line, the model-free
boundary kept for every law but the model-based baseline."""

from __future__ import annotations

import inspect
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.control import registry
from tdetsm_cli.errors import ScenarioError
from tdetsm_cli.model.robots import known_robots

PAPER_SCENARIOS = ("sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma")
LAWS = tuple(n for n in registry.names() if registry.is_law(n))
MODEL_FREE = tuple(n for n in LAWS if registry.family(n) != "model-based")
MODEL_BASED = tuple(n for n in LAWS if registry.family(n) == "model-based")


def test_the_registry_holds_the_paper_family_the_laws_and_the_model_based_baselines():
    assert registry.names()[:5] == ("hsia", "jin", "smc", "tsm", "tsm-lpf")
    assert set(LAWS) == {"ntsm", "sta", "asmc", "pid", "adrc", "ctc", "slotine-li"}
    assert MODEL_BASED == ("ctc", "slotine-li")
    assert {registry.family(n) for n in MODEL_FREE} == {"tde", "baseline"}
    assert registry.family("pid") == registry.family("adrc") == "baseline"
    for name in registry.names():  # every row has a label and `tdetsm list` a line
        assert registry.LABELS[name] and registry.summary(name)


@pytest.mark.parametrize("robot", known_robots())
def test_every_model_free_law_is_built_from_numbers_alone_on_every_robot(robot, monkeypatch):
    """The boundary for the laws after the paper: built from the joint count, the period and
    (n,) float arrays (pid: its torque limit too), never an object of the model; and each is
    handed only y, the reference and its own applied torque (the plug-in protocol)."""
    sc = load_scenario("track", {"robot.urdf": robot, "run.duration": 0.01, "startup.hold": 0.0})
    for name in MODEL_FREE:
        law = registry.build(name, sc)
        init = inspect.signature(type(law).__init__).parameters
        assert list(init)[:3] == ["self", "n", "period"], (name, list(init))
        for key, value in sc.laws[name].items():
            assert isinstance(value, np.ndarray) and value.shape == (sc.n,), (name, key)
            assert value.dtype == np.float64, (name, key)
        step = inspect.signature(law.step).parameters
        assert list(step) == ["y", "q_d", "qd_d", "qdd_d", "tau_prev"], name
        result = simulate(sc, name)
        assert result.engine == "compiled-plant" and np.all(np.isfinite(result.q)), name


def test_the_model_based_baselines_alone_load_a_model():
    """The model-based baselines are the laws whose modules need Pinocchio: each, built for a
    scenario, holds a model of its own loaded from the URDF (never the plant's object), and
    lives in baselines/; every other law's source names none."""
    import pinocchio as pin

    sc = load_scenario("puma", {"run.duration": 0.01, "startup.hold": 0.0})
    for name in MODEL_BASED:
        module = registry._modules()[name]
        assert module.__name__.startswith("tdetsm_cli.control.baselines."), name
        law = registry.build(name, sc)
        assert isinstance(law.model, pin.Model) and law.model is not sc.robot.model, name
        assert law.model.nv == sc.n and list(law.model.names) == list(sc.robot.model.names)
    for name in MODEL_FREE:
        source = inspect.getsource(registry._modules()[name])
        assert "pinocchio" not in source.replace("no pinocchio", "").replace("never pinocchio", "")
        assert "load_robot" not in source and "robots" not in source.split('"""', 2)[2], name


@pytest.mark.parametrize("scenario", PAPER_SCENARIOS)
@pytest.mark.parametrize("law", LAWS)
def test_every_law_runs_every_paper_scenario_at_its_shipped_gains(law, scenario):
    """Each law at the gains the scenario ships ([control.NAME], else the law's defaults):
    the whole run finishes (no divergence: SimulationDiverged would fail the test) with a
    finite error below the scenario's divergence bound at every instant."""
    sc = load_scenario(scenario)
    result = simulate(sc, law)
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau))
    assert np.max(np.abs(result.q_des - result.q)) < sc.divergence_error


def test_compare_runs_every_law_in_one_table(tmp_path):
    """The issue's command: one table of RMS and one of the other metrics, nine rows each,
    each law under its label, every row ok and carrying every metric."""
    names = "hsia,tsm,ntsm,sta,asmc,pid,adrc,ctc,slotine-li"
    out = tdetsm("compare", "puma", "--controllers", names, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("┏") == 2  # the RMS, the other metrics
    for name in names.split(","):
        assert registry.LABELS[name] in out.stdout, name
    rep = json.loads(
        tdetsm("compare", "puma", "--controllers", names, "--json", cwd=tmp_path).stdout
    )
    assert [r["controller"] for r in rep["rows"]] == names.split(",")
    assert all(r["status"] == "ok" for r in rep["rows"])
    sc = load_scenario("puma")
    for row in rep["rows"]:
        assert len(row["rms"]) == len(row["max"]) == 3 and len(row["tau_rms"]) == sc.n
        assert all(0.0 <= x <= 1.0 for x in row["saturated_share"])
        assert all(x >= 0.0 for x in row["chattering"])
        assert all(m >= r for m, r in zip(row["max"], row["rms"], strict=True))  # max >= rms


@pytest.mark.parametrize(
    "table, key, rule",
    [
        ("[control.ntsm]\np = 2.0\nq = 3.0", "control.ntsm.p", "p/q must lie in (1, 2)"),
        ("[control.ntsm]\np = 7.0\nq = 3.0", "control.ntsm.p", "p/q must lie in (1, 2)"),
        ("[control.ntsm]\nspeed = 1.0", "control.ntsm.speed", "not a gain of this law"),
        ("[control.ntsm]\nk = -1.0", "control.ntsm.k", "in [0, inf)"),
        ("[control.sta]\nk1 = -1.0", "control.sta.k1", "got -1"),
        ("[control.asmc]\nmu = -1.0", "control.asmc.mu", "got -1"),
        ("[control.pid]\nk_i = -5.0", "control.pid.k_i", "got -5"),
        ("[control.adrc]\nomega_o = 0.0", "control.adrc.omega_o", "in (0, inf]"),
        ("[control.adrc]\nomega_o = nan", "control.adrc.omega_o", "got nan"),
        ("[control.adrc]\nomega_o = -100.0", "control.adrc.omega_o", "got -100"),
        ("[control.ctc]\nmodel_error = 0.0", "control.ctc.model_error", "in (0, inf)"),
        ("[control.ctc]\nmodel_error = -1.0", "control.ctc.model_error", "in (0, inf)"),
        ("[control.ctc]\nk_i = -1.0", "control.ctc.k_i", "in [0, inf)"),
        ("[control.ctc]\nfriction_error = -1.0", "control.ctc.friction_error", "in [0, inf)"),
        ("[control.ctc]\nfriction_width = 0.0", "control.ctc.friction_width", "in (0, inf)"),
        ("[control.slotine-li]\nadapt = -1.0", "control.slotine-li.adapt", "in [0, inf)"),
        ("[control.slotine-li]\nmodel_error = 0.0", "control.slotine-li.model_error", "(0, inf)"),
        ("[control.slotine-li]\nfriction = 0.5", "control.slotine-li.friction", "whole number"),
        ("[control.slotine-li]\nfriction = 2", "control.slotine-li.friction", "in [0, 1]"),
        ("[control.slotine-li]\nfriction_width = [1.0]", "slotine-li.friction_width", "list of 2"),
        ("[control]\npid = 5.0", "control.pid", "must be a table of pid's gains"),
        ("[control.pid]\nk_p = [1.0, 2.0, 3.0]", "control.pid.k_p", "a list of 2"),
    ],
)
def test_a_bad_gain_of_a_law_is_one_line_naming_it_before_anything_runs(tmp_path, table, key, rule):
    (tmp_path / "s.toml").write_text(f'extends = "sim-two"\n{table}\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "s.toml")
    assert key in str(info.value) and rule in str(info.value), str(info.value)
    out = tdetsm("run", "s.toml", "--controller", "tsm", "--out", "out", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_laws_gains_from_the_scenario_reach_the_law():
    """[control.ntsm] k = 50 is what the built law holds; other laws keep their defaults."""
    sc = load_scenario("sim-two", {"control.ntsm.k": 50.0})
    assert np.array_equal(sc.laws["ntsm"]["k"], [50.0, 50.0])
    assert not np.array_equal(load_scenario("sim-two").laws["ntsm"]["k"], [50.0, 50.0])
    a, b = simulate(sc, "ntsm"), simulate(load_scenario("sim-two"), "ntsm")
    assert not np.array_equal(a.tau, b.tau)


def test_asmcs_adaptive_gain_is_logged_like_the_other_terms():
    """K(t) is in the result (and a saved run) as n_hat is: asmc's, at every instant, never
    below mu; NaN for a law without one (the compiled family included)."""
    sc = load_scenario("sim-two", {"run.duration": 1.0})
    r = simulate(sc, "asmc")
    mu = sc.laws["asmc"]["mu"]
    assert r.K.shape == r.q.shape and np.all(np.isfinite(r.K)) and np.all(mu <= r.K)
    assert np.ptp(r.K[:, 0]) > 0  # it adapts
    assert np.all(np.isnan(simulate(sc, "tsm").K)) and np.all(np.isnan(simulate(sc, "ntsm").K))


def test_bench_names_the_law_whose_run_diverged(tmp_path):
    (tmp_path / "s.toml").write_text('extends = "sim-two"\n[control.ntsm]\nb = 1e308\n')
    out = tdetsm("bench", "s.toml", "--laws", "--duration", "0.1", cwd=tmp_path)
    assert out.returncode == 1 and len(out.stderr.splitlines()) == 1
    assert out.stderr.startswith("tdetsm: bench s.toml --controller ntsm: diverged at t = ")


def test_rerun_of_a_law_with_the_compiled_engine_names_run_json(tmp_path):
    out = tdetsm("run", "sim-two", "-c", "asmc", "--duration", "0.1", "--out", "r", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    meta = json.loads((tmp_path / "r" / "run.json").read_text())
    assert meta["engine"] == "compiled-plant"
    (tmp_path / "r" / "run.json").write_text(json.dumps({**meta, "engine": "compiled"}))
    out = tdetsm("rerun", "r", cwd=tmp_path)
    assert out.returncode == 2 and len(out.stderr.splitlines()) == 1
    assert out.stderr.startswith("tdetsm: error: r/run.json: engine: engine 'compiled': only")
    (tmp_path / "r" / "run.json").write_text(json.dumps({**meta, "controller": "ntsm "}))
    out = tdetsm("plot", "r", "-o", "x.png", cwd=tmp_path)
    assert out.returncode == 2 and "r/run.json: controller: must be a controller's" in out.stderr


SHIPPED = Path(__file__).resolve().parents[1] / "docs" / "league"


def _shipped(suite: str) -> dict:
    return json.loads((SHIPPED / f"{suite}.json").read_text(encoding="utf-8"))


def _figures(x, path=""):
    """Every number of a league table, by its path."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _figures(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _figures(v, f"{path}[{i}]")
    elif isinstance(x, float):
        yield path, x


# The shipped tables were computed on one machine; another computes the same runs with other
# round-off (glibc picks FMA or plain kernels for exp and pow by CPU, and pip picks the
# library versions), which stick-slip then amplifies.  Measured between two machines: 1.8e-4
# relative on sim-one's means, 1e-2 on the SCARAs' and puma's; ranks equal on sim-one.  On
# the machine that wrote them the figures are equal to the bit.
SIM_ONE_RTOL = 1e-3


def test_the_shipped_league_of_sim_one_is_what_the_league_computes():
    """docs/league/paper.json (the docs' tables) against the league run again on its first
    scenario: every rank equal, every mean and interval bound within SIM_ONE_RTOL."""
    from tdetsm_cli.faces.cli import _finite
    from tdetsm_cli.studies import league as lg

    stored = _shipped("paper")
    suite = lg.load_suite("paper")
    assert stored["suite"] == {"name": "paper", "version": suite.version, "plants": suite.plants}
    first = replace(suite, entries=suite.entries[:1])
    got = _finite(lg.league(first, threads=2)["scenarios"][0])
    want = stored["scenarios"][0]
    assert [(r["key"], r["rank"]) for r in got["rows"]] == [
        (r["key"], r["rank"]) for r in want["rows"]
    ]
    for g, w in zip(got["rows"], want["rows"], strict=True):
        for name in ("rms_norm", "max_norm", "tau_rms_norm", "chattering_norm"):
            for (where, a), (_, b) in zip(_figures(g[name]), _figures(w[name]), strict=True):
                assert a == pytest.approx(b, rel=SIM_ONE_RTOL), f"{g['key']} {name}{where}"


@pytest.mark.slow
@pytest.mark.parametrize("suite", ["paper", "hardware", "frictionless"])
def test_every_shipped_league_is_what_the_league_computes(suite):
    """On the machine that wrote docs/league (tools/gen_league_docs.py says how), bit for bit."""
    from tdetsm_cli.faces.cli import _finite
    from tdetsm_cli.studies import league as lg
    from tdetsm_cli.studies.metrics import TIMING

    rep = _finite(lg.league(lg.load_suite(suite), threads=2))
    rep.pop(TIMING)
    stored = _shipped(suite)
    stored.pop(TIMING, None)
    assert json.dumps(rep) == json.dumps(stored)


@pytest.mark.slow
def test_the_shipped_robustness_table_is_what_the_study_computes():
    """docs/league/robustness-puma.json (docs/workbench.md's robustness table and its
    figures) against the study run again: 128 runs, 13 s on 2 cores; every median and worst
    RMS within 2 % (another machine's round-off, as for the league)."""
    from tdetsm_cli.studies import robustness as study

    stored = _shipped("robustness-puma")
    box = study.make_box()  # the default box, as the command without a range option
    planned = study.plan("puma", box, stored["runs"], ["hsia", "jin", "tsm", "ntsm"])
    rep = study.run_plan(planned, 2).report()
    for got, want in zip(rep["controllers"], stored["controllers"], strict=True):
        assert got["bounded"] == want["bounded"]
        assert got["median_rms"] == pytest.approx(want["median_rms"], rel=0.02)
        assert got["worst_rms"] == pytest.approx(want["worst_rms"], rel=0.02)
