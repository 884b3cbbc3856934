"""The road layer depends on nothing above it: imports flow one way, from road up.

``roadenv.road`` may import the standard library, numpy, scipy, the shared helpers
``roadenv._validation`` / ``roadenv._io`` and its own modules, never the vehicle, the
env, the agents or the evaluation. Inside the package the module imports form no cycle.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import roadenv.road

ROAD_DIR = Path(roadenv.road.__file__).parent
ALLOWED_ROADENV = ("roadenv._validation", "roadenv._io")
ALLOWED_THIRD_PARTY = (
    "numpy",
    "scipy",
    "numba",
    "pyopencrg",
)  # numba: the lookup kernels; pyopencrg: the optional .crg reader


def _imports(path: Path) -> list[tuple[int, str, tuple[str, ...]]]:
    """(line, module, names) of every import in a file, function-level ones included."""
    out: list[tuple[int, str, tuple[str, ...]]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name, ()) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path.name}:{node.lineno}: relative import"
            out.append((node.lineno, str(node.module), tuple(a.name for a in node.names)))
    return out


def _allowed(module: str) -> bool:
    root = module.split(".")[0]
    if root == "roadenv":
        return module.startswith("roadenv.road") or module in ALLOWED_ROADENV
    return root in ALLOWED_THIRD_PARTY or root in sys.stdlib_module_names


def test_road_imports_only_helpers_numpy_scipy() -> None:
    files = sorted(ROAD_DIR.glob("*.py"))
    assert len(files) >= 8
    bad = [
        f"{p.name}:{line}: {module}"
        for p in files
        for line, module, _ in _imports(p)
        if not _allowed(module)
    ]
    assert not bad, "roadenv.road imports outside its layer:\n" + "\n".join(bad)


def test_road_modules_import_no_cycle() -> None:
    modules = {p.stem for p in ROAD_DIR.glob("*.py") if p.stem != "__init__"}
    graph: dict[str, set[str]] = {}
    for m in modules:
        deps = set()
        for _, module, names in _imports(ROAD_DIR / f"{m}.py"):
            if module == "roadenv.road":  # from roadenv.road import <submodule>
                deps.update(n for n in names if n in modules)
            elif module.removeprefix("roadenv.road.") in modules:
                deps.add(module.removeprefix("roadenv.road."))
        graph[m] = deps
    done: set[str] = set()

    def visit(m: str, path: tuple[str, ...]) -> None:
        assert m not in path, "import cycle: " + " -> ".join((*path, m))
        if m in done:
            return
        for dep in sorted(graph[m]):
            visit(dep, (*path, m))
        done.add(m)

    for m in sorted(modules):
        visit(m, ())
    # the synthesis is the bottom of the road layer: it builds arrays, not containers
    assert graph["synthesis"] <= {"coherence", "iso8608"}


def test_importing_road_loads_no_upper_layer() -> None:
    code = (
        "import sys, roadenv.road\n"
        "up = sorted(m for m in sys.modules if m.split('.')[:2] in "
        "[['roadenv', p] for p in ('vehicle', 'envs', 'evaluation', 'training', 'cli', "
        "'comfort', 'plots')] or m.split('.')[0] == 'agents')\n"
        "print(','.join(up))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROAD_DIR.parent.parent,
    )
    assert done.stdout.strip() == ""
