"""Torque limits on by default and guaranteed between the nodes; exact friction energy;
golden values of the shipped tasks.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from quadrature_reference import simpson_energy_and_work

import planning
from kinematics.energy import energy_metrics
from optim import TimeEnergyProblem, time_lower_bound
from studies.tasks import load_task

DENSE_PERIOD_S = 5e-4  # an independent check four times finer than the controller's 2 ms


def _dense_torque_ratio(robot, trajectory, limits) -> float:
    t = np.union1d(np.arange(0.0, trajectory.duration, DENSE_PERIOD_S), trajectory.breakpoints)
    q, qd, qdd = (trajectory.evaluate(t, k) for k in (0, 1, 2))
    return float(np.max(np.abs(robot.rne(q, qd, qdd)) / limits.torque))


@pytest.fixture(scope="module")
def pick():
    return load_task("pick_and_place")


@pytest.mark.xdist_group("shipped_pick_and_place")  # tests/conftest.py
def test_torque_limits_are_on_by_default_and_reported_when_off(pick, shipped_problem):
    on = shipped_problem("pick_and_place")  # pick.problem(): the task's defaults
    assert on.torque_limits and pick.torque_limits
    fastest = on.single_objective_optima()[0]  # on.solve_min_time(), solved once per run
    assert fastest.success and fastest.torque_limits_enforced
    assert _dense_torque_ratio(pick.robot, fastest.trajectory, on.limits) <= 1 + 1e-6
    row = fastest.to_dict()
    assert row["torque_limits_enforced"] is True
    assert row["worst_limit_ratio"] == pytest.approx(1.0, abs=1e-6)  # torque binds

    off = pick.problem(torque_limits=False).solve_min_time()
    assert off.success and not off.torque_limits_enforced
    # the torque ratio is still reported, and counted in the worst limit ratio
    assert np.max(off.peak_torque_ratio) > 1.05
    assert off.worst_limit_ratio == pytest.approx(np.max(off.peak_torque_ratio), rel=1e-12)
    assert off.to_dict()["torque_limits_enforced"] is False
    assert off.total_time_s < fastest.total_time_s  # the torque limit costs time


def test_torque_between_nodes_is_refined_until_it_holds(pick):
    """Few nodes and a tight torque limit: the dense check finds violations between the
    nodes, the solve adds nodes there (and, once they run out, tightens the nodal bound)
    until an independent 0.5 ms check holds to 1 + 1e-6. The first 4 waypoints (3.2 s of
    CPU against 11.6 s for all 8): 3 nodes added, and without them the bound tightened."""
    tight = dataclasses.replace(pick.limits, torque=0.6 * pick.limits.torque)
    waypoints = pick.waypoints_rad[:4]
    problem = TimeEnergyProblem(pick.robot, waypoints, tight, torque_nodes=2,
                                **pick.boundary_kwargs())  # fmt: skip
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    assert solution.extra_torque_nodes >= 1 and "adding" in solution.message
    assert _dense_torque_ratio(pick.robot, solution.trajectory, tight) <= 1 + 1e-6
    # the ratio is taken against the limits in use, not the robot file's
    assert np.max(solution.peak_torque_ratio) == pytest.approx(1.0, abs=1e-6)

    # no extra nodes allowed: the nodal bound alone is tightened, still feasible
    strict = TimeEnergyProblem(pick.robot, waypoints, tight, torque_nodes=2,
                               torque_refinement_nodes=0, **pick.boundary_kwargs())  # fmt: skip
    tightened = strict.solve_min_time()
    assert tightened.success, tightened.message
    assert "tightening the nodal torque bound" in tightened.message
    assert _dense_torque_ratio(pick.robot, tightened.trajectory, tight) <= 1 + 1e-6
    assert tightened.total_time_s >= solution.total_time_s - 1e-9  # more conservative


@pytest.mark.parametrize("seed", [3, 8])
def test_held_out_tasks_at_twice_the_limits_reach_t_min_with_torque(seed, rb08a3):
    rng = np.random.default_rng(seed)
    ready = np.deg2rad([0, -90, 0, 0, -90, 0])
    n = int(rng.integers(6, 11))
    waypoints = ready + rng.uniform(-1, 1, (n, 6)) * np.deg2rad([80, 30, 40, 90, 40, 120])
    limits = rb08a3.limits.scaled(2.0)
    problem = TimeEnergyProblem(rb08a3, waypoints, limits)
    solution = problem.solve(1.0)
    assert solution.success, solution.message
    assert solution.total_time_s == pytest.approx(problem.references[0], rel=1e-8)
    assert _dense_torque_ratio(rb08a3, solution.trajectory, limits) <= 1 + 1e-6
    assert time_lower_bound(limits, waypoints) <= solution.total_time_s


def test_puma_energy_with_coulomb_friction_matches_independent_quadrature(puma560):
    """A 5-3-5 trajectory with velocity reversals inside its pieces: E and W equal scipy's
    Simpson quadrature split at the reversals found independently (numpy roots of each
    piece's velocity polynomial); the unsplit Gauss rule would be off by > 1e-5."""
    waypoints = np.array(
        [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.6, -0.4, 0.5, 0.8, -0.5, 0.7],
         [0.1, 0.3, -0.2, -0.4, 0.6, -0.6], [0.7, -0.2, 0.4, 0.5, -0.3, 0.9],
         [0.2, 0.1, 0.0, 0.0, 0.2, 0.0]]
    )  # fmt: skip
    # moving ends: at a rest end q̇ has a triple root, and round-off in evaluating it
    # flips sign(q̇) within ~1e-5 s of the end, which a sampling reference would pick up
    traj = planning.HybridSpline535(waypoints, [0.8, 0.7, 0.9, 0.8], start_velocity=0.2,
                                    end_velocity=-0.3)  # fmt: skip
    reversals = []
    for k, (t0, piece) in enumerate(zip(traj.breakpoints[:-1], traj.coefficients, strict=True)):
        h = traj.breakpoints[k + 1] - t0
        for j in range(6):
            velocity = np.polynomial.polynomial.polyder(piece[:, j])
            roots = np.polynomial.polynomial.polyroots(velocity)
            real = roots[np.abs(roots.imag) < 1e-12].real
            reversals += (t0 + real[(real > 1e-9) & (real < h - 1e-9)]).tolist()
    assert len(reversals) >= 6
    cuts = np.unique(np.concatenate([traj.breakpoints, reversals]))

    energy, work = simpson_energy_and_work(traj, puma560, cuts, points=2001)
    metrics = energy_metrics(traj, puma560)
    # the target is 1e-6; the power kinks inside a piece limit Simpson's W to ~1e-9
    assert metrics.torque_squared_N2m2s == pytest.approx(energy, rel=1e-10)
    assert metrics.mechanical_work_J == pytest.approx(work, rel=1e-8)
    # the case exercises the jumps: Gauss–Legendre without the split is visibly off
    x, w = np.polynomial.legendre.leggauss(16)
    b = traj.breakpoints
    t = ((b[:-1, None] + b[1:, None]) / 2 + (b[1:, None] - b[:-1, None]) / 2 * x).ravel()
    weights = ((b[1:, None] - b[:-1, None]) / 2 * w).ravel()
    q, qd, qdd = (traj.evaluate(t, d) for d in (0, 1, 2))
    unsplit = float(weights @ np.sum(puma560.rne(q, qd, qdd) ** 2, axis=1))
    assert abs(unsplit / energy - 1) > 1e-5


# Golden values: (T_min s, E at T_min, T at E_min s, E_min) in (N·m)²·s of the shipped
# tasks with their default options (torque limits on), as computed by this code when it
# was pinned (2026-12-15). They guard against regressions that only make results worse
# (a more conservative hull, a coarser torque check, a worse solver setting). Their
# correctness is checked independently elsewhere: every solution passes the exact and
# dense limit checks (tests/test_optim.py) and T_min stays above time_lower_bound.
# Re-pinned (2026-12-17) when solve_min_time became lexicographic (least energy subject to
# T <= T_1 (1 + 1e-9), optim._lexicographic): T_min +9.9e-10 relative on every task (the
# stated δ), E at T_min lower by 1.8e-7 (kr16) ... 2.4e-5 (paper_joints123; pick_and_place
# 668598.365 -> 668597.149); the E_min columns are unchanged (within 3e-10).
# fmt: off
GOLDEN = {
    "pick_and_place": (3.3749113640269397, 668597.1493269783, 3.487133332275653, 664838.0143873945),
    "pick_and_place_fast": (2.6713413497090217, 715476.030321908, 3.194142919579944,
                            646982.2666794581),
    "paper_joints123": (2.3010658827248247, 321237.02654720744, 2.7986954082258024,
                        276115.08281155187),
    "long_path": (5.081028008424176, 828709.1401999411, 5.274201353903544, 808840.7963373121),
    "kr16_2_pick_and_place": (3.550583546546015, 1978045.2788424194, 3.9973587863772577,
                              1877618.4319855953),
    # re-pinned after the IPOPT warm-start pushes went 1e-9 -> 1e-6: the min-energy solve
    # now reaches a lower local optimum (E_min 13254.46 -> 13239.62, -0.11 %)
    "puma560_pick_and_place": (3.5212744783238197, 13412.469447537502, 3.6332509905525345,
                               13239.621748752183),
}
# fmt: on


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_values_of_the_shipped_tasks(name, shipped_problem):
    task = load_task(name)
    fastest, cheapest = shipped_problem(name).single_objective_optima()
    assert fastest.success and cheapest.success
    got = (fastest.total_time_s, fastest.energy_N2m2s, cheapest.total_time_s,
           cheapest.energy_N2m2s)  # fmt: skip
    np.testing.assert_allclose(got, GOLDEN[name], rtol=1e-5)
    assert time_lower_bound(task.limits, task.waypoints_rad) < fastest.total_time_s
