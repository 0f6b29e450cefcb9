"""Paper Fig. 6: 12-point path, blended corners vs stopping at every corner.

A 12-point polyline chosen inside the RB08A3 workspace (base frame, mm, below), period
2 ms, a_max = 500 mm/s², J_max = 2000 mm/s³ (paper), v_max = 150 mm/s and requested
blend radius 25 mm (our choice; radii shrink automatically on short segments). Tool
orientation fixed as in the TOML 'ready' configuration (pointing down). Both plans are
converted to joints through the closed-form IK on one branch.

Run: ``python -m studies.cartesian_blend [--out DIR]`` (default ``results/cartesian_blend``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

import planning
from studies._cli import make_parser, output_dir
from studies._figures import plot_robot
from studies.cartesian_line import (
    A_MAX,
    J_MAX,
    MM,
    PERIOD_S,
    TOOL_NOTE,
    joint_samples,
    load_rb08a3,
    out_dir,
    samples_frame,
)

V_MAX = 150 * MM
RADIUS = 25 * MM
POINTS_MM = np.array(
    [
        [800, -250, 1000],
        [1000, -250, 1000],
        [1000, -150, 1050],
        [800, -150, 1050],
        [800, -50, 1000],
        [1000, -50, 1000],
        [960, 60, 1050],
        [800, 50, 1050],
        [820, 130, 1000],
        [1000, 150, 1000],
        [1000, 250, 900],
        [980, 262, 900],
    ],
    dtype=float,
)


def _plot(blended, stop, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for path, label, style in ((stop, "stop at every corner", "--"), (blended, "blended", "-")):
        t = np.arange(0.0, path.duration, PERIOD_S)
        ax.plot(*(path.position(t) / MM).T, style, label=label)
    ax.scatter(*POINTS_MM.T, color="k", s=10)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.legend()
    ax2 = fig.add_subplot(1, 2, 2)
    for path, label in ((stop, "stop at every corner"), (blended, "blended")):
        t = np.arange(0.0, path.duration, PERIOD_S)
        ax2.plot(t, path.sample(t).speed_m_s / MM, label=f"{label} ({path.duration:.2f} s)")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("path speed (mm/s)")
    ax2.legend()
    fig.suptitle(
        f"The paper's arc blend (radius {RADIUS / MM:g} mm, corner deviation up to "
        f"{np.max(blended.corner_deviation_m) / MM:.1f} mm) against stop-and-go\ntool limits "
        f"{V_MAX / MM:g} mm/s, {A_MAX / MM:g} mm/s², {J_MAX / MM:g} mm/s³; path length "
        f"{blended.length_m / MM:.1f} mm blended, {stop.length_m / MM:.1f} mm through the corners",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(out / "blend.png", dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    parser = make_parser("python -m studies.cartesian_blend", __doc__)
    parser.add_argument(
        "--out", type=output_dir, default=Path("results/cartesian_blend"), help="output folder"
    )
    args = parser.parse_args(argv)
    out = out_dir(args.out, "cartesian_blend")
    robot, R = load_rb08a3()
    P = POINTS_MM * MM
    blended = planning.blended_path(P, RADIUS, V_MAX, A_MAX, J_MAX)
    stop = planning.stop_and_go_path(P, V_MAX, A_MAX, J_MAX)
    frames = []
    for name, path in (("blended", blended), ("stop_and_go", stop)):
        jt = joint_samples(path, robot, R)
        df = samples_frame(path, jt)
        df.insert(0, "plan", name)
        frames.append(df)
        if name == "blended":
            jt_b = jt
        else:
            jt_s = jt
    pd.concat(frames).to_csv(out / "samples.csv", index=False)
    corners = pd.DataFrame(
        {
            "corner": np.arange(1, P.shape[0] - 1),
            "radius_mm": blended.corner_radii_m / MM,
            "deviation_mm": blended.corner_deviation_m / MM,
            "speed_mm_s": blended.corner_speeds_m_s / MM,
        }
    )
    corners.to_csv(out / "corners.csv", index=False)
    _plot(blended, stop, out)
    plot_robot(robot, jt_b.time_s, jt_b.q_rad, f"{robot.name}: blended 12-point path",
               out / "robot.png")  # fmt: skip
    sb = blended.sample(jt_b.time_s)
    print("12-point path: blended corners vs stop at every corner (paper Fig. 6), GSK RB08A3")
    print(
        f"  v_max = {V_MAX / MM:.0f} mm/s (chosen), a_max = 500 mm/s^2, J_max = 2000 mm/s^3, "
        f"requested radius {RADIUS / MM:.0f} mm, period {PERIOD_S * 1e3:.0f} ms; {TOOL_NOTE}"
    )
    print(
        f"  stop-and-go total time {stop.duration:.3f} s, blended {blended.duration:.3f} s, "
        f"ratio blended/stop = {blended.duration / stop.duration:.3f}"
    )
    print(f"  max corner deviation {blended.max_corner_deviation_m / MM:.3f} mm; per corner:")
    print(corners.round(3).to_string(index=False))
    print(
        f"  blended: max speed {sb.speed_m_s.max() / MM:.2f} mm/s, max |a| "
        f"{sb.acc_magnitude_m_s2.max() / MM:.2f} mm/s^2, max jerk (away from line-arc "
        f"junctions) {sb.jerk_m_s3.max() / MM:.1f} mm/s^3"
    )
    print(
        f"  joints: blended branch {jt_b.branch}, max speed {100 * jt_b.max_speed_ratio:.1f} % "
        f"of limit; stop-and-go branch {jt_s.branch}, {100 * jt_s.max_speed_ratio:.1f} %"
    )
    print(f"  wrote {out / 'blend.png'}, {out / 'robot.png'}, {out / 'samples.csv'}, "
          f"{out / 'corners.csv'}")  # fmt: skip


if __name__ == "__main__":
    main()
