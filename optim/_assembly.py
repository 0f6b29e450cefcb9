"""What every family of :class:`optim.TimeEnergyProblem` builds (:mod:`optim.families`).

:class:`BuiltNLP` (the solver factory and the maps between x and the NLP's z),
:func:`compose` (objective and constraint blocks from an NLP's terms, in a fixed order)
and the parameter vector of every family's NLP.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from kinematics.energy import gauss_legendre

from ._blocks import Blocks


@dataclass(frozen=True)
class BuiltNLP:
    """What a family builds: the solver and how to move between x and the NLP's z.

    ``make_solver(extra=None)`` creates the IPOPT solver (``extra``: options over the
    problem's; the NLP's exact derivatives, compiled): the problem calls it at its first solve.
    ``parts`` (piece-assembled NLPs only, else None): () → (NLP dict, IPOPT options, the
    exact derivative functions ``grad_f``, ``jac_g``, ``hess_lag``), made once; the row
    screening of warm solves (:mod:`optim._screen`) builds its reduced solvers from them.
    """

    make_solver: Callable[..., ca.Function]
    blocks: Blocks
    evaluate: ca.Function  # x -> (T s, E (N·m)²·s, worst bound ratio)
    lift: ca.Function | None  # x -> z (None: z = x)
    n_z: int
    z_lower: np.ndarray
    z_upper: np.ndarray
    formulation: str
    parts: Callable[[], tuple[dict, dict, dict]] | None = None


def assembled_solvers(name: str, nlp: dict, options: dict, derivatives: Callable[[], dict]):
    """(make_solver, parts) of a piece-assembled NLP (see :class:`BuiltNLP`).

    ``derivatives()`` gives IPOPT's exact ``grad_f``, ``jac_g`` and ``hess_lag``
    (:meth:`optim._nlp.PieceAssembly.derivative_functions`); they are made once and
    shared by every solver of the problem (warm, cold, stage 2, screened).
    """
    made: dict = {}

    def parts() -> tuple[dict, dict, dict]:
        if "derivatives" not in made:  # a failed compile leaves it unmade: retried
            made["derivatives"] = derivatives()
        return nlp, options, made["derivatives"]

    def make_solver(extra=None) -> ca.Function:
        return ca.nlpsol(name, "ipopt", nlp, {**options, **(extra or {}), **parts()[2]})

    return make_solver, parts


def compose(terms, params, segment_sums=None, segment_bounds=None):
    """(objective, blocks) of an NLP from its terms; the block order is fixed.

    g = [continuity, hull, total_time, (segment_durations), torque, extra_torque]; the
    hull rows lie in [-1, 1], T ≤ cap (set per solve), torque in [-1, 1], extra torque
    rows free until a solve activates them.
    """
    weight, t_ref, e_ref = params[0], params[1], params[2]
    objective = weight * terms.total_time / t_ref + (1 - weight) * terms.energy / e_ref
    blocks = Blocks()
    if terms.equalities.shape[0]:
        blocks.add("continuity", terms.equalities, 0.0, 0.0)
    blocks.add("hull", terms.kinematic, -1.0, 1.0)
    blocks.add("total_time", terms.total_time, -np.inf, np.inf)
    if segment_sums is not None:
        blocks.add("segment_durations", segment_sums, *segment_bounds)
    if terms.torque is not None:
        blocks.add("torque", terms.torque, -1.0, 1.0)
    if terms.extra_torque is not None:
        blocks.add("extra_torque", terms.extra_torque, -np.inf, np.inf)
    return objective, blocks


def _params(problem, n_pieces: int):
    """w, T_ref, E_ref, then the extra torque node fractions (piece-major)."""
    return ca.MX.sym("p", 3 + n_pieces * problem._slots)


def _node_inputs(problem, n_pieces: int):
    """What every lifted build starts from: the Gauss–Legendre nodes and weights of the
    energy quadrature, the torque node fractions (None without torque limits), the
    robot's CasADi RNE and the NLP parameters (:func:`_params`)."""
    gl_nodes, gl_weights = gauss_legendre(problem.quadrature_nodes)
    torque_fractions = (np.linspace(0.0, 1.0, problem.torque_nodes)
                        if problem.torque_limits else None)  # fmt: skip
    rne = problem.robot.rne_casadi(friction=problem.friction)
    return gl_nodes, gl_weights, torque_fractions, rne, _params(problem, n_pieces)


def _no_extra(problem, n_pieces: int) -> ca.DM:
    return ca.DM(np.concatenate([[1.0, 1.0, 1.0], np.zeros(n_pieces * problem._slots)]))


@dataclass(frozen=True)
class _Terms:
    total_time: ca.MX
    energy: ca.MX
    equalities: ca.MX
    kinematic: ca.MX
    torque: ca.MX | None
    extra_torque: ca.MX | None


def _torque_segments(blocks: Blocks, problem, nodes_per_piece) -> None:
    """Record the piece of every torque row (node-major, dof rows per node) in ``blocks``."""
    dof, slots = problem.dof, problem._slots
    pieces = len(nodes_per_piece)
    segments = {
        "torque": np.repeat(np.repeat(np.arange(pieces), nodes_per_piece), dof),
        "extra_torque": np.repeat(np.repeat(np.arange(pieces), slots), dof),
    }
    for name, segment in segments.items():
        if name in blocks:
            block = blocks[name]
            blocks._blocks[name] = type(block)(block.name, block.rows, block.lower,
                                               block.upper, segment)  # fmt: skip
