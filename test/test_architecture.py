"""The package's architecture as tests: no import circles (module-level or inside functions), the
layers import downhill only, and the ROS-free core imports no rclpy."""
import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "hydraulic_ros"
# layers, lowest first: a module may import from its own layer or any lower one
LAYERS = (
    ("exceptions", "jsonio", "arguments"),
    ("model", "recording", "topics"),
    ("control",),
    ("sim",),
    ("identify", "diagnose", "drivers"),
    ("nodes",),
    ("cli",),
)
CORE = ("model", "control", "sim", "identify", "diagnose", "recording")


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, name: str) -> set:
    """Every hydraulic_ros module ``path`` imports, at module level or inside a function."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("hydraulic_ros")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("hydraulic_ros"):
                continue
            for a in node.names:  # `from . import units`: the submodule, not its package
                out.add(f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod)
    return out


MODULES = {_module_name(p) for p in PKG.rglob("*.py")}


def _graph() -> dict:
    files = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        graph[name] = {m for m in _imports(path, name) if m in files and m != name}
    return graph


def _cycles(graph: dict) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_circles():
    cycles = _cycles(_graph())
    assert not cycles, "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


def _layer(name: str) -> int:
    top = name.split(".")[1] if name.count(".") else ""
    for i, layer in enumerate(LAYERS):
        if top in layer:
            return i
    return -1


def test_layers_import_downhill():
    bad = []
    for name, deps in _graph().items():
        mine = _layer(name)
        for d in deps:
            if mine >= 0 and _layer(d) > mine:
                bad.append(f"{name} -> {d}")
    assert not bad, "imports up the layers: " + ", ".join(sorted(bad))


@pytest.mark.parametrize("layer", CORE)
def test_core_imports_no_rclpy(layer):
    for path in (PKG / layer).rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.split(".")[0] in ("rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs") for n in names), path


def test_the_checker_finds_a_circle():
    """The circle finder itself: a two-module circle and a three-module one are found, a chain is not."""
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
