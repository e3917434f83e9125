"""The package's import graph: no cycle between modules or between subpackages, entry points on top."""

import ast
from pathlib import Path

import astg_rl

ROOT = Path(astg_rl.__file__).resolve().parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_imports(path: Path) -> set[str]:
    """astg_rl modules imported by ``path`` at run time (module level or inside functions), leaving out
    ``if TYPE_CHECKING:`` blocks, which only annotate."""
    tree = ast.parse(path.read_text())
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped |= {id(n) for n in ast.walk(node)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("astg_rl"):
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("astg_rl")}
    return found


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        targets = set()
        for imported in _runtime_imports(path):
            while imported not in modules and "." in imported:  # `from astg_rl.x import y` where y is a name
                imported = imported.rsplit(".", 1)[0]
            if imported != name:
                targets.add(imported)
        graph[name] = targets
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def _subpackage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and (ROOT / parts[1]).is_dir()) else parts[-1]


def test_no_import_cycle_between_modules():
    graph = {m: {t for t in ts if not (m.startswith(t + ".") or t == "astg_rl")} for m, ts in _graph().items()}
    # a package's __init__ re-exports its modules: drop the edges from a module up to its own package
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_no_import_cycle_between_subpackages():
    graph: dict[str, set[str]] = {}
    for module, targets in _graph().items():
        if module == "astg_rl":
            continue  # the top-level __init__ re-exports the env
        src = _subpackage(module)
        graph.setdefault(src, set()).update(_subpackage(t) for t in targets if t != "astg_rl" and _subpackage(t) != src)
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_only_the_entry_points_import_the_cli_and_libraries_never_import_upward():
    layers = {"config": 0, "io": 0, "lazy": 0, "tdutils": 0, "run_files": 0, "checkpoint": 1, "envs": 2, "models": 3, "policies": 3,
              "eval": 4, "learning": 5, "cli": 6, "bench": 6, "deploy": 0}  # deploy: numpy and onnxruntime alone
    for module, targets in _graph().items():
        if module == "astg_rl":
            continue
        src = _subpackage(module)
        for target in targets:
            if target == "astg_rl":
                continue
            dst = _subpackage(target)
            assert layers[dst] <= layers[src], f"{module} imports {target}: {src} sits below {dst}"


def test_the_detector_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_every_config_key_has_a_one_line_comment():
    """BenchMARL's rule for shipped YAMLs: a reader learns what each key does where it is set (a
    section header, ``key:`` with nothing after it, needs none)."""
    import re

    from astg_rl.config import CONFIG_DIR

    valued = re.compile(r"^\s*(- |[\w./]+:\s*\S)")  # a key with a value, or a list entry
    bare = [f"{path.relative_to(CONFIG_DIR)}:{number}: {line.strip()}"
            for path in sorted(CONFIG_DIR.rglob("*.yaml"))
            for number, line in enumerate(path.read_text().splitlines(), 1)
            if valued.match(line) and "#" not in line]
    assert not bare, bare
