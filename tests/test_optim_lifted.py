"""The lifted NLP (long paths) against the NLP over durations alone (short paths).

``optim._nlp`` makes the knot velocities decision variables and supplies its own exact
Hessian; these tests force it on a 7-segment task, where the dense formulation is the
independent reference, and check the hand-assembled Hessian by finite differences.
"""

from __future__ import annotations

import numpy as np
import pytest

from studies.tasks import load_task

#: The lifted problem is the task's default one (formulation "auto" is lifted, asserted
#: below), shared with the golden tests of pick_and_place: its optima are solved once.
pytestmark = pytest.mark.xdist_group("shipped_pick_and_place")  # tests/conftest.py


@pytest.fixture(scope="module")
def pair(shipped_problem):
    dense = load_task("pick_and_place").problem(formulation="dense")
    lifted = shipped_problem("pick_and_place")
    assert lifted.formulation == "lifted"
    assert dense._n_nlp == dense.n_var and lifted._n_nlp > lifted.n_var
    return dense, lifted


@pytest.fixture(scope="module")
def lifted_half(pair):
    """The lifted problem's w = 0.5 point (both Hessian cases read it)."""
    return pair[1].solve(0.5)


def test_same_single_objective_optima(pair):
    dense, lifted = pair
    for a, b in zip(dense.single_objective_optima(), lifted.single_objective_optima(),
                    strict=True):  # fmt: skip
        assert a.success and b.success
        assert b.total_time_s == pytest.approx(a.total_time_s, rel=1e-8)
        assert b.energy_N2m2s == pytest.approx(a.energy_N2m2s, rel=1e-8)
        np.testing.assert_allclose(b.durations_s, a.durations_s, rtol=1e-5)


def test_same_weighted_and_epsilon_points(pair):
    dense, lifted = pair
    for weight in (0.8, 0.3):
        a, b = dense.solve(weight), lifted.solve(weight)
        assert b.energy_N2m2s == pytest.approx(a.energy_N2m2s, rel=1e-7)
        np.testing.assert_allclose(b.durations_s, a.durations_s, rtol=1e-5)
    cap = 1.01 * dense.references[0]
    a, b = dense.solve_min_energy(cap), lifted.solve_min_energy(cap)
    assert b.energy_N2m2s == pytest.approx(a.energy_N2m2s, rel=1e-7)


def test_evaluate_is_the_same_function(pair, rng):
    dense, lifted = pair
    x = dense._x_init * rng.uniform(0.8, 1.5, size=(50, dense.n_var))
    a, b = dense.evaluate(x), lifted.evaluate(x)
    np.testing.assert_allclose(b.total_time_s, a.total_time_s, rtol=1e-14)
    np.testing.assert_allclose(b.energy_N2m2s, a.energy_N2m2s, rtol=1e-10)
    np.testing.assert_allclose(b.worst_limit_ratio, a.worst_limit_ratio, rtol=1e-10)


@pytest.mark.parametrize("weight", [0.5, 1.0])  # 1.0: the energy Hessian is skipped
def test_hand_assembled_hessian_matches_finite_differences(pair, lifted_half, rng, weight):
    _, lifted = pair
    solution = lifted_half
    z, lam_g = solution.warm_start["x0"], solution.warm_start["lam_g0"].copy()
    # the extra torque nodes too: anywhere in their segments, with non-zero multipliers
    n_extra = lifted.n_segments * lifted._slots
    assert n_extra > 0 and lifted.torque_limits
    p = np.concatenate([[weight, *lifted.references], rng.uniform(0.0, 1.0, n_extra)])
    lam_g[lifted.blocks.slice("extra_torque")] = rng.normal(0.0, 0.1, n_extra * lifted.dof)
    solver = lifted._solver
    hess = np.asarray(solver.get_function("nlp_hess_l")(z, p, 1.0, lam_g))
    grad_f, jac_g = solver.get_function("nlp_grad_f"), solver.get_function("nlp_jac_g")

    def grad_lagrangian(x):
        return np.asarray(grad_f(x, p)[1]).ravel() + np.asarray(jac_g(x, p)[1]).T @ lam_g

    step = 1e-6 * np.maximum(1.0, np.abs(z))
    numeric = np.empty((z.size, z.size))
    for k in range(z.size):
        dz = np.zeros(z.size)
        dz[k] = step[k]
        numeric[:, k] = (grad_lagrangian(z + dz) - grad_lagrangian(z - dz)) / (2 * step[k])
    numeric = 0.5 * (numeric + numeric.T)
    upper = np.triu(np.ones_like(numeric, dtype=bool))
    scale = np.max(np.abs(numeric))
    np.testing.assert_allclose(np.triu(hess)[upper], numeric[upper], atol=1e-5 * scale)


def test_assembled_gradient_and_jacobian_match_finite_differences(pair, rng):
    """grad_f and jac_g (assembled from the pieces) against central differences of f, g."""
    _, lifted = pair
    solver = lifted._solver
    z = lifted._z_init * rng.uniform(0.9, 1.1, lifted._n_nlp)
    n_extra = lifted.n_segments * lifted._slots
    p = np.concatenate([[0.4, 3.0, 2.0e5], rng.uniform(0.0, 1.0, n_extra)])
    f_fn, g_fn = solver.get_function("nlp_f"), solver.get_function("nlp_g")
    f0, grad = (np.asarray(v).ravel() for v in solver.get_function("nlp_grad_f")(z, p))
    g0, jac = solver.get_function("nlp_jac_g")(z, p)
    jac = jac.full()
    assert f0[0] == pytest.approx(float(f_fn(z, p)), rel=1e-14)
    np.testing.assert_allclose(np.asarray(g0).ravel(), np.asarray(g_fn(z, p)).ravel(), rtol=1e-14)
    step = 1e-6 * np.maximum(1.0, np.abs(z))
    num_grad, num_jac = np.empty(z.size), np.empty(jac.shape)
    for k in range(z.size):
        dz = np.zeros(z.size)
        dz[k] = step[k]
        num_grad[k] = (float(f_fn(z + dz, p)) - float(f_fn(z - dz, p))) / (2 * step[k])
        num_jac[:, k] = np.asarray(g_fn(z + dz, p) - g_fn(z - dz, p)).ravel() / (2 * step[k])
    np.testing.assert_allclose(grad, num_grad, atol=1e-6 * np.max(np.abs(num_grad)))
    np.testing.assert_allclose(jac, num_jac, atol=1e-6 * np.max(np.abs(num_jac)))
