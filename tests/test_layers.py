"""The package's shape, read from the source with ``ast`` (nothing is imported).

- Layers: a module imports only from layers to its left (and its own package):
  errors, _atomic, _budget -> runtime -> spaces -> formats -> model -> play -> motion ->
  outputs | inputs | synthetic (siblings: none imports another) -> cli.
- No import circle between modules (imports inside functions and under TYPE_CHECKING count:
  they are dependencies all the same).
- No module over 900 lines; package ``__init__`` modules only re-export.
- No compatibility module: a module that moves takes its importers with it (issue 29).
- Scripts (fuzz/, benchmarks/, examples/) never import from tests/.

docs/architecture.md explains the layers; a new package gets its rank in :data:`LAYERS`.
"""
from __future__ import annotations

import ast
from pathlib import Path
from typing import Dict, List, Optional, Set, Tuple

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "meteor_anim"

#: top-level name -> rank; a module may import only lower ranks (or its own top-level name)
LAYERS: Dict[str, int] = {
    "errors": 0, "_lazy": 0, "_atomic": 1, "_budget": 1, "runtime": 2, "spaces": 3, "formats": 4, "model": 5,
    "play": 6, "motion": 7, "outputs": 8, "inputs": 8, "synthetic": 8, "blender": 9, "cli": 10,
    "__init__": 11, "__main__": 11,   # the package's face: may use anything
}
MAX_LINES = 900
#: modules allowed over MAX_LINES for now (each with the issue that splits it)
TOO_LONG_FOR_NOW: Set[str] = set()
#: known circles, each owned by an open issue (a new circle fails the test)
CIRCLES_FOR_NOW: Set[str] = set()
#: package roots that still hold code (each with the issue that thins it)
THICK_INITS_FOR_NOW: Set[str] = set()


def _modules() -> Dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _imports(name: str, path: Path) -> List[Tuple[str, int, List[str]]]:
    """(imported module, line, names taken from it) for every import statement in the file."""
    tree = ast.parse(path.read_text("utf-8"), str(path))
    package = name if _is_package(name) else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((mod, node.lineno, [a.name for a in node.names]))
    return out


def _targets(mod: str, names: List[str]) -> List[str]:
    """The project modules an import reaches: ``from pkg import sub`` reaches ``pkg.sub``."""
    if not (mod == "meteor_anim" or mod.startswith("meteor_anim.")):
        return []
    subs = [f"{mod}.{n}" for n in names if f"{mod}.{n}" in MODULES]
    rest = [n for n in names if f"{mod}.{n}" not in MODULES]
    return subs + ([mod] if rest or not names else [])


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _graph() -> Dict[str, Dict[str, int]]:
    """module -> {imported project module: first line}."""
    g: Dict[str, Dict[str, int]] = {}
    for name, path in MODULES.items():
        edges: Dict[str, int] = {}
        for mod, line, names in _imports(name, path):
            if mod == "meteor_anim" and names == ["__version__"]:
                continue   # the version string, not the package's re-exports
            for t in _targets(mod, names):
                if t != name:
                    edges.setdefault(t, line)
        g[name] = edges
    return g


GRAPH = _graph()


def test_top_level_names_are_the_layers():
    tops = {_top(m) for m in MODULES}
    assert tops <= set(LAYERS), f"top-level names outside the layer table: {sorted(tops - set(LAYERS))}"


def test_imports_follow_the_layers():
    bad = []
    for name, edges in GRAPH.items():
        mine = _top(name)
        for target, line in edges.items():
            theirs = _top(target)
            if theirs == mine:
                continue
            if LAYERS[theirs] >= LAYERS[mine]:
                how = "a sibling" if LAYERS[theirs] == LAYERS[mine] else "a later layer"
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{line}: {mine} imports {target} ({how})")
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


def test_no_import_circles():
    state: Dict[str, int] = {}
    stack: List[str] = []
    cycles: List[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in GRAPH.get(m, {}):
            if state.get(t) == 1:
                cycles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)
    new = [c for c in cycles if c not in CIRCLES_FOR_NOW]
    assert not new, "import circles:\n" + "\n".join(new)


def test_no_module_is_too_long():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text("utf-8").splitlines())) > MAX_LINES}
    assert set(long) <= TOO_LONG_FOR_NOW, f"modules over {MAX_LINES} lines: {long}"


def _only_re_exports(path: Path) -> Optional[int]:
    """The line of the first statement of a package root that is not a re-export, or None."""
    for node in ast.parse(path.read_text("utf-8")).body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            continue
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if all(getattr(t, "id", "") in ("__all__", "__version__", "_LAZY") for t in targets):
                continue
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            continue   # a lazy re-export (through a _LAZY table), where measured to matter
        return node.lineno
    return None


@pytest.mark.parametrize("name", sorted(m for m in MODULES if _is_package(m)))
def test_package_roots_only_re_export(name):
    line = _only_re_exports(MODULES[name])
    if name in THICK_INITS_FOR_NOW:
        pytest.xfail(f"{name} still holds code (issue 8 moves it out)")
    assert line is None, f"{MODULES[name].relative_to(ROOT)}:{line}: a package root only re-exports"


def test_scripts_do_not_import_tests():
    bad = []
    for folder in ("fuzz", "benchmarks", "examples"):
        for p in sorted((ROOT / folder).rglob("*.py")):
            for mod, line, _ in _imports(folder + "." + p.stem, p):
                if mod == "tests" or mod.startswith("tests."):
                    bad.append(f"{p.relative_to(ROOT)}:{line}: imports {mod}")
    assert not bad, "\n".join(bad)


def test_no_compatibility_modules():
    """The moved modules' old paths are gone (issue 29), and nothing imports them."""
    import importlib.util
    for old in ("meteor_anim.formats.errors", "meteor_anim.formats._atomic", "meteor_anim.runtime.character",
                "meteor_anim.cli.commands"):
        assert old not in MODULES and importlib.util.find_spec(old) is None, f"{old} is back"


def test_jobs_gathers_the_six_job_modules():
    """``runtime.jobs`` is the jobs' one import point (not a shim: it is their public face)."""
    import importlib

    from meteor_anim.runtime import jobs
    for job in ("sample", "locate", "blend", "local_to_model", "sample_to_model", "skin"):
        assert getattr(jobs, job) is getattr(importlib.import_module(f"meteor_anim.runtime.{job}"), job)
