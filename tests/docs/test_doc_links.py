"""Every relative link in README.md and docs/*.md points at a file that exists and, with
a ``#fragment`` into a Markdown page, at one of that page's headings."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import unquote

import pytest

from ._markdown import ROOT, anchors, doc_pages, links, slug

_EXTERNAL = ("http://", "https://", "mailto:")


def _broken(page: Path) -> list[str]:
    problems = []
    for line, target in links(page):
        if target.startswith(_EXTERNAL):
            continue
        path_part, _, fragment = target.partition("#")
        dest = (page.parent / unquote(path_part)).resolve() if path_part else page
        where = f"{page.relative_to(ROOT)}:{line}: {target}"
        if not dest.exists():
            problems.append(f"{where}: no such file")
        elif ROOT not in dest.parents and dest != ROOT:
            problems.append(f"{where}: outside the repository")
        elif fragment and dest.suffix == ".md" and fragment not in anchors(dest):
            problems.append(f"{where}: no heading with this anchor")
        elif fragment and dest.suffix != ".md":
            problems.append(f"{where}: a fragment into a file that is not Markdown")
    return problems


@pytest.mark.parametrize("page", doc_pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page: Path) -> None:
    assert _broken(page) == []


def test_every_docs_page_is_on_the_index() -> None:
    index = ROOT / "docs" / "index.md"
    linked = {(index.parent / t.partition("#")[0]).resolve() for _, t in links(index)}
    pages = {p.resolve() for p in (ROOT / "docs").glob("*.md")} - {index.resolve()}
    assert sorted(p.name for p in pages - linked) == []


def test_the_checker_catches_a_broken_link(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    (tmp_path / "other.md").write_text("# Other page\n\n## A `code` heading (x.py)\n")
    page.write_text(
        "# Title\n\n[ok](other.md#a-code-heading-xpy) [self](#title)\n"
        "[gone](missing.md) [bad anchor](other.md#nope)\n"
        "```\n[in code](missing.md)\n# not a heading\n```\n`[span](missing.md)`\n"
    )
    found = [t for _, t in links(page)]
    assert found == ["other.md#a-code-heading-xpy", "#title", "missing.md", "other.md#nope"]
    assert anchors(tmp_path / "other.md") == {"other-page", "a-code-heading-xpy"}
    assert slug("2.4a Scheduled on the speed (`agents/schedule.py`)") == (
        "24a-scheduled-on-the-speed-agentsschedulepy"
    )
