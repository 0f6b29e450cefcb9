"""``rne`` runs :func:`kinematics.dynamics._rnea` as a recorded straight-line tape
(:mod:`kinematics._tape`): bit for bit the generic recursion, with its structural-zero
folding, on every shipped robot, with and without friction, for any gravity."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import kinematics
import kinematics.dynamics as dynamics
from kinematics._tape import INPUT, straight_line

ROBOTS = ("rb08a3", "puma560", "kr16_2", "irb2400", "lrmate200id")


def _generic_rne(robot, q, qd, qdd, *, friction=True, gravity=None):
    """The recursion on whole columns, as before the tape (folding at every call)."""
    theta = q.T + robot.chain.offsets_rad[:, None]
    base = tuple(float(x) for x in -dynamics._gravity_in_base(robot, gravity))
    tau = dynamics._rnea(
        dynamics._link_constants(robot, robot.dynamics), np.cos(theta), np.sin(theta),
        np.ascontiguousarray(qd.T), np.ascontiguousarray(qdd.T), base,
        np.sign(qd.T) if friction else None,
    )  # fmt: skip
    return np.column_stack(np.broadcast_arrays(*tau))


@pytest.mark.parametrize("name", ROBOTS)
def test_taped_rne_is_bit_identical_to_the_generic_recursion(name):
    robot = kinematics.load_robot(name)
    rng = np.random.default_rng(7)
    for size in (1, 5, dynamics._BLOCK + 3):
        q, qd, qdd = rng.uniform(-2.5, 2.5, (3, size, robot.n_joints))
        qd[::2, 1] = 0.0  # Coulomb sign 0
        for friction, gravity in itertools.product((True, False), (None, [0.0, 0.0, 0.0],
                                                                  [0.3, -1.2, -9.7])):  # fmt: skip
            taped = robot.rne(q, qd, qdd, friction=friction, gravity=gravity)
            generic = _generic_rne(robot, q, qd, qdd, friction=friction, gravity=gravity)
            np.testing.assert_array_equal(taped, generic)


def test_straight_line_replays_the_operations_and_folds_like_the_recursion():
    def recursion(scale, x, y):  # constants folded in Python, the rest recorded
        a = x[0] * y[1] - scale * x[1]
        b = -(a + 0.0 * 2.0) * a + y[0]
        return [b, 1.5 * scale, a - b, x[1]]

    f = straight_line(recursion, (2, 2), 3.0, INPUT, INPUT)
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(2, 2, 9))
    expected = recursion(3.0, list(x), list(y))
    got = f(x, y)
    assert got[1] == 4.5
    for e, g in zip(expected, got, strict=True):
        np.testing.assert_array_equal(g, e)
