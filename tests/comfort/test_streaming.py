"""Streaming ISO 2631-1 weighting: equivalence with the offline filter, reset, pickling."""

from __future__ import annotations

import pickle

import numba
import numpy as np
import pytest

from roadenv import comfort
from roadenv.comfort import StreamingWeighting, sos_filter_sample

N = 5000


def _stream(sw: StreamingWeighting, x: np.ndarray) -> np.ndarray:
    """Feed (B, N) samples column by column; return (B, N) outputs."""
    return np.stack([sw.step(x[:, n]) for n in range(x.shape[1])], axis=1)


@pytest.mark.parametrize("kind", ["k", "d"])
@pytest.mark.parametrize("fs", [100.0, 1000.0])
def test_streaming_equals_offline(kind: str, fs: float) -> None:
    rng = np.random.default_rng(11)
    x = rng.standard_normal((3, N)) * np.array([[0.1], [1.0], [5.0]])  # three series
    want = comfort.weighted_acceleration(x, fs, kind)
    got = _stream(StreamingWeighting(kind, fs, 3), x)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_single_env_bitwise_equals_batched_rows() -> None:
    rng = np.random.default_rng(12)
    x = rng.standard_normal((4, 2000))
    batched = _stream(StreamingWeighting("k", 100.0, 4), x)
    for b in range(4):
        single = _stream(StreamingWeighting("k", 100.0, 1), x[b : b + 1])
        assert np.array_equal(single[0], batched[b])


def test_reset_per_env() -> None:
    rng = np.random.default_rng(13)
    x = rng.standard_normal((3, 600))
    sw = StreamingWeighting("k", 100.0, 3)
    _stream(sw, x[:, :300])
    sw.reset(np.array([False, True, False]))
    assert np.all(sw.state[1] == 0.0) and np.any(sw.state[0] != 0.0)
    got = _stream(sw, x[:, 300:])
    fresh = comfort.weighted_acceleration(x[1, 300:], 100.0)
    continued = comfort.weighted_acceleration(x[[0, 2]], 100.0)[:, 300:]
    np.testing.assert_allclose(got[1], fresh, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(got[[0, 2]], continued, rtol=1e-12, atol=1e-14)
    sw.reset()
    assert np.all(sw.state == 0.0)


def test_pickle_round_trip_continues_identically() -> None:
    rng = np.random.default_rng(14)
    x = rng.standard_normal((2, 800))
    sw = StreamingWeighting("d", 200.0, 2)
    _stream(sw, x[:, :400])
    clone = pickle.loads(pickle.dumps(sw))
    assert (clone.kind, clone.fs, clone.batch_size) == ("d", 200.0, 2)
    assert np.array_equal(clone.state, sw.state) and clone.state is not sw.state
    assert np.array_equal(_stream(clone, x[:, 400:]), _stream(sw, x[:, 400:]))
    assert set(sw.__getstate__()) == {"kind", "fs", "batch_size", "sos", "state"}


def test_state_layout_is_scipy_zi() -> None:
    sw = StreamingWeighting("k", 1000.0, 5)
    assert sw.state.shape == (5, 4, 2) and sw.state.dtype == np.float64
    assert np.array_equal(sw.sos, comfort.weighting_sos("k", 1000.0))


@numba.njit(parallel=True)
def _fused_step(sos: np.ndarray, state: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Stand-in for the environment's fused kernel: call the kernel inside prange."""
    out = np.empty(x.shape[0])
    for b in numba.prange(x.shape[0]):
        out[b] = 2.0 * sos_filter_sample(sos, state, b, x[b])
    return out


@pytest.mark.integration
def test_kernel_callable_from_prange_loop() -> None:
    rng = np.random.default_rng(15)
    x = rng.standard_normal((8, 300))
    sw = StreamingWeighting("k", 100.0, 8)
    state = np.zeros_like(sw.state)
    got = np.stack([_fused_step(sw.sos, state, x[:, n]) for n in range(300)], axis=1)
    assert np.array_equal(got, 2.0 * _stream(sw, x))


def test_bad_input() -> None:
    with pytest.raises(ValueError, match=r"^kind "):
        StreamingWeighting("z", 100.0, 1)
    with pytest.raises(ValueError, match=r"^fs "):
        StreamingWeighting("k", 0.0, 1)
    with pytest.raises(ValueError, match=r"^fs must be >= 100 Hz"):
        StreamingWeighting("k", 50.0, 1)
    with pytest.raises(ValueError, match=r"^batch_size "):
        StreamingWeighting("k", 100.0, 0)
    sw = StreamingWeighting("k", 100.0, 2)
    with pytest.raises(ValueError, match=r"^x must have shape \(2,\)"):
        sw.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"^x must be finite"):
        sw.step(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match=r"^mask "):
        sw.reset(np.array([1, 0]))
    assert np.all(sw.state == 0.0)  # nothing was filtered
