"""Straight-line numpy code for a recursion written on scalars (a recorded tape).

:func:`kinematics.dynamics._rnea` is written once on *scalars* that are numpy arrays
(all samples at once) or CasADi ``SX``, with structural zeros and ones (Python floats)
folded by ``_mul``/``_add``/``_sub`` at every call. On numpy arrays that folding, the
tuples and the helper calls cost about 2 ms of Python per call whatever the number of
samples (~1 500 array operations remain for a 6-axis arm), which dominates the small
calls of the root refinement in :mod:`kinematics.energy`.

:func:`straight_line` runs such a recursion once on tracer scalars (:class:`_Var`),
records every array operation that remains after the folding (``+``, ``-``, ``*``,
unary ``-``, operands in their order, constants as the exact floats met), and compiles
the tape into one Python function of the input arrays. Replaying the same IEEE
operations on the same operands in the same order gives bit-identical results; the
temporaries are assigned to reused names (a linear scan over their last uses), so no
more arrays stay alive than in the recursion itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

__all__ = ["INPUT", "straight_line"]

#: Marks, in the arguments of :func:`straight_line`, where a group of array inputs goes.
INPUT = object()


class _Tape:
    """The recorded operations: (result id, op, left, right); an operand is an int
    (a variable id) or a float (a constant)."""

    def __init__(self, n_inputs: int) -> None:
        self.n_vars = n_inputs
        self.ops: list[tuple[int, str, object, object]] = []

    def record(self, op: str, left, right) -> _Var:
        out = _Var(self, self.n_vars)
        self.n_vars += 1
        self.ops.append((out.id, op, _operand(left), _operand(right)))
        return out


def _operand(x):
    if x is None:  # the missing right operand of a unary minus
        return None
    if isinstance(x, _Var):
        return x.id
    if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x):
        return float(x)
    raise TypeError(f"cannot record an operand of type {type(x).__name__}: {x!r}")


class _Var:
    """A tracer scalar: every arithmetic operation on it is recorded on its tape."""

    __slots__ = ("id", "tape")

    def __init__(self, tape: _Tape, index: int) -> None:
        self.tape, self.id = tape, index

    def __add__(self, other):
        return self.tape.record("+", self, other)

    def __radd__(self, other):
        return self.tape.record("+", other, self)

    def __sub__(self, other):
        return self.tape.record("-", self, other)

    def __rsub__(self, other):
        return self.tape.record("-", other, self)

    def __mul__(self, other):
        return self.tape.record("*", self, other)

    def __rmul__(self, other):
        return self.tape.record("*", other, self)

    def __neg__(self):
        return self.tape.record("neg", self, None)


def straight_line(recursion: Callable, groups: Sequence[int], *constants) -> Callable:
    """Compile ``recursion`` into straight-line numpy code.

    Parameters
    ----------
    recursion : callable
        Called once as ``recursion(*args)``, where ``args`` is ``constants`` with each
        ``None`` replaced by the next group of tracer scalars (a list); it returns a
        sequence of scalars (tracers, or floats where a result is a constant).
    groups : sequence of int
        Sizes of the scalar groups, in the order of the :data:`INPUT` entries (e.g.
        ``(n, n, n, n)`` for cos θ, sin θ, q̇, q̈).
    constants : any
        The recursion's arguments; :data:`INPUT` marks where a group of array inputs goes.

    Returns
    -------
    callable
        ``f(*arrays)``, one array of shape (group size, N) per group, returning the
        list of outputs (arrays (N,), or floats where the recursion returned a
        constant), bit for bit those of ``recursion`` called on the arrays' rows.
    """
    tape = _Tape(sum(groups))
    inputs, start = [], 0
    for size in groups:
        inputs.append([_Var(tape, start + i) for i in range(size)])
        start += size
    it = iter(inputs)
    args = [next(it) if c is INPUT else c for c in constants]
    outputs = [_operand(o) for o in recursion(*args)]
    return _compile(tape, groups, outputs)


def _compile(tape: _Tape, groups: Sequence[int], outputs: list) -> Callable:
    last = {}  # variable id -> index of the last op that reads it (outputs: never freed)
    for k, (_, _, left, right) in enumerate(tape.ops):
        for x in (left, right):
            if isinstance(x, int):
                last[x] = k
    keep = {o for o in outputs if isinstance(o, int)}
    names: dict[int, str] = {}
    free: list[str] = []
    counter = [0]

    def fresh() -> str:
        if free:
            return free.pop()
        counter[0] += 1
        return f"r{counter[0]}"

    lines, start = [], 0
    for g, size in enumerate(groups):
        for i in range(size):
            if start + i in last or start + i in keep:
                names[start + i] = fresh()
                lines.append(f"{names[start + i]} = a{g}[{i}]")
        start += size

    def text(x) -> str:
        return names[x] if isinstance(x, int) else f"({float.__repr__(x)})"

    for k, (out, op, left, right) in enumerate(tape.ops):
        expr = f"-{text(left)}" if op == "neg" else f"{text(left)} {op} {text(right)}"
        for x in (left, right):  # operands read for the last time: their names free up
            if isinstance(x, int) and last.get(x) == k and x not in keep and x in names:
                free.append(names.pop(x))
        if out not in last and out not in keep:
            continue  # never read (cannot happen for a recursion's tape, but cheap)
        names[out] = fresh()
        lines.append(f"{names[out]} = {expr}")
    result = ", ".join(text(o) for o in outputs)
    params = ", ".join(f"a{g}" for g in range(len(groups)))
    source = f"def _f({params}):\n" + "".join(f"    {line}\n" for line in lines)
    source += f"    return [{result}]\n"
    namespace: dict = {}
    exec(compile(source, "<kinematics._tape>", "exec"), namespace)
    return namespace["_f"]
