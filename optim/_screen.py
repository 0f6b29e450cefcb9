"""Row screening of warm solves: IPOPT on the rows near a bound, then checked on all rows.

Which solves
------------
:func:`optim._solve.solve_rounds` screens every warm IPOPT call under a time cap (a
front's ε points; the lexicographic stage 2 from :data:`STAGE_TWO_ROWS` rows on) or at
0 < w < 1 (weighted points), of the 5-3-5 lifted NLP; the anchors' other solves (w = 1
stage 1, the uncapped minimum energy) and every cold start use all rows, and so do the
Hermite families (screened, their warm solves took more iterations). :class:`optim.PathProblem`
screens every warm solve the same way (:meth:`optim.PathProblem._ipopt`: a front's
points, the refinement rounds after a tightening, the lexicographic stage 2), with the
reduced solvers made from its warm solver's own derivatives (:func:`optim._path_nlp.parts`).
``ENABLED = False`` turns it off (benchmarks, tests).

Why
---
At a warm optimum of pick_and_place (5-3-5, torque limits on) only 3–8 of the 1 687
constraint rows carry a multiplier, yet every row costs IPOPT a slack, a barrier term
and its place in the KKT system: of a warm ε solve's 0.40 s CPU in IPOPT, 0.27 s was
IPOPT's own work (the factorisations and back-solves of the augmented system) and
0.13 s the CasADi evaluations. On the rows within :data:`MARGIN` of a bound at the
start (about 250) IPOPT's own work drops to about 0.05 s. On a 200-waypoint path
(37 399 rows, 6 170 kept) the stage 2 of the minimum time took 9.5 s CPU instead of
about 27 s (``benchmarks/bench_screen.py``). Along a Cartesian path (``PathProblem``, the
12-point contour: 129 knots, 5 139 rows with the middle rows, about 1 415 kept) IPOPT's
own work was ~90 % of a warm front solve; the 21-point ε front took 6.4 s CPU instead of
11.2 s (8.1 instead of 14.2 at another load; ``benchmarks/bench_front_post.py``).

How (the result is the full problem's)
--------------------------------------
1. At the warm start z₀, every row's slack to its nearer bound as a fraction of the
   row's range (one evaluation of all of g) selects the rows: the equalities, and every
   row with slack < :data:`MARGIN` (NaN included); rows without bounds (inactive extra
   torque nodes) never.
2. IPOPT solves the NLP on those rows only (its own solver per row set, made from the
   family's exact derivatives: the full Jacobian's rows, the full Hessian with the
   multipliers scattered back; cached per problem, :data:`CACHE_SIZE` sets).
3. All rows are evaluated at the result. Any left-out row with slack <
   :data:`RECHECK` of its range (violated, at its bound, or NaN) is added and the NLP
   re-solved from that primal-dual point, until none is; the left-out rows then hold
   with room to spare, so the point is a KKT point of the full NLP with zero
   multipliers on them. A solve that does not converge, or needs more than
   :data:`MAX_ROUNDS` screened solves, is redone by the full solver from the original
   start (the iterations of both are counted).

Pure: the rows, the solvers and so the bits depend only on the call's arguments (a
solver is a function of its row set, whether cached or made anew). The result then
goes through the same independent check as every other (:func:`optim._verify.verified`:
exact limit ratios and the dense torque pass).
"""

from __future__ import annotations

from collections import OrderedDict

import casadi as ca
import numpy as np

#: screen the warm front solves (False: every solve on all rows, for the benchmarks and the
#: tests that compare the two)
ENABLED = True
#: the lexicographic stage 2 is screened from this many rows on: it is degenerate (IPOPT
#: stops at 1e-8, optim._solve), and screened its durations move within that (1.05e-9 s
#: on pick_and_place_fast, whose golden durations are pinned to 1e-9; T and E to 1e-9);
#: the shipped tasks have at most ~5 000 rows, the 200-waypoint path 37 399
STAGE_TWO_ROWS = 10_000
MARGIN = 0.3  # keep the rows within this fraction of their range from a bound at the start
RECHECK = 1e-4  # a left-out row this close to its bound (fraction of its range) is added
MAX_ROUNDS = 6  # screened solves per call before the full solver takes over
CACHE_SIZE = 32  # reduced solvers kept per problem (row sets)


def slack_fractions(g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> np.ndarray:
    """Each row's distance to its nearer bound over its range (over 1 when one-sided).

    Negative: violated; inf: no finite bound; NaN where g is NaN.
    """
    finite_range = np.isfinite(ubg - lbg) & (ubg > lbg)
    span = np.where(finite_range, ubg - lbg, 1.0)
    with np.errstate(invalid="ignore"):
        lower = np.where(np.isfinite(lbg), g - lbg, np.inf)
        upper = np.where(np.isfinite(ubg), ubg - g, np.inf)
    return np.minimum(lower, upper) / span


class Screening:
    """The screened solves of one problem (made once, from ``BuiltNLP.parts``)."""

    def __init__(self, parts) -> None:
        nlp, options, derivatives = parts()
        self._options, self._full = options, derivatives
        x, p = nlp["x"], nlp["p"]
        self._n_x, self._n_p, self._m = x.shape[0], p.shape[0], nlp["g"].shape[0]
        self._g = ca.Function("g_all", [x, p], [nlp["g"]])
        self._f = ca.Function("f", [x, p], [nlp["f"]])
        self._solvers: OrderedDict[bytes, ca.Function] = OrderedDict()

    def rows_g(self, z, p) -> np.ndarray:
        """Every row of g at (z, p)."""
        return np.asarray(self._g(z, p), dtype=float).ravel()

    def solver(self, rows: np.ndarray, extra: dict | None = None) -> ca.Function:
        """IPOPT on the rows ``rows`` of g (sorted indices), with the options ``extra``
        over the problem's; made once per row set and options."""
        extra = extra or {}
        key = rows.astype(np.int64).tobytes() + repr(sorted(extra.items())).encode()
        if key in self._solvers:
            self._solvers.move_to_end(key)
            return self._solvers[key]
        keep = rows.tolist()
        x, p = ca.MX.sym("x", self._n_x), ca.MX.sym("p", self._n_p)
        sigma, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(keep))
        g_all, jac = self._full["jac_g"](x, p)
        scatter = ca.DM(ca.Sparsity.triplet(self._m, len(keep), keep, list(range(len(keep)))),
                        1.0)  # fmt: skip
        hess = self._full["hess_lag"](x, p, sigma, ca.mtimes(scatter, lam))
        derivatives = {
            "grad_f": self._full["grad_f"],
            "jac_g": ca.Function("jac_g", [x, p], [g_all[keep], jac[keep, :]], ["x", "p"],
                                 ["g", "jac_g_x"]),
            "hess_lag": ca.Function("hess_lag", [x, p, sigma, lam], [hess],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess"]),
        }  # fmt: skip
        nlp = {"x": x, "p": p, "f": self._f(x, p), "g": self._g(x, p)[keep]}
        options = {**self._options, **extra, **derivatives}
        solver = ca.nlpsol("time_energy_screened", "ipopt", nlp, options)
        self._solvers[key] = solver
        if len(self._solvers) > CACHE_SIZE:
            self._solvers.popitem(last=False)
        return solver

    def solve(self, full: ca.Function, args: dict, extra: dict | None = None) -> tuple[dict, dict]:
        """(result, stats) of one warm IPOPT call ``full(**args)``, screened (module doc);
        ``extra``: IPOPT options of the reduced solvers over the problem's (those ``full``
        has, or PathProblem's small starting barrier); ``full`` as it is takes over.

        ``result`` has the full call's ``x``, ``lam_x`` and ``lam_g`` (zero on the
        left-out rows); ``stats`` the last solve's, with ``iter_count`` summed over the
        call's solves, ``screened_rows`` (rows of the last screened solve, or the full
        count when the full solver took over) and ``screen_rounds`` (screened solves;
        0: the full solver took over).
        """
        lbg, ubg = (np.asarray(args[k], dtype=float) for k in ("lbg", "ubg"))
        p = args["p"]
        slack = slack_fractions(self.rows_g(args["x0"], p), lbg, ubg)
        keep = (lbg == ubg) | ~(slack >= MARGIN)
        x0, lam_x0 = args["x0"], args["lam_x0"]
        lam_g0 = np.asarray(args["lam_g0"], dtype=float)
        iterations = 0
        for rounds in range(1, MAX_ROUNDS + 1):
            rows = np.flatnonzero(keep)
            solver = self.solver(rows, extra)
            result = solver(p=p, lbx=args["lbx"], ubx=args["ubx"], lbg=lbg[rows],
                            ubg=ubg[rows], x0=x0, lam_x0=lam_x0, lam_g0=lam_g0[rows])  # fmt: skip
            stats = dict(solver.stats())
            iterations += int(stats.get("iter_count", 0))
            if not stats.get("success", False):
                break
            x0 = np.asarray(result["x"], dtype=float).ravel()
            lam_x0 = np.asarray(result["lam_x"], dtype=float).ravel()
            lam_g0 = np.zeros(self._m)
            lam_g0[rows] = np.asarray(result["lam_g"], dtype=float).ravel()
            close = ~keep & ~(slack_fractions(self.rows_g(x0, p), lbg, ubg) >= RECHECK)
            if not close.any():
                stats.update(iter_count=iterations, screened_rows=int(rows.size),
                             screen_rounds=rounds)  # fmt: skip
                return {"x": x0, "lam_x": lam_x0, "lam_g": lam_g0}, stats
            keep |= close
        result = full(**args)
        stats = dict(full.stats())
        stats.update(iter_count=iterations + int(stats.get("iter_count", 0)),
                     screened_rows=self._m, screen_rounds=0)  # fmt: skip
        return result, stats


def screening(problem, parts=None) -> Screening | None:
    """``problem``'s :class:`Screening` (made once), or None when its NLP has no
    piece-assembled derivatives (the dense 5-3-5). ``parts``: the ``BuiltNLP.parts``
    callable of a problem that has no ``_nlp.parts`` (``optim.PathProblem``)."""
    if "_screening" not in problem.__dict__:
        parts = problem._nlp.parts if parts is None else parts
        problem.__dict__["_screening"] = None if parts is None else Screening(parts)
    return problem.__dict__["_screening"]
