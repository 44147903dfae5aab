"""The package's layering: no import cycles, a core free of OMPL and viewers, a cheap root import.

The import graph is read from the source with `ast` (top-level and function-level imports of
every module), so the test needs no import of the package and names every offending edge.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from without_ompl import BLOCK_OMPL

PACKAGE = Path(__file__).resolve().parent.parent / "ft_ompl"
FORBIDDEN_IN_CORE = ("ompl", "meshcat", "matplotlib")
# Layers allowed to use OMPL or a viewer: the OMPL adapters, the viewers, the command line, and
# the modules that run OMPL planners or draw figures on behalf of a command.
NON_CORE_PACKAGES = ("ft_ompl.ompl_bridge", "ft_ompl.viz", "ft_ompl.cli")
NON_CORE_MODULES = {
    "ft_ompl.methods",  # runs the methods as OMPL planners
    "ft_ompl.verify",  # fault injection replans with OMPL's RRTConnect
    "ft_ompl.runtime_recovery",  # off the certificate it replans with OMPL's RRTConnect
    "ft_ompl.bench",  # times the OMPL planners
    "ft_ompl.recoverability.bench",  # compares the grid with the OMPL-run methods on the study protocol
    "ft_ompl.coldstart_bench",  # times plan and verify (OMPL) on a cold and a warm kernel cache
    "ft_ompl.continuum_bench",  # times the continuum mode against the sampled one through plan()
    "ft_ompl.baselines.pk_bench",  # times the pk baseline through plan(), in worker processes
    "ft_ompl.study.runners",  # plans every study scenario with the OMPL methods
    "ft_ompl.study.report",  # draws the report's figures (matplotlib)
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _targets(node: ast.Import | ast.ImportFrom, module: str) -> list[str]:
    """Dotted names a statement imports: for `from X import y`, X.y when that is a module."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = node.module or ""
    if node.level:  # relative import
        pkg = module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]
        for _ in range(node.level - 1):
            pkg = pkg.rpartition(".")[0]
        base = f"{pkg}.{base}" if base else pkg
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]


def _imports(module: str) -> dict[str, set[str]]:
    """{"top": names imported when the module is imported, "function": inside functions}.
    Imports under `if TYPE_CHECKING:` never run and are left out."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    out: dict[str, set[str]] = {"top": set(), "function": set()}

    def visit(node: ast.AST, where: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for sub in child.orelse:
                    visit(sub, where)
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                out[where].update(_targets(child, module))
            inner = "function" if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)) else where
            visit(child, inner)

    visit(tree, "top")
    return out


IMPORTS = {m: _imports(m) for m in MODULES}


def _internal(name: str) -> str | None:
    """The package module a dotted import name loads (None: not ours)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _with_parents(module: str) -> list[str]:
    """Importing a.b.c runs a/__init__, a/b/__init__ and then a.b.c."""
    parts = module.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts) + 1)]


def _top_closure(start: set[str]) -> set[str]:
    """Every package module that importing the modules `start` executes."""
    seen: set[str] = set()
    todo = [p for m in start for p in _with_parents(m)]
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        for name in IMPORTS[m]["top"]:
            target = _internal(name)
            if target is not None:
                todo += _with_parents(target)
    return seen


def _external_roots(module: str, where: str) -> set[str]:
    return {name.split(".")[0] for name in IMPORTS[module][where] if _internal(name) is None}


def _is_core(module: str) -> bool:
    return module not in NON_CORE_MODULES and not any(
        module == p or module.startswith(p + ".") for p in NON_CORE_PACKAGES)


def test_the_graph_sees_the_package():
    assert {"ft_ompl", "ft_ompl.methods", "ft_ompl.planfile", "ft_ompl.cli", "ft_ompl.study.store"} <= set(MODULES)
    assert "ft_ompl.scenario" in {_internal(n) for n in IMPORTS["ft_ompl.planfile"]["top"]}
    assert "ompl" in _external_roots("ft_ompl.study.runners", "function")  # function-level imports are seen


def test_no_import_cycle_at_top_level():
    """Explicit top-level imports between modules form no cycle (Tarjan's strongly connected
    components; the implicit import of a parent package is not an edge: Python has started it)."""
    graph = {m: sorted({t for n in IMPORTS[m]["top"] if (t := _internal(n)) is not None and t != m}) for m in MODULES}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            strongconnect(v)
    assert not cycles, f"import cycles: {cycles}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _is_core(m)))
def test_core_module_imports_no_ompl_nor_viewer(module):
    """A core module imports none of OMPL, meshcat or matplotlib, itself (at any level) or
    through what importing the modules it uses runs."""
    own = _external_roots(module, "top") | _external_roots(module, "function")
    used = {t for where in ("top", "function") for n in IMPORTS[module][where] if (t := _internal(n)) is not None}
    reached = {m: _external_roots(m, "top") for m in _top_closure(used | {module})}
    bad = sorted({x for x in own if x in FORBIDDEN_IN_CORE}
                 | {f"{x} (via {m})" for m, roots in reached.items() for x in roots if x in FORBIDDEN_IN_CORE})
    assert not bad, f"{module} reaches {', '.join(bad)}"


# Modules still a little over ~450 lines (issue 12): the workspace's candidate boundaries (its crossing paths need CandidateCurve moved first,
# or the split makes an import cycle). Nothing new may join them.
NOT_YET_SPLIT = {"ft_ompl.workspace.candidates"}


def test_no_module_is_long():
    lines = {m: len(p.read_text(encoding="utf-8").splitlines()) for m, p in MODULES.items()}
    long = {m: n for m, n in lines.items() if n > 460 and m not in NOT_YET_SPLIT}
    assert not long, f"modules above ~450 lines: {long}"


def _run(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)


def test_import_ft_ompl_is_cheap():
    out = _run("import sys, ft_ompl; print(sorted({m.split('.')[0] for m in sys.modules} & {'numba', 'ompl', 'meshcat', "
               "'matplotlib', 'pinocchio'}))")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_root_api_names():
    out = _run("import ft_ompl, ft_ompl.methods; from ft_ompl import load_scenario, plan, verify_plan, save_plan, "
               "load_plan, PlanStatus, PlanResult; print(ft_ompl.plan is ft_ompl.methods.plan, ft_ompl.PlanStatus.CERTIFIED.value, "
               "ft_ompl.__version__)")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "certified", "0.1.0"]


_WITHOUT_OMPL = BLOCK_OMPL + """import ft_ompl.planfile
from ft_ompl.viz.content import load_view

result = ft_ompl.planfile.load_plan(sys.argv[1])
rec = result.certificate.recover(0.4, 1) if result.certificate is not None else None
content = load_view(sys.argv[1], manifolds=False)
assert not [m for m in sys.modules if m == "ompl" or m.startswith("ompl.")]
print(result.method, result.status.value, None if rec is None else bool(rec.valid), content.failure is not None)
"""


def test_plan_files_are_read_without_ompl(viz_plans):
    """Reading a plan file, recovering along its certificate and building its view need no OMPL."""
    blocked = _run(_WITHOUT_OMPL.replace("import ft_ompl.planfile", "import ompl"), str(viz_plans["files"]["surface"]))
    assert blocked.returncode != 0 and "blocked by the test" in blocked.stderr  # the blocker works
    out = _run(_WITHOUT_OMPL, str(viz_plans["files"]["surface"]))
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["surface", "certified", "True", "True"]
    out = _run(_WITHOUT_OMPL, str(viz_plans["files"]["rrtconnect"]))
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["rrtconnect", "unprotected", "None", "False"]
