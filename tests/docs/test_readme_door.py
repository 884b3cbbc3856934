"""The README is a front door: short, its two commands exactly those of ``.ci/run``, a
ten-line ``gym.make`` example that runs, the benchmark table where it can be swapped in,
and (with the docs) no reference to an issue tracker readers cannot see."""

from __future__ import annotations

import re

import pytest

from ._markdown import ROOT, doc_pages, prose_lines

README = (ROOT / "README.md").read_text(encoding="utf-8")
CI = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
BENCHMARK_MARKER = "<!-- benchmark table: regenerated from results/benchmark -->"


def _ci_command(label: str) -> str:
    """The line after ``# --- README <label> command`` in .ci/run."""
    lines = CI.splitlines()
    i = next(i for i, line in enumerate(lines) if line.startswith(f"# --- README {label} command"))
    return lines[i + 1]


@pytest.mark.parametrize(
    ("label", "expected"),
    [
        (
            "set-up",
            'python3 -m venv .venv && . .venv/bin/activate && pip install -c constraints.txt -e ".[dev]"',
        ),
        ("test", 'python -m pytest -m "not slow" -q -n auto --dist loadfile --durations=20'),
    ],
)
def test_the_two_commands_are_ci_s(label: str, expected: str) -> None:
    assert _ci_command(label) == expected
    assert expected in README.splitlines()


def test_short() -> None:
    assert len(README.splitlines()) <= 200


def test_benchmark_table_under_its_marker() -> None:
    lines = README.splitlines()
    i = lines.index(BENCHMARK_MARKER)
    heading = max(j for j in range(i) if lines[j].startswith("## "))
    assert lines[heading] == "## Benchmark"
    assert lines[i + 1].startswith("| agent |") and set(lines[i + 2]) <= set("|-: ")
    rows = [line for line in lines[i + 3 :] if line.startswith("|")]
    assert len(rows) >= 3 and all(line.count("|") == lines[i + 1].count("|") for line in rows[:3])


def test_benchmark_table_is_the_committed_results() -> None:
    """The README's table is ``benchmarks/readme_table.py``'s, from results/benchmark."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "readme_table", ROOT / "benchmarks" / "readme_table.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    lines = README.splitlines()
    i = lines.index(BENCHMARK_MARKER)
    end = next(j for j in range(i + 1, len(lines)) if not lines[j].startswith("|"))
    assert "\n".join(lines[i + 1 : end]) == module.table()


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.M | re.S)


def test_the_gym_make_example_runs() -> None:
    (example,) = _python_blocks(README)
    assert len(example.strip().splitlines()) <= 10
    scope: dict = {}
    exec(compile(example, "README.md", "exec"), scope)  # noqa: S102
    assert scope["obs"].shape == (22,) and len(scope["env"].unwrapped.observation_names) == 22


_TRACKER = re.compile(
    r"\b(?:issue|issues|ticket|pull request|PR)\s*#?\d+|(?<![\w/&])#\d+\b", re.IGNORECASE
)


@pytest.mark.parametrize("page", doc_pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_issue_tracker_references(page) -> None:
    hits = []
    for n, line in prose_lines(page.read_text(encoding="utf-8")):
        text = re.sub(r"\]\([^)]*\)", "]()", re.sub(r"`[^`]*`", "", line))  # not in code or links
        hits += [f"{page.name}:{n}: {m.group(0)}" for m in _TRACKER.finditer(text)]
    assert hits == []
