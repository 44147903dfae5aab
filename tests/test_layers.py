"""The package's layering (docs/design.md §17): no import cycle at any depth, a core free of OMPL
and viewers, a root that holds the API, a cheap root import.

The import graph is read from the source with `ast` (top-level and function-level imports of
every module), so the test needs no import of the package and names every offending edge.
"""

from __future__ import annotations

import ast
import fnmatch
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from without_ompl import BLOCK_OMPL

PACKAGE = Path(__file__).resolve().parent.parent / "ft_ompl"
FORBIDDEN_IN_CORE = ("ompl", "meshcat", "matplotlib")
# Layers allowed to use OMPL or a viewer (at any import depth): the OMPL adapters, the viewers,
# the command line, the benchmarks, and the modules that run OMPL planners or draw figures on
# behalf of a command. Everything else is the computational core (docs/design.md §17).
NON_CORE_PACKAGES = ("ft_ompl.ompl_bridge", "ft_ompl.viz", "ft_ompl.cli", "ft_ompl.bench")
NON_CORE_MODULES = {
    "ft_ompl.methods.run",  # runs the methods as OMPL planners
    "ft_ompl.protection.best_effort",  # plans smaller joint sets, samples coverage with RRTConnect replans
    "ft_ompl.methods.lazy.planner",  # lazy recoverability replans every recovery with OMPL
    "ft_ompl.verification.verify",  # fault injection replans with OMPL's RRTConnect
    "ft_ompl.verification.dynamic",  # locks at speed: run-time recoveries seeded through OMPL
    "ft_ompl.runtime.recovery",  # off the certificate it replans with OMPL's RRTConnect
    "ft_ompl.study",  # the study package exports its runners
    "ft_ompl.study.runners",  # plans every study scenario with the OMPL methods
    "ft_ompl.study.report",  # draws the report's figures (matplotlib)
}
# Every method's OMPL planner is an adapter too (its record names it by a "module:function"
# reference, resolved when run, so the registry itself stays in the core).
NON_CORE_PATTERNS = ("ft_ompl.methods.*.ompl",)


def _module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


class ImportGraph:
    """The imports of every module of a package, read with `ast`: {"top": names imported when
    the module is imported, "function": inside functions, "types": under `if TYPE_CHECKING:`,
    for annotations only (they never run, so no depth below includes them unless asked)}."""

    def __init__(self, package: Path) -> None:
        self.package = package
        self.modules = {_module_name(p, package): p for p in sorted(package.rglob("*.py"))}
        self.imports = {m: self._imports(m) for m in self.modules}

    def _targets(self, node: ast.Import | ast.ImportFrom, module: str) -> list[str]:
        """Dotted names a statement imports: for `from X import y`, X.y when that is a module."""
        if isinstance(node, ast.Import):
            return [a.name for a in node.names]
        base = node.module or ""
        if node.level:  # relative import
            pkg = module if self.modules[module].name == "__init__.py" else module.rpartition(".")[0]
            for _ in range(node.level - 1):
                pkg = pkg.rpartition(".")[0]
            base = f"{pkg}.{base}" if base else pkg
        return [f"{base}.{a.name}" if f"{base}.{a.name}" in self.modules else base for a in node.names]

    def _imports(self, module: str) -> dict[str, set[str]]:
        tree = ast.parse(self.modules[module].read_text(encoding="utf-8"))
        out: dict[str, set[str]] = {"top": set(), "function": set(), "types": set()}

        def visit(node: ast.AST, where: str) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and _is_type_checking(child):
                    visit(ast.Module(body=child.body, type_ignores=[]), "types")
                    visit(ast.Module(body=child.orelse, type_ignores=[]), where)
                    continue
                if isinstance(child, (ast.Import, ast.ImportFrom)):
                    out[where].update(self._targets(child, module))
                inner = "function" if where != "types" and isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                                              ast.Lambda)) else where
                visit(child, inner)

        visit(tree, "top")
        return out

    def internal(self, name: str) -> str | None:
        """The package module a dotted import name loads (None: not ours)."""
        while name and name not in self.modules:
            name = name.rpartition(".")[0]
        return name or None

    def edges(self, module: str, where: tuple[str, ...] = ("top", "function")) -> set[str]:
        return {t for w in where for n in self.imports[module][w] if (t := self.internal(n)) is not None and t != module}

    def cycles(self, where: tuple[str, ...] = ("top", "function")) -> list[list[str]]:
        """Strongly connected groups of more than one module, following the explicit imports at
        the given depths; the implicit import of a parent package is not an edge (Python has
        started it before the module that imports it back)."""
        return _strongly_connected({m: sorted(self.edges(m, where)) for m in self.modules})

    def folder(self, module: str) -> str:
        """The layer a module belongs to: its folder under the package (`ft_ompl.methods.lazy.ompl`
        -> `methods`), or the module itself when it sits at the package's root."""
        parts = module.split(".")
        return parts[1] if len(parts) > 1 and (self.package / parts[1]).is_dir() else module

    def folder_cycles(self, where: tuple[str, ...] = ("top", "function", "types")) -> list[list[str]]:
        """Strongly connected groups of more than one folder (type-only imports included: a
        folder that names another's types depends on it as much)."""
        graph: dict[str, set[str]] = {}
        for m in self.modules:
            graph.setdefault(self.folder(m), set()).update(
                f for t in self.edges(m, where) if (f := self.folder(t)) != self.folder(m))
        return _strongly_connected({f: sorted(ts) for f, ts in graph.items()})


def _strongly_connected(graph: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of more than one node, each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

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
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            strongconnect(v)
    return found


GRAPH = ImportGraph(PACKAGE)
MODULES, IMPORTS, _internal = GRAPH.modules, GRAPH.imports, GRAPH.internal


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
    return (module not in NON_CORE_MODULES
            and not any(module == p or module.startswith(p + ".") for p in NON_CORE_PACKAGES)
            and not any(fnmatch.fnmatchcase(module, p) for p in NON_CORE_PATTERNS))


def test_the_graph_sees_the_package():
    assert {"ft_ompl", "ft_ompl.methods.run", "ft_ompl.planfile.format", "ft_ompl.cli", "ft_ompl.study.store"} <= set(MODULES)
    assert "ft_ompl.scenario.definition" in {_internal(n) for n in IMPORTS["ft_ompl.planfile.format"]["top"]}
    assert "ompl" in _external_roots("ft_ompl.study.runners", "function")  # function-level imports are seen


def test_no_import_cycle_at_any_depth():
    """No module imports one that imports it back, whether the imports run when a module is
    imported or inside a function (a function-level import only delays the cycle)."""
    assert not GRAPH.cycles(), f"import cycles: {GRAPH.cycles()}"


def test_no_cycle_between_folders():
    """Each folder is one layer (docs/design.md §17): no folder imports, through any chain and
    counting imports for annotations only, a folder that imports it back."""
    assert not GRAPH.folder_cycles(), f"folder cycles: {GRAPH.folder_cycles()}"


def test_the_folder_check_sees_type_only_imports(tmp_path):
    """The check itself: two folders tied by a module-level import one way and an import for
    annotations only the other way are a cycle of folders, though no cycle of modules."""
    pkg = tmp_path / "pkg"
    for folder in ("low", "high"):
        (pkg / folder).mkdir(parents=True)
        (pkg / folder / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "high" / "a.py").write_text("from pkg.low.b import g\n")
    (pkg / "low" / "b.py").write_text("def g():\n    return 1\n")
    assert ImportGraph(pkg).folder_cycles() == []
    (pkg / "low" / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.high.a import g\n")
    assert ImportGraph(pkg).cycles() == []
    assert ImportGraph(pkg).folder_cycles() == [["high", "low"]]


def test_the_cycle_check_sees_function_level_imports(tmp_path):
    """The check itself: a cycle closed by an import inside a function is found, and only then."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import g\n\ndef f():\n    return g()\n")
    (pkg / "b.py").write_text("def g():\n    return 1\n")
    assert ImportGraph(pkg).cycles() == []
    (pkg / "b.py").write_text("def g():\n    from pkg import a  # closes the cycle\n    return a\n")
    assert ImportGraph(pkg).cycles() == [["pkg.a", "pkg.b"]]
    assert ImportGraph(pkg).cycles(where=("top",)) == []


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _is_core(m)))
def test_core_module_imports_no_ompl_nor_viewer(module):
    """A core module imports none of OMPL, meshcat or matplotlib, itself (at any level) or
    through the modules it uses (at any level: their function-level imports too)."""
    own = _external_roots(module, "top") | _external_roots(module, "function")
    reached: set[str] = set()
    todo = list(GRAPH.edges(module))
    while todo:
        m = todo.pop()
        if m not in reached:
            reached.add(m)
            todo += GRAPH.edges(m)
    bad = sorted({x for x in own if x in FORBIDDEN_IN_CORE}
                 | {f"{x} (via {m})" for m in reached for x in _external_roots(m, "top") | _external_roots(m, "function")
                    if x in FORBIDDEN_IN_CORE})
    assert not bad, f"{module} reaches {', '.join(bad)}"


def test_every_method_record_names_code_that_exists():
    """A record's references to the layers above the core (its OMPL planner, its figure)
    resolve, and point into those layers; its CLI summary speaks for every status."""
    from ft_ompl.methods.registry import METHODS
    from ft_ompl.plans.method import resolve

    for record in METHODS.values():
        for ref in filter(None, (record.planner, record.figure)):
            assert callable(resolve(ref)), ref
            assert not _is_core(ref.partition(":")[0]), f"{record.name}: {ref} is core: import it instead of naming it"
        assert record.codec.statuses and "unreachable" in record.codec.statuses


def test_every_module_says_what_it_is():
    """One concept per module: each module opens with a docstring that names it."""
    missing = sorted(m for m, p in MODULES.items() if not ast.get_docstring(ast.parse(p.read_text(encoding="utf-8"))))
    assert not missing, f"modules without a docstring: {missing}"


def test_the_root_holds_the_api_and_little_else():
    root = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert root == ["__init__.py", "angles.py"], root


def _run(code: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)


def test_import_ft_ompl_is_cheap():
    out = _run("import sys, ft_ompl; print(sorted({m.split('.')[0] for m in sys.modules} & {'numba', 'ompl', 'meshcat', "
               "'matplotlib', 'pinocchio'}))")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_root_api_names():
    out = _run("import ft_ompl, ft_ompl.methods.run; from ft_ompl import load_scenario, plan, verify_plan, save_plan, "
               "load_plan, PlanStatus, PlanResult; print(ft_ompl.plan is ft_ompl.methods.run.plan, ft_ompl.PlanStatus.CERTIFIED.value, "
               "ft_ompl.__version__)")
    assert out.returncode == 0, out.stderr
    version = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    assert out.stdout.split() == ["True", "certified", version]


_WITHOUT_OMPL = BLOCK_OMPL + """import ft_ompl.planfile.format
from ft_ompl.viz.content import load_view

result = ft_ompl.planfile.format.load_plan(sys.argv[1])
rec = result.certificate.recover(0.4, 1) if result.certificate is not None else None
content = load_view(sys.argv[1], manifolds=False)
assert not [m for m in sys.modules if m == "ompl" or m.startswith("ompl.")]
print(result.method, result.status.value, None if rec is None else bool(rec.valid), content.failure is not None)
"""


def test_plan_files_are_read_without_ompl(viz_plans):
    """Reading a plan file, recovering along its certificate and building its view need no OMPL."""
    blocked = _run(_WITHOUT_OMPL.replace("import ft_ompl.planfile.format", "import ompl"), str(viz_plans["files"]["surface"]))
    assert blocked.returncode != 0 and "blocked by the test" in blocked.stderr  # the blocker works
    out = _run(_WITHOUT_OMPL, str(viz_plans["files"]["surface"]))
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["surface", "certified", "True", "True"]
    out = _run(_WITHOUT_OMPL, str(viz_plans["files"]["rrtconnect"]))
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["rrtconnect", "unprotected", "None", "False"]
