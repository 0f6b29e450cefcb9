"""Export a study's trajectories for a robot controller: ROS 2, CSV or parquet.

Run::

    python -m studies.export results/pareto/pick_and_place --format ros2 --period 0.002
        [--trajectory knee] [--out DIR] [--include-infeasible]

Reads the study folder's ``trajectories.json`` (the exact spline of every trajectory:
breakpoints and piece coefficients, see :mod:`studies._trajectories`), rebuilds each
spline and samples it at the controller period (t = 0, Δt, 2Δt, …, and the end time).
The samples are the spline's own values (no resampling of stored samples), so they
equal it to round-off. Writes, per trajectory, to ``DIR`` (default ``<study>/export``):

* ``ros2``: ``<name>.yaml``, a ``trajectory_msgs/msg/JointTrajectory`` message
  (``header``, ``joint_names``, ``points`` with ``positions`` [rad], ``velocities``
  [rad/s], ``accelerations`` [rad/s²], ``effort`` (empty) and ``time_from_start``
  {``sec``, ``nanosec``}), the YAML that ``ros2 topic pub`` and ``yaml.safe_load`` read;
* ``csv``: ``<name>.csv`` with ``t_s``, ``q{j}_rad``, ``qd{j}_rad_s``, ``qdd{j}_rad_s2``,
  ``qddd{j}_rad_s3``;
* ``parquet``: one ``trajectories.parquet`` with the same columns and a ``trajectory``
  column (the trajectories within their limits; see below for the others).

Limits: a trajectory whose recorded ``limit_ratios`` (see :mod:`studies._trajectories`)
exceed its limits (e.g. the classical cubic baseline of a Pareto study) is not written:
left out of an export of the whole study with a note, refused when named with
``--trajectory``. With ``--include-infeasible`` it is written, its file name says so
(``baseline_cubic.INFEASIBLE.yaml``; in parquet, the marked trajectories go into
``trajectories.INFEASIBLE.parquet``, the others stay in ``trajectories.parquet``) and its
first line says which limit it exceeds by how much (a ``#`` comment in YAML and CSV; a
``limit_note`` column in parquet). A trajectory written without ``limit_ratios`` (an
older study) is treated the same way, marked ``UNCHECKED``.

Every name that becomes a file name follows the rule of task names, the number of
samples is bounded (:data:`studies._common.MAX_SAMPLES`, checked before allocating),
and a sample that is not finite (coefficients that overflow) is refused: each is a
one-line error, exit status 2.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from studies._cli import make_parser, output_dir, positive_float
from studies._common import sample_times, write_atomic
from studies._trajectories import (
    check_trajectory_name,
    limit_note,
    load_definitions,
    marked_name,
    noted,
    write_marked_parquet,
)

__all__ = ["FORMATS", "Export", "export", "joint_trajectory_yaml", "main", "sample_frame"]

FORMATS = ("ros2", "csv", "parquet")
_QUANTITIES = (("q", "rad"), ("qd", "rad_s"), ("qdd", "rad_s2"), ("qddd", "rad_s3"))


def _samples(trajectory, period_s: float, derivatives: int, name: str = "") -> tuple:
    """Sample times and the first ``derivatives`` derivatives, all finite, else ValueError."""
    t = sample_times(trajectory.duration, period_s)
    values = []
    for k in range(derivatives):
        with np.errstate(over="ignore", invalid="ignore"):  # refused below, naming the sample
            v = trajectory.evaluate(t, k)
        if not np.all(np.isfinite(v)):
            i, j = np.argwhere(~np.isfinite(v))[0]
            raise ValueError(
                f"trajectory {name!r}: derivative {k} of joint {j + 1} is {v[i, j]} at "
                f"t = {t[i]:.6g} s (coefficients too large for floats): nothing written"
            )
        values.append(v)
    return t, values


def sample_frame(trajectory, period_s: float, name: str = "") -> pd.DataFrame:
    """Samples ``t_s``, ``q{j}_rad``, ``qd{j}_rad_s``, ``qdd{j}_rad_s2``, ``qddd{j}_rad_s3``.

    Raises ValueError (naming ``name``) for a sample that is not finite or a grid larger
    than :data:`studies._common.MAX_SAMPLES`.
    """
    t, values = _samples(trajectory, period_s, len(_QUANTITIES), name)
    columns = {"t_s": t}
    for (quantity, unit), v in zip(_QUANTITIES, values, strict=True):
        for j in range(v.shape[1]):
            columns[f"{quantity}{j + 1}_{unit}"] = v[:, j]
    return pd.DataFrame(columns)


def _flow(values: np.ndarray) -> np.ndarray:
    """Rows of floats as YAML flow sequences, shortest round-trip repr (exact)."""
    return np.array(["[" + ", ".join(map(repr, row)) + "]" for row in values.tolist()])


def joint_trajectory_yaml(
    trajectory, joint_names: list[str], period_s: float, name: str = "", note: str = ""
) -> str:
    """A ROS 2 ``trajectory_msgs/msg/JointTrajectory`` as YAML text.

    ``time_from_start`` is the sample time rounded to the nanosecond, split into
    ``sec`` (int) and ``nanosec`` (int in [0, 10⁹)); positions, velocities and
    accelerations are the spline's values at the sample time, written with Python's
    shortest round-trip float repr, so they read back bit for bit. Joint names are
    double-quoted with JSON escapes (valid YAML for any string, quotes included);
    ``note``, if given, is the first line as a ``#`` comment.
    """
    if len(joint_names) != trajectory.dof:
        raise ValueError(f"trajectory {name!r} has {trajectory.dof} joints but "
                         f"{len(joint_names)} joint names were given")  # fmt: skip
    t, values = _samples(trajectory, period_s, 3, name)
    q, qd, qdd = (_flow(v) for v in values)
    sec, nanosec = np.divmod(np.rint(t * 1e9).astype(np.int64), 1_000_000_000)
    points = [
        f"- positions: {a}\n  velocities: {b}\n  accelerations: {c}\n  effort: []\n"
        f"  time_from_start:\n    sec: {s}\n    nanosec: {n}\n"
        for a, b, c, s, n in zip(q, qd, qdd, sec.tolist(), nanosec.tolist(), strict=True)
    ]
    names = ", ".join(json.dumps(joint) for joint in joint_names)
    header = (
        (f"# {note}\n" if note else "")
        + "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ''\n"
        f"joint_names: [{names}]\npoints:\n"
    )
    return header + "".join(points)


@dataclass(frozen=True)
class Export:
    """What :func:`export` did.

    Attributes
    ----------
    written : list of Path
        The files written.
    skipped : dict of str → str
        Trajectories left out (outside their limits, or not checked), with the reason.
    """

    written: list[Path]
    skipped: dict[str, str]


def export(
    folder: Path,
    fmt: str,
    period_s: float,
    names=None,
    out: Path | None = None,
    include_infeasible: bool = False,
) -> Export:
    """Export the trajectories of a study folder (see the module docstring).

    Raises
    ------
    ValueError
        One line naming the file, key, trajectory or value: a bad ``trajectories.json``
        (:func:`studies._trajectories.load_definitions`), an unsafe or unknown ``names``
        entry, a named trajectory outside its limits without ``include_infeasible``,
        nothing left to write, too many samples, or a sample that is not finite.
        Nothing is written then.
    """
    if fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {FORMATS}, got {fmt!r}")
    for name in names or ():
        check_trajectory_name(name, "--trajectory: ")
    trajectories, meta = load_definitions(folder)
    notes = {n: limit_note(r) for n, r in meta["limit_ratios"].items()}
    if names:
        unknown = sorted(set(names) - set(trajectories))
        if unknown:
            raise ValueError(
                f"no trajectory {unknown[0]!r} in {folder}; it has {', '.join(trajectories)}"
            )
        refused = [n for n in names if notes[n] and not include_infeasible]
        if refused:
            raise ValueError(f"trajectory {refused[0]!r} is not written: {notes[refused[0]]} "
                             "(--include-infeasible writes it, marked so)")  # fmt: skip
        trajectories = {n: trajectories[n] for n in names}
    skipped = {}
    if not include_infeasible:
        skipped = {n: notes[n] for n in trajectories if notes[n]}
        trajectories = {n: t for n, t in trajectories.items() if not notes[n]}
        if not trajectories:
            raise ValueError(f"{folder}: every trajectory is outside its limits or unchecked "
                             "(--include-infeasible writes them, marked so)")  # fmt: skip
    out = Path(out) if out is not None else Path(folder) / "export"

    texts: dict[Path, str] = {}  # everything sampled and checked before anything is written
    if fmt == "ros2":
        for name, trajectory in trajectories.items():
            texts[out / marked_name(name, notes[name], "yaml")] = joint_trajectory_yaml(
                trajectory, meta["joint_names"], period_s, name, notes[name]
            )
    elif fmt == "csv":
        for name, trajectory in trajectories.items():
            csv = sample_frame(trajectory, period_s, name).to_csv(index=False, float_format="%.17g")
            texts[out / marked_name(name, notes[name], "csv")] = noted(csv, notes[name])
    else:  # the feasible ones in trajectories.parquet, as without --include-infeasible
        frames = {name: sample_frame(t, period_s, name) for name, t in trajectories.items()}
        return Export(write_marked_parquet(frames, notes, out), skipped)
    for path, text in texts.items():
        write_atomic(path, text)
    return Export(list(texts), skipped)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.export", __doc__, solves=False)
    parser.add_argument("study", type=Path, help="a study output folder with trajectories.json")
    parser.add_argument("--format", choices=FORMATS, default="ros2", help="what to write")
    parser.add_argument("--period", type=positive_float, default=0.002, help="controller period, s")
    parser.add_argument(
        "--trajectory",
        action="append",
        metavar="NAME",
        help="trajectory to export (repeatable; default: all of the study within their limits)",
    )
    parser.add_argument("--out", type=output_dir, help="output folder (default: <study>/export)")
    parser.add_argument(
        "--include-infeasible",
        action="store_true",
        help="also write trajectories outside their limits, marked INFEASIBLE in name and header",
    )
    args = parser.parse_args(argv)
    try:
        done = export(args.study, args.format, args.period, args.trajectory, args.out,
                      args.include_infeasible)  # fmt: skip
    except (ValueError, OSError) as exc:
        parser.error(" ".join(str(exc).split()))
    for name, note in done.skipped.items():
        print(f"not written: {name}: {note} (--include-infeasible writes it)", file=sys.stderr)
    print(f"wrote {len(done.written)} {args.format} file(s) to {done.written[0].parent}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
