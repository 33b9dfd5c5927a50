"""Tuning any law the same way (lawtune.py): every gain in the box, one budget, one optimizer,
one set of limits; plug-ins' tunable declarations."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.control import registry
from tdetsm_cli.errors import UserInputError
from tdetsm_cli.studies import lawtune

SHORT = {"run.duration": 0.5, "startup.hold": 0.1}  # sim-one: 10 s runs otherwise
BUDGET = 8  # lawtune.MIN_BUDGET: the tests' searches; the shipped gains use 64


@pytest.mark.parametrize("name", registry.names())
def test_every_law_searches_the_shared_gains_its_equations_use_and_its_own(name):
    """The box holds M_bar where the law uses it, K_P and K_D (as omega_n and zeta) where it
    uses them, and its own searched gains; the keys it sets are registry.tuned_keys."""
    sc = load_scenario("sim-two")
    box = lawtune.builtin_box(sc, name)
    names = {d.name for d in box.dims}
    shared = set(registry.searched_shared(name))
    assert ("m_bar" in names) == ("m_bar" in shared)
    assert ({"omega_n", "zeta"} <= names) == ("k_p" in shared)
    assert {g.name for g in registry.free_gains(name)} <= names
    over = box.overrides(np.full(len(box.dims), 0.5), sc.n)
    assert set(over) == registry.tuned_keys(name)
    if name in ("hsia", "tsm", "ctc", "adrc"):  # the shared bandwidth of every such law
        assert {"control.k_p", "control.k_d"} <= set(over)


@pytest.mark.parametrize("name", ["tsm", "ntsm", "asmc", "pid", "ctc"])
def test_the_points_stay_in_the_box_and_k_p_k_d_come_from_omega_and_zeta(name):
    """Each coordinate maps [0, 1] onto its bounds: relative gains keep the scenario's
    per-joint ratios, K_P = omega_n^2 and K_D = 2 zeta omega_n with omega_n / sqrt(K_P_0) in
    [0.5, 8] and zeta in [0.5, 1.5]; the start's coordinates map back to the start."""
    sc = load_scenario("sim-two", {"control.m_bar": [0.4, 0.1]})
    box = lawtune.builtin_box(sc, name)
    rng = np.random.default_rng(0)
    for u in rng.random((20, len(box.dims))):
        over = box.overrides(u, sc.n)
        for d, x in zip(box.dims, u, strict=True):
            if d.name in ("omega_n", "zeta"):
                continue
            value = np.atleast_1d(over[d.key])
            if d.relative:
                base = box.start[d.of] if d.of else box.start[d.name]
                factor = value / base
                assert np.allclose(factor, factor[0], rtol=1e-12)
                assert d.lo * (1 - 1e-12) <= factor[0] <= d.hi * (1 + 1e-12)
            else:
                assert np.all(value == value[0]) and d.lo <= value[0] <= d.hi
            assert d.unit(d.factor(float(x))) == pytest.approx(x, abs=1e-12)
        if "control.k_p" in over:
            w = np.sqrt(over["control.k_p"])
            zeta = np.array(over["control.k_d"]) / (2 * w)
            assert np.all((w >= 0.5 * 10 - 1e-9) & (w <= 8 * 10 + 1e-9))
            assert np.allclose(zeta, zeta[0]) and 0.5 - 1e-12 <= zeta[0] <= 1.5 + 1e-12
    at_start = box.overrides(box.start_unit(), sc.n)
    for d in box.dims:
        if d.relative and d.of is None and d.name not in ("omega_n", "zeta"):
            np.testing.assert_allclose(at_start[d.key], box.start[d.name], rtol=1e-12)


@pytest.fixture(scope="module")
def tuned():
    """tsm tuned on a short sim-one, both methods, one worker and two."""
    return {
        (method, threads): lawtune.tune_law(
            "sim-one", "tsm", 16, SHORT, threads=threads, method=method
        )
        for method in lawtune.METHODS
        for threads in (1, 2)
    }


def test_the_same_budget_gives_the_same_trials_bit_for_bit_on_any_number_of_workers(tuned):
    for method in lawtune.METHODS:
        one, two = tuned[(method, 1)], tuned[(method, 2)]
        assert json.dumps(one["trials"]) == json.dumps(two["trials"])
        assert one["best"] == two["best"] and one["runs"] == 16


def test_the_optimizer_shares_the_start_and_the_first_sobol_points_then_refines(tuned):
    """sobol-nm spends half the budget on the start and the first Sobol points, the same as
    sobol's, then Nelder-Mead; both runs count the whole budget."""
    nm, sobol = tuned[("sobol-nm", 1)]["trials"], tuned[("sobol", 1)]["trials"]
    assert len(nm) == len(sobol) == 16
    assert nm[:8] == sobol[:8] and nm[0]["phase"] == "start" and nm[0]["overrides"] == {}
    assert {t["phase"] for t in nm[8:]} <= {"nm", "sobol"} and nm[8]["phase"] == "nm"


def test_every_trial_is_judged_by_the_stated_limits_and_its_cost_is_rms_over_hsias(tuned):
    """Recomputed from its own run: cost = mean over the columns of RMS / Hsia's; feasible
    iff it finished, saturated on at most 1 % of the samples on every joint and chattered
    at most 2 x the proposed law (13) at the scenario's gains; the winner is the cheapest
    feasible trial."""
    rep = tuned[("sobol-nm", 1)]
    sc = load_scenario("sim-one", SHORT)
    ref = simulate(sc, "hsia").rms()
    bound = lawtune.CHATTER * simulate(sc, "tsm").chattering()
    for trial in rep["trials"][::3]:
        run = simulate(load_scenario("sim-one", {**SHORT, **trial["overrides"]}), "tsm")
        assert trial["cost"] == pytest.approx(float(np.mean(run.rms() / ref)), rel=1e-12)
        ok = np.all(run.saturated_share() <= lawtune.SATURATED_SHARE) and np.all(
            run.chattering() <= bound
        )
        assert trial["feasible"] == bool(ok), trial
    feasible = [t["cost"] for t in rep["trials"] if t["feasible"]]
    assert rep["best_cost"] == min(feasible)
    assert rep["trials"][rep["best_run"] - 1]["feasible"]


def test_the_tuned_gains_load_and_write_as_a_scenario(tmp_path):
    out = tdetsm(
        "tune", "sim-one", "-c", "ntsm", "--budget", "8", "--write", "t.toml", "--json",
        "--duration", "0.5", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    sc = load_scenario(tmp_path / "t.toml")
    for key, value in rep["gains"].items():
        *_, gain = key.split(".")
        got = sc.laws["ntsm"][gain] if key.startswith("control.ntsm.") else getattr(sc.gains, gain)
        np.testing.assert_allclose(got, value, rtol=1e-5)  # 6 digits in the file


@pytest.mark.parametrize(
    "args, says",
    [
        (("--controller", "ntsm", "--budget", "3"), "--budget 3: give from 8 to 4096 runs"),
        (("--controller", "nope"), "--controller 'nope': a built-in law"),
        (("--controller", "ntsm", "--write", "x.txt"), "--write x.txt: a scenario file ends"),
    ],
)
def test_bad_tuning_requests_are_one_line_before_anything_runs(tmp_path, args, says):
    out = tdetsm("tune", "sim-two", *args, cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert says in out.stderr, out.stderr
    assert list(tmp_path.iterdir()) == []


DIVERGES = "[run]\nduration = 0.2\n[startup]\nhold = 0.0\n"


def test_writing_the_tuned_gains_never_overwrites_the_tuned_file(tmp_path):
    (tmp_path / "s.toml").write_text(f'extends = "sim-one"\n{DIVERGES}')
    before = (tmp_path / "s.toml").read_text()
    out = tdetsm("tune", "s.toml", "-c", "jin", "--budget", "8", "--write", "s.toml",
                 cwd=tmp_path)  # fmt: skip
    assert out.returncode == 2 and "is the scenario being tuned" in out.stderr
    assert (tmp_path / "s.toml").read_text() == before


PLUGIN = textwrap.dedent(
    '''
    import numpy as np

    class PD:
        """tau = k (q_d - y) + c (qd_d - (y - y_prev) / L): a plain PD, N m."""

        TUNABLE = {
            "k": {"default": 50.0, "bounds": [5.0, 5000.0], "scale": "log"},
            "c": {"default": 5.0, "bounds": [0.5, 200.0], "scale": "log"},
        }

        def __init__(self, n, period, k=50.0, c=5.0):
            self.L, self.k, self.c = period, k, c

        def reset(self, y0, tau0):
            self.y1 = np.array(y0, dtype=float)

        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            v = (y - self.y1) / self.L
            self.y1 = np.array(y, dtype=float)
            return self.k * (q_d - y) + self.c * (qd_d - v)
    '''
)


def test_a_plugin_is_tuned_from_its_tunable_declaration(tmp_path):
    """Run 1 is the declared defaults; every point sets control.options.k, .c inside the
    bounds; the tuning beats the defaults."""
    (tmp_path / "pd.py").write_text(PLUGIN)
    spec = f"{tmp_path / 'pd.py'}:PD"
    rep = lawtune.tune_law("sim-one", spec, 8, SHORT, threads=1)
    assert rep["trials"][0]["overrides"] == {"control.options.k": 50.0, "control.options.c": 5.0}
    for t in rep["trials"]:
        assert 5.0 <= t["overrides"]["control.options.k"] <= 5000.0
        assert 0.5 <= t["overrides"]["control.options.c"] <= 200.0
    assert rep["best_cost"] < rep["start_cost"]


@pytest.mark.parametrize(
    "table, says",
    [
        ("[tunable.k]\nbounds = [5.0, 1.0]", "tunable.k.bounds: needs lo < hi"),
        ("[tunable.k]\nbounds = [1.0, inf]", "tunable.k.bounds: must be finite"),
        ("[tunable.k]\nbounds = [0.0, 1.0]\nscale = 'log'", "a log scale needs lo > 0"),
        ("[tunable.k]\nbounds = [1.0]", "tunable.k.bounds: must be [lo, hi]"),
        ("[tunable.k]\nbounds = [1.0, 2.0]\nscale = 'cubic'", "tunable.k.scale: 'log' or"),
        ("[tunable.k]\nbounds = [1.0, 2.0]\nstep = 1", "tunable.k.step: not a key"),
        ("[tunable.k]\nbounds = [1.0, 2.0]\nrelative = true", "tunable.k.relative: only for"),
        ("[tunable.k]\nbounds = [1.0, 2.0]\ndefault = 'x'", "tunable.k.default: must be"),
        ("[tune.k]\nbounds = [1.0, 2.0]", "has [tunable.NAME] tables and nothing else"),
        ("[tunable]\nk = 3", "tunable.k: must be a table"),
    ],
)
def test_a_bad_tunable_file_is_one_line_naming_its_key_and_nothing_runs(tmp_path, table, says):
    (tmp_path / "pd.py").write_text(PLUGIN)
    (tmp_path / "box.toml").write_text(table + "\n")
    out = tdetsm("league", "sim-one", "-c", "pd.py:PD", "--tunable", "box.toml", cwd=tmp_path)
    assert out.returncode == 2 and out.stdout == "" and len(out.stderr.splitlines()) == 1
    assert says in out.stderr and "box.toml" in out.stderr, out.stderr


def test_a_plugin_without_tunable_gains_is_told_to_give_a_file(tmp_path):
    (tmp_path / "pd.py").write_text(PLUGIN.replace("TUNABLE =", "NOT_TUNABLE ="))
    out = tdetsm("league", "sim-one", "-c", "pd.py:PD", cwd=tmp_path)
    assert out.returncode == 2 and "declares no TUNABLE gains" in out.stderr


def test_a_plugins_bad_declaration_names_the_class(tmp_path):
    (tmp_path / "pd.py").write_text(PLUGIN.replace("[5.0, 5000.0]", '[5.0, float("nan")]'))
    with pytest.raises(UserInputError, match=r"pd\.py:PD: TUNABLE\.k\.bounds: must be finite"):
        lawtune.check_plugin("sim-one", f"{tmp_path / 'pd.py'}:PD", None, "")


def test_nelder_mead_finds_no_worse_than_its_start_point():
    """The refinement starts from the best of the first half: the best over the whole budget
    is at most the best of the first half (a property of keeping every trial)."""
    rep = lawtune.tune_law("sim-one", "jin", 12, SHORT, threads=1)
    first = [t["cost"] for t in rep["trials"][:6] if t["feasible"]]
    if first:
        assert rep["best_cost"] <= min(first)
    assert math.isfinite(rep["best_cost"])
