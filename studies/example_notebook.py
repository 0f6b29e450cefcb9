# %% [markdown]
# # Time–energy optimal trajectories: a notebook tour
#
# Cells in `# %%` form (VS Code, Jupyter via jupytext, Spyder). Run as a script with
# `python -m studies.example_notebook [--out DIR] [--points N]`; figures go to
# `results/example/`. As a script it parses its options first, so `--help` only prints them.

# %%
import os
import sys
from pathlib import Path

if __name__ == "__main__":  # run as a script (not in a notebook, not through runpy)
    from studies._cli import front_points, make_parser, output_dir

    _parser = make_parser("python -m studies.example_notebook", "The notebook tour as a script.")
    _parser.add_argument("--out", type=output_dir, default=Path("results/example"),
                         help="folder for the figures")  # fmt: skip
    _parser.add_argument("--points", type=front_points, default=11, help="front points")
    _args = _parser.parse_args(sys.argv[1:])
    os.environ["EXAMPLE_OUT"], os.environ["EXAMPLE_POINTS"] = str(_args.out), str(_args.points)

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import optim
from studies.tasks import load_task

out = Path(os.environ.get("EXAMPLE_OUT", "results/example"))
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## A task and its problem (built once)

# %%
task = load_task("pick_and_place_fast")  # the Cartesian cycle with 2x limits
problem = task.problem()  # optim.TimeEnergyProblem with the task's limits and boundary
print(f"{task.name}: {task.n_segments} segments, build {problem.build_time_s:.2f} s")

# %% [markdown]
# ## One point: w = 0.5

# %%
solution = problem.solve(0.5)
print(
    f"{solution.status}: T = {solution.total_time_s:.3f} s, "
    f"E = {solution.energy_N2m2s:.4g} (N·m)²·s, worst limit ratio "
    f"{solution.worst_limit_ratio:.6f}, {solution.iterations} iterations"
)

# %%
t = np.arange(0.0, solution.total_time_s, 0.002)
qd = solution.trajectory.evaluate(t, 1)
fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
for j in range(qd.shape[1]):
    ax.plot(t, qd[:, j] / task.limits.velocity[j], label=f"J{j + 1}")
ax.axhline(1.0, color="k", ls="--", lw=0.8)
ax.axhline(-1.0, color="k", ls="--", lw=0.8)
ax.set(xlabel="t [s]", ylabel="q̇ / v_max", title="w = 0.5: joint velocity / limit")
ax.legend(ncol=6, fontsize=8)
fig.savefig(out / "one_point_velocity.png", dpi=100)

# %% [markdown]
# ## A front (ε-constraint spaces the points evenly in T) and its knee

# %%
front = optim.pareto_front(problem, points=int(os.environ.get("EXAMPLE_POINTS", "11")),
                           method="epsilon")  # fmt: skip
knee = optim.knee_point(front)
print(front[["max_time_s", "total_time_s", "energy_N2m2s", "status", "on_front"]])
print(f"knee: T = {knee['total_time_s']:.3f} s, E = {knee['energy_N2m2s']:.4g}")

# %%
fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
ok = front[front["on_front"]]
ax.plot(ok["total_time_s"], ok["energy_N2m2s"], "o-", label="front")
ax.plot(knee["total_time_s"], knee["energy_N2m2s"], "r*", ms=14, label="knee")
ax.set(xlabel="T [s]", ylabel="E [(N·m)²·s]", title=task.name)
ax.legend()
fig.savefig(out / "front.png", dpi=100)
