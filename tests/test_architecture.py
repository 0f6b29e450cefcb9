"""The import architecture of docs/architecture.md, checked from the source with ``ast``.

Every module of the four packages (and the benchmark scripts) is parsed; every
``import`` statement anywhere in it (module level, under ``if``/``try``, under
``if TYPE_CHECKING``, or inside a function) that names a project module is an
arrow. The rules:

(a) the arrows form no circle;
(b) packages import only packages below them: kinematics < planning < optim < studies
    (benchmarks and tests sit on top; no package imports them);
(c) inside kinematics/ every module imports only modules of a lower layer
    (:data:`KINEMATICS_LAYERS`; a new module must be placed there);
(d) no module of the four packages imports a project module inside a function (a lazy
    import is how a circle hides), except the entries of :data:`LAZY_ALLOWED`, each
    with its reason. Function-level imports of optional third-party packages
    (matplotlib, casadi, tqdm, ...) are fine. The benchmark scripts are exempt from
    (d) only: they sit above every package and nothing imports them (rule b), so a
    function-level import there cannot close a circle (they use it to start fast).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("kinematics", "planning", "optim", "studies")  # bottom to top
SCRIPTS = ("benchmarks",)  # above every package; nothing imports them

#: kinematics/ from the ground up; a module may import only modules of lower layers.
KINEMATICS_LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "_validation", "tomlfile"),  # checks, exceptions, typed TOML access
    ("_tape", "_root_finding"),  # straight-line code recording; bracketed root finders
    ("dh", "limits"),  # data: a DH table, joint limits
    ("chain",),  # the one kinematic model and its FK / Jacobian
    ("dynamics",),  # inertial data and mechanical drive terms, RNEA
    ("drives", "ik", "energy"),  # electrical drive data; closed-form IK; energy of a trajectory
    ("opw", "numerical_ik", "energy_models"),  # IK on a chain; energy models
    ("robot",),  # Robot: chain + limits + dynamics + drives, IK dispatch
    ("jacobian_rates",),  # algorithms over a Robot's public API (J̇, J̈ along a motion)
    ("robot_toml", "urdf"),  # readers and writers of robot files
    ("loading",),  # load_robot, builtin_robots: the one entry point
    ("",),  # kinematics/__init__.py: the public names
)

#: (importing module, imported module) -> why a function-level import is needed.
LAZY_ALLOWED: dict[tuple[str, str], str] = {}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _project_modules() -> dict[str, Path]:
    modules = {}
    for top in PACKAGES + SCRIPTS:
        for path in sorted((ROOT / top).rglob("*.py")):
            modules[_module_name(path)] = path
    return modules


MODULES = _project_modules()


class _Imports(ast.NodeVisitor):
    """Collect (target module, line, inside a function) for every import statement."""

    def __init__(self, module: str, is_package: bool):
        self.module, self.is_package = module, is_package
        self.found: list[tuple[str, int, bool]] = []
        self._depth = 0

    def _function(self, node):
        self._depth += 1
        self.generic_visit(node)
        self._depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _function

    def _add(self, target: str, node) -> None:
        # the longest project module the dotted name starts with
        parts = target.split(".")
        for k in range(len(parts), 0, -1):
            name = ".".join(parts[:k])
            if name in MODULES:
                if name != self.module:
                    self.found.append((name, node.lineno, self._depth > 0))
                return

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self._add(alias.name, node)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.module.split(".")
            if not self.is_package:
                base = base[:-1]
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        for alias in node.names:  # `from pkg import submodule` is an arrow to the submodule
            full = f"{target}.{alias.name}"
            self._add(full if full in MODULES else target, node)


def _imports() -> dict[str, list[tuple[str, int, bool]]]:
    out = {}
    for module, path in MODULES.items():
        visitor = _Imports(module, path.name == "__init__.py")
        visitor.visit(ast.parse(path.read_text(encoding="utf-8"), str(path)))
        out[module] = visitor.found
    return out


IMPORTS = _imports()


def _edges() -> dict[str, set[str]]:
    return {m: {t for t, _, _ in found} for m, found in IMPORTS.items()}


def _find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One circle of ``edges`` as [m0, m1, ..., m0], or None (iterative DFS)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for start in sorted(edges):
        if state.get(start):
            continue
        stack = [(start, iter(sorted(edges[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(child) == 1:
                return [*path[path.index(child) :], child]
            elif not state.get(child):
                state[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(edges.get(child, ())))))
    return None


def _top(module: str) -> str:
    return module.split(".")[0]


def test_the_checker_sees_the_project():
    """Guards the test itself: it must parse the real packages and find real arrows."""
    assert {"kinematics.robot", "optim.problem", "studies.tasks", "planning"} <= set(MODULES)
    assert "kinematics.chain" in _edges()["kinematics.robot"]
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set()}) is None
    lazy = _Imports("kinematics.robot", is_package=False)
    lazy.visit(ast.parse("import numpy\nfrom . import chain\ndef f():\n    from .urdf import x\n"))
    assert lazy.found == [("kinematics.chain", 2, False), ("kinematics.urdf", 4, True)]


def test_no_import_circle():
    cycle = _find_cycle(_edges())
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_packages_import_only_downwards():
    rank = {name: i for i, name in enumerate(PACKAGES + SCRIPTS)}
    bad = [
        f"{m}:{line} imports {t}"
        for m, found in IMPORTS.items()
        for t, line, _ in found
        if rank[_top(t)] > rank[_top(m)] or (_top(t) in SCRIPTS and _top(m) != _top(t))
    ]
    assert not bad, "imports upwards: " + "; ".join(bad)


def test_kinematics_layers():
    layer = {}
    for i, names in enumerate(KINEMATICS_LAYERS):
        for name in names:
            layer["kinematics" + (f".{name}" if name else "")] = i
    ours = [m for m in MODULES if _top(m) == "kinematics" and not m.startswith("kinematics.robots")]
    unplaced = sorted(set(ours) - set(layer))
    assert not unplaced, f"modules missing from KINEMATICS_LAYERS: {unplaced}"
    bad = [
        f"{m}:{line} (layer {layer[m]}) imports {t} (layer {layer[t]})"
        for m in ours
        for t, line, _ in IMPORTS[m]
        if _top(t) == "kinematics" and layer[t] >= layer[m]
    ]
    assert not bad, "kinematics imports not strictly downwards: " + "; ".join(bad)


@pytest.mark.parametrize("top", PACKAGES)
def test_no_lazy_import_of_a_project_module(top):
    bad = [
        f"{m}:{line} imports {t} inside a function"
        for m, found in IMPORTS.items()
        if _top(m) == top
        for t, line, lazy in found
        if lazy and (m, t) not in LAZY_ALLOWED
    ]
    assert not bad, "; ".join(bad)
