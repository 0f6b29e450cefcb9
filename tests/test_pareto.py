"""Pareto helpers against independent references (pymoo, analytic fronts) and a fake solver."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from optim.pareto import (
    flag_dominated,
    front_chains,
    hypervolume_2d,
    knee_point,
    nearest_anchor,
    non_dominated_mask,
    pareto_front,
    solve_link,
    solve_point,
    sweep_parameters,
)
from optim.solution import Solution, energy_column

pymoo = pytest.importorskip("pymoo")
from pymoo.indicators.hv import HV  # noqa: E402
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting  # noqa: E402

# --- pure helpers ---------------------------------------------------------------------


def test_non_dominated_mask_matches_pymoo(rng):
    for _ in range(20):
        F = rng.uniform(0, 1, (int(rng.integers(1, 60)), 2))
        F[:, 1] = np.round(F[:, 1], 1)  # ties in one objective
        expected = np.zeros(len(F), bool)
        expected[NonDominatedSorting().do(F, only_non_dominated_front=True)] = True
        np.testing.assert_array_equal(non_dominated_mask(F[:, 0], F[:, 1]), expected)


def test_non_dominated_mask_duplicates_nan_and_tolerance():
    T = np.array([1.0, 1.0, 2.0, np.nan, 1.5, 3.0])
    E = np.array([5.0, 5.0, 4.0, 0.0, 4.5 + 1e-12, 4.0 - 1e-12])
    np.testing.assert_array_equal(non_dominated_mask(T, E), [True, True, True, False, True, True])
    # with a tolerance the 1e-12 improvement of point 5 is a tie: point 2 dominates it
    np.testing.assert_array_equal(
        non_dominated_mask(T, E, tolerance=(1e-9, 1e-9)), [True, True, True, False, True, False]
    )
    with pytest.raises(ValueError, match="same length"):
        non_dominated_mask([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="tolerance"):
        non_dominated_mask([1.0], [1.0], tolerance=(-1.0, 0.0))


def test_hypervolume_matches_pymoo(rng):
    reference = np.array([1.1, 1.2])
    for _ in range(20):
        F = rng.uniform(0, 1.3, (int(rng.integers(1, 40)), 2))  # some beyond the reference
        inside = F[np.all(F < reference, axis=1)]
        expected = HV(ref_point=reference)(inside) if len(inside) else 0.0
        assert hypervolume_2d(F, reference) == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_hypervolume_simple_cases():
    assert hypervolume_2d([[1.0, 1.0]], [2.0, 3.0]) == pytest.approx(2.0)
    assert hypervolume_2d([[1.0, 2.0], [2.0, 1.0]], [3.0, 3.0]) == pytest.approx(3.0)
    assert hypervolume_2d([[3.0, 1.0], [np.nan, 0.0]], [3.0, 3.0]) == 0.0
    assert hypervolume_2d(np.zeros((0, 2)), [1.0, 1.0]) == 0.0
    with pytest.raises(ValueError, match="reference"):
        hypervolume_2d([[1.0, 1.0]], [np.inf, 1.0])
    # 3 numbers are no (T, E) pairs (was numpy's "cannot reshape array of size 3")
    with pytest.raises(ValueError, match=r"points must have shape \(N, 2\).* got shape \(3,\)"):
        hypervolume_2d([1, 2, 3], (5, 5))
    with pytest.raises(ValueError, match=r"points must have shape \(N, 2\).* got shape \(1, 4\)"):
        hypervolume_2d([[1, 2, 3, 4]], (5, 5))  # was read as two points
    with pytest.raises(TypeError, match="points must be real numbers, got string"):
        hypervolume_2d([["1", "2"]], (5, 5))


def test_knee_of_hyperbolic_front_is_analytic():
    """E = 1/T on [1, 4]: normalised distance to the chord is maximal at T = 2."""
    T = np.linspace(1.0, 4.0, 301)
    front = pd.DataFrame({"total_time_s": T, "energy_N2m2s": 1.0 / T, "success": True})
    assert knee_point(front)["total_time_s"] == pytest.approx(2.0, abs=0.01)


def test_knee_ignores_failed_and_dominated_rows_and_degenerate_fronts():
    T = np.linspace(1.0, 4.0, 31)
    frame = pd.DataFrame({"total_time_s": T, "energy_N2m2s": 1.0 / T, "success": True})
    extra = pd.DataFrame(
        {"total_time_s": [1.9, 2.0], "energy_N2m2s": [0.1, 0.6], "success": [False, True]}
    )  # a failed "super point" and a dominated one (E=0.6 > 1/2)
    frame = pd.concat([frame, extra], ignore_index=True)
    knee = knee_point(frame)
    assert knee["total_time_s"] == pytest.approx(2.0) and knee["energy_N2m2s"] == 0.5
    two = pd.DataFrame({"total_time_s": [2.0, 1.0], "energy_N2m2s": [1.0, 2.0]})
    assert knee_point(two).name == 1  # fewer than 3 points: the min-time point
    with pytest.raises(ValueError, match="empty"):
        knee_point(frame.assign(success=False))
    with pytest.raises(ValueError, match="no column 'energy_N2m2s'"):
        knee_point(frame.drop(columns="energy_N2m2s"))


def _model_front(T, model="mechanical_positive_work") -> pd.DataFrame:
    """A front minimising ``model`` (E = 1/T, all on the front) whose ∫Στ² rises with T."""
    return pd.DataFrame({"total_time_s": T, "success": True, "energy_model": model,
                         f"energy_{model}_J": 1.0 / T, "energy_N2m2s": 1e5 * T})  # fmt: skip


def test_a_front_is_judged_on_the_energy_its_problem_minimised():
    # under another model the least-work point was flagged dominated (its ∫Στ² is the
    # highest) and the knee was the fastest, costliest point
    front = flag_dominated(_model_front(np.linspace(1.0, 4.0, 31)))
    assert front["on_front"].all() and not front["dominated"].any()
    knee = knee_point(front)
    assert knee["total_time_s"] == pytest.approx(2.0)  # as for E = 1/T in energy_N2m2s
    assert energy_column(front) == "energy_mechanical_positive_work_J"
    assert energy_column(front.assign(energy_model="torque_squared")) == "energy_N2m2s"
    assert energy_column(front.drop(columns="energy_model")) == "energy_N2m2s"  # older rows
    with pytest.raises(ValueError, match="no column 'energy_mechanical_positive_work_J'"):
        knee_point(front.drop(columns="energy_mechanical_positive_work_J"))
    mixed = pd.concat([front, _model_front(np.array([1.0, 2.0]), "copper_loss")])
    with pytest.raises(ValueError, match="mixes energy models"):
        knee_point(mixed)


def test_sweep_parameters():
    np.testing.assert_allclose(sweep_parameters("weighted", 5), [1, 0.75, 0.5, 0.25, 0])
    np.testing.assert_allclose(sweep_parameters("epsilon", 3), [0, 0.5, 1])
    with pytest.raises(ValueError, match="method"):
        sweep_parameters("nsga", 3)
    with pytest.raises(ValueError, match="points"):
        sweep_parameters("weighted", 0)
    # bounded, so that a typo cannot allocate gigabytes; True is not a count
    with pytest.raises(ValueError, match="points must be at most 10000, got 1000000000"):
        sweep_parameters("epsilon", 10**9)
    with pytest.raises(TypeError, match="points must be a positive integer, got bool True"):
        sweep_parameters("epsilon", True)
    with pytest.raises(ValueError, match=r"points must be a positive integer, got 2\.5"):
        sweep_parameters("epsilon", 2.5)


# --- sweeps on an analytic fake problem -----------------------------------------------


class AnalyticProblem:
    """Separable stand-in with a known front: T = Σh, E = Σ c/h + g Σh, h ≥ h_min.

    Weighted optimum per segment: h = max(h_min, sqrt(c (1−w)/E_r / (w/T_r + (1−w) g/E_r)));
    ε optimum: h = max(h_min, sqrt(c / (g + λ))) with λ ≥ 0 from Σh = cap (bisection).
    """

    def __init__(self, fail_weight=None, raise_weight=None):
        self.c = np.array([1.0, 4.0, 2.0])
        self.g, self.h_min = 0.5, np.array([0.3, 0.4, 0.2])
        self.references = (self.h_min.sum(), self._energy(np.sqrt(self.c / self.g)))
        self.fail_weight, self.raise_weight = fail_weight, raise_weight
        self.calls = 0

    def _energy(self, h):
        return float(np.sum(self.c / h) + self.g * np.sum(h))

    def _solution(self, h, weight=None, max_time_s=None, success=True):
        z = np.zeros(3)
        return Solution(
            success, "Solve_Succeeded" if success else "Infeasible_Problem_Detected",
            "ok" if success else "fake failure", weight, max_time_s, h, float(h.sum()),
            self._energy(h), 0.0, z, z, z, z, 3, 0.0,
        )  # fmt: skip

    def solve(self, weight, warm_start=True):
        self.calls += 1
        if weight == self.raise_weight:
            raise RuntimeError("solver exploded")
        t_ref, e_ref = self.references
        w = weight
        if w == 1.0:
            h = self.h_min.copy()
        else:
            h = np.sqrt(self.c * (1 - w) / e_ref / (w / t_ref + (1 - w) * self.g / e_ref))
        h = np.maximum(h, self.h_min)
        return self._solution(h, weight=weight, success=weight != self.fail_weight)

    def solve_min_time(self, warm_start=True):
        return self._solution(self.h_min.copy(), weight=1.0)

    def single_objective_optima(self, *, workers=1):
        return self.solve_min_time(), self.solve_min_energy(None)

    def _h_eps(self, lam):
        return np.maximum(self.h_min, np.sqrt(self.c / (self.g + lam)))

    def solve_min_energy(self, max_time_s=None, warm_start=True):
        self.calls += 1
        h = self._h_eps(0.0)
        if max_time_s is not None and h.sum() > max_time_s:
            lo, hi = 0.0, 1e9
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if self._h_eps(mid).sum() > max_time_s else (lo, mid)
            h = self._h_eps(hi)
        return self._solution(h, max_time_s=max_time_s)


def test_weighted_front_columns_order_and_monotone():
    front = pareto_front(AnalyticProblem(), points=11, method="weighted")
    assert len(front) == 11
    np.testing.assert_allclose(front["weight"], np.linspace(1, 0, 11))
    for column in ("total_time_s", "energy_N2m2s", "duration_0_s", "status", "iterations",
                   "method", "weight", "max_time_s", "dominated", "on_front"):  # fmt: skip
        assert column in front.columns
    assert front["dominated"].dtype == bool and not front["dominated"].any()
    assert np.all(np.diff(front["total_time_s"]) >= 0)
    assert np.all(np.diff(front["energy_N2m2s"]) <= 0)
    fake = AnalyticProblem()
    np.testing.assert_allclose(front["total_time_s"].iloc[0], fake.h_min.sum())
    np.testing.assert_allclose(front["total_time_s"].iloc[-1], np.sqrt(fake.c / fake.g).sum())


def test_epsilon_front_caps_are_even_and_active():
    fake = AnalyticProblem()
    front = pareto_front(fake, points=6, method="epsilon", spacing="even")
    t_min, t_emin = fake.h_min.sum(), np.sqrt(fake.c / fake.g).sum()
    np.testing.assert_allclose(front["max_time_s"], np.linspace(t_min, t_emin, 6), rtol=1e-12)
    np.testing.assert_allclose(front["total_time_s"], front["max_time_s"], rtol=1e-9)
    assert front["weight"].isna().all() and front["on_front"].all()
    # the ε front lies on the weighted front: same energy at the same total time
    weighted = pareto_front(fake, points=41, method="weighted")
    E_interp = np.interp(front["total_time_s"], weighted["total_time_s"], weighted["energy_N2m2s"])
    assert np.all(front["energy_N2m2s"] <= E_interp + 1e-12)


def test_failed_and_raising_points_are_kept_as_data():
    front = pareto_front(AnalyticProblem(fail_weight=0.5, raise_weight=0.25), points=5)
    assert len(front) == 5
    failed = front.set_index("weight").loc[[0.5, 0.25]]
    assert not failed["success"].any() and not failed["on_front"].any()
    assert failed.loc[0.25, "status"] == "Exception"
    assert "solver exploded" in failed.loc[0.25, "message"]
    assert failed.loc[0.5, "status"] == "Infeasible_Problem_Detected"
    assert front["success"].sum() == 3 and front["on_front"].sum() == 3


def test_dominated_point_is_flagged_not_dropped():
    class Worse(AnalyticProblem):
        def solve(self, weight, warm_start=True):
            solution = super().solve(weight, warm_start)
            if weight == 0.5:  # a poorly converged point: slower and costlier than w=0.75
                h = super().solve(0.75).durations_s + np.array([10.0, 0.0, 0.0])
                return self._solution(h, weight=weight)
            return solution

    front = pareto_front(Worse(), points=5)
    assert len(front) == 5
    np.testing.assert_array_equal(front["dominated"], [False, False, True, False, False])
    np.testing.assert_array_equal(front["on_front"], ~front["dominated"])


def test_solve_point_epsilon_with_failed_anchor_is_data():
    class NoMinTime(AnalyticProblem):
        def solve_min_time(self, warm_start=True):
            return self._solution(self.h_min.copy(), weight=1.0, success=False)

    row = solve_point(NoMinTime(), "epsilon", 0.5)
    assert row["success"] is False and row["status"] == "Infeasible_Problem_Detected"
    assert "min-time anchor failed: fake failure" in row["message"] and row["method"] == "epsilon"


def test_bad_sweep_arguments_raise_before_any_solve():
    """A failed solve is a row; a wrong problem, method or parameter is the caller's error
    (they were failed rows: "AttributeError: 'str' object …", "method must be …", a NaN
    cap; an ε fraction of 2 capped the time beyond the minimum-energy one)."""
    fake = AnalyticProblem()
    with pytest.raises(TypeError, match=r"problem must be an optim.TimeEnergyProblem .* str 'x'"):
        pareto_front("x", points=3)
    with pytest.raises(TypeError, match=r"problem must be .* \(it has no solve, solve_min_energy"):
        solve_point(None, "epsilon", 0.5)
    with pytest.raises(
        ValueError, match=r"method must be one of \('weighted', 'epsilon'\), got 'bogus'"
    ):
        solve_point(fake, "bogus", 0.5)
    for method, bad in (("epsilon", float("nan")), ("epsilon", 2.0), ("weighted", -0.1)):
        with pytest.raises(
            ValueError, match=rf"parameter \(the .*\) must be in \[0, 1\], got {bad}"
        ):
            solve_point(fake, method, bad)
    for bad in ("0.5", True, None):
        with pytest.raises(
            TypeError, match=r"parameter \(the fraction f of the ε range\) must be a"
        ):
            solve_point(fake, "epsilon", bad)
    with pytest.raises(ValueError, match=r"must be in \[0, 1\], got 1.5"):
        solve_link(fake, "weighted", 1.5, fake.single_objective_optima(), 0)


# --- chains ----------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["weighted", "epsilon"])
def test_front_chains_cover_the_front_contiguously_from_both_ends(method):
    for points in (1, 2, 3, 4, 5, 21):
        grid = [float(p) for p in sweep_parameters(method, points)]  # fast end first
        chains = front_chains(method, points)
        assert sorted(p for c in chains for p in c.parameters) == sorted(grid)  # each once
        assert len(chains) == min(points, 2) and [c.anchor for c in chains] == [0, 1][: len(chains)]
        for chain in chains:
            index = [grid.index(p) for p in chain.parameters]
            assert index[0] == (0 if chain.anchor == 0 else len(grid) - 1)  # starts at its end
            assert np.all(np.abs(np.diff(index)) == 1)  # neighbours, toward the middle
            assert all(nearest_anchor(method, p, (0, 1)) == chain.anchor for p in chain.parameters)


class Recording(AnalyticProblem):
    """Tags every solution's warm-start point with a serial number and records the
    tag each weighted solve was started from."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.serial, self.produced, self.received = 0, {}, {}
        self.optima = super().single_objective_optima()  # tags 1 and 2, solved once

    def single_objective_optima(self, *, workers=1):
        return self.optima

    def _solution(self, h, weight=None, max_time_s=None, success=True):
        self.serial += 1
        solution = super()._solution(h, weight, max_time_s, success)
        point = {"x0": np.array([float(self.serial)])} if success else None
        return dataclasses.replace(solution, warm_start=point)

    def solve(self, weight, warm_start=True):
        self.received[weight] = float(warm_start.warm_start["x0"][0])
        solution = super().solve(weight, warm_start)
        self.produced[weight] = self.serial
        return solution


def test_each_chain_point_starts_from_the_last_converged_one_before_it():
    fake = Recording(fail_weight=0.75)
    front = pareto_front(fake, points=5, method="weighted")  # chains [1, .75, .5], [0, .25]
    fastest, cheapest = (float(s.warm_start["x0"][0]) for s in fake.optima)
    assert (fastest, cheapest) == (1.0, 2.0)
    # the ends (w = 1, w = 0) are the anchors themselves, not solved again
    assert fake.received == {
        0.75: fastest,
        0.5: fastest,  # 0.75 failed: no point of its own, the chain keeps the anchor's
        0.25: cheapest,
    }
    assert front["total_time_s"].iloc[0] == fake.optima[0].total_time_s
    np.testing.assert_array_equal(front["weight"], [1.0, 0.75, 0.5, 0.25, 0.0])


def test_hypervolume_spacing_beats_even_caps_on_the_analytic_front():
    fake = AnalyticProblem()
    even = pareto_front(fake, points=7, method="epsilon", spacing="even")
    greedy = pareto_front(fake, points=7, method="epsilon", spacing="hypervolume")
    assert len(greedy) == 7 and greedy["success"].all() and greedy["on_front"].all()
    f = greedy["parameter"].to_numpy()
    assert f[0] == 0.0 and f[-1] == 1.0 and np.all(np.diff(f) > 0)
    assert np.all((f * 2**6) % 1 == 0)  # each cap bisects a gap
    # the front is steepest at the minimum-time end: the caps crowd there
    assert np.diff(f)[0] < np.diff(f)[-1]
    T = np.concatenate([even["total_time_s"], greedy["total_time_s"]])
    E = np.concatenate([even["energy_N2m2s"], greedy["energy_N2m2s"]])
    reference = np.array([T.max() + 0.1 * np.ptp(T), E.max() + 0.1 * np.ptp(E)])

    def hv(front):
        return hypervolume_2d(front[["total_time_s", "energy_N2m2s"]].to_numpy(), reference)

    assert hv(greedy) > hv(even) * 1.001
    again = pareto_front(AnalyticProblem(), points=7, method="epsilon", spacing="hypervolume")
    pd.testing.assert_frame_equal(greedy.drop(columns="wall_time_s"),
                                  again.drop(columns="wall_time_s"))  # fmt: skip


class ModelProblem(AnalyticProblem):
    """The analytic front minimising ``copper_loss``: its exact energy in J, with an
    ∫Στ² (``energy_N2m2s``) that rises with T, opposite to it."""

    def _solution(self, h, weight=None, max_time_s=None, success=True):
        solution = super()._solution(h, weight, max_time_s, success)
        return dataclasses.replace(
            solution, energy_model="copper_loss", energy_N2m2s=1e5 * solution.total_time_s,
            energy_values={"energy_copper_loss_J": solution.energy_N2m2s},
        )  # fmt: skip


@pytest.mark.parametrize("spacing", ["adaptive", "hypervolume"])
def test_epsilon_caps_and_flags_follow_the_minimised_model_not_the_torque_squared(spacing):
    # the placement's spans and gap areas read energy_N2m2s: under another model they
    # saw a front rising in E and placed the caps as on no front at all
    own = pareto_front(ModelProblem(), points=7, method="epsilon", spacing=spacing)
    plain = pareto_front(AnalyticProblem(), points=7, method="epsilon", spacing=spacing)
    np.testing.assert_array_equal(own["parameter"], plain["parameter"])
    np.testing.assert_array_equal(own["energy_copper_loss_J"], plain["energy_N2m2s"])
    assert own["on_front"].all() and knee_point(own).name == knee_point(plain).name


def test_an_unknown_method_names_every_method():
    with pytest.raises(ValueError, match=r"\('weighted', 'epsilon', 'both'\), got 'foo'"):
        pareto_front(AnalyticProblem(), points=3, method="foo")


def test_spacing_is_checked():
    with pytest.raises(ValueError, match="spacing must be one of"):
        pareto_front(AnalyticProblem(), points=3, method="epsilon", spacing="log")
    with pytest.raises(ValueError, match="spacing='hypervolume' places ε caps; method 'weighted'"):
        pareto_front(AnalyticProblem(), points=3, method="weighted", spacing="hypervolume")


class SloppyEnds(AnalyticProblem):
    """Its weighted ends land 1e-5 off the optima, as IPOPT's do from another start."""

    def solve(self, weight, warm_start=True):
        solution = super().solve(weight, warm_start)
        if weight in (0.0, 1.0):
            h = solution.durations_s * (1 + 1e-5)
            return self._solution(h, weight=weight)
        return solution


def test_both_methods_share_the_ends_of_the_front():
    fake = SloppyEnds()
    front = pareto_front(fake, points=5, method="both")
    fastest, cheapest = fake.single_objective_optima()
    ends = front[front["parameter"].isin([0.0, 1.0])]
    time_end = ends[(ends["method"] == "weighted") == (ends["parameter"] == 1.0)]
    for rows, anchor in ((time_end, fastest), (ends.drop(time_end.index), cheapest)):
        assert len(rows) == 2
        assert (rows["total_time_s"] == anchor.total_time_s).all()
        assert (rows["energy_N2m2s"] == anchor.energy_N2m2s).all()
    # so no successful point of the whole front dominates another beyond 1e-7 relative
    T, E = front["total_time_s"].to_numpy(), front["energy_N2m2s"].to_numpy()
    assert non_dominated_mask(T, E, tolerance=(1e-7 * T.max(), 1e-7 * E.max())).all()


def _analytic_front_energy(fake: AnalyticProblem):
    """E*(T) of the analytic front, independently of the fake's bisection: the ε optimum
    h(λ) = max(h_min, sqrt(c / (g + λ))) traced over a dense λ grid and interpolated."""
    lam = np.concatenate([[0.0], np.geomspace(1e-6, 1e6, 200_001)])
    h = np.maximum(fake.h_min, np.sqrt(fake.c / (fake.g + lam[:, None])))
    T, E = h.sum(axis=1)[::-1], ((fake.c / h).sum(axis=1) + fake.g * h.sum(axis=1))[::-1]
    return lambda t: np.interp(t, T, E)


def test_adaptive_spacing_is_the_default_and_near_the_optimal_placement():
    """The default ε caps reach within 0.3 % of the best hypervolume any 9 points on the
    analytic front can have (scipy's Nelder–Mead over the 7 interior times, pymoo's
    indicator), and more than the bisection and the even caps (measured: 0.99803,
    0.99644, 0.96711 of that optimum)."""
    from scipy.optimize import minimize

    n = 9
    fronts = {s: pareto_front(AnalyticProblem(), n, "epsilon", spacing=s)
              for s in ("even", "hypervolume", "adaptive")}  # fmt: skip
    default = pareto_front(AnalyticProblem(), n, "epsilon")
    pd.testing.assert_frame_equal(default.drop(columns="wall_time_s"),
                                  fronts["adaptive"].drop(columns="wall_time_s"))  # fmt: skip
    front = fronts["adaptive"]
    assert len(front) == n and front["success"].all() and front["on_front"].all()
    f = front["parameter"].to_numpy()
    assert f[0] == 0.0 and f[-1] == 1.0 and np.all(np.diff(f) > 0)
    # the first pass (4 of 9) bisects; the second pass lands off the dyadic grid
    assert np.sum((f * 2**10) % 1 == 0) >= 4 and np.sum((f * 2**10) % 1 != 0) >= 1

    points = {s: fr[["total_time_s", "energy_N2m2s"]].to_numpy() for s, fr in fronts.items()}
    union = np.vstack(list(points.values()))
    reference = union.max(axis=0) + 0.1 * np.ptp(union, axis=0)
    indicator = HV(ref_point=reference)
    fake = AnalyticProblem()
    energy = _analytic_front_energy(fake)
    t0, t1 = fake.h_min.sum(), np.sqrt(fake.c / fake.g).sum()

    def negative_hv(z):  # the staircase of points on the front (T up, E down)
        T = np.concatenate([[t0], t0 + (t1 - t0) * np.sort(np.clip(z, 0.0, 1.0)), [t1]])
        return -np.sum(np.diff(np.append(T, reference[0])) * (reference[1] - energy(T)))

    runs = [minimize(negative_hv, z, method="Nelder-Mead",
                     options={"maxiter": 8_000, "xatol": 1e-8, "fatol": 1e-12})
            for z in (np.linspace(0, 1, n)[1:-1], f[1:-1])]  # fmt: skip
    z = min(runs, key=lambda run: run.fun).x
    T = np.concatenate([[t0], t0 + (t1 - t0) * np.sort(np.clip(z, 0.0, 1.0)), [t1]])
    best = indicator(np.column_stack([T, energy(T)]))
    hv = {s: indicator(p) for s, p in points.items()}
    assert hv["adaptive"] >= 0.997 * best
    assert hv["adaptive"] > hv["hypervolume"] > hv["even"]
    for s, p in points.items():  # our indicator agrees with pymoo's
        assert hypervolume_2d(p, reference) == pytest.approx(hv[s], rel=1e-12)


def test_adaptive_second_pass_does_not_depend_on_its_order():
    """Every second-pass cap starts from the first-pass point just faster than it, so
    solving one alone from that point gives its row exactly (any order, any worker)."""
    from optim._placement import first_pass
    from optim.pareto import _bisection, solve_link

    fake = AnalyticProblem()
    anchors = fake.single_objective_optima()
    front = pareto_front(fake, 9, "epsilon")
    first = _bisection(AnalyticProblem(), first_pass(9), anchors)
    firsts = {f for f, _, _ in first}
    assert len(firsts) == 4 and firsts <= set(front["parameter"])
    T = [row["total_time_s"] for _, row, _ in first]
    for _, row in front[~front["parameter"].isin(firsts)].iterrows():
        k = int(np.searchsorted(T, row["total_time_s"])) - 1
        alone, _ = solve_link(AnalyticProblem(), "epsilon", row["parameter"], anchors, 0,
                              first[k][2])  # fmt: skip
        assert alone["energy_N2m2s"] == row["energy_N2m2s"]
        assert alone["total_time_s"] == row["total_time_s"]


def test_model_fractions_place_points_optimally_on_a_known_curve():
    """On the circular arc y = 1 − sqrt(1 − (1 − x)²) (convex, decreasing), one point
    between the ends maximises (1 − x)(1 − y(x)); the model through 5 exact points
    puts it within 1e-2 of the brute-force maximiser."""
    from optim._placement import model_fractions

    def curve(x):
        return 1.0 - np.sqrt(np.clip(1.0 - (1.0 - x) ** 2, 0.0, None))

    x = np.array([0.0, 0.05, 0.3, 0.6, 1.0])
    grid = np.linspace(0.0, 1.0, 200_001)
    # one more point in the gap (0.3, 0.6): it adds (0.6 − x)(y(0.3) − y(x))
    inside = grid[(grid > 0.3) & (grid < 0.6)]
    target = inside[np.argmax((0.6 - inside) * (curve(0.3) - curve(inside)))]
    xs = model_fractions(x, curve(x), 4)
    assert len(xs) == 4 and all(0 < v < 1 for v in xs) and not set(xs) & set(x)
    near = [v for v in xs if 0.3 < v < 0.6]
    assert len(near) == 1 and abs(near[0] - target) < 1e-2
    with pytest.raises(ValueError, match="sorted"):
        model_fractions(x[::-1], curve(x[::-1]), 2)
