"""Every ``python -m studies.<name>``: complete --help that runs nothing, one-line errors."""

from __future__ import annotations

import importlib
import importlib.util
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STUDIES = [
    "pareto",
    "sweep",
    "compare_nsga2",
    "hybrid_vs_cubic",
    "kinematics_demo",
    "cartesian_line",
    "cartesian_arc",
    "cartesian_blend",
    "cartesian",
    "export",
    "energy_models",
]


def _option_blocks(help_text: str) -> dict[str, str]:
    """Option name → its help text (all lines up to the next option)."""
    body = help_text.split("options:", 1)[1]
    blocks: dict[str, str] = {}
    current = None
    for line in body.splitlines():
        match = re.match(r"^  (-{1,2}[\w-]+)", line)
        if match:
            current = match.group(1)
            blocks[current] = line
        elif current is not None:
            blocks[current] += " " + line.strip()
    return blocks


@pytest.mark.parametrize("name", STUDIES)
def test_help_names_the_module_and_every_default(name, capsys):
    module = importlib.import_module(f"studies.{name}")
    with pytest.raises(SystemExit) as exit_info:
        module.main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: python -m studies.{name} ")
    blocks = _option_blocks(text)
    assert len(blocks) >= 2, text
    for option, block in blocks.items():
        if option in ("-h", "--help"):
            continue
        parser_help = block.split(None, 1)[1] if " " in block.strip() else ""
        assert parser_help.strip(), f"{name} {option} has no help text"
        action_required = "required" in block or option in ("--task", "--tasks")
        assert "default" in block or action_required, f"{name} {option}: no default shown"


def test_example_notebook_help_runs_nothing(tmp_path):
    """``--help`` of the notebook script prints the options and writes no figure."""
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "studies.example_notebook", "--help", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: python -m studies.example_notebook")
    assert "(default: 11)" in done.stdout
    assert list(tmp_path.iterdir()) == []
    assert time.perf_counter() - start < 30


def _error(main, argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err.strip().splitlines()[-1]


@pytest.mark.parametrize("name", ["pareto", "sweep", "compare_nsga2", "energy_models"])
def test_missing_and_unknown_task_are_argparse_errors(name, capsys, tmp_path):
    main = importlib.import_module(f"studies.{name}").main
    flag = "--tasks" if name == "sweep" else "--task"
    line = _error(main, [], capsys)
    assert f"the following arguments are required: {flag}" in line
    line = _error(main, [flag, "no_such_task"], capsys)
    assert line.startswith(f"python -m studies.{name}: error: argument {flag}")
    assert "'no_such_task'" in line and "pick_and_place" in line  # names the shipped tasks
    bad = tmp_path / "bad.toml"
    bad.write_text('robot = "rb08a3"\ndescription = "x"\ntorqe_limits = true\n')
    line = _error(main, [flag, str(bad)], capsys)
    assert "torqe_limits" in line and "bad.toml" in line


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda t: t.replace('robot = "rb08a3"\n', 'robot = "rb08a3"\nlimit_scale = 1e300\n'),
         "limit_scale"),
        (lambda t: t.replace('robot = "rb08a3"\n', 'robot = "rb08a3"\nlimit_scale = 1e-300\n'),
         "limit_scale"),
        (lambda t: t.replace("start_velocity = 0.0", "start_velocity = 1e9"),
         "boundary.start_velocity"),
    ],
)  # fmt: skip
def test_unusable_limits_in_a_task_file_are_argparse_errors(edit, key, capsys, tmp_path):
    """A scale that overflows the timing, a boundary beyond the limits: exit 2 naming the
    file and the key, not a traceback from the spline or the optimiser (exit 1)."""
    from studies import pareto

    bad = tmp_path / "bad.toml"
    bad.write_text(edit((ROOT / "studies/tasks/pick_and_place.toml").read_text()))
    line = _error(pareto.main, ["--task", str(bad), "--points", "2", "--no-figures",
                                "--out", str(tmp_path / "out")], capsys)  # fmt: skip
    assert f"{bad}: key '{key}'" in line


@pytest.mark.parametrize("name", ["pareto", "sweep", "compare_nsga2", "energy_models"])
def test_points_below_two_and_out_a_file_are_argparse_errors(name, capsys, tmp_path):
    main = importlib.import_module(f"studies.{name}").main
    flag = "--tasks" if name == "sweep" else "--task"
    line = _error(main, [flag, "paper_joints123", "--points", "1"], capsys)
    assert "argument --points: must be an integer >= 2 and <= 10000, got 1" in line
    line = _error(main, [flag, "paper_joints123", "--points", "1000000000"], capsys)
    assert "argument --points: must be an integer >= 2 and <= 10000, got 1000000000" in line
    line = _error(main, [flag, "paper_joints123", "--points", "many"], capsys)
    assert "argument --points: must be an integer, got 'many'" in line
    a_file = tmp_path / "front.csv"
    a_file.write_text("x\n")
    line = _error(main, [flag, "paper_joints123", "--out", str(a_file)], capsys)
    assert "argument --out" in line and "exists and is not a folder" in line
    # a folder below a file cannot be made: refused before any solve, not after it
    line = _error(main, [flag, "paper_joints123", "--out", str(a_file / "sub")], capsys)
    assert "argument --out" in line and f"cannot be made: {str(a_file)!r} is a file" in line


@pytest.mark.parametrize("out", ["", "  "])
@pytest.mark.parametrize("name", ["pareto", "sweep", "export"])
def test_an_empty_out_is_an_argparse_error(name, out, capsys, tmp_path, monkeypatch):
    # Path("") is ".": --out '' wrote the study's files into the current folder
    monkeypatch.chdir(tmp_path)
    main = importlib.import_module(f"studies.{name}").main
    argv = {"pareto": ["--task", "paper_joints123"], "sweep": ["--tasks", "paper_joints123"],
            "export": [str(tmp_path)]}[name]  # fmt: skip
    line = _error(main, [*argv, "--out", out], capsys)  # not the current folder
    assert line.endswith(f"argument --out: must name a folder, got {out!r}"), line
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("workers", ["0", "-3", "101", "100000"])
def test_sweep_workers_must_be_positive_and_at_most_100(workers, capsys):
    from studies import sweep

    line = _error(sweep.main, ["--tasks", "paper_joints123", "--workers", workers], capsys)
    assert f"argument --workers: must be an integer >= 1 and <= 100, got {workers}" in line


def test_unreachable_scheduler_fails_fast_with_one_line(capsys, tmp_path):
    pytest.importorskip("dask.distributed")
    from studies import sweep

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    start = time.perf_counter()
    argv = ["--tasks", "paper_joints123", "--scheduler", address, "--connect-timeout", "1",
            "--out", str(tmp_path)]  # fmt: skip
    line = _error(sweep.main, argv, capsys)
    assert time.perf_counter() - start < 5
    assert f"argument --scheduler: cannot connect to '{address}' within 1 s" in line
    assert not any(tmp_path.iterdir())  # nothing written before the connection


def test_export_errors(capsys, tmp_path):
    from studies import export

    line = _error(export.main, [str(tmp_path)], capsys)
    assert "no trajectories.json" in line
    line = _error(export.main, [str(tmp_path), "--period", "0"], capsys)
    assert "argument --period: must be finite and > 0, got 0" in line


BENCHMARKS = sorted(p.name for p in (ROOT / "benchmarks").glob("bench_*.py"))


@pytest.mark.parametrize("name", BENCHMARKS)
def test_benchmark_help_runs_nothing_and_shows_defaults(name, capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))  # as when run as a script
    spec = importlib.util.spec_from_file_location(f"_bench_{name[:-3]}", ROOT / "benchmarks" / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    start = time.perf_counter()
    with pytest.raises(SystemExit) as exit_info:
        module.main(["--help"])
    assert exit_info.value.code == 0 and time.perf_counter() - start < 1
    text = capsys.readouterr().out
    assert text.startswith(f"usage: python benchmarks/{name}")
    for option, block in _option_blocks(text).items():
        if option not in ("-h", "--help"):
            assert "(default: " in block, f"{name} {option}: no default shown"


def test_pareto_energy_needs_drives_for_electrical_models(capsys):
    from studies import pareto

    line = _error(pareto.main, ["--task", "kr16_2_pick_and_place", "--energy", "copper_loss"],
                  capsys)  # fmt: skip
    assert "needs drive data" in line and "[drives]" in line
    line = _error(pareto.main, ["--task", "pick_and_place", "--energy", "joules"], capsys)
    assert "argument --energy: invalid choice: 'joules'" in line
