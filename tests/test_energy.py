"""Energy metrics: quadrature rules, convergence, and agreement with independent quadratures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from quadrature_reference import power_sign_changes, simpson_energy_and_work
from scipy import integrate

from kinematics import (
    EnergyMetrics,
    RobotModelError,
    energy_metrics,
    gauss_legendre,
    segment_quadrature,
    torque_squared_integral,
)


class QuinticTrajectory:
    """Rest-to-rest quintic blend between waypoints on each segment (test double).

    q(t) = q_k + (q_{k+1} − q_k) s(u), u = (t − t_k)/h_k, s = 10u³ − 15u⁴ + 6u⁵:
    C² with zero rate and acceleration at every breakpoint.
    """

    def __init__(self, breakpoints, waypoints):
        self.breakpoints = np.asarray(breakpoints, dtype=float)
        self.waypoints = np.asarray(waypoints, dtype=float)

    def evaluate(self, t, derivative):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        b = self.breakpoints
        k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, b.size - 2)
        h = (b[k + 1] - b[k])[:, None]
        u = (t - b[k])[:, None] / h
        dq = self.waypoints[k + 1] - self.waypoints[k]
        if derivative == 0:
            return self.waypoints[k] + dq * (10 * u**3 - 15 * u**4 + 6 * u**5)
        if derivative == 1:
            return dq * (30 * u**2 - 60 * u**3 + 30 * u**4) / h
        if derivative == 2:
            return dq * (60 * u - 180 * u**2 + 120 * u**3) / h**2
        raise ValueError(derivative)


@pytest.fixture
def trajectory(robot):
    # an ordinary pick-and-place-like motion within the joint limits
    lo, hi = robot.limits.position.T
    mid, span = (lo + hi) / 2.0, np.minimum((hi - lo) / 2.0, 2.0)
    fractions = np.array(
        [[0.0] * 6, [0.5, -0.4, 0.3, 0.6, -0.5, 0.8], [-0.3, 0.2, -0.4, -0.6, 0.4, -0.2]]
    )
    return QuinticTrajectory([0.0, 1.2, 2.0], mid + 0.6 * fractions * span)


# --- quadrature rules -------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 5, 16])
def test_gauss_legendre_exact_to_degree_2n_minus_1(n):
    x, w = gauss_legendre(n)
    assert x.shape == w.shape == (n,)
    assert np.all((x > 0) & (x < 1)) and np.all(np.diff(x) > 0) and np.all(w > 0)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    for k in range(2 * n):
        assert w @ x**k == pytest.approx(1.0 / (k + 1), rel=1e-13)
    if n <= 5:  # and no further (the degree-2n error is ~1e-6 for n = 5, below eps at 16)
        assert abs(w @ x ** (2 * n) - 1.0 / (2 * n + 1)) > 1e-8


def test_segment_quadrature_integrates_piecewise_functions():
    b = np.array([0.0, 0.3, 1.1, 1.5])
    t, w = segment_quadrature(b, 12)
    assert t.shape == w.shape == (36,)
    assert w.sum() == pytest.approx(1.5, abs=1e-14)
    f = lambda s: np.exp(np.sin(3 * s)) + np.abs(s - 1.1)  # kink only at a breakpoint  # noqa: E731
    reference = integrate.quad(f, 0, 1.5, points=[1.1], epsabs=1e-13)[0]
    assert w @ f(t) == pytest.approx(reference, rel=1e-10)


def test_torque_squared_integral_of_constant_torque():
    t, w = segment_quadrature([0.0, 0.5, 2.0], 4)
    tau = np.tile([3.0, -4.0, 0.0, 1.0, 0.0, 0.0], (t.size, 1))
    assert torque_squared_integral(tau, w) == pytest.approx(26.0 * 2.0, rel=1e-14)


# --- metrics on a robot ----------------------------------------------------------------------


def _integrand(trajectory, robot, friction):
    def state(t):
        return (trajectory.evaluate(np.array([t]), d) for d in (0, 1, 2))

    def tau_sq(t):
        q, qd, qdd = state(t)
        return float(np.sum(robot.rne(q, qd, qdd, friction=friction) ** 2))

    def power_abs(t):
        q, qd, qdd = state(t)
        return float(np.sum(np.abs(robot.rne(q, qd, qdd, friction=friction) * qd)))

    return tau_sq, power_abs


def test_energy_matches_an_independent_simpson_quadrature(robot, trajectory):
    """E and W against Simpson's rule (2001 samples per piece) on pieces cut at the
    breakpoints and at the sign changes of every joint power τ_j q̇_j, found here by
    bisection: inside a piece Στ² and Σ|τ_j q̇_j| are smooth (each |τ_j q̇_j| is ±τ_j q̇_j
    there), so Simpson's error is O(h⁴) ≈ 1e-14 relative; it is checked, not assumed:
    twice the samples change neither integral by 1e-11, far inside the 1e-8 and 1e-7
    asserted. (This replaced scipy's adaptive quad, one RNE call per node: 40 s of the
    suite; the rule, the cuts and the root finder share nothing with kinematics.energy.)"""
    metrics = energy_metrics(trajectory, robot, friction=False)
    kinks = power_sign_changes(trajectory, robot, friction=False)
    assert kinks.size >= 2  # |τ q̇| really has kinks inside the segments here
    cuts = np.union1d(trajectory.breakpoints, kinks)
    energy, work = simpson_energy_and_work(trajectory, robot, cuts, 2001, friction=False)
    finer = simpson_energy_and_work(trajectory, robot, cuts, 4001, friction=False)
    assert finer == pytest.approx((energy, work), rel=1e-11)
    assert metrics.torque_squared_N2m2s == pytest.approx(energy, rel=1e-8)
    assert metrics.mechanical_work_J == pytest.approx(work, rel=1e-7)
    assert metrics.duration_s == 2.0


@pytest.mark.parametrize("friction", [False, True])
def test_convergence_when_nodes_doubled(robot, trajectory, friction):
    coarse = energy_metrics(trajectory, robot, nodes_per_segment=16, friction=friction)
    fine = energy_metrics(trajectory, robot, nodes_per_segment=32, friction=friction)
    for name in ("torque_squared_N2m2s", "mechanical_work_J"):
        a, b = getattr(coarse, name), getattr(fine, name)
        assert b > 0.0
        assert abs(a - b) < 1e-3 * abs(b), name


def _true_peaks(trajectory, robot, friction=True, duration=2.0):
    """Independent peaks: 50 µs sampling, then scipy's bounded Brent around each joint's max."""
    from scipy.optimize import minimize_scalar

    t = np.linspace(0.0, duration, round(duration / 5e-5) + 1)
    q, qd, qdd = (trajectory.evaluate(t, d) for d in (0, 1, 2))
    tau = np.abs(robot.rne(q, qd, qdd, friction=friction))
    peaks = np.max(tau, axis=0)
    for j, k in enumerate(np.argmax(tau, axis=0)):
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]

        def minus_abs(x, j=j):
            s = (trajectory.evaluate(np.array([x]), d) for d in (0, 1, 2))
            return -abs(float(robot.rne(*s, friction=friction)[0, j]))

        best = minimize_scalar(minus_abs, bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-12})  # fmt: skip
        peaks[j] = max(peaks[j], -best.fun)
    return peaks


def test_peak_torque_is_the_true_maximum(robot, trajectory):
    metrics = energy_metrics(trajectory, robot)
    true_peak = _true_peaks(trajectory, robot)
    assert np.all(metrics.peak_torque_Nm <= true_peak * (1 + 1e-12))  # a value it really takes
    np.testing.assert_allclose(metrics.peak_torque_Nm, true_peak, rtol=1e-9)
    np.testing.assert_allclose(metrics.peak_torque_ratio, true_peak / robot.limits.torque,
                               rtol=1e-9)  # fmt: skip
    peaks = metrics.torque_peaks  # the largest refined local maximum of each joint is the peak
    for j in range(robot.n_joints):
        assert np.max(peaks.abs_torque_Nm[peaks.joint == j]) == metrics.peak_torque_Nm[j]


class SineTrajectory:
    """q_j = A_j sin(ω_j t + φ_j): smooth, with velocity reversals inside the segments."""

    def __init__(self, duration, amplitude, omega, phase):
        self.breakpoints = np.array([0.0, duration / 2, duration])
        self.A, self.w, self.p = (np.asarray(v, float) for v in (amplitude, omega, phase))

    def evaluate(self, t, derivative):
        x = np.atleast_1d(np.asarray(t, float))[:, None] * self.w + self.p
        return self.A * self.w**derivative * np.sin(x + derivative * np.pi / 2)

    def reversals(self):
        """Exact times where some q̇_j = 0: ω t + φ = π/2 + kπ."""
        T = self.breakpoints[-1]
        out = []
        for w, p in zip(self.w, self.p, strict=True):
            k = np.arange(-10, 40)
            t = (np.pi / 2 + k * np.pi - p) / w
            out.append(t[(t > 0) & (t < T)])
        return np.sort(np.concatenate(out))


def reversing_sine() -> SineTrajectory:
    """A 2 s, 6-joint sine trajectory with more than 10 velocity reversals."""
    return SineTrajectory(2.0, [0.6, 0.4, 0.5, 0.8, 0.5, 0.9], [4.1, 3.3, 5.2, 6.0, 4.7, 7.3],
                          [0.3, 1.1, -0.4, 0.9, 2.0, -1.3])  # fmt: skip


def test_energy_with_coulomb_friction_is_exact(puma560):
    """τ jumps where q̇ changes sign: split there, E and W match an independent Simpson
    quadrature split at the analytic reversals (1e-9; W has kinks inside, 1e-7)."""
    traj = reversing_sine()
    reversals = traj.reversals()
    assert reversals.size > 10
    metrics = energy_metrics(traj, puma560)
    cuts = np.unique(np.concatenate([traj.breakpoints, reversals]))
    energy, work = simpson_energy_and_work(traj, puma560, cuts, points=4001)
    assert metrics.torque_squared_N2m2s == pytest.approx(energy, rel=1e-9)
    assert metrics.mechanical_work_J == pytest.approx(work, rel=1e-7)
    # converged: more nodes per piece change nothing at 1e-10
    finer = energy_metrics(traj, puma560, nodes_per_segment=32)
    assert finer.torque_squared_N2m2s == pytest.approx(metrics.torque_squared_N2m2s, rel=1e-10)
    # the peak includes the one-sided limits at the jumps
    true_peak = _true_peaks(traj, puma560)
    np.testing.assert_allclose(metrics.peak_torque_Nm, true_peak, rtol=1e-6)


def test_result_is_frozen_and_flattens(rb08a3):
    traj = QuinticTrajectory([0.0, 1.0], np.array([[0.0] * 6, [0.3] * 6]))
    metrics = energy_metrics(traj, rb08a3, nodes_per_segment=8)
    assert isinstance(metrics, EnergyMetrics)
    with pytest.raises(dataclasses.FrozenInstanceError):
        metrics.duration_s = 2.0  # type: ignore[misc]
    row = metrics.to_dict()
    assert row["duration_s"] == 1.0
    assert row["peak_torque_Nm_j2"] == metrics.peak_torque_Nm[1]
    assert row["peak_torque_ratio_j6"] == metrics.peak_torque_ratio[5]
    assert all(isinstance(v, float) for v in row.values())


def test_no_torque_limits_gives_nan_ratio(rb08a3):
    robot = dataclasses.replace(rb08a3, limits=dataclasses.replace(rb08a3.limits, torque=None))
    traj = QuinticTrajectory([0.0, 1.0], np.array([[0.0] * 6, [0.3] * 6]))
    assert np.all(np.isnan(energy_metrics(traj, robot).peak_torque_ratio))


def test_errors(rb08a3):
    with pytest.raises(ValueError, match="integer >= 1"):
        gauss_legendre(0)
    with pytest.raises(ValueError, match="integer >= 1"):
        gauss_legendre(2.5)
    with pytest.raises(
        ValueError, match=r"strictly increasing: segment 1 runs from 1.0 s to 1.0 s"
    ):
        segment_quadrature([0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=">= 2 times"):
        segment_quadrature([0.0])
    with pytest.raises(ValueError, match=r"tau_Nm must be \(K, n_joints\)"):
        torque_squared_integral(np.zeros((4, 6)), np.zeros(3))

    class Wrong(QuinticTrajectory):
        def evaluate(self, t, derivative):
            return super().evaluate(t, derivative)[:, :5]

    with pytest.raises(ValueError, match=r"evaluate\(t, 0\) must return shape \(\d+, 6\)"):
        energy_metrics(Wrong([0.0, 1.0], np.zeros((2, 6))), rb08a3)
    no_dyn = dataclasses.replace(rb08a3, dynamics=None)
    with pytest.raises(RobotModelError, match="has no dynamics"):
        energy_metrics(QuinticTrajectory([0.0, 1.0], np.zeros((2, 6))), no_dyn)
