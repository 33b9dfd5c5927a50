"""Desired trajectories (exact derivatives) and the sensor layer (noise, quantization)."""

import numpy as np
import pytest

from tdetsm_cli.model.sensors import Encoder, encoder_resolution
from tdetsm_cli.model.trajectories import DecayingSine, QuinticSegments


def central(f, t, dt):
    return (f(t + dt) - f(t - dt)) / (2 * dt)


@pytest.mark.parametrize(
    "traj",
    [
        DecayingSine(amplitude=np.array([0.15]), period=5.0),
        QuinticSegments(
            times=np.array([0.0, 3.0, 9.0, 15.0]),
            positions=np.radians(np.array([[0.0, 0.0], [30.0, -10.0], [-30.0, 20.0], [30.0, 0.0]])),
        ),
    ],
)
def test_velocity_and_acceleration_are_the_exact_derivatives(traj):
    """The analytic qd, qdd agree with central differences of q (error O(dt^2) ~ 1e-9 here)."""
    t = np.linspace(0.05, 14.95 if isinstance(traj, QuinticSegments) else 9.95, 3001)
    dt = 1e-5

    def q(x):
        return traj.sample(x)[0]

    def qd(x):
        return traj.sample(x)[1]

    _, v, a = traj.sample(t)
    np.testing.assert_allclose(v, central(q, t, dt), rtol=0, atol=1e-7)
    np.testing.assert_allclose(a, central(qd, t, dt), rtol=0, atol=1e-6)


def test_decaying_sine_is_simulation_one():
    traj = DecayingSine(amplitude=np.array([0.15]), period=5.0)
    t = np.array([0.0, 1.0, 2.5, 7.3])
    w = 2 * np.pi / 5.0
    np.testing.assert_allclose(
        traj.sample(t)[0][:, 0], 0.15 * (1 - np.exp(-w * t)) * np.sin(w * t), rtol=1e-14, atol=1e-15
    )
    # before t = 0 (a hold phase) it rests at its start
    q, v, a = traj.sample(np.array([-0.5]))
    assert q[0, 0] == 0.0 and v[0, 0] == 0.0 and a[0, 0] == 0.0


def test_quintic_rests_at_knots_and_holds_outside():
    times = np.array([0.0, 3.0, 9.0])
    pos = np.array([[0.0], [1.0], [-1.0]])
    traj = QuinticSegments(times=times, positions=pos)
    q, v, a = traj.sample(np.array([-1.0, 0.0, 3.0, 9.0, 12.0]))
    np.testing.assert_array_equal(q[:, 0], [0.0, 0.0, 1.0, -1.0, -1.0])
    assert np.all(v == 0) and np.all(a == 0)
    # a rest-to-rest quintic peaks at 15/8 of the mean speed at mid-segment
    _, v, _ = traj.sample(np.array([1.5]))
    assert v[0, 0] == pytest.approx(1.0 / 3.0 * 15.0 / 8.0, rel=1e-12)


def test_uniform_noise_is_bounded_seeded_and_centred():
    enc = Encoder(resolution=np.zeros(2), noise="uniform", noise_amplitude=np.full(2, 1e-6))
    q = np.array([0.3, -0.2])
    a = enc.draw_noise(np.random.default_rng(5), 3, 2)
    assert np.array_equal(a, enc.draw_noise(np.random.default_rng(5), 3, 2))  # same seed
    # one (K, n) draw is K draws of n in turn: the compiled core is handed the whole array
    rng = np.random.default_rng(5)
    rows = [rng.uniform(-1.0, 1.0, size=2) * 1e-6 for _ in range(3)]
    assert np.array_equal(a, np.array(rows))
    noise = enc.draw_noise(np.random.default_rng(7), 20000, 2)
    ys = np.array([enc.measure(q, row) for row in noise])
    assert np.all(np.abs(ys - q) <= 1e-6)
    # mean of U(-a, a) over 20000 draws: standard error a / sqrt(3 * 20000) = 4e-9
    assert np.all(np.abs((ys - q).mean(axis=0)) < 2e-8)


def test_gaussian_noise_rows_are_sequential_draws():
    enc = Encoder(resolution=np.zeros(3), noise="gaussian", noise_amplitude=np.full(3, 2e-6))
    rng = np.random.default_rng(11)
    rows = [rng.standard_normal(size=3) * 2e-6 for _ in range(50)]
    assert np.array_equal(enc.draw_noise(np.random.default_rng(11), 50, 3), np.array(rows))


def test_quantization_rounds_to_counts():
    r = encoder_resolution(4096, 100)  # the SCARA's joint 1 (Section 6.1.1)
    assert r == pytest.approx(2 * np.pi / 409600, rel=1e-15)
    enc = Encoder(resolution=np.array([r, 0.0]), noise="none", noise_amplitude=np.zeros(2))
    q = np.array([0.123456789, 0.123456789])
    y = enc.measure(q)
    assert abs(y[0] - q[0]) <= r / 2 and y[1] == q[1]
    k = y[0] / r
    assert abs(k - round(k)) < 1e-9  # a whole number of counts
