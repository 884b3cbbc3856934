"""The active limit: the expected reward per step of the optimal active suspension.

No damper can do better than a force actuator that may push as well as pull. With the
same information as the shipped policies (the road preview, by default 3 m ahead of
every wheel, and the car's state), on the linear model and the reward's quadratic
terms, the optimal actuator is an LQR: :func:`agents.preview.design_preview_lqr` on the
model of :func:`agents.preview.build_model` with

- the ISO 8608 road model of the condition (class, speed, the env's left/right
  coherence and track, :mod:`agents.road_model`) for the road beyond the preview,
- the rear wheels in the road register (they drive the front track a wheelbase later),
- the Wk filter, and the reward's absolute terms (Wk-weighted heave acceleration, roll,
  tyre loads, deflections), comfort gain 1,
- no price on the force but a regularisation (:data:`ACTIVE_CONTROL_WEIGHT`; the cost
  at the end of a step prices the step's force through the state it moves, but at 0
  the Riccati solver can fail).

The controller knows the whole design state, the road model's lag state included (an
actuator with memory can track it from the preview). In closed loop the stationary
covariance ``S`` of the state solves the discrete Lyapunov equation
``S = (F - B K) S (F - B K)^T + G_e Se G_e^T``, and the expected cost of each reward
term is ``E[w y^2] = w (H_x - H_u K) S (H_x - H_u K)^T + w H_e Se H_e^T``
(:meth:`PreviewDesign.expected_terms`); the sum equals the Riccati form
``tr(P G_e Se G_e^T) + tr(W H_e Se H_e^T)`` (:meth:`PreviewDesign.average_cost`). The
active limit is minus that sum, in the reward's units (per step). The bump-stop and
terminal penalties are left out (the linear model has neither), so the limit is an
upper bound of the reward on the linear model, not of the env's nonlinear car (a
wheel leaving the ground, a bump stop), which the optimal actuator never meets in
expectation anyway.

:func:`simulate_active` runs the same closed loop on the same model driven by the road
model's innovations (tests/agents/test_active_limit.py checks the closed form against it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.preview import PreviewDesign, build_model, design_preview_lqr, road_register
from agents.road_model import road_model_for
from roadenv._validation import check_nonnegative, check_positive_int
from roadenv.envs.config import RideConfig, make_config

#: The preview of the shipped policies [m] (10 points over 3 m, every wheel).
PREVIEW_DISTANCE = 3.0
#: Reward terms of the active limit (the reward's quadratic terms).
TERMS = ("comfort", "roll", "tyre", "travel")
#: Price of |F / 1 kN|^2 per step of the active limit: a regularisation (at 0 the Riccati
#: solver can fail); from 1e-8 to 1e-10 the limit moves by less than 2e-4 per step.
ACTIVE_CONTROL_WEIGHT = 1e-8


@dataclass(frozen=True)
class ActiveBound:
    """The active limit of one condition.

    Attributes:
        road_class, speed_kmh: the condition.
        preview_distance: the preview of the controller [m] (0: none).
        reward: expected reward per step, ``-sum(terms)``.
        terms: expected cost per step of each reward term (:data:`TERMS`).
        design: the optimal controller and its model.
    """

    road_class: str
    speed_kmh: float
    preview_distance: float
    reward: float
    terms: dict[str, float]
    design: PreviewDesign


def active_bound(
    road_class: str,
    speed_kmh: float,
    env_config: RideConfig | None = None,
    preview_distance: float = PREVIEW_DISTANCE,
) -> ActiveBound:
    """The active limit of condition (``road_class``, ``speed_kmh``), see the module docstring.

    Args:
        road_class: ISO 8608 class A..H.
        speed_kmh: speed [km/h].
        env_config: the env's other options (car, reward weights, travel limit, control
            rate, coherence); default ``RideConfig()``. Its road class, speed and
            observation layout are not used.
        preview_distance: how far ahead of every wheel the controller sees the road
            [m]; default the shipped policies' 3 m; 0 for no preview (the rear wheels
            still drive the front wheels' past).

    Raises:
        ValueError: a bad class, speed or preview distance, or an env configuration the
            road model does not cover (uncompensated right track).
    """
    d = check_nonnegative("preview_distance", preview_distance)
    base = env_config if env_config is not None else RideConfig()
    cfg = make_config(base, road_class=road_class, speed_kmh=float(speed_kmh))
    road = road_model_for(cfg, "active_bound")
    register = road_register(cfg.speed_range_kmh[0] / 3.6, cfg.dt, cfg.vehicle.wheelbase, d, True)
    model = build_model(cfg.vehicle, cfg.dt, register, road, wk=True)
    design = design_preview_lqr(
        model,
        cfg.reward,
        cfg.travel_limit,
        comfort_gain=1.0,
        control_weight=ACTIVE_CONTROL_WEIGHT,
        absolute=True,
    )
    expected = design.expected_terms()
    terms = {name: expected[name] for name in TERMS}
    return ActiveBound(
        cfg.road_classes[0], float(speed_kmh), d, -float(sum(terms.values())), terms, design
    )


def active_bound_reward(
    road_class: str,
    speed_kmh: float,
    env_config: RideConfig | None = None,
    preview_distance: float = PREVIEW_DISTANCE,
) -> float:
    """The active limit's expected reward per step (see :func:`active_bound`)."""
    return active_bound(road_class, speed_kmh, env_config, preview_distance).reward


def passive_terms(
    road_class: str, speed_kmh: float, env_config: RideConfig | None = None
) -> dict[str, float]:
    """Expected cost per step of each reward term for the nominal passive dampers, closed form.

    The same model, road model and Lyapunov equation as the active limit, with the
    force of linear dampers ``F = -c v_r`` at every instant (linear between steps,
    the first-order hold of :func:`agents.preview.car_discrete`). A check of the
    model against the env: it gives the env's passive reward per step within 1.3 %
    at C 70, B 100 and D 50 (docs/baselines.md); the rest is the damper lag, the
    road's band limits and the nonlinear tyre and bump stops the model leaves out.
    """
    from agents.lqr import RewardOutputs
    from agents.preview import _lyapunov, cost_outputs
    from roadenv.vehicle.model import corner_matrix

    base = env_config if env_config is not None else RideConfig()
    cfg = make_config(base, road_class=road_class, speed_kmh=float(speed_kmh))
    p = cfg.vehicle
    register = road_register(cfg.speed_range_kmh[0] / 3.6, cfg.dt, p.wheelbase, 0.0, True)
    m = build_model(p, cfg.dt, register, road_model_for(cfg, "passive_terms"), wk=True)
    assert m.Se is not None  # the ISO road model
    y, w = cost_outputs(m, cfg.reward, cfg.travel_limit, 1.0, absolute=True)
    c = np.diag(p.passive_damping)
    k = np.zeros((4, m.n))  # F = -K X = -c (T q_b' - z_u')
    k[:, 7:10] = c @ corner_matrix(p)
    k[:, 10:14] = -c
    # F_k+1 = -K X_k+1 enters X_k+1 itself: solve (I + f1 K) X_k+1 = (F - f0 K) X_k + Ge e.
    lhs = np.eye(m.n) + m.next.f1 @ k
    a_cl = np.linalg.solve(lhs, m.F - m.next.f0 @ k)
    g_cl = np.linalg.solve(lhs, m.next.e)
    se: np.ndarray = m.Se
    sigma = _lyapunov(a_cl, g_cl @ se @ g_cl.T)
    h = y.x - y.f0 @ k - y.f1 @ k @ a_cl
    h_e = y.e - y.f1 @ k @ g_cl
    var = np.einsum("ij,jk,ik->i", h, sigma, h) + np.einsum("ij,jk,ik->i", h_e, se, h_e)
    wv = w * var
    return {name: float(wv[rows].sum()) for name, rows in RewardOutputs.TERMS.items()}


def simulate_active(
    bound: ActiveBound, steps: int, runs: int, seed: int = 0, burn_in: int = 500
) -> dict[str, np.ndarray]:
    """The optimal actuator on its own model, driven by the road model's innovations.

    ``runs`` independent runs of ``burn_in + steps`` steps from rest; returns each
    term's mean cost per step over the last ``steps`` steps of every run, (runs,)
    arrays keyed by :data:`TERMS` (and ``"reward"``).
    """
    from agents.lqr import RewardOutputs

    steps = check_positive_int("steps", steps)
    runs = check_positive_int("runs", runs)
    d = bound.design
    m = d.model
    rng = np.random.default_rng(seed)
    a_cl = d.closed_loop()
    h = d.outputs.x - d.outputs.u @ d.K
    assert m.Se is not None  # the ISO road model
    chol = np.linalg.cholesky(m.Se)
    x = np.zeros((runs, m.n))
    sums = np.zeros((runs, len(d.weights)))
    for k in range(burn_in + steps):
        e = rng.standard_normal((runs, m.ne)) @ chol.T
        y = x @ h.T + e @ d.outputs.e.T
        if k >= burn_in:
            sums += d.weights * y**2
        x = x @ a_cl.T + e @ m.next.e.T
    mean = sums / steps
    out = {name: mean[:, rows].sum(axis=1) for name, rows in RewardOutputs.TERMS.items()}
    out["reward"] = -sum(out[t] for t in TERMS)
    return out
