"""One pass for the energy metrics and every energy model: exact against independent
references, few dynamics calls, and its root finder against analytic roots."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from quadrature_reference import sign_changes, simpson_on_pieces
from test_energy import reversing_sine

from kinematics import energy_metrics, energy_metrics_and_values, energy_values
from kinematics.energy import ROOT_TOLERANCE_S, _roots, _run


def _drive(steps, fun):
    """Answer the requests (t, k) of a root generator with ``fun(t, k)``."""
    return _run(steps, lambda request: fun(*request))


def _sign_changes(traj, robot, kinked, cuts, scan: int = 2001) -> np.ndarray:
    """Zeros of every column of kinked(q̇, τ) between ``cuts``: a fine scan, then 60
    bisection steps (the test's own root finder, :func:`quadrature_reference.sign_changes`)."""
    t = np.concatenate([np.linspace(a, b, scan)[1:-1] for a, b in itertools.pairwise(cuts)])
    return sign_changes(traj, robot, kinked, t)


def test_every_model_matches_simpson_split_at_its_own_kinks_with_coulomb_friction(puma560):
    """Puma 560 with Coulomb friction (τ jumps at the analytic velocity reversals) and
    drives: E, W and every energy model of the single pass against Simpson's rule on
    pieces split at the reversals and at the kinks the test finds itself."""
    traj = reversing_sine()
    d = puma560.drives
    c, eta, idle = d.copper_coefficient_W_per_Nm2, d.amplifier_efficiency, d.bus_idle_power_W
    reversals = traj.reversals()
    assert reversals.size > 10
    cuts = np.unique(np.concatenate([traj.breakpoints, reversals]))

    def power(qd, tau):  # P_j = τ q̇ + c τ², W
        return tau * qd + c * tau**2

    def bus(qd, tau):
        p = power(qd, tau)
        return np.sum(np.where(p > 0, p / eta, eta * p), axis=1) + idle

    def kinked(qd, tau):
        return np.column_stack([tau * qd, power(qd, tau), bus(qd, tau)])

    fine = np.unique(np.concatenate([cuts, _sign_changes(traj, puma560, kinked, cuts)]))
    integrands = {
        "torque_squared": lambda qd, tau: np.sum(tau**2, axis=1),
        "copper_loss": lambda qd, tau: np.sum(c * tau**2, axis=1),
        "mechanical_positive_work": lambda qd, tau: np.sum(np.maximum(tau * qd, 0), axis=1),
        "electrical_no_regen": lambda qd, tau: (
            np.sum(np.maximum(power(qd, tau), 0) / eta, axis=1) + idle
        ),
        "electrical_regen": lambda qd, tau: np.maximum(bus(qd, tau), 0),
    }
    metrics, values = energy_metrics_and_values(traj, puma560)
    assert values.relative_change <= 1e-6
    for model, integrand in integrands.items():
        reference = simpson_on_pieces(traj, puma560, fine, integrand, points=801)
        assert values.value(model) == pytest.approx(reference, rel=1e-11), model
    work = simpson_on_pieces(traj, puma560, fine, lambda qd, tau: np.sum(np.abs(tau * qd), axis=1),
                             points=801)  # fmt: skip
    assert metrics.mechanical_work_J == pytest.approx(work, rel=1e-11)
    assert metrics.torque_squared_N2m2s == pytest.approx(
        simpson_on_pieces(traj, puma560, cuts, integrands["torque_squared"], points=801), rel=1e-11
    )


def test_one_pass_needs_four_rne_calls_and_equals_the_two_functions(puma560, rne_calls):
    """Dense grid + nodes + reversal sides; two refinement rounds; the rule nodes. The
    separate functions give the same numbers (they are the same pass)."""
    traj = reversing_sine()
    metrics, values = energy_metrics_and_values(traj, puma560)
    assert len(rne_calls) == 4, rne_calls
    assert rne_calls[0] >= 2.0 / 2e-3
    alone = energy_metrics(traj, puma560)
    assert alone.torque_squared_N2m2s == metrics.torque_squared_N2m2s
    assert alone.mechanical_work_J == metrics.mechanical_work_J
    np.testing.assert_array_equal(alone.peak_torque_Nm, metrics.peak_torque_Nm)
    assert energy_values(traj, puma560) == values


def test_roots_of_smooth_and_kinked_functions_are_within_the_tolerance():
    """sin(ω t) − 0.3 (two rounds) and a kink |t − t_k| − d right at a root (the check
    fails, Illinois steps take over): every root within ROOT_TOLERANCE_S of the exact."""
    t = np.linspace(0.0, 3.0, 1501)  # 2 ms grid
    omega = np.array([2.3, 7.9, 13.0])

    def smooth(x, col):
        return np.sin(omega[col] * x) - 0.3

    v = np.sin(omega[None, :] * t[:, None]) - 0.3
    k, col = np.nonzero(v[1:] * v[:-1] < 0)
    requests = []

    def answer(x, i):
        requests.append(x.size)
        return smooth(x, col[i])

    found = _drive(_roots(t[k], t[k + 1], v[k, col], v[k + 1, col], np.zeros(k.size)), answer)
    base = np.arcsin(0.3)
    m = np.arange(-1, 8)[:, None]
    exact = np.concatenate([((base + 2 * np.pi * m) / omega).ravel(),
                            ((np.pi - base + 2 * np.pi * m) / omega).ravel()])  # fmt: skip
    error = np.min(np.abs(found[:, None] - exact[None, :]), axis=1)
    assert k.size > 10 and np.all(error <= ROOT_TOLERANCE_S)
    assert len(requests) == 2

    t_root = 1.2345678  # a kink of slope ratio 50 exactly at the root
    lo, hi = np.array([t_root - 1.3e-3]), np.array([t_root + 0.7e-3])

    def kinked(x, i):
        return np.where(x < t_root, 50.0 * (x - t_root), x - t_root)

    root = _drive(_roots(lo, hi, kinked(lo, 0), kinked(hi, 0), np.zeros(1)), kinked)
    assert abs(root[0] - t_root) <= ROOT_TOLERANCE_S
