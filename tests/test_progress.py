"""Progress of long jobs: a bar on a terminal, a plain line every few percent elsewhere."""

from __future__ import annotations

import io

import pytest

from roadenv._progress import LINE_PERCENT, LineProgress, progress_bar, progress_iter


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_gets_a_line_every_few_percent_and_the_end() -> None:
    out = io.StringIO()
    bar = progress_bar(200, "evaluate", "roads", stream=out)
    assert isinstance(bar, LineProgress)
    for i in range(200):
        bar.set_postfix_str(f"road {i}")
        bar.update(1)
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == round(100 / LINE_PERCENT)
    assert lines[0].startswith("evaluate: 10/200 roads (5 %), ") and "left; road 9" in lines[0]
    assert lines[-1].startswith("evaluate: 200/200 roads (100 %), ")
    assert "left" not in lines[-1] and lines[-1].endswith("; road 199")


def test_large_updates_print_once_per_update_and_an_interrupted_job_its_count() -> None:
    out = io.StringIO()
    bar = progress_bar(32_768, "training", "steps", stream=out)
    for _ in range(3):
        bar.update(16_384 // 8)  # 2,048 steps: 6.25 %, over one 5 % mark each
    bar.close()
    lines = out.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines] == [
        "training: 2,048/32,768 steps",
        "training: 4,096/32,768 steps",
        "training: 6,144/32,768 steps",
    ]
    bar.close()  # closing twice prints nothing more
    assert out.getvalue().splitlines() == lines


def test_a_terminal_gets_a_tqdm_bar_and_disabled_shows_nothing() -> None:
    tqdm = pytest.importorskip("tqdm")
    term = _Terminal()
    bar = progress_bar(3, "oracle", "roads", stream=term)
    assert isinstance(bar, tqdm.tqdm)
    bar.update(3)
    bar.close()
    assert "3/3" in term.getvalue()
    quiet = io.StringIO()
    assert list(progress_iter("abc", "x", "items", enabled=False, stream=quiet)) == ["a", "b", "c"]
    assert quiet.getvalue() == ""


def test_progress_iter_yields_every_item_with_its_postfix() -> None:
    out = io.StringIO()
    got = list(progress_iter(range(4), "Table 2 seeds", "seeds", stream=out, postfix=str))
    assert got == [0, 1, 2, 3]
    assert out.getvalue().splitlines()[-1].startswith("Table 2 seeds: 4/4 seeds (100 %)")
    assert out.getvalue().splitlines()[-1].endswith("; 3")
    with pytest.raises(ValueError, match="total must be an integer >= 0"):
        progress_bar(-1, "x", "items")
