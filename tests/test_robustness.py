"""tdetsm robustness: N plants drawn from a box, on the batch machinery (robustness.py).

Each test can fail: the figures are recomputed from the runs themselves, the draws are held
to one plant per seed, the numbers to the workers, the share bounded to the TDE's own
stability condition, and every bad input to one line and exit 2 with nothing on stdout."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.errors import UserInputError
from tdetsm_cli.faces.cli import RANGES
from tdetsm_cli.faces.plots import robustness as robustness_figure
from tdetsm_cli.scenario.scenarios import UNITS
from tdetsm_cli.studies import robustness as study
from tdetsm_cli.studies.metrics import TIMING

SHORT = {"run.duration": 2.0}  # sim-two: 1 s hold + 2 s of trajectory


def short_box(**ranges) -> study.Box:
    return study.make_box(
        {f"--{k.replace('_', '-')}": v for k, v in ranges.items()},
        fixed=SHORT,
        fixed_origin={"run.duration": "--duration"},
    )


def test_the_range_options_are_the_studys():
    assert set(RANGES) == set(study.RANGE_OPTIONS)


def test_share_median_and_worst_are_the_runs_own_recomputed_alone():
    """sim-two (sensor noise: the seed matters) on the default box.  Every run is recomputed
    alone with simulate() from the overrides the study reports for its seed: the RMS
    figures are equal bit for bit, and the median and worst are those of the recomputed
    runs.  The plant of a seed is the same for both controllers (the same overrides)."""
    res = study.run("sim-two", short_box(), 5, ["hsia", "tsm"], workers=2)
    assert [d.seed for d in res.draws] == [1, 2, 3, 4, 5]
    assert set(res.draws[0].params) == {"friction.scale", "control.m_bar"}
    # the draws stay inside the default box
    factors = [d.params["friction.scale"] for d in res.draws]
    assert all(0.5 <= f <= 1.5 for f in factors) and len(set(factors)) == 5
    for c in res.controllers:
        alone = np.array(
            [simulate(load_scenario("sim-two", d.overrides), c.controller).rms() for d in res.draws]
        )
        assert c.status == ("bounded",) * 5 and c.share == 1.0
        assert np.array_equal(c.rms, alone)  # bit for bit
        assert np.array_equal(c.median, np.median(alone, axis=0))
        assert np.array_equal(c.worst, alone.max(axis=0))
        assert c.rms[c.worst_per_column[0], 0] == alone[:, 0].max()
    rep = res.report()
    k = UNITS[res.scenario.unit]
    tsm = rep["controllers"][1]
    assert tsm["median_rms"] == [float(x) * k for x in res.controllers[1].median]
    worst = tsm["worst_run"]
    rerun = simulate(load_scenario("sim-two", worst["overrides"]), "tsm").rms()
    assert [float(x) * k for x in rerun] == worst["rms"]  # the worst run, rerun from the report


def test_a_box_of_zero_width_is_one_plant_for_every_seed():
    """lo = hi: every draw is the scenario's own value times 1 (exact), so on sim-one (no
    sensor noise: the seed draws nothing else) every seed is one plant: median = worst = the
    scenario's run, bit for bit.  On sim-two the seed still draws the sensor noise."""
    res = study.run("sim-one", study.make_box({"--friction": "1:1", "--m-bar": "1:1"}), 4)
    for c in res.controllers:
        one = simulate(load_scenario("sim-one"), c.controller).rms()
        assert np.array_equal(c.rms, np.tile(one, (4, 1)))
        assert np.array_equal(c.median, c.worst)
    noisy = study.run("sim-two", short_box(friction="1:1", m_bar="1:1"), 3, ["tsm"])
    assert len({tuple(r) for r in noisy.controllers[0].rms}) == 3


def test_one_worker_and_two_give_the_same_numbers_bit_for_bit(tmp_path):
    args = ["robustness", "sim-two", "--duration", "2", "--runs", "6", "--json"]
    one = tdetsm(*args, "--workers", "1", cwd=tmp_path)
    two = tdetsm(*args, "--workers", "2", cwd=tmp_path)
    assert one.returncode == two.returncode == 0, one.stderr + two.stderr
    a, b = json.loads(one.stdout), json.loads(two.stdout)
    a.pop(TIMING), b.pop(TIMING)
    assert a == b
    assert [c["controller"] for c in a["controllers"]] == ["hsia", "jin", "tsm"]
    assert len({json.dumps(r) for r in a["controllers"][2]["rms"]}) == 6  # 6 plants


def test_the_share_bounded_follows_the_tde_condition_on_sim_one(tmp_path):
    """On sim-one (one joint, inertia I = 1.0 kg m^2 about it) the TDE's condition (Lemma 2)
    is |1 - M_bar / I| < 1, that is 0 < M_bar < 2 kg m^2.  With M_bar drawn from 0.5 to 3
    (the scenario's 0.5 x U(1, 6)) every run below 1.8 stays bounded and every run above
    2.3 diverges, for Hsia's law and the proposed one (the margins: the boundary measured at
    2.05-2.1, where friction and the 1 ms period blur it).  The share bounded counts them,
    the medians are over the bounded runs only, and the figure counts the diverged ones."""
    out = tdetsm(
        "robustness", "sim-one", "--m-bar", "1:6", "--runs", "16", "--controllers",
        "hsia,tsm", "--json", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr  # a diverged run is a result, not an error
    rep = json.loads(out.stdout)
    m_bar = [d["params"]["control.m_bar"] for d in rep["draws"]]
    assert min(m_bar) < 1.8 and max(m_bar) > 2.3  # both sides drawn
    for c in rep["controllers"]:
        for m, s in zip(m_bar, c["status"], strict=True):
            if m < 1.8:
                assert s == "bounded", (c["controller"], m)
            if m > 2.3:
                assert s == "diverged", (c["controller"], m)
        bounded = [r for r in c["rms"] if r is not None]
        assert c["bounded"] == len(bounded) and c["bounded_share"] == len(bounded) / 16
        assert c["median_rms"] == [float(np.median([r[0] for r in bounded]))]
        assert c["diverged"] == 16 - len(bounded) > 0
        assert all("diverged at t = " in r["reason"] for r in c["not_bounded"])
    fig = robustness_figure(rep)
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    lost = rep["controllers"][1]["diverged"]
    assert labels[1] == f"tsm\n({lost} diverged)"


def test_actuator_delay_up_to_2l_does_not_improve_the_proposed_law():
    """scara-circle, the proposed law (13).  A delay d holds the torque the TDE assumes
    acted over the last period off the plant for d (up to two periods): it takes phase from
    the loop, and the TSM term sig(s)^gamma, whose gain grows without bound as s -> 0, is
    what feels it.  Every run of the box [0, 2 L] stays bounded (no better than the
    zero-delay box's 4 of 4), its median RMS is above the zero-delay RMS and its worst is
    over 1.5 times it, per axis (measured: 2.0-3.6 times over seeds 1-4)."""
    fixed, where = {"run.duration": 1.0}, {"run.duration": "--duration"}
    zero = study.run(
        "scara-circle", study.make_box({"--delay": "0:0"}, None, fixed, where), 4, ["tsm"]
    )
    late = study.run(
        "scara-circle", study.make_box({"--delay": "0:0.002"}, None, fixed, where), 4, ["tsm"]
    )
    z, d = zero.controllers[0], late.controllers[0]
    assert np.array_equal(z.median, z.worst)  # one plant: no noise, no other draw
    assert d.share <= z.share == 1.0
    assert np.all(d.median > z.median) and np.all(d.worst > 1.5 * z.worst)
    delays = [x.params["actuator.delay"] for x in late.draws]
    assert all(0.0 <= x <= 0.002 for x in delays) and max(delays) > 0.001


def test_the_table_fits_80_columns_and_names_the_worst_run(tmp_path):
    out = tdetsm(
        "robustness", "sim-one", "--runs", "3", "--friction", "0.8:1.2", "--plot", "r.svg",
        cwd=tmp_path, env={"COLUMNS": "80"},
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "3/3" in out.stdout and "median" in out.stdout and "worst" in out.stdout
    assert "tsm: worst run seed " in out.stdout and "friction.scale = " in out.stdout
    assert (tmp_path / "r.svg").stat().st_size > 0 and "figure: r.svg" in out.stdout


def test_a_box_file_draws_any_key_and_sets_values(tmp_path):
    """The box file's [batch.random] (any key, the batch grammar) joins the options, its
    [batch.set] holds for every run: the draws are the batch's (seed and key only)."""
    box = tmp_path / "box.toml"
    box.write_text(
        '[batch.random]\n"friction.viscous" = { scale = [0.9, 1.1] }\n[batch.set]\nduration = 1.0\n'
    )
    b = study.make_box({"--delay": "0:0.001"}, box)
    res = study.run("sim-one", b, 3, ["tsm"])
    for d in res.draws:
        assert d.overrides["run.duration"] == 1.0
        assert 0.0 <= d.params["actuator.delay"] <= 0.001
        assert 13.5 <= d.params["friction.viscous"] <= 16.5  # sim-one's 15 N m s/rad x U
    assert res.scenario.duration == 1.0
    again = study.run("sim-one", b, 3, ["hsia", "tsm"])  # more controllers: the same plants
    assert [d.params for d in again.draws] == [d.params for d in res.draws]
    assert np.array_equal(again.controllers[1].rms, res.controllers[0].rms)


def test_stiffness_scales_the_drive_trains_of_a_scenario_that_has_them():
    """--stiffness draws drive.stiffness per joint on scara-flex (planned: the draws are what
    is checked); a scenario without [drive] has nothing to scale, and says so naming the
    option."""
    p = study.plan("scara-flex", study.make_box({"--stiffness": "0.5:1.5"}), 3, ["tsm"])
    nominal = p.scenario.drive.stiffness
    for r in p.batch.runs:
        ratio = np.array(r.params["drive.stiffness"]) / nominal
        assert np.all((ratio >= 0.5) & (ratio <= 1.5)) and ratio[0] != ratio[1]
        assert np.array_equal(p.batch.scenarios[r.run_id].drive.stiffness, ratio * nominal)
    with pytest.raises(UserInputError, match=re.escape("--stiffness 0.5:1.5: scara-circle has")):
        study.plan("scara-circle", study.make_box({"--stiffness": "0.5:1.5"}), 3)


def box_file(tmp_path, text: str) -> str:
    (tmp_path / "box.toml").write_text(text)
    return "box.toml"


BAD = [
    (["--runs", "0"], "--runs"),
    (["--runs", "200000"], "at most 100,000 runs"),
    (["--delay", "1:0"], "--delay '1:0': needs LO <= HI"),
    (["--delay", "abc"], "--delay 'abc': not a range LO:HI"),
    (["--delay", "0:1:2"], "--delay '0:1:2': not a range LO:HI"),
    (["--friction", "nan:1"], "--friction 'nan:1': LO and HI must be finite"),
    (["--delay", "0:0.003"], "actuator.delay (from --delay 0:0.003): must be in [0, 0.002]"),
    (["--payload", "-1:1"], "robot.payload (from --payload -1:1)"),
    (["--m-bar", "0:1"], "control.m_bar (from --m-bar 0:1): must be > 0"),
    (["--friction", "-0.5:1"], "friction.scale (from --friction -0.5:1): must be >= 0"),
    (["--duration", "-1"], "run.duration (from --duration)"),
    (["--controllers", " "], "--controllers: empty"),
    (["--controllers", "tsm,tsm"], "--controllers: tsm is listed twice"),
    (["--controllers", "tsm,nope"], "--controllers"),
    (["--plot", "fig.txt"], "--plot fig.txt: the file must end in .png, .pdf or .svg"),
    (["--plot", "no/such/fig.png"], "no folder"),
    (["--box", "missing.toml"], "missing.toml: cannot be read"),
]
BAD_BOXES = [
    ('[batch]\nscenario = "puma"\n', "box.toml: batch.scenario: not a key of a box file"),
    ("[other]\nx = 1\n", "box.toml: a box file has a [batch.random] table"),
    ("[batch.random]\npayload = { uniform = [2, 1] }\n", "payload: uniform = [lo, hi] needs lo"),
    ("[batch.random]\npayload = { wide = [0, 1] }\n", "box.toml: batch.random.payload: must"),
    ("[batch.random]\nnot_a_key = { uniform = [0, 1] }\n", "box.toml: batch.random.not_a_key"),
    ('[batch.random]\n"friction.scale" = { uniform = [0, 1] }\n', "which --friction"),
    ('[batch.random]\n"run.seed" = { choice = [1, 2] }\n', "the seeds are --runs'"),
    ("[batch.set]\nduration = 1.0\n", "batch.random: missing or empty"),
    ("[batch.set]\nduration = { a = 1 }\n", "box.toml: batch.set.duration: must be a number"),
    ("[batch.random]\ndelay = { uniform = [0, 1] }\n", "box.toml"),
]


@pytest.mark.parametrize(("args", "needle"), BAD)
def test_bad_inputs_are_one_line_exit_2_and_nothing_on_stdout(tmp_path, args, needle):
    out = tdetsm("robustness", "scara-circle", "--runs", "2", *args, cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert needle in out.stderr, out.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize(("text", "needle"), BAD_BOXES)
def test_bad_box_files_are_one_line_naming_the_file_and_key(tmp_path, text, needle):
    name = box_file(tmp_path, text)
    args = ["--friction", "0.5:1"] if "--friction" in needle else []
    out = tdetsm("robustness", "scara-circle", "--runs", "2", "--box", name, *args, cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert needle in out.stderr, out.stderr


def test_a_scale_of_a_tuned_gain_scales_the_tuned_values():
    """track writes control.m_bar = "tuned": the default box's M_bar scale draws around the
    values the robot's tuned gains resolve to (it was refused, naming a key never written)."""
    p = study.plan("track", study.make_box({}), 2, ["tsm"])
    tuned = p.scenario.gains.m_bar
    for r in p.batch.runs:
        ratio = np.array(r.params["control.m_bar"]) / tuned
        assert np.all((ratio >= 0.5) & (ratio <= 1.5))
