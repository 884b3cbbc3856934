"""Compile one batch loop twice, serially and over threads, from a single source.

The batched kernels (:mod:`roadenv.vehicle.core`, :mod:`roadenv.envs.core`) loop over
blocks of cars with ``numba.prange``. Small batches run that loop serially (threads
cost more than they save), large ones with ``parallel=True``. :func:`serial_and_parallel`
builds both dispatchers from one Python function, so the loop and its argument list
are written once.

Numba's on-disk cache (``cache=True``) names a function's index file after its module,
``__qualname__`` and first line, and keys the entries by signature and bytecode, not
by the ``parallel`` flag. Two dispatchers made from the same function object would
therefore share one cache entry, and the second to compile would load the first's
code (a "parallel" kernel that runs serially, or the reverse). Each variant here is a
copy of the function with its own qualname (``<name>_serial``, ``<name>_parallel``),
hence its own cache files; ``tests/test_numba.py`` checks this in fresh
processes.

The first run compiles the kernels for about a minute; :func:`announce_compilation`
says so on stderr when the on-disk cache is cold (:func:`cache_is_warm`).
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any

import numba as nb


def _renamed(py_func: Callable[..., Any], suffix: str) -> types.FunctionType:
    """A copy of ``py_func`` (same code and globals) whose name and qualname end in suffix."""
    code = py_func.__code__  # type: ignore[attr-defined]
    copy = types.FunctionType(
        code,
        py_func.__globals__,  # type: ignore[attr-defined]
        py_func.__name__ + suffix,
        py_func.__defaults__,  # type: ignore[attr-defined]
        py_func.__closure__,  # type: ignore[attr-defined]
    )
    copy.__qualname__ = py_func.__qualname__ + suffix
    copy.__module__ = py_func.__module__
    copy.__doc__ = py_func.__doc__
    return copy


def serial_and_parallel(py_func: Callable[..., Any]) -> tuple[Any, Any]:
    """``(serial, parallel)`` numba dispatchers of one loop over ``numba.prange``.

    ``serial`` is ``njit(cache=True)`` (``prange`` acts as ``range``), ``parallel`` is
    ``njit(cache=True, parallel=True)``; each has its own on-disk cache entry.
    """
    serial = nb.njit(cache=True)(_renamed(py_func, "_serial"))
    parallel = nb.njit(cache=True, parallel=True)(_renamed(py_func, "_parallel"))
    return serial, parallel


#: Said once per process on stderr when a kernel about to run has no compiled code in
#: numba's on-disk cache.
COMPILE_MESSAGE = (
    "roadenv: compiling the physics kernels, first run only (about a minute on 2 cores; "
    "cached on disk for later runs)"
)
_announced = False


def cache_is_warm(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache holds code of ``dispatcher`` that this process can load.

    Reads the function's cache index as numba does (:class:`numba.core.caching.Cache`):
    the index must exist, be of this numba version and match the source file's stamp
    (its modification time and size), and hold an entry for this machine's code
    generator and the function's current bytecode (and closure). A dispatcher that
    has already compiled or loaded code in this process counts as warm. False when
    the dispatcher has no on-disk cache.
    """
    if getattr(dispatcher, "signatures", None):
        return True
    cache = getattr(dispatcher, "_cache", None)
    index = getattr(cache, "_cache_file", None)
    if cache is None or index is None or not hasattr(cache, "_index_key"):
        return False
    try:
        overloads = index._load_index()
        codegen = dispatcher.targetctx.codegen()
        want = cache._index_key(None, codegen)[1:]
    except Exception:  # an unreadable index: numba will recompile
        return False
    return any(tuple(key[1:]) == tuple(want) for key in overloads)


def announce_compilation(*dispatchers: Any) -> bool:
    """Say :data:`COMPILE_MESSAGE` on stderr, once per process, if any of ``dispatchers``
    will compile (:func:`cache_is_warm` is False). Returns whether it was said now."""
    global _announced
    if _announced or all(cache_is_warm(d) for d in dispatchers):
        return False
    _announced = True
    print(COMPILE_MESSAGE, file=sys.stderr, flush=True)
    return True
