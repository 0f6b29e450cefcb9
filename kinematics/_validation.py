"""Small input checks shared by the kinematics functions (private)."""

from __future__ import annotations

import numpy as np


def refuse_text(value, name: str, kind: str) -> None:
    """TypeError "``name`` must be ``kind``" for text or a bool where a number goes, which
    ``float`` and ``np.asarray(..., dtype=float)`` would take ("3" as 3, True as 1,
    ``["0"] * 6`` as six zeros): a str, bytes or bool, or an array or list holding text."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise TypeError(f"{name} must be {kind}, got {value!r}")
    if not isinstance(value, (list, tuple, np.ndarray)):
        return
    try:
        array = np.asarray(value)
    except ValueError:  # ragged: the numeric conversion names it
        return
    text = array.dtype.kind in "US" or (
        array.dtype.kind == "O" and any(isinstance(v, (str, bytes)) for v in array.ravel())
    )
    if text:
        raise TypeError(f"{name} must be {kind}, got text: {value!r}")


def as_finite_array(value, name: str, *, last_dims: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float array, raising ``ValueError`` for bad input.

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        Name used in error messages (e.g. ``"q"``).
    last_dims : tuple of int, optional
        Required trailing shape, e.g. ``(6,)`` or ``(4, 4)``.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    refuse_text(value, name, "numbers")  # "0" converts to 0.0 above
    if last_dims is not None:
        k = len(last_dims)
        if array.ndim < k or array.shape[array.ndim - k :] != tuple(last_dims):
            raise ValueError(
                f"{name} must have shape (..., {', '.join(map(str, last_dims))}), got {array.shape}"
            )
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise ValueError(
            f"{name} contains a non-finite value {array[tuple(bad)]} at index {tuple(bad)}"
        )
    return array


def frozen_array(values, shape: tuple[int, ...]) -> np.ndarray:
    """``values`` as a read-only float array of exactly ``shape``, all finite."""
    array = np.array(values, dtype=float)
    if array.shape != shape:
        raise ValueError(f"expected shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"non-finite value in {array.tolist()}")
    array.setflags(write=False)
    return array


def optional_positive(value, name: str, note: str = "") -> float | None:
    """None, or ``value`` as a finite float > 0 (``ValueError`` naming ``name`` otherwise).

    ``note`` is appended to the condition in the message, e.g. " (or None for exact)".
    """
    if value is None:
        return None
    number = float(value)
    if not np.isfinite(number) or number <= 0.0:
        raise ValueError(f"{name} must be finite and > 0{note}, got {number}")
    return number


def readonly_array(values, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``values`` as a read-only float array (of ``shape`` when given; not checked finite)."""
    array = np.array(values, dtype=float)
    if shape is not None and array.shape != shape:
        raise ValueError(f"expected shape {shape}, got {array.shape}")
    array.setflags(write=False)
    return array
