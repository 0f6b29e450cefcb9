"""optim._hv_bound: the exact best k-subset hypervolume against brute force, and the
front bound against fronts whose best k points are known independently."""

from itertools import combinations

import numpy as np
import pytest

from optim import best_subset_hypervolume, front_hypervolume_bound, hypervolume_2d


def _brute(points, reference, k):
    """Best hypervolume of every subset of size <= k, by enumeration."""
    best = 0.0
    for size in range(1, k + 1):
        for subset in combinations(range(len(points)), size):
            best = max(best, hypervolume_2d(points[list(subset)], reference))
    return best


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_best_subset_matches_brute_force(seed, k):
    rng = np.random.default_rng(seed)
    n = 9
    # a mix: a convex front, a concave one, and dominated/outside points
    t = np.sort(rng.uniform(0.0, 1.0, n))
    e = (1.0 - t) ** (0.5 if seed % 2 else 2.0) + rng.uniform(0, 0.3, n) * (seed > 3)
    points = np.column_stack([t, e])
    points[0] = [1.5, 0.1] if seed == 5 else points[0]  # beyond the reference in T
    reference = np.array([1.2, 1.3])
    hv, chosen = best_subset_hypervolume(points, reference, k)
    assert hv == pytest.approx(_brute(points, reference, k), rel=1e-12, abs=1e-15)
    assert len(chosen) <= k
    assert hypervolume_2d(points[chosen], reference) == pytest.approx(hv, rel=1e-12)


def test_best_subset_all_points_when_k_large():
    points = np.array([[0.0, 1.0], [0.5, 0.4], [1.0, 0.0], [0.6, 0.9]])
    reference = (2.0, 2.0)
    hv, chosen = best_subset_hypervolume(points, reference, 10)
    assert hv == pytest.approx(hypervolume_2d(points, reference))
    assert sorted(chosen) == [0, 1, 2]  # the dominated (0.6, 0.9) adds nothing


def test_best_subset_bad_input():
    with pytest.raises(ValueError, match="k must be"):
        best_subset_hypervolume([[0, 1]], (1, 2), 0)
    with pytest.raises(ValueError, match="reference"):
        best_subset_hypervolume([[0, 1]], (1, np.nan), 2)
    assert best_subset_hypervolume([[3, 3]], (1, 1), 2)[0] == 0.0


@pytest.mark.parametrize("shape", ["convex", "concave", "knee"])
def test_front_bound_brackets_the_best_k_of_a_fine_front(shape):
    """The bound from a coarse sample holds the best k points of a 40x finer sample of
    the same front (computed by the exact DP, itself checked above), and any k points."""
    front = {
        "convex": lambda t: (1.0 - t) ** 3,
        "concave": lambda t: 1.0 - t**2,
        "knee": lambda t: np.where(t < 0.2, 1.0 - 4.5 * t, 0.125 * (1.0 - t)),
    }[shape]
    reference, k = np.array([1.1, 1.1]), 6
    coarse = np.linspace(0.0, 1.0, 31)
    bound = front_hypervolume_bound(coarse, front(coarse), reference, k)
    fine = np.linspace(0.0, 1.0, 1201)
    best_fine, _ = best_subset_hypervolume(np.column_stack([fine, front(fine)]), reference, k)
    assert bound.lower <= best_fine + 1e-12
    assert best_fine <= bound.upper + 1e-12
    rng = np.random.default_rng(0)
    for _ in range(50):
        t = rng.uniform(0.0, 1.0, k)
        assert hypervolume_2d(np.column_stack([t, front(t)]), reference) <= bound.upper
    # the gap closes as the sample gets denser
    denser = np.linspace(0.0, 1.0, 301)
    tight = front_hypervolume_bound(denser, front(denser), reference, k)
    assert tight.upper - tight.lower < 0.2 * (bound.upper - bound.lower)
    assert tight.lower <= best_fine + 1e-12 <= tight.upper + 2e-12


@pytest.mark.parametrize("power", [2.0, 3.0, 6.0])
def test_convex_bound_is_tighter_and_still_holds(power):
    """On convex fronts the convex bound holds the best k of a 40x finer sample (the DP),
    lies below the monotone bound, and narrows the gap to the lower bound."""
    reference, k = np.array([1.1, 1.1]), 7
    coarse = np.linspace(0.0, 1.0, 31)
    fine = np.linspace(0.0, 1.0, 1201)
    best_fine, _ = best_subset_hypervolume(np.column_stack([fine, (1 - fine) ** power]),
                                           reference, k)  # fmt: skip
    plain = front_hypervolume_bound(coarse, (1 - coarse) ** power, reference, k)
    convex = front_hypervolume_bound(coarse, (1 - coarse) ** power, reference, k, convex=True,
                                     subdivisions=8)  # fmt: skip
    assert convex.lower == plain.lower
    assert convex.lower <= best_fine + 1e-12 <= convex.upper + 2e-12
    assert convex.upper < plain.upper
    assert convex.upper - convex.lower < 0.5 * (plain.upper - plain.lower)


def test_convex_bound_refuses_a_sample_that_is_not_convex():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="not convex at T = "):
        front_hypervolume_bound(t, 1.0 - t**2, (1.1, 1.1), 3, convex=True)
    with pytest.raises(ValueError, match="subdivisions"):
        front_hypervolume_bound(t, (1.0 - t) ** 2, (1.1, 1.1), 3, convex=True, subdivisions=0)
