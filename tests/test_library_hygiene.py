"""Importing the library changes no process-wide state: backend, warning filters, umask."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SCRIPT = r"""
import importlib, json, pkgutil, sys, warnings
import matplotlib

# Record who installs a process-wide warning filter or picks a backend: third-party
# libraries may (ray, torch do on import); the project's own modules must not.
calls = []


def spy(name, original):
    def wrapper(*args, **kwargs):
        # The caller's frame alone (inspect.stack() would read the source of every frame).
        calls.append((name, sys._getframe(1).f_globals.get("__name__", "?")))
        return original(*args, **kwargs)

    return wrapper


warnings.filterwarnings = spy("warnings.filterwarnings", warnings.filterwarnings)
warnings.simplefilter = spy("warnings.simplefilter", warnings.simplefilter)
matplotlib.use = spy("matplotlib.use", matplotlib.use)


def umask():
    with open("/proc/self/status") as fh:
        return next(line.split()[1] for line in fh if line.startswith("Umask:"))


before = {"backend": matplotlib.rcParams._get_backend_or_none(), "umask": umask()}
import roadenv, agents

names = []
for pkg in (roadenv, agents):
    for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
        importlib.import_module(info.name)
        names.append(info.name)
after = {"backend": matplotlib.rcParams._get_backend_or_none(), "umask": umask()}
ours = [c for c in calls if c[1].split(".")[0] in ("roadenv", "agents")]
print(json.dumps({"before": before, "after": after, "modules": len(names), "ours": ours}))
"""


@pytest.mark.integration
def test_importing_every_module_sets_no_process_wide_state() -> None:
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300, check=True
    )
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    assert doc["modules"] > 40
    assert doc["ours"] == []  # no warning filter or backend set by a module of ours
    assert doc["after"] == doc["before"]


def test_atomic_write_leaves_the_umask_alone(tmp_path) -> None:
    import os

    from roadenv._io import atomic_write_text

    old = os.umask(0o027)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        assert os.umask(0o027) == 0o027  # unchanged by the write
        assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)


def test_re_raised_exceptions_keep_their_cause() -> None:
    """No ``raise ... from None`` in the library: a wrapped error keeps its cause."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    offenders = []
    for path in sorted([*root.glob("roadenv/**/*.py"), *root.glob("agents/**/*.py")]):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Raise)
                and isinstance(node.cause, ast.Constant)
                and node.cause.value is None
            ):
                offenders.append(f"{path.relative_to(root)}:{node.lineno}")
    assert not offenders, offenders
