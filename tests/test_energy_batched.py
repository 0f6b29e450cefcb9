"""energy_metrics evaluates the dynamics in a few batched calls; rne caches per-robot constants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import optimize, special
from test_energy import QuinticTrajectory, reversing_sine

from kinematics import energy_metrics
from kinematics.dynamics import rne


def test_friction_trajectory_needs_few_rne_calls(puma560, rne_calls):
    # many velocity reversals: before batching this took 36 rne calls (30 of them regula
    # falsi on τⱼ q̇ⱼ crawling at the Coulomb jumps), now 1 + refinement rounds + 1
    traj = reversing_sine()
    energy_metrics(traj, puma560)
    assert len(rne_calls) <= 8, rne_calls
    # the first call holds the dense grid (2 ms), quadrature nodes and reversal sides
    assert rne_calls[0] >= 2.0 / 2e-3


def _rest_trajectory(robot, rest_joints):
    lo, hi = robot.limits.position.T
    mid, span = (lo + hi) / 2.0, np.minimum((hi - lo) / 2.0, 2.0)
    fractions = np.array(
        [[0.0] * 6, [0.5, -0.4, 0.3, 0.6, -0.5, 0.8], [-0.3, 0.2, -0.4, -0.6, 0.4, -0.2]]
    )
    fractions[:, rest_joints] = 0.0  # these joints never move: q̇ ≡ 0, τ q̇ ≡ 0
    return QuinticTrajectory([0.0, 1.2, 2.0], mid + 0.6 * fractions * span)


def _independent_work(traj, robot) -> float:
    """W = ∫ Σⱼ |τⱼ q̇ⱼ| dt: kinks from a 10 µs scan polished by scipy's brentq, then a
    40-node Gauss-Legendre rule on every smooth piece between them."""

    def state(t):
        return [traj.evaluate(np.atleast_1d(t), d) for d in (0, 1, 2)]

    def power(t):
        q, qd, qdd = state(t)
        return robot.rne(q, qd, qdd) * qd

    b = traj.breakpoints
    t = np.linspace(b[0], b[-1], 200_001)
    p = power(t)
    kinks = [
        optimize.brentq(lambda x, j=j: float(power(x)[0, j]), t[k], t[k + 1], xtol=1e-15)
        for j in range(p.shape[1])
        for k in np.nonzero(p[1:, j] * p[:-1, j] < 0.0)[0]
    ]
    cuts = np.unique(np.concatenate([b, kinks]))
    x, w = special.roots_legendre(40)
    h = np.diff(cuts)[:, None]
    nodes = (cuts[:-1, None] + h * (x + 1.0) / 2.0).ravel()
    return float((h * w / 2.0).ravel() @ np.sum(np.abs(power(nodes)), axis=1))


def test_work_with_joints_at_rest_matches_a_reference_and_stays_small(puma560, rne_calls):
    """A joint at rest makes τⱼq̇ⱼ zero at every grid point: no work split there (before,
    1000 splits × 16 nodes × 6 joints = 96 k samples); W still matches the reference."""
    traj = _rest_trajectory(puma560, [3, 5])
    metrics = energy_metrics(traj, puma560)
    assert sum(rne_calls[1:]) < 2000, rne_calls
    assert metrics.mechanical_work_J == pytest.approx(_independent_work(traj, puma560), rel=1e-10)


def test_rne_constants_are_per_robot(rb08a3):
    """The cached link constants follow the model: a payload's static torque is Jᵀ(m g)."""
    q = np.array([[0.3, -0.9, 0.4, 0.2, -0.7, 0.5], [-0.6, -0.4, -0.2, 1.0, 0.9, -0.3]])
    zero = np.zeros_like(q)
    flange = dataclasses.replace(rb08a3, tool=np.eye(4))  # Jacobian at the flange
    bare = dataclasses.replace(flange, dynamics=flange.dynamics.with_payload(0.0))
    loaded = dataclasses.replace(flange, dynamics=flange.dynamics.with_payload(5.0))
    tau_bare = rne(bare, q, zero, zero)
    tau_loaded = rne(loaded, q, zero, zero)
    assert np.array_equal(rne(bare, q, zero, zero), tau_bare)  # cached: the same numbers
    g = np.asarray(flange.dynamics.gravity_m_s2)
    expected = np.einsum("bin,i->bn", flange.jacobian(q)[:, :3, :], -5.0 * g)
    np.testing.assert_allclose(tau_loaded - tau_bare, expected, rtol=1e-12, atol=1e-9)
