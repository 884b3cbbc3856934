"""Pinned values of generated roads for fixed seeds: a refactor must not change a road.

The statistics tests accept any road with the right spectrum and coherence; these
accept only the roads the code makes today. The values were printed by this code
(``repr`` of the float) before ``roadenv/road/generate.py`` was split by concern.
The tolerances cover only the last-bit differences an FFT library may give on
another platform (1e-15 m on heights of about 1e-2 m in float64, 1e-7 m in float32);
a change in the amplitudes, the phase draws or the delay moves them by millimetres.
The generators' states after a draw are compared exactly: they pin the number and
order of the random numbers a road consumes.
"""

from __future__ import annotations

import numpy as np

from roadenv.road import generate_lr_tracks_batch, generate_profile, generate_road

ATOL_64 = 1e-15  # m
ATOL_32 = 1e-7  # m


def test_generate_road_pinned() -> None:
    road = generate_road(2024, road_class="C", length_m=200.0, dx=0.05, wheelbase=2.97)
    assert road.n_samples == 4000
    idx = [0, 1234, 2999, 3999]
    expected = {
        "left": [
            0.0030430500613844733,
            -0.005828941334494629,
            0.013438294980657205,
            0.003942110924893904,
        ],
        "right": [
            0.00547606882447617,
            -0.012346866133410878,
            0.008823704529614382,
            0.004989280455480046,
        ],
        "rear left": [
            0.009894248860329649,
            -0.024955353948756576,
            0.029520515533416593,
            0.011145404286658882,
        ],
        "rear right": [
            0.004385115899201319,
            -0.023704453639971975,
            0.03665080842437805,
            0.0038579573878336454,
        ],
    }
    got = {
        "left": road.left,
        "right": road.right,
        "rear left": road.delayed_tracks[0],
        "rear right": road.delayed_tracks[1],
    }
    for name, values in expected.items():
        np.testing.assert_allclose(got[name][idx], values, rtol=0, atol=ATOL_64, err_msg=name)
    # between grid points: the four wheels by linear interpolation (FL, FR, RL, RR)
    np.testing.assert_allclose(
        road.heights([10.0123])[:, 0],
        [-0.015361753477111332, -0.01223154203971736, -0.015337009250489803, -0.011035343871863293],
        rtol=0,
        atol=ATOL_64,
    )


def test_generate_profile_pinned() -> None:
    profile = generate_profile(7, "D", 50.0, 2.0, 500.0)
    assert profile.heights.shape == (4, 1000)
    np.testing.assert_allclose(
        profile.heights[:, 777],
        [0.005873870329544919, 0.001962361020402429, 0.015141189836397602, -0.009273418559508953],
        rtol=0,
        atol=ATOL_64,
    )


def test_batched_float32_tracks_and_draws_pinned() -> None:
    rngs = [np.random.default_rng(11), np.random.default_rng(12)]
    tracks = generate_lr_tracks_batch(rngs, "C", "ammon", 2048, 0.05, True, np.float32)
    assert tracks.shape == (2, 2, 2048) and tracks.dtype == np.float32
    np.testing.assert_allclose(
        tracks[:, :, 100].ravel(),
        [
            -0.013643198646605015,
            -0.0062550753355026245,
            -0.010118473321199417,
            -0.014960231259465218,
        ],
        rtol=0,
        atol=ATOL_32,
    )
    # the next draw of each generator: the road consumed exactly 2 n_band uniforms
    assert [r.random() for r in rngs] == [0.7494149610519439, 0.3721894245717928]
