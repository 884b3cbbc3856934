"""The reverse-mode derivative of the streaming Wk filter against the filter itself.

The filter is linear, so a difference quotient of any step size is exact up to round-off
(about 1e-16 of the state over the step): the adjoint must match it to 1e-9.
"""

from __future__ import annotations

import numpy as np

from roadenv.comfort.iso2631 import weighting_sos
from roadenv.comfort.streaming import sos_filter_sample, sos_filter_sample_vjp


def test_vjp_is_the_transpose_of_one_filter_sample() -> None:
    sos = np.ascontiguousarray(weighting_sos("k", 100.0))
    n = sos.shape[0]
    rng = np.random.default_rng(5)
    state0 = rng.normal(size=(1, n, 2))
    x0 = 0.7
    g_y = rng.normal()
    g_next = rng.normal(size=(n, 2))

    def scalar(state: np.ndarray, x: float) -> float:
        s = state.copy()
        y = sos_filter_sample(sos, s, 0, x)
        return g_y * y + float(np.sum(g_next * s[0]))

    g_state = g_next.copy()
    g_x = sos_filter_sample_vjp(sos, g_state, g_y)
    eps = 1e-3
    fd_x = (scalar(state0, x0 + eps) - scalar(state0, x0 - eps)) / (2 * eps)
    fd_state = np.zeros((n, 2))
    for s in range(n):
        for j in range(2):
            e = np.zeros((1, n, 2))
            e[0, s, j] = eps
            fd_state[s, j] = (scalar(state0 + e, x0) - scalar(state0 - e, x0)) / (2 * eps)
    assert abs(g_x - fd_x) <= 1e-9 * max(1.0, abs(fd_x))
    assert np.abs(g_state - fd_state).max() <= 1e-9 * max(1.0, np.abs(fd_state).max())


def test_vjp_over_a_record_gives_the_impulse_response() -> None:
    # d y_K / d x_k of the filtered record is the filter's impulse response h_{K-k}.
    from scipy.signal import sosfilt, unit_impulse

    sos = np.ascontiguousarray(weighting_sos("k", 100.0))
    n_steps = 64
    h = sosfilt(sos, unit_impulse(n_steps))
    g_state = np.zeros((sos.shape[0], 2))
    grads = np.zeros(n_steps)
    grads[-1] = sos_filter_sample_vjp(sos, g_state, 1.0)  # y_K itself
    for k in range(n_steps - 2, -1, -1):
        grads[k] = sos_filter_sample_vjp(sos, g_state, 0.0)  # earlier outputs not priced
    # Round-off of 64 steps of the recursion: about 1e-14 of the largest entry.
    assert np.abs(grads[::-1] - h).max() <= 1e-12 * np.abs(h).max()
