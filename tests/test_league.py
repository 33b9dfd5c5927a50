"""The league (league.py): suites, plants drawn with common random numbers, several metrics
normalized by the reference, intervals and shared ranks."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pytest
from test_cli import tdetsm
from test_lawtune import PLUGIN

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.control import registry
from tdetsm_cli.studies import league as lg
from tdetsm_cli.studies.metrics import TIMING

SUITE = textwrap.dedent(
    """
    name = "test"
    version = 3
    plants = 3
    [box]
    "friction.scale" = { uniform = [0.8, 1.2] }
    [[entry]]
    scenario = "sim-one"
    set = { "run.duration" = 0.6, "startup.hold" = 0.0 }
    """
)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("suite")
    (folder / "suite.toml").write_text(SUITE)
    suite = lg.load_suite(str(folder / "suite.toml"))
    one = lg.league(suite, threads=1)
    two = lg.league(suite, threads=2)
    return suite, one, two


def test_the_same_suite_gives_the_same_report_bit_for_bit_on_any_number_of_workers(report):
    _, one, two = report
    one, two = dict(one), dict(two)
    one.pop(TIMING), two.pop(TIMING)
    assert json.dumps(one) == json.dumps(two)
    assert one["suite"] == {"name": "test", "version": 3, "plants": 3}


def test_every_law_and_the_reference_meet_the_same_plants(report):
    """The rows: the reference (13) at the paper's gains, then every built-in that runs the
    scenario; the reference's normalized metrics are 1 exactly on every plant."""
    _, rep, _ = report
    (table,) = rep["scenarios"]
    keys = [r["key"] for r in table["rows"]]
    assert keys[0] == lg.REFERENCE_KEY and set(keys[1:]) == set(registry.names())
    ref = table["rows"][0]
    for name, (_, _, normalized) in lg.METRICS.items():
        if normalized:
            assert ref[f"{name}_plants"] == [1.0] * 3
            assert ref[f"{name}_norm"] == {"mean": 1.0, "low": 1.0, "high": 1.0, "n": 3}


def test_a_rows_figures_are_its_own_runs_on_the_drawn_plants(report):
    """Plant k draws friction.scale from k alone, in [0.8, 1.2], sensor seed k; a row's
    normalized RMS on plant k is its run's RMS over the reference's on that plant."""
    suite, rep, _ = report
    (entry,) = suite.entries
    (table,) = rep["scenarios"]
    row = next(r for r in table["rows"] if r["key"] == "jin")
    base = load_scenario(entry.scenario, entry.set)
    for k in (1, 2, 3):
        plant = lg.plant_overrides(entry, base, k)
        assert plant["run.seed"] == k and 0.8 <= plant["friction.scale"] <= 1.2
        sc = load_scenario(entry.scenario, {**entry.set, **row["overrides"], **plant})
        ref_sc = load_scenario(entry.scenario, {**entry.set, **plant})
        ratio = np.mean(simulate(sc, "jin").rms() / simulate(ref_sc, "tsm").rms())
        assert row["rms_plants"][k - 1] == pytest.approx(float(ratio), rel=1e-12)
    draws = {lg.plant_overrides(entry, base, k)["friction.scale"] for k in (1, 2, 3)}
    assert len(draws) == 3  # three different plants


def test_the_interval_is_students_t_and_overlapping_laws_share_a_rank():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    st = lg.interval(x)
    half = 2.364624251592785 * np.std(x, ddof=1) / math.sqrt(8)  # t(0.975, 7)
    assert st["mean"] == 4.5 and st["high"] - st["mean"] == pytest.approx(half, rel=1e-12)
    a = {"mean": 1.0, "low": 0.9, "high": 1.1}
    b = {"mean": 1.05, "low": 1.0, "high": 1.1}  # overlaps a
    c = {"mean": 2.0, "low": 1.8, "high": 2.2}  # wholly above a and b
    d = {"mean": 0.5, "low": 0.5, "high": 0.5}  # diverged somewhere: after every other
    assert lg.shared_ranks([a, b, c, d], [0, 0, 0, 1]) == [1, 1, 3, 4]
    assert lg.interval(np.array([1.0, math.inf]))["mean"] == math.inf


def test_the_overall_rank_is_by_the_geometric_mean_of_the_entries_per_plant(report):
    _, rep, _ = report
    (table,) = rep["scenarios"]
    for r in rep["rank"]:
        row = next(x for x in table["rows"] if x["key"] == r["key"])
        assert r["rms"]["mean"] == pytest.approx(row["rms_norm"]["mean"], rel=1e-12)
        assert set(r["rank"]) == set(lg.METRICS)
    assert rep["pareto"] and set(rep["pareto"]) <= {r["key"] for r in rep["rank"]}
    ranks = [r["rank"]["rms"] for r in rep["rank"]]
    assert ranks == sorted(ranks) and ranks[0] == 1


def test_a_law_that_diverges_ranks_after_every_law_that_does_not(tmp_path):
    (tmp_path / "s.toml").write_text(
        'extends = "sim-one"\n[run]\nduration = 0.3\n[startup]\nhold = 0.0\n'
        '[league.jin]\n"control.beta" = 1e12\n'
    )
    (tmp_path / "suite.toml").write_text(
        'version = 1\nplants = 2\n[[entry]]\nscenario = "s.toml"\n'
    )
    out = tdetsm("league", "--suite", "suite.toml", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout, parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))
    rank = {r["key"]: r for r in rep["rank"]}
    assert rank["jin"]["diverged_on"] and rank["jin"]["rank"]["rms"] == len(rank)
    assert rep["scenarios"][0]["plants"] == 1  # no box, no noise: one plant


def test_an_entry_where_the_reference_diverges_is_in_its_own_unit_and_out_of_the_rank(
    tmp_path,
):
    """Nothing can be divided by a diverged reference: that entry's figures are the metrics
    themselves and the overall rank is the other entries' alone, to the bit."""
    base = 'extends = "sim-one"\n[run]\nduration = 0.3\n[startup]\nhold = 0.0\n'
    (tmp_path / "s.toml").write_text(base)
    # 0.3 s of sim-one at a 1e-7 rad divergence bound: every law stops, the reference too,
    # except where a law holds the error below it (none does)
    (tmp_path / "lost.toml").write_text(base + "[report]\ndivergence_error = 1e-7\n")
    entries = '[[entry]]\nscenario = "s.toml"\n'
    (tmp_path / "one.toml").write_text("version = 1\nplants = 2\n" + entries)
    (tmp_path / "two.toml").write_text(
        "version = 1\nplants = 2\n" + entries + '[[entry]]\nscenario = "lost.toml"\n'
    )
    one = lg.league(lg.load_suite(str(tmp_path / "one.toml")), threads=1)
    two = lg.league(lg.load_suite(str(tmp_path / "two.toml")), threads=1)
    lost = two["scenarios"][1]
    assert not lost["normalized"] and lost["reference_diverged"] == lost["plants"] == 1
    assert json.dumps(two["rank"]) == json.dumps(one["rank"])
    assert "not in the overall rank" in lg.markdown(two)
    (tmp_path / "none.toml").write_text(
        'version = 1\nplants = 2\n[[entry]]\nscenario = "lost.toml"\n'
    )
    out = tdetsm("league", "--suite", "none.toml", cwd=tmp_path)
    assert out.returncode == 1 and out.stderr.count("\n") == 1 and "reference" in out.stderr
    assert out.stdout == ""


@pytest.mark.parametrize("value", ["1e308", "-1e308", "5e-324"])
def test_extreme_tuned_gains_are_a_diverged_row_or_one_line_naming_the_table(tmp_path, value):
    (tmp_path / "s.toml").write_text(
        'extends = "sim-one"\n[run]\nduration = 0.2\n[startup]\nhold = 0.0\n'
        f'[league.tsm]\n"control.beta" = {value}\n"control.m_bar" = {value}\n'
    )
    (tmp_path / "suite.toml").write_text(
        'version = 1\nplants = 1\n[[entry]]\nscenario = "s.toml"\n'
    )
    out = tdetsm("league", "--suite", "suite.toml", "--json", cwd=tmp_path)
    assert "Traceback" not in out.stderr
    if out.returncode == 2:
        assert len(out.stderr.splitlines()) == 1 and "league.tsm" in out.stderr, out.stderr
    else:
        assert out.returncode == 0, out.stderr
        rep = json.loads(out.stdout, parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))
        rank = {r["key"]: r for r in rep["rank"]}
        assert "tsm" in rank  # ran: diverged (1e308) or, at 5e-324, a slow loop that stays


def test_a_plugin_is_tuned_with_the_same_budget_and_placed_in_every_table(tmp_path):
    (tmp_path / "pd.py").write_text(PLUGIN)
    (tmp_path / "suite.toml").write_text(SUITE)
    out = tdetsm(
        "league", "--suite", "suite.toml", "-c", "pd.py:PD", "--budget", "8", "--json",
        cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    (tuned,) = rep["plugins"]
    assert tuned["controller"] == "pd.py:PD" and tuned["budget"] == 8
    row = next(r for r in rep["scenarios"][0]["rows"] if r["key"] == "pd.py:PD")
    assert row["gains"] == "tuned" and row["overrides"] == tuned["best"]
    assert any(r["key"] == "pd.py:PD" for r in rep["rank"])
    out = tdetsm("league", "--suite", "suite.toml", "-c", "pd.py:PD", "--budget", "8",
                 cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0 and "PD" in out.stdout


@pytest.mark.parametrize(
    "suite, says",
    [
        (None, "--suite nope: not a suite (one of paper, hardware, frictionless"),
        ('version = 1\n[[entry]]\nscenario = "missing"\n', "suite.toml: entry[1].scenario:"),
        ('version = 0\n[[entry]]\nscenario = "sim-one"\n', "suite.toml: version: must be"),
        ("version = 1\n", "suite.toml: entry: must be a non-empty list"),
        ('version = 1\n[box]\n"friction.scale" = { uniform = [2, 1] }\n[[entry]]\n'
         'scenario = "sim-one"\n', "suite.toml: box.friction.scale: uniform = [lo, hi] needs"),
        ('version = 1\nseeds = 3\n[[entry]]\nscenario = "sim-one"\n', "suite.toml: seeds: not"),
        ('version = 1\n[[entry]]\nscenario = "sim-one"\nset = { "control.k_p" = -1.0 }\n',
         "suite.toml: entry[1].scenario:"),
        ('version = 1\n[[entry]]\nscenario = "sim-one"\nspeed = 2\n', "entry[1].speed: not a"),
    ],
)  # fmt: skip
def test_a_bad_suite_is_one_line_naming_the_file_and_key_and_nothing_runs(tmp_path, suite, says):
    if suite is not None:
        (tmp_path / "suite.toml").write_text(suite)
    out = tdetsm("league", "--suite", "suite.toml" if suite else "nope", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert says in out.stderr, out.stderr


@pytest.mark.parametrize(
    "args, says",
    [
        (("--plants", "0"), "--plants: must be an integer in [1, 64]"),
        (("--budget", "4", "-c", "x.py:X"), "--budget 4: give from 8"),
        (("--tunable", "t.toml"), "--tunable: only with --controller"),
        (("sim-one", "--suite", "paper"), "give --suite or SCENARIOS, not both"),
        (("-c", "tsm"), "--controller tsm: a built-in is in the league already"),
    ],
)
def test_bad_league_options_are_one_line(tmp_path, args, says):
    out = tdetsm("league", *args, cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert says in out.stderr, out.stderr


def test_the_shipped_suites_load_and_name_their_versions():
    for name in lg.SUITES:
        suite = lg.load_suite(name)
        assert suite.version >= 1 and suite.entries and suite.plants == 8
    hardware = lg.load_suite("hardware")
    assert {e.label for e in hardware.entries} >= {"scara-flex", "puma, 2.15 kg"}
    assert next(e for e in hardware.entries if e.label == "scara-flex").gains == "scara-circle"


@pytest.mark.slow
def test_where_the_model_is_complete_the_exact_model_ctc_is_at_or_near_the_top():
    """The frictionless suite: ctc, with the exact rigid-body model, shares the first rank by
    RMS or is within the first three (the sanity check the suite exists for)."""
    rep = lg.league(lg.load_suite("frictionless"), threads=2)
    ctc = next(r for r in rep["rank"] if r["key"] == "ctc")
    assert ctc["rank"]["rms"] <= 3, [(r["key"], r["rank"]["rms"]) for r in rep["rank"]]
