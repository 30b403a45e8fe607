"""The package's shape: layers that import only downward, no import cycles, nothing imports the
CLI, at most eight modules at the top, and a light `import mjxcpg`."""

from __future__ import annotations

import ast
import subprocess
import sys
from importlib import metadata
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "mjxcpg"


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in it: lazy imports count too)."""
    mods = {_module(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mjxcpg"):
                for a in node.names:  # `from pkg import sub` imports the submodule
                    sub = f"{node.module}.{a.name}"
                    deps.add(sub if sub in mods else node.module)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("mjxcpg")}
        graph[name] = {d for d in deps if d in mods and d != name}
    return graph


# The layers, bottom to top: the one place the order is written. A module may import its own
# layer and the layers below it. The top-level modules are layers of their own: `errors` and
# `validate` under everything, the `evaluator` above the backends it drives.
LAYERS = (
    ("mjxcpg.errors", "mjxcpg.validate"),
    ("mjxcpg.runtime",),
    ("mjxcpg.model",),
    ("mjxcpg.walk",),
    ("mjxcpg.media",),
    ("mjxcpg.backends",),
    ("mjxcpg.evaluator",),
    ("mjxcpg.algorithms",),
    ("mjxcpg.search",),
    ("mjxcpg.study",),
    ("mjxcpg.export",),
    ("mjxcpg.report",),
    ("mjxcpg.cli",),
)


def _floor(module: str) -> int | None:
    for i, names in enumerate(LAYERS):
        if any(module == n or module.startswith(n + ".") for n in names):
            return i
    return None


def test_every_module_belongs_to_a_layer():
    assert [m for m in _graph() if m != "mjxcpg" and _floor(m) is None] == []


def test_layers_import_only_their_own_layer_or_below():
    upward = []
    for m, deps in _graph().items():
        if m == "mjxcpg":  # the lazy public API names every layer on purpose
            continue
        for d in sorted(deps):
            if d == "mjxcpg":  # the package root: its __version__, which imports nothing
                continue
            if _floor(d) > _floor(m):
                upward.append(f"{m} -> {d}")
    assert upward == []


def test_at_most_eight_modules_at_the_top():
    top = sorted(p.name for p in PACKAGE.glob("*.py") if p.name != "__init__.py")
    assert len(top) <= 8, top


def test_every_layer_says_what_it_may_import():
    for names in LAYERS:
        for n in names:
            path = PACKAGE.parent / n.replace(".", "/")
            init = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
            doc = ast.get_docstring(ast.parse(init.read_text())) or ""
            if path.is_dir():
                assert "may import" in doc.lower(), (
                    f"{init}: the layer's docstring names what it may import"
                )
            else:
                assert doc, f"{init} has no docstring"


def test_no_module_imports_the_cli():
    assert [m for m, deps in _graph().items() if "mjxcpg.cli" in deps] == []


def test_the_import_graph_outside_the_algorithms_has_no_cycles():
    graph = {m: d for m, d in _graph().items() if not m.startswith("mjxcpg.algorithms")}
    graph.pop("mjxcpg", None)  # the lazy public API names everything on purpose
    done, path = set(), []

    def visit(m):
        assert m not in path, " -> ".join([*path[path.index(m) :], m])
        if m in done or m not in graph:
            return
        path.append(m)
        for d in sorted(graph[m]):
            visit(d)
        path.pop()
        done.add(m)

    for m in sorted(graph):
        visit(m)


def test_import_mjxcpg_is_light_and_has_a_version():
    code = (
        "import sys, mjxcpg; "
        "print(mjxcpg.__version__, 'jax' in sys.modules, 'mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == [metadata.version("mjxcpg"), "False", "False"]


# import name -> distribution name, where they differ
_DISTRIBUTION = {"PIL": "pillow"}


def test_every_package_imported_directly_is_declared():
    import re
    import tomllib

    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["project"]
    specs = project["dependencies"] + [
        d for ds in project["optional-dependencies"].values() for d in ds
    ]
    declared = {re.split(r"[\[<>=!~ ;]", s, maxsplit=1)[0].lower() for s in specs}
    imported = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported.add(node.module.split(".")[0])
    third_party = {m for m in imported if m not in sys.stdlib_module_names and m != "mjxcpg"}
    missing = sorted(m for m in third_party if _DISTRIBUTION.get(m, m).lower() not in declared)
    assert missing == []
