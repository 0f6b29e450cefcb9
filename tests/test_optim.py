"""The time-energy optimiser: limits everywhere, front shape, optimality, failures as data."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

import planning
from optim import Solution, TimeEnergyProblem
from studies.tasks import load_task

CONTROLLER_PERIOD_S = 2e-3
TOL = 1e-6  # the promise: limits hold to 1e-6 relative


def _problem(name: str, **options) -> TimeEnergyProblem:
    return load_task(name).problem(**options)


@pytest.fixture(scope="module")
def pick(shipped_problem) -> TimeEnergyProblem:
    """pick_and_place's default problem, shared with its golden tests: optima solved once
    (the tests that use only it go with them, ``SHIPPED_PICK``)."""
    return shipped_problem("pick_and_place")


SHIPPED_PICK = pytest.mark.xdist_group("shipped_pick_and_place")  # tests/conftest.py


@pytest.fixture(scope="module")
def wide() -> TimeEnergyProblem:
    return _problem("pick_and_place_fast", torque_limits=False)


def _dense_ratios(solution: Solution, limits) -> np.ndarray:
    """Peak |q^(k)| / limit at every 2 ms sample plus every breakpoint (k = 1, 2, 3)."""
    traj = solution.trajectory
    t = np.union1d(np.arange(0.0, traj.duration, CONTROLLER_PERIOD_S), traj.breakpoints)
    return np.array(
        [
            np.max(np.abs(traj.evaluate(t, k)) / lim)
            for k, lim in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
        ]
    )


# Golden values: recorded from the code BEFORE optim was restructured into families and
# constraints (commit 062210c, `python /tmp/golden.py`: single_objective_optima() and
# solve(0.5) of each shipped task, default options). The 5-3-5 path must stay identical.
# T_min, E at T_min and its durations re-pinned when solve_min_time became lexicographic
# (optim._lexicographic: a second stage, least energy at T <= T_1 (1 + 1e-9)): T_min +9.9e-10
# relative, E at T_min lower (pick_and_place 668598.365 -> 668597.149, paper_joints123
# 321244.821 -> 321237.028), durations moved by up to 2.6e-5 s; E_min and E(w=0.5) unchanged.
# Per task: (T_min s, E at T_min, durations at T_min s, E_min, E at w = 0.5) in (N·m)²·s.
_GOLDEN_535 = {
    "paper_joints123": (
        2.3010658827248247,
        321237.02654720744,
        [
            0.4283647034676283,
            0.20924547737053603,
            0.33628391543077735,
            0.2678931959271633,
            0.2542419251903894,
            0.8050366653383304,
        ],
        276115.08281155187,
        291795.5986284833,
    ),
    "pick_and_place": (
        3.3749113640269397,
        668597.1493269783,
        [
            0.6135425559369604,
            0.31404824861523584,
            0.3491372902118052,
            0.41867545140168916,
            0.27017500234989045,
            0.24031057941825326,
            1.169022236093105,
        ],
        664838.0143873945,
        668304.6058304219,
    ),
    "pick_and_place_fast": (
        2.6713413497090217,
        715476.030321908,
        [
            0.4827431703715268,
            0.24849644798639037,
            0.23727409336350033,
            0.2728462233079482,
            0.2677033474372995,
            0.2444325143384087,
            0.9178455529039476,
        ],
        646982.2666794581,
        674677.7072864863,
    ),
    "long_path": (
        5.081028008424176,
        828709.1401999411,
        [
            0.4769461285371081,
            0.22664446995657495,
            0.19180668120116195,
            0.1870192207894189,
            0.1639670918665004,
            0.20891714296709488,
            0.18634707475367893,
            0.1862251455382034,
            0.16463010135270764,
            0.208418441042277,
            0.1863039451315574,
            0.1861798554458812,
            0.16495340541035786,
            0.2081887132533751,
            0.18633051261987452,
            0.1863357330068386,
            0.1636929871483544,
            0.20912335015793712,
            0.18636160452406783,
            0.18623185795376404,
            0.16459122372467644,
            0.2118883745642373,
            0.20101768874380163,
            0.43890725873472597,
        ],
        808840.7963373121,
        814377.2114155066,
    ),
}


@pytest.mark.parametrize(
    "task", ["pick_and_place", "pick_and_place_fast", "paper_joints123", "long_path"]
)
def test_limits_hold_densely_on_shipped_tasks(task, shipped_problem):
    problem = shipped_problem(task)
    solutions = {}
    for weight in (1.0, 0.5, 0.0):
        solution = solutions[weight] = problem.solve(weight)
        assert solution.success, solution.message
        dense = _dense_ratios(solution, problem.limits)
        assert np.all(dense <= 1 + TOL), (weight, dense)
        # the reported (exact-extrema) ratios bound every sample and are attained
        assert solution.worst_limit_ratio >= dense.max() - 1e-9
        assert solution.worst_limit_ratio <= 1 + TOL
        np.testing.assert_allclose(solution.trajectory.evaluate([0.0], 0)[0], problem.waypoints[0])
    # the 5-3-5 results are those of the code before the restructuring, to 1e-9
    t_min, e_fast, durations, e_min, e_half = _GOLDEN_535[task]
    fastest, cheapest = problem.single_objective_optima()
    assert fastest.total_time_s == pytest.approx(t_min, rel=1e-9, abs=0)
    assert fastest.energy_N2m2s == pytest.approx(e_fast, rel=1e-9, abs=0)
    np.testing.assert_allclose(fastest.durations_s, durations, rtol=0, atol=1e-9)
    assert cheapest.energy_N2m2s == pytest.approx(e_min, rel=1e-9, abs=0)
    assert solutions[0.5].energy_N2m2s == pytest.approx(e_half, rel=1e-9, abs=0)


@SHIPPED_PICK
def test_time_optimal_solution_touches_a_limit(pick):
    # w = 1 drives T down until some limit is active: the worst ratio is 1 (not < 1)
    solution = pick.single_objective_optima()[0]  # pick.solve_min_time(), solved once
    assert solution.worst_limit_ratio == pytest.approx(1.0, abs=1e-5)


def _dense_energy(solution: Solution, robot) -> float:
    """∫Σ τ² dt by composite Simpson on a 0.25 ms grid per segment (independent of GL)."""
    from scipy.integrate import simpson

    total = 0.0
    b = solution.trajectory.breakpoints
    for t0, t1 in itertools.pairwise(b):
        t = np.linspace(t0, t1, 2 * int(np.ceil((t1 - t0) / 5e-4)) + 1)
        q, qd, qdd = (solution.trajectory.evaluate(t, k) for k in range(3))
        total += simpson(np.sum(robot.rne(q, qd, qdd) ** 2, axis=1), x=t)
    return total


@SHIPPED_PICK
def test_reported_energy_matches_dense_rne_quadrature(pick):
    for weight in (1.0, 0.0):
        solution = pick.solve(weight)
        assert solution.energy_N2m2s == pytest.approx(_dense_energy(solution, pick.robot), rel=1e-3)


def test_front_is_monotone(wide):
    solutions = [wide.solve(w) for w in np.linspace(1.0, 0.0, 6)]
    assert all(s.success for s in solutions)
    times = np.array([s.total_time_s for s in solutions])
    energies = np.array([s.energy_N2m2s for s in solutions])
    assert np.all(np.diff(times) >= -1e-7 * times[:-1]), times
    assert np.all(np.diff(energies) <= 1e-7 * energies[:-1]), energies
    # the wide task really trades: > 10 % in time, > 5 % in energy
    assert times[-1] > 1.1 * times[0] and energies[0] > 1.05 * energies[-1]


def test_epsilon_and_weighted_agree_where_they_meet(wide):
    weighted = wide.solve(0.5)
    epsilon = wide.solve_min_energy(weighted.total_time_s)
    assert epsilon.success
    assert epsilon.energy_N2m2s == pytest.approx(weighted.energy_N2m2s, rel=1e-6)
    np.testing.assert_allclose(epsilon.durations_s, weighted.durations_s, rtol=1e-4)


def test_min_time_beats_stop_at_every_waypoint(pick, wide):
    for problem in (pick, wide):
        fastest = problem.solve_min_time()
        baseline = planning.joint_stop_and_go(problem.waypoints, problem.limits)
        assert fastest.total_time_s < baseline.duration, (fastest.total_time_s, baseline.duration)


def test_solutions_invariant_to_normaliser_scale(wide):
    t_ref, e_ref = wide.references
    task = load_task("pick_and_place_fast")
    scaled = TimeEnergyProblem(
        task.robot,
        task.waypoints_rad,
        task.limits,
        references=(3.7 * t_ref, 3.7 * e_ref),
        torque_limits=False,
    )
    a, b = wide.solve(0.5), scaled.solve(0.5)
    np.testing.assert_allclose(a.durations_s, b.durations_s, rtol=1e-5)
    # the epsilon-constraint solution does not depend on E_ref at all
    other = TimeEnergyProblem(
        task.robot,
        task.waypoints_rad,
        task.limits,
        references=(t_ref, 10.0 * e_ref),
        torque_limits=False,
    )
    cap = 1.05 * t_ref
    np.testing.assert_allclose(
        wide.solve_min_energy(cap).durations_s, other.solve_min_energy(cap).durations_s, rtol=1e-5
    )


def test_no_feasible_perturbation_improves_the_objective(wide, rng):
    weight = 0.5
    solution = wide.solve(weight)
    t_ref, e_ref = wide.references
    x = wide.decision_vector(solution)

    def objective(ev):
        return weight * ev.total_time_s / t_ref + (1 - weight) * ev.energy_N2m2s / e_ref

    best = objective(wide.evaluate(x))
    candidates = x * (1 + rng.uniform(-2e-3, 2e-3, size=(4000, x.size)))
    ev = wide.evaluate(candidates)
    feasible = ev.worst_limit_ratio <= 1.0
    assert feasible.sum() >= 50  # the test must actually probe something
    assert np.min(objective(ev)[feasible]) >= best - 1e-9


@SHIPPED_PICK
def test_warm_and_cold_starts_agree(pick):
    warm = pick.solve(0.3)
    cold = pick.solve(0.3, warm_start=False)
    np.testing.assert_allclose(warm.durations_s, cold.durations_s, rtol=1e-5)
    pick.solve(0.35)
    assert pick.solve(0.3).iterations <= cold.iterations


@SHIPPED_PICK
def test_evaluate_is_vectorised_and_matches_solution(pick):
    solution = pick.solve(0.5)
    x = pick.decision_vector(solution)
    single = pick.evaluate(x)
    assert single.total_time_s == pytest.approx(solution.total_time_s, rel=1e-12)
    assert single.energy_N2m2s == pytest.approx(solution.energy_N2m2s, rel=1e-3)
    assert single.worst_limit_ratio <= 1 + TOL
    batch = pick.evaluate(np.stack([x, 1.1 * x, 0.9 * x]))
    assert batch.total_time_s.shape == (3,)
    assert batch.energy_N2m2s[0] == pytest.approx(single.energy_N2m2s, rel=1e-12)
    # uniform time scaling by c scales jerk by 1/c³, the Bernstein ratios likewise
    assert batch.worst_limit_ratio[2] == pytest.approx(single.worst_limit_ratio / 0.9**3, rel=1e-9)
    lower, upper = pick.bounds
    assert lower.shape == upper.shape == (pick.n_var,) and np.all(lower < upper)
    with pytest.raises(ValueError, match="entries per row"):
        pick.evaluate(np.ones(pick.n_var + 1))


def test_torque_limits_hold_densely():
    problem = _problem("pick_and_place_fast", torque_limits=True)
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    assert np.max(solution.peak_torque_ratio) <= 1 + TOL
    traj = solution.trajectory
    t = np.arange(0.0, traj.duration, 1e-3)
    tau = problem.robot.rne(*(traj.evaluate(t, k) for k in range(3)))
    assert np.max(np.abs(tau) / problem.limits.torque) <= 1 + TOL
    unconstrained = _problem("pick_and_place_fast", torque_limits=False).solve_min_time()
    assert np.max(unconstrained.peak_torque_ratio) > 1.0  # the bound was really active
    assert solution.total_time_s > unconstrained.total_time_s


@SHIPPED_PICK
def test_failures_are_data(pick):
    t_min = pick.references[0]
    capped = pick.solve_min_energy(0.5 * t_min)
    assert not capped.success and "below the minimum time" in capped.message
    assert np.isfinite(capped.total_time_s) or capped.status == "Exception"

    task = load_task("pick_and_place")
    impossible = TimeEnergyProblem(
        task.robot, task.waypoints_rad, task.limits.scaled(1e-3), max_duration_s=5.0
    )
    for solution in (impossible.solve(1.0), impossible.solve_min_energy(10.0)):
        assert not solution.success and solution.status == "Infeasible_Limits"
        assert "velocity limits" in solution.message

    starved = TimeEnergyProblem(
        task.robot, task.waypoints_rad, task.limits, ipopt_options={"max_iter": 1}
    )
    outcome = starved.solve_min_time(warm_start=False)
    assert not outcome.success and outcome.status == "Maximum_Iterations_Exceeded"


def test_bad_input_raises_before_building(rb08a3):
    task = load_task("pick_and_place")
    W = task.waypoints_rad
    with pytest.raises(ValueError, match=r"shape \(n\+1, 6\)"):
        TimeEnergyProblem(rb08a3, W[:, :5])
    with pytest.raises(ValueError, match="at least 4 waypoints"):
        TimeEnergyProblem(rb08a3, W[:3])
    bad = W.copy()
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match="waypoint 2 joint 4 is not finite"):
        TimeEnergyProblem(rb08a3, bad)
    bad = W.copy()
    bad[1, 1] = rb08a3.limits.position[1, 1] + 0.1
    with pytest.raises(ValueError, match=r"waypoint 1 joint 2 .* outside its position limits"):
        TimeEnergyProblem(rb08a3, bad)
    bad = W.copy()
    bad[4] = bad[3]
    with pytest.raises(ValueError, match="waypoints 3 and 4 are identical"):
        TimeEnergyProblem(rb08a3, bad)
    problem = TimeEnergyProblem(rb08a3, W)
    with pytest.raises(ValueError, match=r"weight must be in \[0, 1\]"):
        problem.solve(1.5)
    with pytest.raises(ValueError, match="max_time_s must be > 0"):
        problem.solve_min_energy(-1.0)


@SHIPPED_PICK
def test_warm_start_from_a_solution_is_order_independent(pick):
    fastest, cheapest = pick.single_objective_optima()
    assert fastest.total_time_s == pytest.approx(pick.references[0], rel=1e-12)
    assert cheapest.energy_N2m2s == pytest.approx(pick.references[1], rel=1e-12)
    first = pick.solve(0.7, warm_start=fastest)
    pick.solve(0.1)  # whatever ran in between ...
    again = pick.solve(0.7, warm_start=fastest)  # ... the same start gives the same answer
    np.testing.assert_array_equal(first.durations_s, again.durations_s)
    other = _problem("paper_joints123")
    with pytest.raises(ValueError, match="different problem"):
        other.solve(0.5, warm_start=fastest)


def test_position_limits_hold_between_waypoints(rb08a3):
    # joint 1 passes 169.5 deg then 168 deg: the time-optimal spline swings past its
    # 170 deg limit between those waypoints unless the position bound is imposed
    W = np.radians(
        [[0, -90, 0, 0, -90, 0], [150, -90, 0, 0, -90, 0], [169.5, -85, 5, 0, -90, 0],
         [168, -88, 2, 0, -90, 0], [60, -90, 0, 0, -90, 0], [0, -90, 0, 0, -90, 0]]
    )  # fmt: skip
    upper = rb08a3.limits.position[0, 1]
    wide = dataclasses.replace(rb08a3.limits, position=3 * rb08a3.limits.position)
    free = TimeEnergyProblem(rb08a3, W, wide).solve_min_time()
    assert free.trajectory.value_range(0)[1][0] > upper + 1e-3  # the overshoot is real
    bounded = TimeEnergyProblem(rb08a3, W).solve_min_time()
    assert bounded.success, bounded.message
    low, high = bounded.trajectory.value_range(0)
    assert np.all(high <= rb08a3.limits.position[:, 1] + 1e-9)
    assert np.all(low >= rb08a3.limits.position[:, 0] - 1e-9)
    t = np.arange(0.0, bounded.total_time_s, CONTROLLER_PERIOD_S)
    assert np.all(rb08a3.within_limits(bounded.trajectory.evaluate(t, 0), tolerance=1e-9))
    # the bound shapes the solution; the Bernstein hull keeps it within 1 % of the limit
    assert 0.99 < bounded.peak_position_ratio[0] <= 1.0
    assert bounded.total_time_s > free.total_time_s
