"""Write the env card into docs/env.md from the docstring of ``roadenv.envs.RoadRideEnv``.

    python docs/make_env_md.py          # rewrite the card between the markers
    python docs/make_env_md.py --check  # exit 1 if docs/env.md is out of date

The card is the docstring itself (dedented, Sphinx roles such as ``:class:`` dropped);
the rest of docs/env.md is written by hand. ``tests/docs/test_env_card.py`` runs the
check, so the docstring and the page cannot drift apart.
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "env.md"
BEGIN = "<!-- BEGIN env card: generated from roadenv.envs.RoadRideEnv's docstring by python docs/make_env_md.py; edit the docstring, not this block -->"
END = "<!-- END env card -->"


def card() -> str:
    """The env card as Markdown: the docstring of ``RoadRideEnv``."""
    if str(ROOT) not in sys.path:  # this checkout's roadenv, whatever is installed
        sys.path.insert(0, str(ROOT))
    from roadenv.envs import RoadRideEnv

    text = inspect.cleandoc(RoadRideEnv.__doc__ or "")
    return re.sub(r":(?:class|func|meth|mod|data|attr):`", "`", text)


def render(page: str) -> str:
    """``page`` with the text between the markers replaced by the current card."""
    head, sep, rest = page.partition(BEGIN)
    _, sep2, tail = rest.partition(END)
    if not sep or not sep2:
        raise ValueError(f"{PAGE.name} must hold the markers {BEGIN!r} and {END!r}")
    return f"{head}{BEGIN}\n\n{card()}\n\n{END}{tail}"


def main(argv: list[str]) -> int:
    old = PAGE.read_text(encoding="utf-8")
    new = render(old)
    if "--check" in argv:
        if new != old:
            print(f"{PAGE} is out of date: run python docs/make_env_md.py", file=sys.stderr)
            return 1
        return 0
    if new != old:
        PAGE.write_text(new, encoding="utf-8")
        print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
