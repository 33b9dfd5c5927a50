"""Batches (tdetsm_cli/batch.py): a run in a batch is the same run alone, bit for bit."""

import numpy as np

from tdetsm_cli import SimulationDiverged, load_scenario, simulate
from tdetsm_cli.loop.engines import simulate_batch

FIELDS = (
    "q",
    "qd",
    "y",
    "tau",
    "tau_cmd",
    "n_hat",
    "injection",
    "correction",
    "s",
    "soft",
    "hard",
    "saturated",
    "error",
)


def alone(sc, controller, seed):
    try:
        return simulate(sc, controller, seed=seed)
    except SimulationDiverged as exc:
        return exc


def assert_same(batch, single):
    for b, a in zip(batch, single, strict=True):
        if isinstance(a, SimulationDiverged):
            assert isinstance(b, SimulationDiverged) and str(b) == str(a) and b.t == a.t
            continue
        for name in FIELDS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_every_controller_and_a_divergence_in_one_batch():
    """sim-two with noise: every member of the family, other seeds, saturation on one run, and
    one run that diverges (torque limits below gravity): each equals its run alone, and the
    divergence is reported without spoiling the others."""
    over = {"run.duration": 1.5, "startup.hold": 0.2}
    sc = load_scenario("sim-two", over)
    sat = load_scenario("sim-two", dict(over, **{"actuator.torque_limit": [35.0, 14.0]}))
    weak = load_scenario("sim-two", dict(over, **{"actuator.torque_limit": [20.0, 9.0]}))
    cases = [
        (sc, "hsia", None),
        (sc, "jin", None),
        (sc, "tsm", None),
        (sc, "smc", 2),
        (sc, "tsm-lpf", 3),
        (weak, "hsia", None),
        (sat, "tsm", None),
    ]
    batch = simulate_batch(cases)
    single = [alone(*c) for c in cases]
    assert isinstance(single[5], SimulationDiverged)
    assert single[6].saturation_count().sum() > 0
    assert_same(batch, single)


def test_stick_slip_payload_and_saturation_on_the_puma():
    """PUMA with stiction (joints stuck during rests: the per-run event path), runs with and
    without a 2.15 kg payload (their own models), and saturation: bit for bit."""
    over = {"run.duration": 2.0, "startup.hold": 0.5}
    a = load_scenario("puma", over)
    b = load_scenario("puma", dict(over, **{"robot.payload": 2.15}))
    c = load_scenario("puma", dict(over, **{"actuator.torque_limit": [12.0, 40.0, 38.28]}))
    cases = [(a, "hsia", None), (a, "tsm", None), (b, "tsm", None), (c, "jin", None)]
    batch = simulate_batch(cases)
    single = [alone(*x) for x in cases]
    assert any((r.qd == 0.0).all(axis=1).any() for r in single)  # something sticks
    assert single[3].saturation_count().sum() > 0
    assert_same(batch, single)


def test_mixed_robots_and_grids_on_two_threads():
    """Runs of different robots, durations and control periods share one batch; on one thread
    or two, each equals its run alone, bit for bit (threads take the runs as they come)."""
    cases = [
        (load_scenario("sim-two", {"run.duration": 1.0}), "tsm", None),
        (load_scenario("sim-two", {"run.duration": 2.0}), "jin", 4),
        (load_scenario("sim-one", {"run.duration": 1.5}), "tsm", None),
        (load_scenario("scara-chaotic", {"run.duration": 0.5}), "tsm", None),
        (
            load_scenario(
                "puma", {"run.duration": 0.7, "control.period": 2e-3, "plant.step": 2e-3}
            ),
            "hsia",
            None,
        ),
    ]
    single = [alone(*c) for c in cases]
    assert_same(simulate_batch(cases, threads=1), single)
    assert_same(simulate_batch(cases, threads=2), single)
