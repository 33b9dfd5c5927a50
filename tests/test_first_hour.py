"""A user's first hour (issue 23): one override for any key, sweeps of any numeric key, a
divergence that names the TDE condition, tuned scenarios that travel, plug-ins that import
their own modules."""

from __future__ import annotations

import json

import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate


def test_set_overrides_any_key_as_the_file_would(tmp_path):
    out = tdetsm(
        "run", "sim-one", "--duration", "0.2", "--set", "control.k_p=2500", "--set",
        "control.k_d=100", "--json", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    (tmp_path / "s.toml").write_text('extends = "sim-one"\n[control]\nk_p = 2500.0\nk_d = 100.0\n')
    want = simulate(load_scenario(tmp_path / "s.toml", {"run.duration": 0.2}), "tsm").rms()
    assert json.loads(out.stdout)["rows"][0]["rms"] == pytest.approx(want * 1e3, rel=0, abs=0)


@pytest.mark.parametrize(
    "args, says",
    [
        (["--set", "control.foo=1"], "control.foo (from --set control.foo): unknown key"),
        (["--set", "control.k_p=-1"], "control.k_p (from --set control.k_p): must be >= 0"),
        (["--set", "kp=1"], "expected KEY=VALUE with a dotted scenario key"),
        (["--set", "control.gamma=0.5", "--gamma", "0.4"], "given by --gamma too"),
        (["--set", "friction.coulomb=[1, 2, 3]"], "friction.coulomb"),
    ],
)
def test_a_bad_set_is_one_line_naming_the_key(tmp_path, args, says):
    out = tdetsm("run", "sim-one", *args, cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "", out.stderr
    assert out.stderr.count("\n") == 1 and says in out.stderr, out.stderr


@pytest.mark.parametrize("command", ["compare", "robustness", "tune"])
def test_set_is_on_every_command_that_runs_a_scenario(tmp_path, command):
    out = tdetsm(command, "sim-one", "--set", "control.nothing=1", cwd=tmp_path)
    assert out.returncode == 2 and "control.nothing (from --set control.nothing)" in out.stderr


def test_sweep_takes_any_numeric_key_and_a_plugins_option(tmp_path):
    from pathlib import Path

    out = tdetsm(
        "sweep", "sim-one", "--duration", "0.3", "--param", "control.k_p=400:1800:700", "--json",
        cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert rep["param"] == "control.k_p" and rep["values"] == [400.0, 1100.0, 1800.0]
    for v, rms in zip(rep["values"], rep["rms"], strict=True):
        sc = load_scenario("sim-one", {"run.duration": 0.3, "control.k_p": v})
        assert rms == pytest.approx(simulate(sc, "tsm").rms() * 1e3, rel=0, abs=0)
    example = Path(__file__).parents[1] / "docs" / "examples" / "boundary_layer.py"
    out = tdetsm(
        "sweep", "sim-one", "--duration", "0.3", "-c", f"{example}:BoundaryLayerTDE",
        "--param", "control.options.phi=0.001,0.01", "--json", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rms = json.loads(out.stdout)["rms"]
    assert rms[0] != rms[1]  # the option reached the plug-in
    out = tdetsm("sweep", "sim-one", "--param", "control.none=1,2", cwd=tmp_path)
    assert out.returncode == 2 and "control.none (from --param control.none 1)" in out.stderr


def test_a_divergence_names_the_tde_condition_where_it_is_broken(tmp_path):
    out = tdetsm("run", "sim-one", "--m-bar", "5", cwd=tmp_path)
    assert out.returncode == 1 and out.stderr.count("\n") == 1
    assert "the TDE condition (Lemma 2) is broken at the scenario's M_bar" in out.stderr
    assert "max ||I - M^-1 M_bar|| = 4 " in out.stderr  # |1 - 5 / 1.0| for the 1 kg m^2 arm


def test_a_tuned_scenario_extends_a_shipped_one_by_its_name(tmp_path):
    from tdetsm_cli.scenario.paths import data_dir
    from tdetsm_cli.studies.tune import extends_target

    assert extends_target(str(data_dir("scenarios") / "track.toml")) == "track"
    (tmp_path / "mine.toml").write_text('extends = "track"\n')
    assert extends_target(str(tmp_path / "mine.toml")) == str((tmp_path / "mine.toml").resolve())


def test_the_tuner_says_when_its_m_bar_breaks_lemma_2():
    from tdetsm_cli.studies.tune import lemma2_note

    broken = {"tde_condition": {"max": 1.8, "share_below_1": 0.03}}
    assert "on 3 % of the trajectory only" in lemma2_note(broken) and "--guard" in (
        lemma2_note(broken)
    )
    assert lemma2_note({"tde_condition": {"max": 0.5, "share_below_1": 1.0}}) is None


def test_the_examples_ship_and_run_from_any_folder(tmp_path):
    """tdetsm examples copies the docs' examples out of the installed package; the README's
    batch then runs from any folder.  A file already there is refused, nothing written."""
    out = tdetsm("examples", "ex", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in (tmp_path / "ex").iterdir()) == [
        "boundary_layer.py",
        "study.toml",
    ]
    dry = tdetsm("batch", "ex/study.toml", "--dry-run", cwd=tmp_path)
    assert dry.returncode == 0 and "27 runs" in dry.stdout, dry.stderr
    (tmp_path / "ex" / "study.toml").write_text("mine")
    again = tdetsm("examples", "ex", cwd=tmp_path)
    assert again.returncode == 2 and "exists already" in again.stderr
    assert (tmp_path / "ex" / "study.toml").read_text() == "mine"


def test_units_follow_each_joints_type(tmp_path):
    """panda's fingers slide: their errors are lengths (report.length_unit, mm by default),
    their efforts forces (N), in the table, --json and the figures; the arm's joints keep the
    angle unit (issue 23: the fingers' metres were printed as if radians)."""
    from tdetsm_cli.faces import plots
    from tdetsm_cli.loop.engines import run_controllers
    from tdetsm_cli.studies import metrics

    over = {"robot.urdf": "panda", "run.duration": 0.3}
    sc = load_scenario("track", over)
    assert sc.robot.prismatic == (False,) * 7 + (True, True)
    assert sc.column_units == ["1e-3 deg"] * 7 + ["1e-3 m"] * 2
    res = simulate(sc, "tsm")
    rep = metrics.comparison(sc, {"tsm": res})
    rms = rep["rows"][0]["rms"]
    assert rms[:7] == pytest.approx(list(res.rms()[:7] * 180e3 / 3.141592653589793), rel=1e-15)
    assert rms[7:] == pytest.approx(list(res.rms()[7:] * 1e3), rel=1e-15)
    assert rep["units"][-1] == "1e-3 m" and rep["effort_units"][-2:] == ["N", "N"]
    assert rep["unit"] == "1e-3 deg; 1e-3 m for panda_finger_joint1, panda_finger_joint2"
    um = load_scenario("track", {**over, "report.length_unit": "um"})
    assert um.column_units[-1] == "1e-6 m" and um.column_scales[-1] == 1e6
    fig = plots.comparison(sc, run_controllers(sc, ["tsm"]))
    assert fig.axes[-1].get_ylabel().endswith("(1e-3 m)") and fig.axes[0].get_ylabel().endswith(
        "(1e-3 deg)"
    )
    out = tdetsm("run", "track", "--robot", "panda", "--set", "report.length_unit=km", cwd=tmp_path)
    assert out.returncode == 2 and "report.length_unit" in out.stderr
    revolute = load_scenario("puma")
    assert revolute.unit_label == "1e-3 deg" and revolute.effort_units == ["N m"] * 3


def test_a_batch_and_its_summary_give_a_prismatic_joints_error_as_a_length(tmp_path):
    """results.csv names a prismatic joint's error columns _m (SI metres) and its force's _N,
    and summarize gives the errors in mm beside the angles of the revolute joints, saying so
    in the group's unit."""
    import csv

    (tmp_path / "p.toml").write_text(
        '[batch]\nscenarios = ["track"]\ncontrollers = ["tsm"]\nseeds = 1\n[batch.set]\n'
        '"run.duration" = 0.3\n"robot.urdf" = "panda"\n'
    )
    assert tdetsm("batch", "p.toml", "--out", "r", cwd=tmp_path).returncode == 0
    (row,) = list(csv.DictReader((tmp_path / "r" / "results.csv").open()))
    assert "rms_panda_finger_joint1_m" in row and "rms_panda_joint1_rad" in row
    # a finger's effort is a force: its column in N, the arm's torques in N m
    assert float(row["tau_rms_panda_finger_joint1_N"]) > 0 and "tau_rms_panda_joint1_Nm" in row
    assert "tau_rms_panda_finger_joint1_Nm" not in row
    out = tdetsm("summarize", "r", "--json", cwd=tmp_path)
    group = json.loads(out.stdout)["groups"][0]
    assert group["unit"] == "1e-3 deg; 1e-3 m for panda_finger_joint1, panda_finger_joint2"
    finger = group["rms"]["panda_finger_joint1"]["mean"]
    assert finger == float(row["rms_panda_finger_joint1_m"]) * 1e3
    arm = group["rms"]["panda_joint2"]["mean"]
    assert arm == pytest.approx(float(row["rms_panda_joint2_rad"]) * 180e3 / 3.141592653589793)
