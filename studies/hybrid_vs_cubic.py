"""5-3-5 hybrid spline vs classical cubic B-spline (the seed paper's Figs. 7-9).

Joints 1-3 of the GSK RB08A3 move through seven waypoints; joints 4-6 are held at the
"ready" wrist pose. Both trajectories use the SAME waypoints and segment durations:

* classical: one interpolating cubic B-spline with zero end velocities
  (:class:`planning.CubicBSpline`) -- its acceleration jumps at start and stop;
* hybrid: quintic – cubic B-spline – quintic (:class:`planning.HybridSpline535`),
  rest-to-rest (zero velocity and acceleration at both ends), default C³ join rule; the
  Bessel finite-difference join rule is shown as a third row for comparison.

Waypoints (deg; our choice -- the paper prints none), read from the task file
``studies/tasks/paper_joints123.toml``, which the optimiser studies use too::

    J1:   0   20   45   60   40   15  -10
    J2: -90  -80  -70  -75  -85  -95  -90
    J3:   0   15   25   10  -10  -25   -5

Durations (s): 1.0, 0.8, 0.8, 0.8, 0.8, 1.0 (T = 5.2 s), chosen so the hybrid stays within
the RB08A3 velocity/acceleration limits (ratios are printed).

**The comparison is at equal time**: every trajectory has the same waypoints and the same
segment durations, hence the same T, under the same (nominal) limits. It is not a
comparison of two feasible trajectories: the classical cubic starts and stops with a step
in acceleration (from 0 at rest), an unbounded jerk, so it violates every jerk limit
(``feasible`` False, ``end_acceleration_step`` True, ``max_jerk_ratio`` inf; its
``peak_jerk_*`` are its pieces' own, between the steps), whatever its durations.
``feasible`` covers position, velocity, acceleration, jerk (exact, joints 1-3; 4-6 are
held) and torque (every 2 ms, all joints). The table's
``energy_vs_cubic_pct`` is each trajectory's ∫Στ² against the cubic's at that same T
(positive: it costs more).

Run: ``python -m studies.hybrid_vs_cubic [--out DIR]`` (default ``results/hybrid_vs_cubic``).
Writes ``joint1.png`` … ``joint3.png`` (angle, velocity, acceleration, jerk) and
``table.csv``; prints the table.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import kinematics
import planning
from studies._cli import make_parser, output_dir
from studies._common import sample_times
from studies._figures import plot_robot
from studies.tasks import load_task

TASK = "paper_joints123"  # waypoints: studies/tasks/paper_joints123.toml
DURATIONS_S = np.array([1.0, 0.8, 0.8, 0.8, 0.8, 1.0])
SAMPLE_PERIOD_S = 2e-3


def waypoints_rad() -> np.ndarray:
    """(7, 6) joint waypoints in rad from the ``paper_joints123`` task file.

    Joints 1–3 move, joints 4–6 stay at the ready wrist pose; the file says why.
    """
    return load_task(TASK).waypoints_rad


def build_trajectories() -> dict[str, planning.PiecewisePolynomial]:
    q = waypoints_rad()
    return {
        "hybrid 5-3-5 (C3 joins)": planning.HybridSpline535(q, DURATIONS_S),
        "hybrid 5-3-5 (Bessel joins)": planning.HybridSpline535(
            q, DURATIONS_S, join_velocities="bessel"
        ),
        "cubic B-spline": planning.CubicBSpline(q, DURATIONS_S),
    }


def table(trajectories, robot) -> pd.DataFrame:
    rows = []
    lim = robot.limits
    for name, traj in trajectories.items():
        ends = traj.evaluate([0.0, traj.duration], 2)[:, :3]
        ext = traj.extrema()
        row = {"trajectory": name, "duration_s": traj.duration}
        for j in range(3):
            row[f"acc_start_j{j + 1}_deg_s2"] = np.degrees(abs(ends[0, j]))
            row[f"acc_stop_j{j + 1}_deg_s2"] = np.degrees(abs(ends[1, j]))
        for j in range(3):
            row[f"peak_acc_j{j + 1}_deg_s2"] = np.degrees(ext.acceleration_rad_s2[j])
        for j in range(3):
            row[f"peak_jerk_j{j + 1}_deg_s3"] = np.degrees(ext.jerk_rad_s3[j])
        low, high = traj.value_range(0)
        middle, half = lim.position.mean(axis=1), np.diff(lim.position, axis=1).ravel() / 2
        row["max_position_ratio"] = float(np.max(np.maximum(high - middle, middle - low) / half))
        row["max_vel_ratio"] = float(np.max(ext.velocity_rad_s[:3] / lim.velocity[:3]))
        row["max_acc_ratio"] = float(np.max(ext.acceleration_rad_s2[:3] / lim.acceleration[:3]))
        step = bool(np.any(np.abs(ends) > 1e-9))  # an acceleration step at a rest end
        # the step is an unbounded jerk: peak_jerk_* are the pieces' own, between the ends
        row["max_jerk_ratio"] = (np.inf if step else
                                 float(np.max(ext.jerk_rad_s3[:3] / lim.jerk[:3])))  # fmt: skip
        t = np.append(np.arange(0.0, traj.duration, 2e-3), traj.duration)  # the 2 ms period
        tau = robot.rne(*(traj.evaluate(t, k) for k in range(3)))
        row["max_torque_ratio"] = float(np.max(np.abs(tau) / lim.torque))
        row["torque_squared_N2m2s"] = kinematics.energy_metrics(traj, robot).torque_squared_N2m2s
        row["end_acceleration_step"] = step
        ratios = ("max_position_ratio", "max_vel_ratio", "max_acc_ratio", "max_jerk_ratio",
                  "max_torque_ratio")  # fmt: skip
        row["feasible"] = max(row[r] for r in ratios) <= 1.0 + 1e-9
        rows.append(row)
    df = pd.DataFrame(rows).set_index("trajectory")
    cubic = df.loc["cubic B-spline", "torque_squared_N2m2s"]
    df["energy_vs_cubic_pct"] = 100.0 * (df["torque_squared_N2m2s"] / cubic - 1.0)
    return df


def plot(trajectories, out: Path) -> list[Path]:
    labels = ["angle [deg]", "velocity [deg/s]", "acceleration [deg/s²]", "jerk [deg/s³]"]
    styles = {
        "hybrid 5-3-5 (C3 joins)": dict(color="C0", lw=1.8),
        "hybrid 5-3-5 (Bessel joins)": dict(color="C2", lw=1.0, ls=":"),
        "cubic B-spline": dict(color="C3", lw=1.2, ls="--"),
    }
    paths = []
    first = next(iter(trajectories.values()))
    t = np.append(np.arange(0.0, first.duration, SAMPLE_PERIOD_S), first.duration)
    values = {n: [tr.evaluate(t, r) for r in range(4)] for n, tr in trajectories.items()}
    for j in range(3):
        fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
        for r, ax in enumerate(axes):
            for name in trajectories:
                ax.plot(t, np.degrees(values[name][r][:, j]), label=name, **styles[name])
            for tb in first.breakpoints:
                ax.axvline(tb, color="0.85", lw=0.6, zorder=0)
            ax.set_ylabel(labels[r])
            ax.grid(alpha=0.3)
        axes[0].plot(first.breakpoints, np.degrees(waypoints_rad()[:, j]), "ko", ms=4)
        axes[0].set_title(f"RB08A3 joint {j + 1}: 5-3-5 hybrid vs classical cubic B-spline\n"
                          f"equal time T = {first.duration:.2f} s; the cubic is infeasible "
                          "(acceleration step at both rest ends)", fontsize=9)  # fmt: skip
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        path = out / f"joint{j + 1}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = make_parser("python -m studies.hybrid_vs_cubic", __doc__)
    parser.add_argument(
        "--out", type=output_dir, default=Path("results/hybrid_vs_cubic"), help="output folder"
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    robot = kinematics.load_robot("rb08a3")
    trajectories = build_trajectories()
    df = table(trajectories, robot)
    df.to_csv(args.out / "table.csv")
    paths = plot(trajectories, args.out)
    hybrid = trajectories["hybrid 5-3-5 (C3 joins)"]
    t = sample_times(hybrid.duration)
    paths.append(args.out / "robot.png")
    plot_robot(
        robot, t, hybrid.evaluate(t, 0), "RB08A3 along the hybrid 5-3-5 (C3 joins)", paths[-1]
    )
    with pd.option_context("display.width", 200, "display.max_columns", 40):
        print(df.round(3).T.to_string())
    e = df["energy_vs_cubic_pct"]["hybrid 5-3-5 (C3 joins)"]
    print(
        f"comparison at equal time (T = {hybrid.duration:.3f} s for all, same waypoints and "
        "durations, nominal RB08A3 limits): the hybrid 5-3-5 "
        + (f"costs {e:.2f} % more" if e > 0 else f"saves {-e:.2f} %")
        + " ∫Στ² than the cubic B-spline, which is infeasible: its acceleration steps from 0"
        " (rest) to acc_start at t = 0 and from acc_stop to 0 at T (an unbounded jerk"
        " impulse, not in peak_jerk); the hybrid starts and stops with zero acceleration."
    )
    print("wrote", ", ".join(str(p) for p in [*paths, args.out / "table.csv"]))
    return df


if __name__ == "__main__":
    main()
