"""The README is a user's guide that tells the truth about the project it ships with.

Its dependency list agrees with pyproject.toml, its task table with studies/tasks/, its
test command with .ci/run; every study command it shows names real options; it holds no
development log; the files it points to exist. The commands new to the guide run as
pasted (slow tests).
"""

from __future__ import annotations

import importlib
import re
import shlex
import shutil
import sys
from pathlib import Path

import pytest

from studies.tasks import builtin_tasks, load_task

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
BASH = re.findall(r"^```bash\n(.*?)^```", README, re.S | re.M)


def _name(requirement: str) -> str:
    """``"dask[distributed]>=2024.1"`` → ``"dask"``."""
    return re.split(r"[\s\[<>=;!~]", requirement.strip(), maxsplit=1)[0].lower()


def _readme_dependencies() -> dict[str, set[str]]:
    section = README.split("<!-- dependencies:", 1)[1].split("\n## ", 1)[0]
    groups = {}
    for bullet in re.findall(r"^- \*\*(.+?)\*\*: (.*?)(?=^- |\Z)", section, re.S | re.M):
        title, text = bullet
        key = "runtime" if title == "Runtime" else title.strip("`").split("`")[0]
        text = re.sub(r"\([^)]*\)", "", " ".join(text.split())).split(". ")[0]
        names = {w.strip(" .").lower() for w in text.split(",")}
        groups[key] = {n for n in names if n and not n.startswith("the ")}
    return groups


def test_readme_dependencies_are_pyproject_s():
    readme = _readme_dependencies()
    project = {"runtime": {_name(r) for r in PYPROJECT["project"]["dependencies"]}}
    for extra, requirements in PYPROJECT["project"]["optional-dependencies"].items():
        project[extra] = {_name(r) for r in requirements if not r.startswith("time-energy")}
    assert readme == project


def test_readme_task_table_is_studies_tasks():
    section = README.split("<!-- tasks-table:", 1)[1].split("\n\n", 1)[0]
    rows = [line.split("|")[1:-1] for line in section.splitlines()[3:]]
    table = {r[0].strip().strip("`"): [c.strip() for c in r[1:4]] for r in rows}
    assert sorted(table) == builtin_tasks()
    for name, (robot, waypoints, limits) in table.items():
        task = load_task(name)
        source = tomllib.loads(Path(task.source).read_text(encoding="utf-8"))
        assert robot == f"`{source['robot']}`", name
        assert int(waypoints) == task.waypoints_rad.shape[0], name
        assert limits == f"×{task.limit_scale:g}", name
        assert task.torque_limits  # "Every task has torque limits on."


def test_readme_is_a_guide_not_a_log():
    assert len(README.splitlines()) <= 450
    assert not re.search(r"\bissue \d+|\bstop \d+\b", README, re.I)
    assert not re.search(r"`[0-9a-f]{7,40}`", README)  # commit hashes


def test_readme_test_command_is_the_one_ci_runs():
    command = (
        'python3 -m venv .venv && . .venv/bin/activate && pip install -q -e ".[dev]" '
        "&& python -m pytest -q -n auto"
    )
    assert f"```bash\n{command}\n```" in README
    assert command in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def test_files_the_readme_points_to_exist():
    for path in set(re.findall(r"\b((?:docs|examples|studies/tasks|tests)/[\w./-]+\.\w+)", README)):
        if "*" not in path:
            assert (ROOT / path).is_file(), path


def _study_commands() -> list[list[str]]:
    commands = []
    for block in BASH:
        for line in block.splitlines():
            for part in line.split("&&"):
                words = shlex.split(part)
                if words[:3] in (["python", "-m", w] for w in words[2:3]) and words[2].startswith(
                    "studies."
                ):
                    commands.append(words[2:])
    return commands


def test_every_study_command_in_the_readme_uses_real_options(capsys):
    commands = _study_commands()
    assert len(commands) >= 4
    for module, *args in commands:
        main = importlib.import_module(module).main
        with pytest.raises(SystemExit) as stop:
            main(["--help"])
        assert stop.value.code == 0
        help_text = capsys.readouterr().out
        for option in (a for a in args if a.startswith("--")):
            assert option in help_text, f"{module}: {option}"


@pytest.mark.slow  # a small study and an export, as pasted (15 s of CPU, 2-core machine)
def test_the_guide_s_robot_and_export_commands_run_as_pasted(
    tmp_path, monkeypatch, capsys, small_pareto_study
):
    from studies import export, pareto

    monkeypatch.chdir(tmp_path)
    # compiled, as the command runs by default: the study took 15.1 s of CPU against
    # 22.9 s uncompiled (cache warm; a cold one adds about 1.3 s for the arm, conftest.py)
    commands = {words[0]: words[1:] for words in _study_commands()}
    robot = next(c for m, *c in _study_commands() if m == "studies.pareto" and "--robot" in c)
    assert pareto.main(robot) == 0
    said = capsys.readouterr().out
    assert "note: task pick_and_place_fast was written for rb08a3; running it on" in said
    summary = (tmp_path / "results/pareto/pick_and_place_fast@irb2400/summary.md").read_text()
    assert "limits ×2 (the limit_scale of a task written for rb08a3)" in summary
    # the export reads a main-job folder: put a small one (paper_joints123, 3 points, the
    # one conftest.py shares with tests/test_studies_smoke.py) where the command expects it
    folder = "results/pareto/pick_and_place"
    shutil.copytree(small_pareto_study, tmp_path / folder)
    assert export.main(commands["studies.export"]) == 0
    assert (tmp_path / folder / "export" / "knee.yaml").is_file()
