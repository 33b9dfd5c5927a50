"""The compiled core (tdetsm_cli/core, compiled.py) is the Python implementation, compiled.

The two differ only by round-off (NumPy's vectorized pow against libm's, LU against Cholesky
for the stuck joints, another compiler's ABA): on runs of a few seconds they agree to far
below the errors the paper reports, with the same stick/slip phases.  (Over whole runs of a
quantized TSM loop, round-off grows into a different but equally valid trajectory: the
RMS figures agree to about 1 %, which the convergence test bounds.)
"""

import os
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.control.controllers import CONTROLLERS, TDEController, gains_for
from tdetsm_cli.plant import compiled

CORE = Path(compiled.__file__).parent.parent / "core"  # tdetsm_cli/core, compiled.py in plant/

FORCED_PYTHON = os.environ.get("TDETSM_ENGINE", "").lower() == "python"
pytestmark = pytest.mark.skipif(FORCED_PYTHON, reason="TDETSM_ENGINE=python")


def test_the_core_is_the_installed_extension():
    """The core is built at install (scikit-build-core): an extension module inside the
    installed package, loaded without any compiler, and the codes the Python layer uses come
    from it."""
    path = Path(compiled._core.__file__)
    assert path.suffix in (".so", ".pyd") and path.parent.name == "tdetsm_cli"
    assert compiled.JOINT_TYPES["JointModelRZ"] == 2 and compiled.MAXJ == 12
    assert compiled.STATUS[0] == "finished" and set(compiled.TERM_KINDS) == {
        "Spring",
        "Sine",
        "Constant",
    }


def test_controller_and_friction_headers_include_no_dynamics():
    """The model-free boundary in C++ and C: the controller (and the friction law it never
    sees) include only the standard library and each other; the interface and the bindings name no
    dynamics library either (Pinocchio is behind core.hpp's Plant, in plant.cpp alone)."""
    allowed = {"cmath", "vector", "controller.hpp", "law/td_law.h"}
    for name in ("controller.hpp", "friction.hpp"):
        includes = re.findall(r'#include\s*[<"]([^>"]+)[>"]', (CORE / name).read_text())
        assert set(includes) <= allowed, (name, includes)
    # the law itself (law/, the C99 that `tdetsm export` writes out): the C library and itself
    for name in ("td_law.h", "td_law.c", "td_config.h"):
        includes = re.findall(r'#include\s*[<"]([^>"]+)[>"]', (CORE / "law" / name).read_text())
        assert set(includes) <= {"math.h", "td_law.h", "td_config.h"}, (name, includes)
    for name in ("core.hpp", "bindings.cpp"):
        includes = re.findall(r'#include\s*[<"]([^>"]+)[>"]', (CORE / name).read_text())
        assert not [i for i in includes if "pinocchio" in i or "Eigen" in i], (name, includes)


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_compiled_controller_is_the_python_controller(controller):
    """Fed the measurements and applied torques of a run, the compiled controller gives the
    torques and terms of controllers.py; only pow's last bit may differ (1e-14 of the scale)."""
    sc = load_scenario("sim-two", {"run.duration": 2.0})
    r = simulate(sc, controller)
    g = gains_for(controller, sc.gains)
    tau, terms, _ = compiled.controller_steps(g, r.y, r.q_des, r.qd_des, r.qdd_des, r.tau)
    assert np.array_equal(tau, r.tau_cmd)  # the closed loop ran exactly this controller
    ctrl = TDEController(g)
    ctrl.reset(r.y[0])
    prev = None
    for k in range(len(r.t)):
        py = ctrl.step(r.y[k], r.q_des[k], r.qd_des[k], r.qdd_des[k], prev)
        prev = r.tau[k]
        assert np.abs(py - tau[k]).max() <= 1e-14 * np.abs(tau).max(), k
        for j, name in enumerate(("n_hat", "injection", "correction", "s")):
            scale = np.abs(terms[:, j]).max() + 1e-300
            assert np.abs(getattr(ctrl, name) - terms[k, j]).max() <= 1e-14 * scale, (k, name)


CASES = [
    ("sim-two", {"run.duration": 2.0}, "tsm"),  # Coulomb friction, noise, sticking
    ("sim-two", {"run.duration": 2.0}, "tsm-lpf"),
    ("sim-one", {"run.duration": 4.0}, "tsm"),  # spring and sine, stiction
    ("scara-circle", {"run.duration": 0.5}, "hsia"),  # Stribeck friction, quantized encoders
    ("puma", {"run.duration": 2.0, "robot.payload": 2.0}, "hsia"),  # armature, payload
    ("puma", {"run.duration": 2.0, "actuator.torque_limit": [12.0, 40.0, 38.28]}, "jin"),
]


@pytest.mark.parametrize("name,over,controller", CASES)
def test_compiled_run_is_the_python_run(name, over, controller):
    """Same scenario, both engines: positions within 1e-12 rad (seen: 2e-14), the same joints
    stuck at the same instants, the same saturated periods."""
    sc = load_scenario(name, over)
    c = simulate(sc, controller)
    p = simulate(sc, controller, engine="python")
    assert (c.engine, p.engine) == ("compiled", "python")  # each ran where it says
    assert np.abs(c.q - p.q).max() <= 1e-12
    assert np.array_equal(c.qd == 0.0, p.qd == 0.0)
    assert np.array_equal(c.saturated, p.saturated)
    assert (c.qd == 0.0).any()  # the cases do exercise the stuck phases


def test_divergence_is_reported_the_same_way():
    sc = load_scenario(
        "sim-two", {"run.duration": 1.5, "startup.hold": 0.2, "actuator.torque_limit": [20.0, 9.0]}
    )
    outcomes = []
    for engine in ("auto", "python"):
        with pytest.raises(Exception) as info:
            simulate(sc, "hsia", engine=engine)
        outcomes.append(info.value)
    assert type(outcomes[0]) is type(outcomes[1])
    assert str(outcomes[0]) == str(outcomes[1]) and outcomes[0].t == outcomes[1].t


def test_a_joint_type_the_core_does_not_take_is_named():
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    robot = SimpleNamespace(model=model, urdf="wheel.urdf")
    assert "nq != nv" in compiled.supports(robot)


@pytest.mark.parametrize(("fixed", "smooth"), [(False, 0.0), (True, 0.0), (False, 0.5)])
def test_compiled_friction_solve_is_the_python_solve(fixed, smooth):
    """The friction impulse on random steps of 2-7 joints (ill-conditioned M, stick, slip and
    mixed; test_friction.random_case): the same modes, and numbers equal to 1e-13 of the
    impulse scale (the same operations in the same order; libm's exp on both sides).  `fixed`
    is the convex fallback, reached in runs only where no mode assignment is consistent;
    `smooth` the share of joints without dry friction, which have no mode."""
    from test_friction import random_case

    from tdetsm_cli.model.friction import FrictionSolver

    gen = np.random.default_rng((5 if fixed else 6) + int(10 * smooth))
    for case in range(300):
        n = 2 + case % 6
        fr, M, h, v, v_free, stuck = random_case(gen, n, smooth)
        ref = [
            np.array(x)
            for x in FrictionSolver(fr, h).solve(
                v.tolist(), v_free.tolist(), M.tolist(), stuck.tolist(), fixed=fixed
            )
        ]
        got = compiled.friction_solve(fr, h, v, v_free, M, stuck, fixed)
        assert got is not None, f"case {case}"
        assert np.array_equal(np.sign(got[0]), np.sign(ref[0])), f"case {case}"
        pscale = (
            np.abs(M).max() * (np.abs(v_free).max() + np.abs(ref[0]).max()) + h * fr.static.max()
        )
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * pscale)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma"])
def test_whole_paper_runs_of_the_two_engines_agree_in_their_rms(name):
    """The paper's scenarios at full length, compiled against the Python engine: round-off
    amplified by stick-slip and one-count flips of a quantized sensor can part the runs (see
    test_plugins' puma bound), but every RMS agrees within 2 % and the same runs finish.  Seen:
    at most 1.1 %, on scara-chaotic's tsm (its RMS, 0.036 mm, is a few resolver counts at the
    tip, so one count moved is a visible share); 0.4 % on puma."""
    sc = load_scenario(name)
    for controller in ("hsia", "jin", "tsm"):
        fast = simulate(sc, controller)
        ref = simulate(sc, controller, engine="python")
        assert (fast.engine, ref.engine) == ("compiled", "python")
        assert np.allclose(fast.rms(), ref.rms(), rtol=0.02, atol=0.0), (controller, fast.rms())


def test_the_cores_table_lays_out_every_field_of_every_disturbance_term():
    """core.hpp's TERM_SLOTS is the one layout of a term (compiled.py reads it): each of
    disturbance.py's term classes is a kind the core knows, and every field of it fills a
    slot, so a field added to a class without the core is caught here."""
    import dataclasses

    from tdetsm_cli.model import disturbance

    classes = {c.__name__: c for c in (disturbance.Spring, disturbance.Sine, disturbance.Constant)}
    assert set(compiled.TERM_SLOTS) == set(compiled.TERM_KINDS) == set(classes)
    for name, slots in compiled.TERM_SLOTS.items():
        assert set(slots) <= {"a", "b", "f", "phi"}
        assert set(slots.values()) == {f.name for f in dataclasses.fields(classes[name])}, name
