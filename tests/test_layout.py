"""The package's layers point one way: no module imports, directly or through
others, a module that imports it (imports inside functions included)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "seq2seq_pose"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (at any depth of its code)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")
                    parts = parts[: len(parts) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                # ``from . import geometry`` imports a module, not a name
                targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
            for target in targets:
                if target in modules and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _package_inits(graph):
    # A package's __init__ importing its own private modules, which import
    # siblings through relative imports, is no cycle of layers: leave out the
    # edges from a module to the __init__ of a package that contains it.
    return {
        name: {t for t in targets if not name.startswith(t + ".")}
        for name, targets in graph.items()
    }


def test_the_import_graph_has_no_cycle():
    assert cycles(_package_inits(import_graph())) == []


def test_the_graph_sees_imports_inside_functions():
    graph = import_graph()
    # persistence imports the networks' state switch inside save_model only
    assert "seq2seq_pose.nn._net" in graph["seq2seq_pose.persistence"]


# persistence reads the versions of torch and skorch for a model file's
# metadata, inside save_model: the networks themselves live under nn/.
TORCH_ALLOWED = {"persistence.py"}


def test_torch_is_imported_under_nn_only():
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] == "nn" or str(relative) in TORCH_ALLOWED:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            assert not any(n.split(".")[0] in ("torch", "skorch") for n in names), path


# The layers of docs/api.md, bottom first; the package's __init__ (the lazy
# front door) and the private helpers of the lazy loading are outside them.
LAYERS = (
    {"geometry", "_angles"},
    {
        "exceptions",
        "base",
        "recording",
        "_robot",
        "_structure",
        "_warnings",
        "_atomic",
        "_compat",
        "_plain",
        "_archive",
    },
    {"preprocessing", "odometry", "nn", "filters", "io", "datasets", "metrics"},
    {"scan_matching", "motion", "localization"},
    {
        "pipelines",
        "_model",
        "_relative",
        "_stream_rows",
        "_streaming",
        "persistence",
        "config",
    },
    {"_presets"},
    {"experiment", "report", "plotting", "cli", "ros"},
)
OUTSIDE = {"", "_lazy", "_version"}


def _layer(module: str) -> int | None:
    top = module.removeprefix("seq2seq_pose").lstrip(".").split(".")[0]
    if top in OUTSIDE:
        return None
    return next(i for i, names in enumerate(LAYERS) if top in names)


def test_every_module_has_a_layer():
    for module in import_graph():
        _layer(module)  # StopIteration names a module missing from LAYERS


def test_imports_point_down_the_layers():
    upward = [
        (module, target)
        for module, targets in _package_inits(import_graph()).items()
        for target in targets
        if _layer(module) is not None
        and _layer(target) is not None
        and _layer(target) > _layer(module)
    ]
    assert upward == []
