"""model.static_road_gain: the static equilibrium q = K^-1 [0; K_t] z_road on road offsets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from roadenv.vehicle import core
from roadenv.vehicle.model import corner_matrix, static_road_gain, stiffness_matrix
from roadenv.vehicle.params import ModelOptions, VehicleParams
from roadenv.vehicle.simulate import equilibrium_state

P = VehicleParams()
# The default car and one with unequal axles and corners, so no symmetry hides an error.
CARS = [
    P,
    dataclasses.replace(
        P, spring_stiffness_rear=41000.0, tyre_stiffness_front=190000.0, cg_to_front_axle=1.2
    ),
]


@pytest.mark.parametrize("p", CARS)
def test_static_gain_equals_a_direct_solve(p: VehicleParams) -> None:
    g = static_road_gain(p)
    assert g.shape == (7, 4)
    z = np.random.default_rng(0).normal(0.0, 0.02, (4, 6))  # six road offsets [m]
    rhs = np.zeros((7, 6))
    rhs[3:] = p.tyre_stiffness[:, None] * z  # K q = [0; K_t z]: eq. (22) at rest
    q = np.linalg.solve(stiffness_matrix(p), rhs)
    np.testing.assert_allclose(g @ z, q, rtol=1e-12, atol=1e-15)
    # Residual of the static equations in force units: round-off of a 2e5 N/m matrix.
    np.testing.assert_allclose(stiffness_matrix(p) @ (g @ z), rhs, rtol=0, atol=1e-9)


@pytest.mark.parametrize("p", CARS)
def test_a_planar_road_lifts_the_car_rigidly(p: VehicleParams) -> None:
    # Road heights on a plane z0 + x_i alpha + y_i beta: the car takes the plane's heave,
    # pitch and roll, every wheel its road height, and no spring or tyre deflects.
    z0, alpha, beta = 0.03, -0.004, 0.006
    road = corner_matrix(p) @ np.array([z0, alpha, beta])
    q = static_road_gain(p) @ road
    np.testing.assert_allclose(q, [z0, alpha, beta, *road], rtol=0, atol=1e-15)
    np.testing.assert_allclose(static_road_gain(p) @ np.ones(4), [1, 0, 0, 1, 1, 1, 1], atol=1e-14)


def test_the_gain_does_not_depend_on_the_payload() -> None:
    assert static_road_gain(P.with_payload(350.0)).tobytes() == static_road_gain(P).tobytes()


@pytest.mark.parametrize("p", CARS)
def test_the_equilibrium_is_at_rest_in_the_equations_of_motion(p: VehicleParams) -> None:
    # Started at q = G z with zero rates, the nonlinear core's accelerations vanish
    # (linear tyre, bump stops off): the static balance of eq. (22).
    z = np.array([0.012, -0.008, 0.02, -0.015])
    x = equilibrium_state(p, z)
    np.testing.assert_array_equal(x[:7], static_road_gain(p) @ z)
    np.testing.assert_array_equal(x[7:], 0.0)
    dx = np.empty(core.N_STATE)
    core.derivative(
        x, core.param_row(p), p.passive_damping, z, core.pack_options(ModelOptions()), dx
    )
    np.testing.assert_array_equal(dx[:7], 0.0)
    # Accelerations from forces of up to k_t |z| ~ 5 kN on 58 kg: round-off only.
    np.testing.assert_allclose(dx[7:], 0.0, atol=1e-9)


def test_env_episodes_start_in_the_static_equilibrium() -> None:
    from roadenv.envs.ride_env import RoadRideEnv

    env = RoadRideEnv(payload_kg=(0.0, 300.0))
    for seed in (3, 4):
        env.reset(seed=seed)
        c = env.core
        z = c.out[0, core.OUT_ROAD : core.OUT_ROAD + 4]  # the road under the wheels at x = 0
        g = static_road_gain(env.config.vehicle)
        # The kernel sums G z in its own order: equal to rounding.
        np.testing.assert_allclose(c.state[0, :7], g @ z, rtol=1e-12, atol=1e-18)
        np.testing.assert_array_equal(c.state[0, 7:], 0.0)
