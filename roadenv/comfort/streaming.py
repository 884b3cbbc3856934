"""Causal, stateful, batched ISO 2631-1 weighting for the environment's reward.

The filter is the same sos design as the offline :func:`~roadenv.comfort.weighted_acceleration`
(:func:`~roadenv.comfort.weighting_sos`), run one sample at a time in transposed
direct form II with scipy's ``sosfilt`` state convention, so that streaming a record
sample by sample reproduces the offline result.

:func:`sos_filter_sample` is a numba kernel meant to be called from other numba code
(the environment's fused step kernel, inside its own ``prange`` over envs)::

    y = sos_filter_sample(sos, state, b, x)

:class:`StreamingWeighting` wraps it for Python callers.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from roadenv._validation import check_choice, check_finite_array, check_positive_int
from roadenv.comfort.iso2631 import KINDS, _check_fs, _design

__all__ = ["StreamingWeighting", "sos_filter_batch", "sos_filter_sample", "sos_filter_sample_vjp"]


@numba.njit(cache=True)
def sos_filter_sample(sos: np.ndarray, state: np.ndarray, b: int, x: float) -> float:
    """Filter one sample ``x`` of env ``b`` through the cascade ``sos``; return the output.

    Args:
        sos: float64 (n_sections, 6), rows ``[b0, b1, b2, 1, a1, a2]`` (scipy format,
            a0 = 1).
        state: float64 (B, n_sections, 2) transposed-direct-form-II states, scipy's
            ``sosfilt`` ``zi`` convention per env; ``state[b]`` is updated in place.
        b: env index, 0 <= b < B.
        x: input sample (m/s^2).

    Returns:
        The weighted output sample (m/s^2). No allocation; same operation order as
        scipy's ``sosfilt``.
    """
    y = x
    for s in range(sos.shape[0]):
        x_cur = y
        y = sos[s, 0] * x_cur + state[b, s, 0]
        state[b, s, 0] = sos[s, 1] * x_cur - sos[s, 4] * y + state[b, s, 1]
        state[b, s, 1] = sos[s, 2] * x_cur - sos[s, 5] * y
    return y


@numba.njit(cache=True)
def sos_filter_sample_vjp(sos: np.ndarray, g_state: np.ndarray, g_y: float) -> float:
    """Reverse-mode derivative of :func:`sos_filter_sample` (one env's state, in place).

    The filter is linear: per section, ``y = b0 x + s0``, ``s0+ = b1 x - a1 y + s1``,
    ``s1+ = b2 x - a2 y``, the sections in cascade. Given the adjoint ``g_y`` of the
    output and, in ``g_state`` (n_sections, 2), the adjoints of the state after the
    sample, overwrite ``g_state`` with the adjoints of the state before it and return
    the adjoint of the input ``x``. Sections are visited last to first.
    """
    g = g_y  # adjoint of the current section's output
    for s in range(sos.shape[0] - 1, -1, -1):
        g0 = g_state[s, 0]
        g1 = g_state[s, 1]
        g_out = g - sos[s, 4] * g0 - sos[s, 5] * g1  # y also feeds s0+ and s1+
        g = sos[s, 0] * g_out + sos[s, 1] * g0 + sos[s, 2] * g1  # adjoint of this input
        g_state[s, 0] = g_out
        g_state[s, 1] = g0
    return g


@numba.njit(cache=True)
def sos_filter_batch(sos: np.ndarray, state: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """Filter one sample per env: ``out[b] = sos_filter_sample(sos, state, b, x[b])``."""
    for b in range(x.shape[0]):
        out[b] = sos_filter_sample(sos, state, b, x[b])


class StreamingWeighting:
    """Batched causal ISO 2631-1 weighting, one sample per env per :meth:`step`.

    Args:
        kind: "k" (Wk, vertical) or "d" (Wd, horizontal).
        fs: sampling rate in Hz, >= 8 f4 (100 Hz for Wk, 16 Hz for Wd).
        batch_size: number of independent envs B >= 1.

    Pickles as ``kind``, ``fs``, ``batch_size`` and the ``sos`` and ``state`` arrays.
    """

    def __init__(self, kind: str, fs: float, batch_size: int) -> None:
        self._kind = check_choice("kind", kind, KINDS)
        self._fs = _check_fs(kind, fs)
        self._batch_size = check_positive_int("batch_size", batch_size)
        self._sos = np.array(_design(self._kind, self._fs), dtype=np.float64, order="C")
        self._state = np.zeros((self._batch_size, self._sos.shape[0], 2), dtype=np.float64)
        self._out = np.empty(self._batch_size, dtype=np.float64)

    @property
    def kind(self) -> str:
        """Weighting kind, "k" or "d"."""
        return self._kind

    @property
    def fs(self) -> float:
        """Sampling rate (Hz)."""
        return self._fs

    @property
    def batch_size(self) -> int:
        """Number of envs B."""
        return self._batch_size

    @property
    def sos(self) -> np.ndarray:
        """The (n_sections, 6) coefficients (live array; do not modify)."""
        return self._sos

    @property
    def state(self) -> np.ndarray:
        """The live (B, n_sections, 2) filter state, updated in place by :meth:`step`.

        It can be passed with :attr:`sos` to :func:`sos_filter_sample` from numba code.
        """
        return self._state

    def step(self, x: Any) -> np.ndarray:
        """Filter one acceleration sample per env (m/s^2, shape (B,)); return a_w (B,)."""
        arr = check_finite_array("x", x)
        if arr.shape != (self._batch_size,):
            raise ValueError(f"x must have shape ({self._batch_size},), got {arr.shape}")
        sos_filter_batch(self._sos, self._state, arr, self._out)
        return self._out.copy()

    def reset(self, mask: Any = None) -> None:
        """Zero the state of every env, or of the envs where boolean ``mask`` (B,) is True."""
        if mask is None:
            self._state[...] = 0.0
            return
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.shape != (self._batch_size,):
            raise ValueError(
                f"mask must be a boolean array of shape ({self._batch_size},), "
                f"got dtype {m.dtype} shape {m.shape}"
            )
        self._state[m] = 0.0

    def __getstate__(self) -> dict[str, Any]:
        return {
            "kind": self._kind,
            "fs": self._fs,
            "batch_size": self._batch_size,
            "sos": self._sos.copy(),
            "state": self._state.copy(),
        }

    def __setstate__(self, d: dict[str, Any]) -> None:
        self._kind = str(d["kind"])
        self._fs = float(d["fs"])
        self._batch_size = int(d["batch_size"])
        self._sos = np.array(d["sos"], dtype=np.float64, order="C")
        self._state = np.array(d["state"], dtype=np.float64, order="C")
        if self._state.shape != (self._batch_size, self._sos.shape[0], 2):
            raise ValueError(
                f"state must have shape ({self._batch_size}, {self._sos.shape[0]}, 2), "
                f"got {self._state.shape}"
            )
        self._out = np.empty(self._batch_size, dtype=np.float64)

    def __repr__(self) -> str:
        return (
            f"StreamingWeighting(kind={self._kind!r}, fs={self._fs:g}, "
            f"batch_size={self._batch_size})"
        )
