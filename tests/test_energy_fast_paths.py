"""The cheaper paths of the exact-energy pass give the old numbers or the exact ones.

* The dense grid is the per-segment ``np.linspace`` loop, float for float.
* Brackets whose quartic root fails its check go to geometric probes around a secant
  point: roots within ROOT_TOLERANCE_S of analytic ones in a few rounds, and the whole
  pass on a trajectory that needs them matches Simpson's rule split at the test's own
  kinks.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from quadrature_reference import sign_changes, simpson_on_pieces
from scipy.interpolate import make_interp_spline
from test_energy import QuinticTrajectory

import kinematics.energy as energy_module
from kinematics import energy_metrics_and_values
from kinematics._root_finding import ROOT_TOLERANCE_S, _probed_roots, _roots, _run
from kinematics.energy import PEAK_SAMPLE_PERIOD_S, _analysis, _dense_grid


def test_dense_grid_is_the_linspace_per_segment():
    rng = np.random.default_rng(3)
    for _ in range(200):
        steps = rng.exponential(rng.choice([1e-4, 3e-3, 0.4]), rng.integers(1, 30))
        b = np.cumsum(np.concatenate([[rng.uniform(-2.0, 2.0)], steps]))
        grids, segments = [], []
        for k in range(b.size - 1):
            m = max(2, int(np.ceil((b[k + 1] - b[k]) / PEAK_SAMPLE_PERIOD_S)) + 1)
            grids.append(np.linspace(b[k], b[k + 1], m))
            segments.append(np.full(m, k))
        grid, segment = _dense_grid(b)
        np.testing.assert_array_equal(grid, np.concatenate(grids))
        np.testing.assert_array_equal(segment, np.concatenate(segments))


def _drive(steps, fun):
    requests = []

    def answer(request):
        requests.append(request[0].size)
        return fun(*request)

    return _run(steps, answer), requests


def test_roots_of_c1_functions_are_within_the_tolerance_in_few_rounds():
    """f = slope·(t − r) + c·max(t − t_k, 0)² (a jump of f'' at t_k, near r, as at the
    nodes of an interpolated joint path): the quartic check fails, the probes find
    every root to ROOT_TOLERANCE_S of the exact one, in at most four more rounds."""
    rng = np.random.default_rng(11)
    m = 40
    lo = np.sort(rng.uniform(0.0, 5.0, m))
    h = rng.uniform(0.5e-3, 2e-3, m)
    hi = lo + h
    r = lo + h * rng.uniform(0.05, 0.95, m)
    t_k = r + h * rng.uniform(-0.04, 0.04, m)
    sign = rng.choice([-1.0, 1.0], m)
    slope, c = rng.uniform(0.5, 50.0, m), rng.uniform(1e3, 1e5, m)  # f monotone: one root

    def f(t, k):
        return sign[k] * (slope[k] * (t - r[k]) + c[k] * np.maximum(t - t_k[k], 0.0) ** 2)

    # beyond t_k the root solves c x² + slope x − slope (r − t_k) = 0, x = t − t_k > 0
    d = np.maximum(r - t_k, 0.0)
    exact = t_k + 2.0 * slope * d / (slope + np.sqrt(slope**2 + 4.0 * c * slope * d))
    exact = np.where(r <= t_k, r, exact)
    every = np.arange(m)
    found, requests = _drive(_roots(lo, hi, f(lo, every), f(hi, every), np.zeros(m)), f)
    assert np.all(np.abs(found - exact) <= ROOT_TOLERANCE_S), np.abs(found - exact).max()
    assert len(requests) > 2  # some failed the quartic's check
    assert len(requests) <= 6, requests


def test_probed_roots_of_a_jump_and_of_round_off():
    """A sign jump (no root to converge on: the bracket closes on the jump by halving)
    and a function at its round-off floor near the root (accepted there)."""
    t_jump = 0.7012345678
    lo, hi = np.array([0.7, 0.7]), np.array([0.7019, 0.7019])

    def f(t, k):
        jump = np.where(t < t_jump, -1.0, 2.0)
        flat = np.where(np.abs(t - 0.701) < 3e-10, 1e-14, 5.0 * (t - 0.701))
        return np.where(k == 0, jump, flat)

    which = np.arange(2)
    roots, requests = _drive(
        _probed_roots(lo, hi, f(lo, which), f(hi, which), np.array([0.0, 1e-13]), which), f
    )
    assert abs(roots[0] - t_jump) <= ROOT_TOLERANCE_S
    assert abs(roots[1] - 0.701) <= ROOT_TOLERANCE_S
    assert len(requests) <= 60


class SplineTrajectory:
    """q(t) a quintic interpolating spline (C⁴) through smooth waypoints on one
    segment: τ is only C² at its knots, where the quartic root checks fail."""

    def __init__(self, duration_s: float = 1.5, knots: int = 31, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        t = np.linspace(0.0, duration_s, knots)
        q = np.sin(np.outer(t, [3.0, 2.0, 4.0, 5.0, 3.3, 6.0])) + np.cumsum(
            rng.normal(0.0, 0.01, (knots, 6)), axis=0
        )
        self.knots = t
        self.spline = make_interp_spline(t, q, k=5)
        self.breakpoints = np.array([0.0, duration_s])

    def evaluate(self, t, derivative):
        return self.spline(np.asarray(t, float), derivative)


def test_the_pass_on_a_spline_that_needs_the_probes_finds_every_kink(rb08a3, rne_calls):
    """Every kink the pass splits at (its pieces' ends) is within ROOT_TOLERANCE_S of a
    sign change of τⱼq̇ⱼ, Pⱼ or the bus sum that the test finds itself (fine scan and
    bisection), nearly all of those are split at, and every model matches Simpson's rule
    on the test's pieces to the pass's convergence promise (the spline is C⁴ only, so
    the Gauss rule between its knots is not exact to round-off; the fixed 16-node
    rule of ``mechanical_work_J`` is off by ~4e-5 here and is not compared)."""
    traj = SplineTrajectory()
    d = rb08a3.drives
    c, eta, idle = d.copper_coefficient_W_per_Nm2, d.amplifier_efficiency, d.bus_idle_power_W

    def power(qd, tau):
        return tau * qd + c * tau**2

    def bus(qd, tau):
        p = power(qd, tau)
        return np.sum(np.where(p > 0, p / eta, eta * p), axis=1) + idle

    def electrical(qd, tau):
        return np.column_stack([power(qd, tau), bus(qd, tau)])

    found = _analysis(traj, rb08a3, friction=True, torque_limits_Nm=None, nodes_per_segment=16,
                      kink_columns=electrical, rules=(16, 32))  # fmt: skip
    assert len(rne_calls) > 4  # the probes ran (the quartic alone needs 4 calls)

    def kinked(qd, tau):
        return np.column_stack([tau * qd, electrical(qd, tau)])

    cuts = np.unique(np.concatenate([traj.breakpoints, traj.knots]))
    t = np.concatenate([np.linspace(a, b, 401)[:-1] for a, b in itertools.pairwise(cuts)])
    changes = sign_changes(traj, rb08a3, kinked, t)  # the test's own scan and bisection
    kinks = found.cuts[1:-1]
    assert kinks.size > 50
    at = np.clip(np.searchsorted(changes, kinks), 1, changes.size - 1)
    distance = np.minimum(np.abs(changes[at] - kinks), np.abs(changes[at - 1] - kinks))
    assert np.max(distance) <= ROOT_TOLERANCE_S
    assert np.isin(np.round(changes, 8), np.round(found.cuts, 8)).mean() >= 0.95

    values = energy_metrics_and_values(traj, rb08a3)[1]
    fine = np.unique(np.concatenate([cuts, changes]))
    integrands = {
        "torque_squared": lambda qd, tau: np.sum(tau**2, axis=1),
        "copper_loss": lambda qd, tau: np.sum(c * tau**2, axis=1),
        "mechanical_positive_work": lambda qd, tau: np.sum(np.maximum(tau * qd, 0), axis=1),
        "electrical_no_regen": lambda qd, tau: (
            np.sum(np.maximum(power(qd, tau), 0) / eta, axis=1) + idle
        ),
        "electrical_regen": lambda qd, tau: np.maximum(bus(qd, tau), 0),
    }
    for model, integrand in integrands.items():
        reference = simpson_on_pieces(traj, rb08a3, fine, integrand, points=201)
        assert values.value(model) == pytest.approx(reference, rel=1e-7), model


def test_a_torque_at_round_off_splits_nothing(rb08a3, monkeypatch):
    """τ₆ replaced by round-off-sized noise (1e-17 N·m, changing sign every few µs) gives
    the pieces of τ₆ ≡ 0 and the same values to 1e-13: its sign changes are not kinks."""
    waypoints = [[0.0] * 6, [0.4, -0.3, 0.5, 0.7, -0.6, 0.9], [0.8, 0.1, -0.2, -0.5, 0.3, -0.4]]
    traj = QuinticTrajectory([0.0, 0.8, 1.7], np.array(waypoints))
    rne = energy_module.rne

    def run(last):
        def patched(robot, q, qd, qdd, **kwargs):
            tau = rne(robot, q, qd, qdd, **kwargs)
            tau[:, -1] = last(qd[:, -1])
            return tau

        monkeypatch.setattr(energy_module, "rne", patched)
        return energy_metrics_and_values(traj, rb08a3)

    zero_m, zero_v = run(lambda qd: 0.0)
    noise_m, noise_v = run(lambda qd: 1e-17 * np.sin(3e5 * qd))
    assert noise_v.pieces == zero_v.pieces
    for key, value in zero_v.to_dict().items():
        assert noise_v.to_dict()[key] == pytest.approx(value, rel=1e-13), key
    assert noise_m.mechanical_work_J == pytest.approx(zero_m.mechanical_work_J, rel=1e-13)
    np.testing.assert_allclose(noise_m.peak_torque_Nm[:-1], zero_m.peak_torque_Nm[:-1],
                               rtol=1e-13)  # fmt: skip
