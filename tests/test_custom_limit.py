"""A new limit is one new class passed to the problem: nothing in optim/ changes.

The limit below, defined here and nowhere else, bounds the sum of two joints' speeds,
|q̇ₐ(t)| + |q̇_b(t)| ≤ V at every instant (e.g. a shared drive supply). It is not a box
on one joint: |x| + |y| ≤ V is |x + y| ≤ V and |x − y| ≤ V, and both sums are
polynomials on every piece, so their Bernstein coefficients bound them everywhere
(the convex-hull property). The problem must impose it, report it (``limit_ratios``,
the message) and succeed only when it holds; the check here is independent of both the
NLP and the limit's own ``ratio``: the trajectory sampled densely.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from optim import TimeEnergyProblem
from optim._verify import verified
from planning import PiecewisePolynomial, bernstein_coefficients
from studies.tasks import load_task

JOINTS = (0, 1)  # joints 1 and 2 (of the three the task moves)


@dataclass(frozen=True)
class SpeedSumLimit:
    """|q̇ₐ| + |q̇_b| ≤ ``limit_rad_s`` everywhere, for the joints ``joints`` = (a, b)."""

    joints: tuple[int, int]
    limit_rad_s: float
    name: str = "speed_sum"
    order: int = 1

    def _combinations(self):
        """(dof, 2) matrix M with q̇ M = (q̇ₐ + q̇_b, q̇ₐ − q̇_b)."""
        return lambda dof: np.array(
            [[1.0 if j in self.joints else 0.0 for j in range(dof)],
             [1.0 if j == self.joints[0] else -1.0 if j == self.joints[1] else 0.0
              for j in range(dof)]]
        ).T  # fmt: skip

    def piece_rows(self, c, h, subdivisions, drop):
        """Bernstein coefficients of q̇ₐ ± q̇_b over the sub-intervals, / V (keeps both ends)."""
        if c.shape[0] - 1 - self.order < 0:
            return ca.SX(0, 1)
        b = bernstein_coefficients(c, h, self.order, subdivisions=subdivisions)
        return ca.vec(b @ ca.DM(self._combinations()(c.shape[1]))) / self.limit_rad_s

    def ratio(self, trajectory) -> np.ndarray:
        """Exact max_t (|q̇ₐ| + |q̇_b|) / V = max of the peaks of |q̇ₐ ± q̇_b| / V."""
        c = trajectory.coefficients  # (n, m, dof)
        combined = PiecewisePolynomial(trajectory.breakpoints,
                                       c @ self._combinations()(c.shape[2]))  # fmt: skip
        return np.array([np.max(combined.peak_abs(self.order))]) / self.limit_rad_s


def _dense_speed_sum(trajectory) -> float:
    t = np.union1d(
        np.linspace(0.0, trajectory.duration, 100_000 * int(np.ceil(trajectory.duration)) + 1),
        trajectory.breakpoints,
    )
    qd = trajectory.evaluate(t, 1)
    return float(np.max(np.abs(qd[:, JOINTS[0]]) + np.abs(qd[:, JOINTS[1]])))


@pytest.fixture(scope="module")
def pick():
    # 4 of paper_joints123's waypoints (3 segments; the 7 cost twice the time): the limit
    # is a row per piece, imposed, binding and verified alike on 3 segments or 6
    task = load_task(Path(__file__).resolve().parent / "data" / "paper_joints123_first4.toml")
    free = task.problem().solve_min_time()
    assert free.success, free.message
    return task, free


@pytest.mark.parametrize(
    "family, formulation", [("hybrid535", "lifted"), ("hybrid535", "dense"), ("quintic", "auto")]
)
def test_a_limit_defined_outside_optim_is_imposed_verified_and_reported(pick, family,
                                                                        formulation):  # fmt: skip
    task, free = pick
    if family != "hybrid535":  # the minimum time of the same family without the limit
        free = task.problem(family=family).solve_min_time()
        assert free.success, free.message
    unconstrained = _dense_speed_sum(free.trajectory)
    limit = SpeedSumLimit(JOINTS, 0.8 * unconstrained)  # binds: 20 % below the free peak
    problem = task.problem(constraints=[limit], family=family, formulation=formulation)
    solution = problem.solve_min_time()
    assert solution.success, solution.message
    # independent: the returned trajectory sampled ~100 000 times per second
    dense = _dense_speed_sum(solution.trajectory) / limit.limit_rad_s
    assert dense <= 1 + 1e-6
    # it binds (the hull of the NLP is slightly conservative: the peak is within 2 %)
    # and costs time
    assert dense >= 0.98
    assert solution.total_time_s > free.total_time_s * (1 + 1e-3)
    # reported like the robot's own limits: the exact ratio, the dense samples' to 1e-6
    assert solution.limit_ratios["speed_sum"][0] == pytest.approx(dense, rel=1e-6)
    assert "speed_sum limits verified exactly" in solution.message
    assert solution.to_dict()["peak_speed_sum_ratio"] == solution.limit_ratios["speed_sum"][0]
    assert solution.worst_limit_ratio >= solution.limit_ratios["speed_sum"][0]


def test_a_violated_part_fails_the_solution(pick):
    """The problem trusts the part's check: a trajectory over it is not a success."""
    task, free = pick
    problem = task.problem(constraints=[SpeedSumLimit(JOINTS, 1e3)])  # far above: inactive
    solution = problem.solve_min_time()
    assert solution.success
    strict = SpeedSumLimit(JOINTS, 0.5 * _dense_speed_sum(free.trajectory))
    # the same durations checked against a limit they break (no solve: the verification)
    x = problem.decision_vector(solution)
    checked = TimeEnergyProblem(task.robot, task.waypoints_rad, task.limits,
                                constraints=[strict], **task.boundary_kwargs())  # fmt: skip
    verdict, _ = verified(checked, x, True, "Solve_Succeeded", 0, 1.0, None, np.inf, 0.0, 0)
    assert not verdict.success and verdict.status == "Limit_Violation"
    assert "speed_sum" in verdict.message
    assert verdict.limit_ratios["speed_sum"][0] == pytest.approx(2.0, rel=1e-6)
