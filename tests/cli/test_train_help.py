"""``python train.py --help`` imports no heavy library (torch, SB3, Ray, numba, scipy):
the parser needs only the preset names and the algorithms."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

HEAVY = ("torch", "stable_baselines3", "sb3_contrib", "ray", "numba", "scipy", "agents")

CODE = textwrap.dedent(
    f"""
    import runpy, sys
    sys.argv = ["train.py", "--help"]
    try:
        runpy.run_path("train.py", run_name="__main__")
    except SystemExit as exc:
        assert exc.code == 0, exc.code
    print("heavy:" + ",".join(m for m in {HEAVY!r} if m in sys.modules))
    """
)


def test_train_py_help_imports_no_heavy_library() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", CODE], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "--preset" in proc.stdout and "ppo-default" in proc.stdout
    assert lines[-1] == "heavy:"


def test_the_training_package_imports_its_names_when_used() -> None:
    import roadenv.training as training
    from roadenv.training.presets import PRESETS

    assert training.PRESETS is PRESETS
    assert "train" in dir(training) and "make_train_config" in training.__all__
    try:
        training.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("an unknown name must raise AttributeError")
