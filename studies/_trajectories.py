"""A study's trajectories on disk: their exact definition and their samples.

A study folder holds

* ``trajectories.json``: every trajectory *defined* — breakpoints (s) and power-basis
  piece coefficients (rad/s^k), the form of :class:`planning.PiecewisePolynomial` —
  from which :func:`load_definitions` rebuilds the spline bit for bit (JSON floats
  round-trip exactly), so that ``python -m studies.export`` can sample it at any
  controller period;
* the samples at the 2 ms controller period, either one compressed parquet file
  (zstd, byte-stream-split floats: lossless)
  ``trajectories.parquet`` in long format (a ``trajectory`` column naming each one;
  the default) or one CSV per trajectory in ``trajectories/`` (``--trajectory-format
  csv``). Columns: ``t_s``, ``q{j}_rad``, ``qd{j}_rad_s``, ``qdd{j}_rad_s2``,
  ``qddd{j}_rad_s3``, ``tau{j}_Nm``.

Each definition also records ``limit_ratios``: per limit (``position``, ``velocity``,
``acceleration``, ``jerk`` and, when the robot has torque limits, ``torque``) and per
joint, the trajectory's peak over the limit (exact extrema of the spline; torque at
its refined maxima, :func:`kinematics.energy.energy_metrics`), against the limits
stored under the file's ``limits`` key (the study's, e.g. a task's scaled limits). A
ratio above :data:`FEASIBLE_RATIO` marks a trajectory that violates its limits, which
``python -m studies.export`` refuses unless asked (``--include-infeasible``).
Trajectory names become file names, so they follow the rule of task names
(:func:`studies.tasks.is_safe_name`) when written and when read.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import planning
from kinematics.energy import energy_metrics
from studies._common import (
    trajectory_frame,
    write_atomic,
    write_long_parquet,
)
from studies.tasks import SAFE_NAME_RULE, is_safe_name

__all__ = [
    "DEFINITIONS_FILE",
    "FEASIBLE_RATIO",
    "FORMATS",
    "SAMPLES_FILE",
    "check_trajectory_name",
    "definition",
    "limit_note",
    "limit_ratios",
    "load_definitions",
    "marked_name",
    "noted",
    "write_marked_parquet",
    "write_trajectories",
]

DEFINITIONS_FILE = "trajectories.json"
SAMPLES_FILE = "trajectories.parquet"
FORMATS = ("parquet", "csv")
_SCHEMA = "time-energy-trajectories/piecewise-polynomial/1"
_REBUILD_RTOL = 1e-12
FEASIBLE_RATIO = 1.0 + 1e-6  # peak / limit above this violates the limit (solver tolerance)
LIMIT_KINDS = ("position", "velocity", "acceleration", "jerk", "torque")


def check_trajectory_name(name, where: str = "") -> str:
    """``name`` if it is a safe file name (:func:`studies.tasks.is_safe_name`), else ValueError.

    The message names the value (shortened past 120 characters, with its length).
    """
    if is_safe_name(name):
        return name
    shown = (
        repr(name) if len(repr(name)) <= 122 else f"{repr(name)[:120]}… ({len(name)} characters)"
    )
    raise ValueError(
        f"{where}trajectory name {shown} is not safe: {SAFE_NAME_RULE} (it names a file)"
    )


def limit_note(ratios) -> str:
    """``""`` within the limits, else which limit is exceeded by how much (one line).

    ``ratios``: a trajectory's ``limit_ratios`` (kind → per-joint peak / limit), or None
    when none were recorded (``UNCHECKED``). The note's first word (``INFEASIBLE`` or
    ``UNCHECKED``) is the mark of its file names (:func:`marked_name`).
    """
    if ratios is None:
        return ("UNCHECKED: no limit_ratios recorded for this trajectory (an older study): "
                "its limits were not checked")  # fmt: skip
    worst = max(ratios, key=lambda kind: float(np.max(ratios[kind])))
    peak = float(np.max(ratios[worst]))
    if peak <= FEASIBLE_RATIO:
        return ""
    joint = int(np.argmax(ratios[worst])) + 1
    others = [k for k in ratios if k != worst and float(np.max(ratios[k])) > FEASIBLE_RATIO]
    also = f"; also exceeds {', '.join(others)}" if others else ""
    return (f"INFEASIBLE: exceeds its {worst} limit, peak {peak:.4g}x the limit at joint "
            f"{joint}{also}")  # fmt: skip


def marked_name(stem: str, note: str, suffix: str) -> str:
    """``<stem>.<suffix>``, or ``<stem>.INFEASIBLE.<suffix>`` (the note's mark) when the
    :func:`limit_note` is not empty: the name says what the file holds."""
    mark = note.split(":")[0]
    return f"{stem}.{mark}.{suffix}" if mark else f"{stem}.{suffix}"


def noted(text: str, note: str) -> str:
    """``text`` with the note as a ``#`` first line when there is one (YAML, CSV)."""
    return f"# {note}\n{text}" if note else text


def write_marked_parquet(frames: dict, notes: dict[str, str], folder: Path) -> list[Path]:
    """The samples of ``frames`` (name → frame) as long parquet files, one per mark, so
    that a file's name is true of every trajectory in it: those within their limits in
    ``trajectories.parquet``, the others in ``trajectories.INFEASIBLE.parquet`` with a
    ``limit_note`` column (:func:`limit_note`). Returns the files written."""
    groups: dict[str, dict] = {}
    for name, frame in frames.items():
        if notes[name]:
            frame = frame.assign(limit_note=notes[name])
        file = marked_name(Path(SAMPLES_FILE).stem, notes[name], "parquet")
        groups.setdefault(file, {})[name] = frame
    for file, members in groups.items():
        write_long_parquet(members, Path(folder) / file)
    return [Path(folder) / file for file in groups]


def limit_ratios(spline: planning.PiecewisePolynomial, robot, limits) -> dict[str, list[float]]:
    """Peak over limit per joint of each limit of ``limits`` (a kinematics.JointLimits).

    Position: max |q − m| / h over the exact range of q, with m and h the middle and
    half-width of the joint's range (≤ 1 inside it); velocity, acceleration, jerk: exact
    peak |q^(k)| / limit; torque (when ``limits.torque`` is set): refined peak |τ| / τ_max
    of :func:`kinematics.energy.energy_metrics`. Dimensionless, ≤ 1 within the limits.
    """
    lower, upper = limits.position[:, 0], limits.position[:, 1]
    middle, half = (upper + lower) / 2.0, (upper - lower) / 2.0
    q_min, q_max = spline.value_range(0)
    ratios = {"position": np.maximum(np.abs(q_min - middle), np.abs(q_max - middle)) / half}
    for k, kind in ((1, "velocity"), (2, "acceleration"), (3, "jerk")):
        ratios[kind] = spline.peak_abs(k) / getattr(limits, kind)
    if limits.torque is not None:
        metrics = energy_metrics(spline, robot, torque_limits_Nm=limits.torque)
        ratios["torque"] = np.asarray(metrics.peak_torque_ratio, dtype=float)
    return {kind: np.asarray(r, dtype=float).tolist() for kind, r in ratios.items()}


def definition(trajectory) -> dict:
    """The exact definition of a trajectory as JSON-ready lists.

    A :class:`planning.PiecewisePolynomial` (the 5-3-5 spline, the cubic B-spline) gives
    its own breakpoints and coefficients. Any other trajectory with ``breakpoints`` that
    is a cubic polynomial between them (e.g. :class:`planning.JointStopAndGo`) is
    converted through its Taylor coefficients at each piece start,
    ``c_k = q^(k)(t_i) / k!``; the conversion is checked at the piece midpoints
    (relative 1e-12) and raises ``ValueError`` if the trajectory is not such a cubic.
    """
    if isinstance(trajectory, planning.PiecewisePolynomial):
        breakpoints, coefficients = trajectory.breakpoints, trajectory.coefficients
    else:
        breakpoints = np.asarray(trajectory.breakpoints, dtype=float)
        starts = breakpoints[:-1]
        factorial = np.array([1.0, 1.0, 2.0, 6.0])[:, None, None]
        derivatives = np.stack([trajectory.evaluate(starts, k) for k in range(4)])
        coefficients = np.swapaxes(derivatives / factorial, 0, 1)  # (n, 4, dof)
        rebuilt = planning.PiecewisePolynomial(breakpoints, coefficients)
        mid = 0.5 * (breakpoints[1:] + breakpoints[:-1])
        for k in range(4):
            want, got = trajectory.evaluate(mid, k), rebuilt.evaluate(mid, k)
            scale = max(1.0, float(np.max(np.abs(want))))
            if np.max(np.abs(got - want)) > _REBUILD_RTOL * scale:
                raise ValueError(
                    f"{type(trajectory).__name__} is not a cubic polynomial between its "
                    f"breakpoints (derivative {k} differs by {np.max(np.abs(got - want)):.3g})"
                )
    return {
        "kind": type(trajectory).__name__,
        "duration_s": float(breakpoints[-1] - breakpoints[0]),
        "breakpoints_s": np.asarray(breakpoints, dtype=float).tolist(),
        "coefficients": np.asarray(coefficients, dtype=float).tolist(),
    }


def load_definitions(folder: Path) -> tuple[dict[str, planning.PiecewisePolynomial], dict]:
    """The trajectories of a study folder rebuilt from its ``trajectories.json``.

    Returns
    -------
    (dict of name → planning.PiecewisePolynomial, dict)
        The trajectories and the file's metadata (``joint_names``, ``robot``, …), with
        ``limit_ratios``: name → the recorded ratios (see :func:`limit_ratios`), or None
        for a trajectory written without them.

    Raises
    ------
    ValueError
        One line naming the file and the key or trajectory: no ``trajectories.json``,
        not JSON (or nested too deeply), another schema, ``trajectories`` missing, empty
        or not an object, ``joint_names`` missing or not distinct non-empty strings, an
        unsafe trajectory name, a definition that is not a spline, or a trajectory whose
        joint count differs from ``joint_names``.
    """
    path = Path(folder) / DEFINITIONS_FILE
    if not path.is_file():
        raise ValueError(f"{folder}: no {DEFINITIONS_FILE} (is it a study output folder?)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except RecursionError:
        raise ValueError(f"{path}: not a trajectories file (JSON nested too deeply)") from None
    except ValueError as exc:  # includes a file that is not UTF-8
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("schema") != _SCHEMA:
        raise ValueError(f"{path}: key 'schema' must be {_SCHEMA!r}")
    entries = data.get("trajectories")
    if not isinstance(entries, dict) or not entries:
        got = "missing" if entries is None else f"{type(entries).__name__} {str(entries)[:40]}"
        raise ValueError(f"{path}: key 'trajectories' must be a non-empty object of name → "
                         f"definition, got {got}")  # fmt: skip
    names = data.get("joint_names")
    if (
        not isinstance(names, list)
        or not all(isinstance(n, str) and n.strip() for n in names)
        or len(set(names)) != len(names)
    ):
        raise ValueError(f"{path}: key 'joint_names' must be a list of distinct non-empty "
                         f"strings, got {str(names)[:80]}")  # fmt: skip
    trajectories, ratios = {}, {}
    for name, entry in entries.items():
        check_trajectory_name(name, f"{path}: ")
        try:
            trajectory = planning.PiecewisePolynomial(entry["breakpoints_s"], entry["coefficients"])
        except (KeyError, TypeError, ValueError, RecursionError) as exc:
            reason = f"no key {exc}" if isinstance(exc, KeyError) else str(exc)[:200]
            raise ValueError(f"{path}: trajectory {name!r}: {reason}") from None
        if trajectory.dof != len(names):
            raise ValueError(f"{path}: trajectory {name!r} has {trajectory.dof} joints but "
                             f"'joint_names' has {len(names)}")  # fmt: skip
        trajectories[name] = trajectory
        ratios[name] = _recorded_ratios(entry.get("limit_ratios"), trajectory.dof)
    meta = {k: v for k, v in data.items() if k != "trajectories"}
    meta["limit_ratios"] = ratios
    return trajectories, meta


def _recorded_ratios(value, dof: int) -> dict[str, np.ndarray] | None:
    """The ``limit_ratios`` of a definition as arrays, or None when absent or malformed."""
    if not isinstance(value, dict) or not value or set(value) - set(LIMIT_KINDS):
        return None
    try:
        ratios = {kind: np.asarray(r, dtype=float) for kind, r in value.items()}
    except (TypeError, ValueError):
        return None
    if any(r.shape != (dof,) or not np.all(r >= 0.0) for r in ratios.values()):
        return None  # NaN fails r >= 0
    return ratios


def _entry(definition: dict, extra: dict, note: str) -> dict:
    """A trajectory's entry in ``trajectories.json``, with its ``limit_note`` when it
    exceeds a limit (:func:`limit_note`)."""
    return {**definition, **extra, **({"limit_note": note} if note else {})}


def write_trajectories(
    out: Path,
    trajectories: dict,
    robot,
    fmt: str = "parquet",
    extra: dict | None = None,
    limits=None,
) -> list[Path]:
    """Write ``trajectories.json`` and the 2 ms samples of every trajectory.

    Parameters
    ----------
    out : Path
        The study folder.
    trajectories : dict of str → trajectory
        Name → trajectory (``evaluate(t, k)``, ``duration``, ``breakpoints``).
    robot : kinematics.Robot
        For the torque columns (``robot.rne``) and the joint count.
    fmt : {"parquet", "csv"}
        ``trajectories.parquet`` (zstd, long format) or ``trajectories/<name>.csv``;
        marked ``INFEASIBLE`` outside the limits (see Returns).
    extra : dict, optional
        Per-trajectory metadata stored beside each definition (e.g. durations,
        waypoints, boundary conditions of a 5-3-5 solution).
    limits : kinematics.JointLimits, optional
        The limits each trajectory is checked against (``limit_ratios``, see
        :func:`limit_ratios`); default ``robot.limits``. Stored under ``limits``.

    Returns
    -------
    dict of str → Path
        Name → the samples file holding that trajectory (``trajectories.json`` is
        written too). A trajectory outside its limits (:func:`limit_note`) is marked as
        ``python -m studies.export --include-infeasible`` marks it: its CSV is
        ``<name>.INFEASIBLE.csv`` with the note as a ``#`` first line; in parquet it goes
        to ``trajectories.INFEASIBLE.parquet`` with a ``limit_note`` column
        (:func:`write_marked_parquet`).
    """
    if fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {FORMATS}, got {fmt!r}")
    for name in trajectories:
        check_trajectory_name(name)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    extra = extra or {}
    limits = robot.limits if limits is None else limits
    definitions = {}
    for name, trajectory in trajectories.items():
        entry = definition(trajectory)
        spline = planning.PiecewisePolynomial(entry["breakpoints_s"], entry["coefficients"])
        definitions[name] = {**entry, "limit_ratios": limit_ratios(spline, robot, limits)}
    notes = {name: limit_note(definitions[name]["limit_ratios"]) for name in trajectories}
    document = {
        "schema": _SCHEMA,
        "units": {"time": "s", "position": "rad", "coefficients": "rad/s^k of (t - t_i)^k"},
        "robot": robot.name,
        "joint_names": [f"joint_{j + 1}" for j in range(robot.n_joints)],
        "limits": {
            "position_rad": limits.position.tolist(),
            **{
                f"{kind}_rad_s{k}": getattr(limits, kind).tolist()
                for k, kind in ((1, "velocity"), (2, "acceleration"), (3, "jerk"))
            },
            "torque_Nm": None if limits.torque is None else limits.torque.tolist(),
        },
        # one outside its limits says so here too, as its samples' file does
        "trajectories": {
            name: _entry(definitions[name], extra.get(name, {}), notes[name])
            for name in trajectories
        },
    }
    write_atomic(out / DEFINITIONS_FILE, json.dumps(document, indent=1))
    frames = {name: trajectory_frame(t, robot) for name, t in trajectories.items()}
    if fmt == "csv":
        files = {name: out / "trajectories" / marked_name(name, notes[name], "csv")
                 for name in frames}  # fmt: skip
        for name, frame in frames.items():
            write_atomic(files[name], noted(frame.to_csv(index=False, float_format="%.12g"),
                                            notes[name]))  # fmt: skip
        return files
    paths = {path.name: path for path in write_marked_parquet(frames, notes, out)}
    stem = Path(SAMPLES_FILE).stem
    return {name: paths[marked_name(stem, notes[name], "parquet")] for name in frames}
