"""Controller plug-ins (plugins.py) on the compiled plant, and the typed boundary of the core.

A plug-in is stepped by simulation.drive over _core.Loop; the built-ins run the same loop
wholly in C++ (_core.ClosedLoop).  The tests hold the two to each other bit for bit, show what
a plug-in is handed, and that every way a plug-in can be wrong is one line naming it.
"""

import json
import textwrap

import numpy as np
import pytest
from test_cli import ENV, tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.control.controllers import TDEController
from tdetsm_cli.errors import PluginError, ScenarioError
from tdetsm_cli.loop.engines import prepare
from tdetsm_cli.loop.simulation import drive, periods
from tdetsm_cli.plant import compiled

SHORT = {"run.duration": 1.0, "startup.hold": 0.2}

PLUGINS = textwrap.dedent('''
    import numpy as np
    from tdetsm_cli.control.controllers import Gains, TDEController

    class Wrapped(TDEController):
        """The built-in eq. (13), as a plug-in built by parameter name."""
        def __init__(self, period, m_bar, k_p, k_d, beta, gamma):
            super().__init__(Gains(m_bar, k_p, k_d, beta, gamma, period))

    SEEN = []

    class Spy:
        """Records everything it is handed, and scribbles over what it was handed."""
        SCRIBBLE = True
        def __init__(self, n, period, k_p, gain=1.0, **rest):
            SEEN.append(("init", dict(n=n, period=period, k_p=k_p, gain=gain, **rest)))
            self.n = n
        def reset(self, y0, tau0):
            SEEN.append(("reset", (y0, tau0)))
            self.y_last = y0.copy()
        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            SEEN.append(("step", (y.copy(), q_d, qd_d, qdd_d, tau_prev.copy())))
            tau = 400.0 * (q_d - y) + 40.0 * (qd_d - (y - self.y_last) / 1e-3)
            self.y_last = y.copy()
            for a in (y, q_d, qd_d, qdd_d, tau_prev):
                if self.SCRIBBLE and isinstance(a, np.ndarray) and a.flags.writeable:
                    a[:] = 1e9
            return tau

    class Raises:
        def __init__(self, n): self.k = 0
        def reset(self, y0, tau0): pass
        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            self.k += 1
            if self.k > 10:
                raise RuntimeError("my law broke")
            return np.zeros(len(y))

    class WrongShape:
        def __init__(self, n): pass
        def reset(self, y0, tau0): pass
        def step(self, y, q_d, qd_d, qdd_d, tau_prev): return np.zeros(len(y) + 1)

    class ReturnsNaN:
        def __init__(self, n): pass
        def reset(self, y0, tau0): pass
        def step(self, y, q_d, qd_d, qdd_d, tau_prev): return np.full(len(y), np.nan)

    class NoStep:
        def __init__(self, n): pass
        def reset(self, y0, tau0): pass

    def make_law(n):
        open("called-make_law", "w").close()  # a marker: it must never be called
        return NoStep(n)
''')


@pytest.fixture(scope="module")
def plugin_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("plugins") / "laws.py"
    path.write_text(PLUGINS)
    return path


def test_the_python_controller_as_a_plugin_is_the_compiled_run_bit_for_bit(plugin_file):
    """Eq. (13) in Python, stepped over the compiled plant, equals the all-compiled run in
    every logged array: the same loop on both sides of the boundary, and the Python
    controller's arithmetic is the compiled controller's (libm's pow on both)."""
    for name, over in (
        ("sim-two", {"run.duration": 2.0}),
        ("puma", {"run.duration": 1.0}),
        ("scara-circle", {"run.duration": 0.3}),
    ):
        sc = load_scenario(name, over)
        whole = simulate(sc, "tsm")
        plug = simulate(sc, f"{plugin_file}:Wrapped")
        assert (whole.engine, plug.engine) == ("compiled", "compiled-plant")
        for key in (
            "q",
            "qd",
            "y",
            "tau_cmd",
            "tau",
            "soft",
            "hard",
            "saturated",
            "n_hat",
            "injection",
            "correction",
            "s",
        ):
            assert np.array_equal(getattr(whole, key), getattr(plug, key)), (name, key)


def test_the_plugin_run_and_the_python_engine_differ_by_the_plants_round_off(plugin_file):
    """The same plug-in on the compiled plant and on the Python plant: positions within
    1e-12 rad over 2 s (as the compiled and Python plants, test_compiled), the same stuck
    instants.  Not bit for bit: the plants' ABA and solves round differently."""
    sc = load_scenario("sim-two", {"run.duration": 2.0})
    fast = simulate(sc, f"{plugin_file}:Wrapped")
    ref = simulate(sc, f"{plugin_file}:Wrapped", engine="python")
    assert ref.engine == "python"
    assert np.abs(fast.q - ref.q).max() <= 1e-12
    assert np.array_equal(fast.qd == 0.0, ref.qd == 0.0) and (fast.qd == 0.0).any()


def test_on_a_whole_puma_run_the_two_plants_differ_only_as_round_off_grows():
    """The bound of the plug-in run against the Python engine over puma's 21 s, where the
    plants' round-off does not stay at 1e-14: stick-slip events amplify it (1e-7 rad by
    t = 6.08 s).  Until the first measurement that differs (one encoder count), the torques
    are the same to the bit, so the difference is the plants' alone; after it, the runs
    stay within 10 counts of each other (4.5 seen) and their RMS errors within 1 % (0.4 %
    seen): two equally valid runs of a loop that is sensitive to one count."""
    sc = load_scenario("puma")
    a = simulate(sc, "tsm", engine="compiled-plant")
    b = simulate(sc, "tsm", engine="python")
    assert (a.engine, b.engine) == ("compiled-plant", "python")
    differ = (a.y != b.y).any(axis=1)
    k = int(np.argmax(differ)) if differ.any() else len(a.t)
    assert 0 < k < len(a.t)  # it does happen on this run (t = 6.075 s), so the bound is used
    assert np.array_equal(a.tau_cmd[:k], b.tau_cmd[:k]) and np.array_equal(a.y[:k], b.y[:k])
    count = sc.encoder.resolution
    assert np.all(np.abs(a.q - b.q) <= 10 * count)
    assert np.allclose(a.rms(), b.rms(), rtol=0.01, atol=0.0)


def test_drive_over_the_compiled_loop_is_the_closed_loop_bit_for_bit():
    """The Python driver with the compiled controller object equals ClosedLoop.run."""
    sc = load_scenario("sim-one", {"run.duration": 2.0})
    p = prepare(sc, "tsm", None)
    closed = p.closed_loop()
    closed.run()
    a = p.finish(closed)
    loop = compiled.loop(sc, p.t, p.reference, p.noise)
    terms, _ = drive(loop, compiled.tde_controller(p.gains), p.reference, None, p.t)
    log = loop.log()
    for key in ("q", "qd", "y", "tau", "soft", "hard"):
        assert np.array_equal(getattr(a, key), log[key]), key
    assert np.array_equal(a.s, terms["s"]) and np.array_equal(a.n_hat, terms["n_hat"])


class _Law:
    """A PD law of numpy arrays; its variants below are the ways a plug-in returns a torque
    and keeps its terms that the C++ driver must read as the Python one does."""

    def __init__(self, n, after=None):
        self.k, self.after = 0, after

    def reset(self, y0, tau0):
        self.y1 = y0.copy()

    def torque(self, y, q_d, qd_d):
        tau = 900.0 * (q_d - y) + 60.0 * (qd_d - (y - self.y1) / 1e-3)
        self.y1, self.k = y.copy(), self.k + 1
        return tau

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        tau = self.torque(y, q_d, qd_d)
        self.n_hat, self.s = tau_prev.copy(), (q_d - y)[::-1]  # a float64 view with a stride
        self.injection = [int(round(v)) for v in tau]  # ints: float() takes them
        self.correction = tau.astype(np.float32)  # another dtype
        if self.after is not None and self.k > self.after:
            self.s = self.s[:1]  # a term that changes its length: not logged at all
            del self.injection  # a term that goes: not logged at all
        return tau


class _AsList(_Law):
    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        return self.torque(y, q_d, qd_d).tolist()


class _Float32Strided(_Law):
    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        return np.repeat(self.torque(y, q_d, qd_d).astype(np.float32), 2)[::2]


class _Fails(_Law):
    def __init__(self, n, how):
        super().__init__(n)
        self.how = how

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        tau = self.torque(y, q_d, qd_d)
        if self.k < 30:
            return tau
        return {
            "raise": lambda: 1 / 0,
            "shape": lambda: np.zeros((len(y), 1)),
            "scalar": lambda: 3.0,
            "text": lambda: "torque",
            "none": lambda: None,
            "nan": lambda: tau * np.nan,
            "complex": lambda: tau + 1e-9j,
            "complex-list": lambda: [complex(x) for x in tau],
        }[self.how]()


@pytest.mark.parametrize(
    "make",
    [
        lambda n, g: TDEController(g),
        lambda n, g: compiled.tde_controller(g),
        lambda n, g: _Law(n),
        lambda n, g: _Law(n, after=50),
        lambda n, g: _AsList(n),
        lambda n, g: _Float32Strided(n),
        *(
            (lambda how: lambda n, g: _Fails(n, how))(how)
            for how in (
                "raise",
                "shape",
                "scalar",
                "text",
                "none",
                "nan",
                "complex",
                "complex-list",
            )
        ),
    ],
)
def test_the_compiled_driver_is_the_python_driver_bit_for_bit(make):
    """_core.Loop.drive (C++) and simulation.periods (Python), each over a compiled loop of its
    own: the same periods, torques, logs and logged terms to the bit, the same failure."""
    sc = load_scenario("sim-two", {"run.duration": 0.3, "startup.hold": 0.1})
    p = prepare(sc, "tsm", None)
    rows = [list(r) for r in p.reference]
    got = []
    for run in ("compiled", "python"):
        loop = compiled.loop(sc, p.t, p.reference, p.noise)
        ctrl = make(sc.n, p.gains)
        y = loop.sense()
        ctrl.reset(y, np.zeros(sc.n))
        args = (ctrl, *rows, y, np.zeros(sc.n))
        out = loop.drive(*args) if run == "compiled" else periods(loop, *args)
        got.append((out, loop.log(), loop.status))
    (a, log_a, status_a), (b, log_b, status_b) = got
    assert a["periods"] == b["periods"] > 0 and status_a == status_b
    assert sorted(a["terms"]) == sorted(b["terms"])
    for name in a["terms"]:
        assert np.array_equal(a["terms"][name], b["terms"][name]), name
    for key in log_a:
        assert np.array_equal(log_a[key], log_b[key]), key
    fa, fb = a["failure"], b["failure"]
    assert (fa is None) == (fb is None)
    if fa is not None:
        assert fa[0] == fb[0] and repr(fa[1]) == repr(fb[1]), (fa, fb)


def test_the_terms_rule_and_interrupts_in_the_compiled_driver():
    """What is logged: a term the law has as n numbers after every step (a strided view, ints,
    float32 alike); a term that changes length or goes is not logged.  Ctrl-C in a law stops
    the run as Ctrl-C, not as the law's failure."""
    sc = load_scenario("sim-two", {"run.duration": 0.3, "startup.hold": 0.1})
    p = prepare(sc, "tsm", None)
    rows = [list(r) for r in p.reference]

    def run(ctrl):
        loop = compiled.loop(sc, p.t, p.reference, p.noise)
        y = loop.sense()
        ctrl.reset(y, np.zeros(sc.n))
        return loop.drive(ctrl, *rows, y, np.zeros(sc.n)), loop.log()

    full, log = run(_Law(sc.n))
    k = full["periods"]
    assert k == len(p.t) and sorted(full["terms"]) == ["correction", "injection", "n_hat", "s"]
    assert np.array_equal(full["terms"]["s"][:, ::-1], p.reference[0] - log["y"])
    assert np.array_equal(full["terms"]["n_hat"][1:], log["tau"][:-1])
    assert np.array_equal(full["terms"]["correction"], log["tau_cmd"].astype(np.float32))
    assert np.array_equal(full["terms"]["injection"], np.round(log["tau_cmd"]))
    assert sorted(run(_Law(sc.n, after=50))[0]["terms"]) == ["correction", "n_hat"]

    class Interrupted(_Law):
        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            if self.k > 20:
                raise KeyboardInterrupt
            return self.torque(y, q_d, qd_d)

    with pytest.raises(KeyboardInterrupt):
        run(Interrupted(sc.n))


def test_nothing_handed_to_a_plugin_reaches_the_model(plugin_file):
    """The boundary for plug-ins: at construction the joint count, the period and numbers;
    each period float arrays of (n,) that own their data or are the reference's read-only
    rows, never a Pinocchio object or a view of the plant's state.  A plug-in that scribbles
    over what it was handed leaves the run as it was."""
    import sys

    from tdetsm_cli.control import plugins

    sc = load_scenario("sim-two", SHORT)
    spec = f"{plugin_file}:Spy"
    # here, in this process, to see what it was handed (tdetsm runs a spec in a worker
    # process, sandbox.py, whose run is held equal to this one below)
    plugin = plugins.resolve(spec)
    mod = sys.modules[plugin.factory.__module__]
    a = simulate(sc, plugins.build(plugin, sc))
    seen = list(mod.SEEN)
    mod.SEEN.clear()
    kind, init = seen[0]
    assert kind == "init" and init["n"] == 2 and type(init["period"]) is float
    # what its signature names; **rest gets the control.options keys only (none here)
    assert set(init) == {"n", "period", "k_p", "gain"}
    values = [v for _, args in seen[1:] for v in args] + list(init.values())
    for v in values:
        assert isinstance(v, (np.ndarray, float, int)), type(v)
        assert "pinocchio" not in type(v).__module__
        if isinstance(v, np.ndarray):
            assert v.dtype == np.float64 and v.shape in ((2,), ())
    assert [k for k, _ in seen[1:]].count("reset") == 1
    # the run is the same with a plug-in that does not scribble: what it was handed was its own
    mod.Spy.SCRIBBLE = False
    b = simulate(sc, plugins.build(plugin, sc))
    mod.Spy.SCRIBBLE = True
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    c = simulate(sc, spec)  # in a worker process, scribbling: the same run, to the bit
    assert np.array_equal(a.q, c.q) and np.array_equal(a.tau, c.tau)
    assert c.workers == "processes"
    assert np.isnan(a.n_hat).all()  # Spy has no TDE terms to log


def test_plugin_options_come_from_the_control_options_table(plugin_file, tmp_path):
    scen = tmp_path / "mine.toml"
    scen.write_text('extends = "sim-two"\n[control.options]\ngain = 3.0\n')
    sc = load_scenario(scen, SHORT)
    assert sc.options == {"gain": 3.0}
    simulate(sc, f"{plugin_file}:Spy")
    scen.write_text('extends = "sim-two"\n[control.options]\nphi = 3.0\n')
    with pytest.raises(ScenarioError, match=r"control\.options\.phi: not an option"):
        simulate(load_scenario(scen, SHORT), f"{plugin_file}:Wrapped")
    with pytest.raises(ScenarioError, match=r"control\.options\.phi: missing"):
        simulate(load_scenario("sim-two", SHORT), _needs_phi(tmp_path))


def _needs_phi(tmp_path):
    f = tmp_path / "needs_phi.py"
    f.write_text(
        "class Law:\n    def __init__(self, n, phi): pass\n"
        "    def reset(self, y0, tau0): pass\n    def step(self, *a): return a[0] * 0\n"
    )
    return f"{f}:Law"


def test_a_plugin_failing_in_its_run_is_named(plugin_file):
    sc = load_scenario("sim-two", SHORT)
    with pytest.raises(
        PluginError, match=r"Raises'.*step raised at t = .* RuntimeError: my law broke"
    ):
        simulate(sc, f"{plugin_file}:Raises")
    with pytest.raises(PluginError, match=r"WrongShape'.*shape \(3,\).*expected \(2,\)"):
        simulate(sc, f"{plugin_file}:WrongShape")
    with pytest.raises(PluginError, match=r"ReturnsNaN'.*not finite at t = -0.2000 s on joint 1"):
        simulate(sc, f"{plugin_file}:ReturnsNaN")


@pytest.mark.parametrize(
    "spec, says",
    [
        ("{dir}/nowhere.py:Law", "no file"),
        ("{file}:Missing", "no Missing in"),
        ("{file}:NoStep", "does not meet the controller protocol: no method step"),
        ("no_such_module_here:Law", "cannot find module no_such_module_here"),
        ("pidd", "unknown controller 'pidd'"),
        ("{file}:make_law", "make_law in"),  # a function: refused before anything is called
        ("os:system", "not a class"),  # imported in a worker (the stdlib), never called
    ],
)
def test_a_bad_controller_spec_is_one_line_exit_2_nothing_written(
    plugin_file, tmp_path, spec, says
):
    spec = spec.format(dir=tmp_path, file=plugin_file)
    out_dir = tmp_path / "out"
    out = tdetsm(
        "run",
        "sim-two",
        "--duration",
        "0.2",
        "--controller",
        spec,
        "--out",
        str(out_dir),
        cwd=tmp_path,
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and spec in lines[0] and says in lines[0], out.stderr
    assert not out_dir.exists() and out.stdout == ""
    assert not (tmp_path / "called-make_law").exists()


@pytest.mark.parametrize(
    "spec, says", [("{file}:WrongShape", "shape (3,)"), ("{file}:ReturnsNaN", "not finite")]
)
def test_a_plugin_that_fails_in_its_run_is_one_line_exit_1_nothing_written(
    plugin_file, tmp_path, spec, says
):
    spec = spec.format(file=plugin_file)
    out_dir = tmp_path / "out"
    out = tdetsm(
        "run", "sim-two", "--duration", "0.2", "-c", spec, "--out", str(out_dir), cwd=tmp_path
    )
    assert out.returncode == 1, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and spec in lines[0] and says in lines[0], out.stderr
    assert not out_dir.exists() and out.stdout == ""


def test_compare_prints_the_other_rows_when_a_plugin_fails(plugin_file, tmp_path):
    out = tdetsm(
        "compare",
        "sim-two",
        "--duration",
        "0.5",
        "--json",
        "--controllers",
        f"hsia,tsm,{plugin_file}:Raises",
        cwd=tmp_path,
    )
    assert out.returncode == 1  # the rule: the whole result, then one line, exit 1
    rows = {r["controller"]: r for r in json.loads(out.stdout)["rows"]}
    assert rows["hsia"]["status"] == rows["tsm"]["status"] == "ok"
    assert rows["tsm"]["engine"] == "compiled"
    assert rows[f"{plugin_file}:Raises"]["status"] == "failed"
    assert out.stderr.count("\n") == 1 and "my law broke" in out.stderr


def test_the_worked_example_runs_compares_and_sweeps_from_the_cli(tmp_path):
    from pathlib import Path

    example = Path(__file__).parents[1] / "docs" / "examples" / "boundary_layer.py"
    spec = f"{example}:BoundaryLayerTDE"
    run = tdetsm("run", "sim-two", "--duration", "1", "--json", "-c", spec, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    rep = json.loads(run.stdout)
    assert rep["rows"][0]["engine"] == "compiled-plant" and rep["rows"][0]["status"] == "ok"
    sweep = tdetsm(
        "sweep", "sim-two", "--duration", "1", "--beta", "5,20", "--json", "-c", spec, cwd=tmp_path
    )
    assert sweep.returncode == 0, sweep.stderr


def test_an_installed_plugin_is_listed_and_runs_by_name(tmp_path, plugin_file):
    """An entry point in the group tdetsm.controllers: `tdetsm list` shows it, --controller
    takes its name."""
    pkg = tmp_path / "site"
    (pkg / "mylaws").mkdir(parents=True)
    (pkg / "mylaws" / "__init__.py").write_text(PLUGINS)
    info = pkg / "mylaws-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mylaws\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[tdetsm.controllers]\nwrapped = mylaws:Wrapped\n")
    env = {**ENV, "PYTHONPATH": str(pkg)}
    import subprocess
    import sys
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("tdetsm"))
    listed = subprocess.run([exe, "list"], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert "wrapped" in listed.stdout and "mylaws:Wrapped" in listed.stdout, listed.stderr
    ran = subprocess.run(
        [exe, "run", "sim-two", "--duration", "0.2", "--json", "-c", "wrapped"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert ran.returncode == 0, ran.stderr
    assert json.loads(ran.stdout)["rows"][0]["engine"] == "compiled-plant"


# ---------------------------------------------------------------------------------------
# The typed boundary of the extension


def test_shape_and_dtype_errors_name_the_argument():
    sc = load_scenario("puma", {"run.duration": 0.1})
    plant = compiled.plant(sc)
    with pytest.raises(
        ValueError,
        match=r"Plant.advance: tau: expected a C-contiguous float64 "
        r"array of shape \(any, 3\), got float64 array of shape \(4, 2\)",
    ):
        plant.advance(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"tau: .* got float32"):
        plant.advance(np.zeros((4, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"tau: .* got a non-contiguous"):
        plant.advance(np.zeros((4, 6))[:, ::2])
    with pytest.raises(ValueError, match=r"Plant.reset: v: expected .* shape \(3,\)"):
        plant.reset(np.zeros(3), np.zeros(4))
    arrays = compiled.plant_arrays(sc)
    with pytest.raises(ValueError, match=r"Plant: inertia: expected .* shape \(3, 13\)"):
        compiled._core.Plant(**dict(arrays, inertia=np.zeros((3, 12))))
    with pytest.raises(ValueError, match=r"Plant: joint_type: expected a C-contiguous int32"):
        compiled._core.Plant(**dict(arrays, joint_type=arrays["joint_type"].astype(np.int64)))
    with pytest.raises(ValueError, match=r"Plant: joint_type: code 9 of joint 1"):
        compiled._core.Plant(**dict(arrays, joint_type=np.array([9, 0, 0], dtype=np.int32)))
    p = prepare(sc, "tsm", None)
    with pytest.raises(
        ValueError,
        match=r"Loop: q_des: expected .* shape \(1101, 3\), got float64 array of shape \(1100, 3\)",
    ):
        compiled._core.Loop(
            plant,
            p.t,
            p.reference[0][:-1],
            *p.reference[1:],
            np.zeros(3),
            None,
            np.zeros(3),
            np.full(3, np.inf),
            1.0,
        )
    with pytest.raises(ValueError, match=r"TDEController.step: q_d: expected .* shape \(3,\)"):
        c = compiled.tde_controller(p.gains)
        c.reset(np.zeros(3))
        c.step(np.zeros(3), np.zeros(2), np.zeros(3), np.zeros(3), None)


def test_the_compiled_plant_open_loop_is_the_closed_loop_plant():
    """Plant.advance with the torques a run applied reproduces the run's states (the loop adds
    nothing to the plant) and reports the stuck joints as the zero velocities."""
    sc = load_scenario("sim-two", {"run.duration": 1.0})
    r = simulate(sc, "tsm")
    plant = compiled.plant(sc)
    plant.reset(r.q[0], r.qd[0], r.t[0])
    got = plant.advance(np.ascontiguousarray(r.tau))
    assert np.array_equal(got["q"][:-1], r.q[1:]) and np.array_equal(got["v"][:-1], r.qd[1:])
    assert np.array_equal(got["dry"], r.hard)
    assert got["stuck"].any() and np.all(got["v"][got["stuck"]] == 0.0)


def test_the_compiled_sensor_is_the_python_sensor():
    sc = load_scenario("scara-circle", {"run.duration": 0.1})
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(-3, 3, sc.n)
        noise = rng.uniform(-1e-5, 1e-5, sc.n)
        y = compiled._core.measure(q, noise, np.ascontiguousarray(sc.encoder.resolution))
        assert np.array_equal(y, sc.encoder.measure(q, noise))


def test_every_result_records_its_engine_and_workers(plugin_file, tmp_path):
    """Results, saved runs and --json rows say which engine and which kind of worker ran them."""
    out = tdetsm(
        "run", "sim-two", "--duration", "0.2", "--out", str(tmp_path / "r"), "--json", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["rows"][0]["engine"] == "compiled"
    meta = json.loads((tmp_path / "r" / "run.json").read_text())
    assert (meta["engine"], meta["workers"]) == ("compiled", "main")
    moreau = load_scenario(
        "sim-two", {"run.duration": 0.2, "plant.integrator": "moreau", "plant.step": 1e-4}
    )
    from tdetsm_cli.loop.engines import simulate_batch

    got = simulate_batch([(moreau, "tsm", 1), (moreau, "tsm", 2)], threads=2)
    assert [(r.engine, r.workers) for r in got] == [("python", "processes")] * 2
    alone = simulate(moreau, "tsm", seed=2)  # the same numbers on any workers
    assert np.array_equal(got[1].q, alone.q) and alone.workers == "main"


def test_a_plugin_file_imports_a_module_beside_it(tmp_path):
    """Users split laws into files: `import mylaws` from a file next to mylaws.py works."""
    (tmp_path / "mylaws.py").write_text("import numpy as np\ndef pd(e, k): return k * e\n")
    (tmp_path / "law.py").write_text(
        "import mylaws\n"
        "class Law:\n"
        "    def __init__(self, n): pass\n"
        "    def reset(self, y0, tau0): pass\n"
        "    def step(self, y, q_d, qd_d, qdd_d, tau_prev): return mylaws.pd(q_d - y, 400.0)\n"
    )
    out = tdetsm("run", "sim-one", "--duration", "0.05", "-c", "law.py:Law", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["rows"][0]["status"] == "ok"
