"""Every snippet of docs/integrations.md runs, where its library is installed.

A snippet is the ``python`` code block after a ``<!-- snippet: NAME; needs: MODULES -->``
line. Each runs in a fresh interpreter from the repository root (this checkout's
roadenv), with its datasets in a temporary folder; one whose modules are not installed
is skipped (CI's ``[dev]`` install has TorchRL and MO-Gymnasium).
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ._markdown import ROOT

PAGE = ROOT / "docs" / "integrations.md"
_SNIPPET = re.compile(
    r"^<!-- snippet: (?P<name>[\w-]+); needs: (?P<needs>[\w .-]+) -->\n```python\n(?P<code>.*?)^```",
    re.M | re.S,
)


def _snippets() -> list[tuple[str, list[str], str]]:
    text = PAGE.read_text(encoding="utf-8")
    return [(m["name"], m["needs"].split(), m["code"]) for m in _SNIPPET.finditer(text)]


def test_the_page_has_its_snippets() -> None:
    names = [name for name, _, _ in _snippets()]
    assert names == ["torchrl", "tianshou", "skrl", "sbx", "minari", "mo"]
    assert PAGE.read_text(encoding="utf-8").count("```python") == len(names)


@pytest.mark.parametrize(("name", "needs", "code"), _snippets(), ids=[s[0] for s in _snippets()])
def test_snippet_runs(name: str, needs: list[str], code: str, tmp_path: Path) -> None:
    missing = [m for m in needs if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"{name}: {', '.join(missing)} not installed (see docs/integrations.md)")
    script = tmp_path / f"{name}_snippet.py"
    script.write_text(code, encoding="utf-8")
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        "MINARI_DATASETS_PATH": str(tmp_path / "minari"),
        "MPLBACKEND": "Agg",
    }
    done = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
