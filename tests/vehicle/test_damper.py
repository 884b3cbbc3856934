"""The damper command map c = c_min + (a + 1)/2 (c_max - c_min) and its inverse."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from roadenv.vehicle import damper
from roadenv.vehicle.params import VehicleParams

C_MIN, C_MAX = 300.0, 5000.0  # VehicleParams() defaults; span 4700 N s/m
# Actions whose coefficients are exact in binary: the map must give them exactly.
EXACT = [(-1.0, 300.0), (-0.5, 1475.0), (0.0, 2650.0), (0.5, 3825.0), (1.0, 5000.0)]


def test_defaults_are_the_vehicle_range() -> None:
    p = VehicleParams()
    assert (p.c_min, p.c_max) == (C_MIN, C_MAX)


@pytest.mark.parametrize(("a", "c"), EXACT)
def test_action_to_damping_is_the_linear_map(a: float, c: float) -> None:
    assert damper.action_to_damping(a, C_MIN, C_MAX) == c
    assert damper.damping_to_action(c, C_MIN, C_MAX) == a
    assert damper.normalised_damping(c, C_MIN, C_MAX) == a


def test_action_to_damping_on_arrays_follows_the_formula() -> None:
    rng = np.random.default_rng(0)
    a = rng.uniform(-1.0, 1.0, (50, 4))
    c = damper.action_to_damping(a, C_MIN, C_MAX)
    assert c.shape == (50, 4) and c.dtype == np.float64
    # The same line written another way (endpoint form): equal to rounding.
    other = C_MIN * (1.0 - a) / 2.0 + C_MAX * (1.0 + a) / 2.0
    np.testing.assert_allclose(c, other, rtol=4 * np.finfo(float).eps, atol=0.0)
    # float32 actions keep numpy's promotion (the env's float32 action space).
    c32 = damper.action_to_damping(a.astype(np.float32), C_MIN, C_MAX)
    assert c32.dtype == np.float32


def test_actions_outside_the_box_are_clipped() -> None:
    a = np.array([-7.0, -1.0000001, 1.0000001, 3.0, np.inf, -np.inf, np.nan])
    c = damper.action_to_damping(a, C_MIN, C_MAX)
    np.testing.assert_array_equal(c[:6], [C_MIN, C_MIN, C_MAX, C_MAX, C_MAX, C_MIN])
    assert np.isnan(c[6])


def test_inverse_round_trip_and_clipping() -> None:
    rng = np.random.default_rng(1)
    c = rng.uniform(C_MIN, C_MAX, 1000)
    a = damper.damping_to_action(c, C_MIN, C_MAX)
    assert np.all((a >= -1.0) & (a <= 1.0))
    # Two roundings of at most half an ulp of c_max each way.
    np.testing.assert_allclose(
        damper.action_to_damping(a, C_MIN, C_MAX), c, rtol=0, atol=4 * np.spacing(C_MAX)
    )
    np.testing.assert_allclose(
        a, 2.0 * (c - C_MIN) / (C_MAX - C_MIN) - 1.0, rtol=0, atol=0
    )  # the stated formula, the same operations
    outside = np.array([0.0, 299.0, 5001.0, 1e6])
    np.testing.assert_array_equal(
        damper.damping_to_action(outside, C_MIN, C_MAX), [-1.0, -1.0, 1.0, 1.0]
    )
    # The observation's damper state is not clipped: c_max + span/2 -> 2, c_min - span -> -3.
    np.testing.assert_array_equal(
        damper.normalised_damping(np.array([7350.0, -4400.0]), C_MIN, C_MAX), [2.0, -3.0]
    )


@nb.njit
def _kernel_maps(a, c, cmin, cmax, out_c, out_a):  # type: ignore[no-untyped-def]
    for i in range(a.shape[0]):
        out_c[i] = damper.action_to_damping_kernel(a[i], cmin, cmax)
        out_a[i] = damper.normalised_damping_kernel(c[i], cmin, cmax)


def test_numba_builds_equal_the_numpy_functions_bitwise() -> None:
    rng = np.random.default_rng(2)
    a = rng.uniform(-1.5, 1.5, 2000)
    c = rng.uniform(0.0, 6000.0, 2000)
    out_c, out_a = np.empty(2000), np.empty(2000)
    _kernel_maps(a, c, 500.0, 4000.0, out_c, out_a)
    assert out_c.tobytes() == damper.action_to_damping(a, 500.0, 4000.0).tobytes()
    assert out_a.tobytes() == damper.normalised_damping(c, 500.0, 4000.0).tobytes()


def test_env_commands_the_map_of_its_car() -> None:
    from roadenv.envs import core as ec
    from roadenv.envs.ride_env import RoadRideEnv

    car = {"c_min": 500.0, "c_max": 4000.0}
    env = RoadRideEnv(episode_seconds=0.5, damper_lag=0.0, vehicle=car)
    env.reset(seed=0)
    a = np.array([-2.0, -0.3, 0.4, 1.0], dtype=np.float32)
    obs, _, _, _, info = env.step(a)  # without a lag the command acts at once
    c = damper.action_to_damping(a.astype(np.float64), 500.0, 4000.0)
    np.testing.assert_array_equal(info["damping"], c)
    state = obs[ec.OBS_DAMPING : ec.OBS_DAMPING + 4]  # the observed damper state (no noise)
    np.testing.assert_array_equal(
        state, damper.normalised_damping(c, 500.0, 4000.0).astype(np.float32)
    )
    np.testing.assert_array_equal(
        env.core.damping_to_action(info["damping"]),
        damper.damping_to_action(info["damping"], 500.0, 4000.0),
    )
