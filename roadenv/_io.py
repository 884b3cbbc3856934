"""File input and output: atomic writes, and the one TOML reader.

Atomic output writes to a temporary file beside the target, then renames it: a reader
never sees a half-written file, and a failure leaves nothing behind. :func:`read_toml`
reads the project's TOML inputs (sweep specs, preset files) with one-line errors.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    The temporary name keeps the target's suffix, so writers that look at the
    extension (``np.savez``, matplotlib) behave as they would on the target.
    On any exception the temporary file is removed and the target is untouched.
    The file gets the permissions a plain ``open(path, "w")`` would give it (0666
    less the umask), not ``mkstemp``'s private 0600, without touching the umask.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _create_temporary(target)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def _create_temporary(target: Path) -> Path:
    """A new empty file beside ``target``, created with mode 0666 (the OS applies the umask).

    ``os.open`` with ``O_CREAT | O_EXCL`` never reuses a name, like ``mkstemp``, but
    leaves the permissions to the umask as ``open(path, "w")`` does, so nothing here
    reads or changes the process's umask.
    """
    for _ in range(100):
        name = f".{target.stem}.{secrets.token_hex(4)}.tmp{target.suffix}"
        candidate = target.parent / name
        try:
            fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return candidate
    raise FileExistsError(f"cannot create a temporary file beside {target}")


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def read_toml(
    path: str | os.PathLike[str], error: type[ValueError] = ValueError, what: str = "TOML file"
) -> dict[str, Any]:
    """The TOML document of ``path``.

    Raises:
        ValueError: (of class ``error``) one line naming ``path``: no such file (``what``
            names it: "no such spec file"), not valid TOML, or not a text file.
    """
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: no such {what}")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not a text file: {exc}") from exc
