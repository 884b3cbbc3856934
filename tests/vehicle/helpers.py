"""Shared drivers for the vehicle tests: run the core with an analytic road at stage times."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from roadenv.vehicle import core, model
from roadenv.vehicle.params import ModelOptions, VehicleParams

#: The environment's default integration: two RK4 sub-steps of 5 ms per 10 ms interval.
H_DEFAULT = 0.005  # [s]
N_SUB_DEFAULT = 2

RoadFn = Callable[[np.ndarray], np.ndarray]  # t (n,) [s] -> heights (n, 4) [m]


def flat_road(t: np.ndarray) -> np.ndarray:
    """Zero road heights under all four wheels."""
    return np.zeros((np.size(t), 4))


def drive(
    x0: np.ndarray,
    n_steps: int,
    *,
    road: RoadFn = flat_road,
    damping: np.ndarray | Callable[[int], np.ndarray] | None = None,
    c0: np.ndarray | None = None,
    h: float = H_DEFAULT,
    n_sub: int = N_SUB_DEFAULT,
    params: VehicleParams | None = None,
    options: ModelOptions | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance one car ``n_steps`` times by ``n_sub`` RK4 steps of ``h`` with ``core.advance_one``.

    The road is evaluated exactly at the RK4 stage times. ``damping`` is a fixed (4,)
    command [N s/m] or a function of the step index. Returns t (n_steps + 1,),
    states (n_steps + 1, 14), outputs (n_steps + 1, N_OUT) (row 0 from
    ``core.outputs`` at the initial state) and the actual damper coefficients
    (n_steps + 1, 4).
    """
    p = params if params is not None else VehicleParams()
    o = core.pack_options(options if options is not None else ModelOptions())
    prow = core.param_row(p)
    x = np.array(x0, dtype=float, copy=True)
    cmd_fn: Callable[[int], np.ndarray]
    if damping is None:
        cmd_fn = lambda k: p.passive_damping  # noqa: E731
    elif callable(damping):
        cmd_fn = damping
    else:
        fixed = np.asarray(damping, dtype=float)
        cmd_fn = lambda k: fixed  # noqa: E731
    c_act = np.array(c0 if c0 is not None else cmd_fn(0), dtype=float, copy=True)
    dt = n_sub * h
    t = dt * np.arange(n_steps + 1)
    states = np.empty((n_steps + 1, core.N_STATE))
    outs = np.empty((n_steps + 1, core.N_OUT))
    cs = np.empty((n_steps + 1, 4))
    states[0] = x
    cs[0] = c_act
    core.outputs(x, c_act, prow, o, np.ascontiguousarray(road(t[:1])[0]), outs[0])
    stage_offsets = 0.5 * h * np.arange(2 * n_sub + 1)
    for k in range(n_steps):
        zr = np.ascontiguousarray(road(t[k] + stage_offsets))
        cmd = np.ascontiguousarray(cmd_fn(k), dtype=float)
        core.advance_one(x, c_act, prow, o, cmd, zr, h, n_sub, outs[k + 1])
        states[k + 1] = x
        cs[k + 1] = c_act
    return t, states, outs, cs


def sine_road(freq: float, pattern: np.ndarray, amplitude: float = 0.01) -> RoadFn:
    """Road heights ``amplitude * pattern_i * cos(2 pi f t)`` [m] under wheel i."""
    pat = np.asarray(pattern, dtype=float)

    def road(t: np.ndarray) -> np.ndarray:
        return amplitude * np.cos(2.0 * np.pi * freq * np.atleast_1d(t))[:, None] * pat[None, :]

    return road


def fit_phasor(t: np.ndarray, y: np.ndarray, freq: float) -> np.ndarray:
    """Least-squares complex amplitude Y of ``y ~ Re(Y exp(j 2 pi f t)) + const``.

    y is (n,) or (n, m); returns () or (m,) complex.
    """
    w = 2.0 * np.pi * freq
    basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return coef[0] - 1j * coef[1]


def mechanical_energy(
    x: np.ndarray, p: VehicleParams, options: ModelOptions | None = None
) -> np.ndarray:
    """Kinetic plus potential energy [J] of states x (..., 14) on a flat road.

    ``0.5 dq^T M dq + 0.5 q^T K_s q`` (springs) plus the tyre potential and, when
    enabled, the bump-stop potential ``0.5 k_b (|d| - limit)^2`` beyond the limit.
    The linear tyre stores ``0.5 k_t z_u^2``. The unilateral tyre's force is clipped
    at ``-F0`` (static load) once the wheel is ``delta = F0 / k_t`` above the road, so
    its potential (the integral of the clipped force) is ``0.5 k_t z_u^2`` up to
    ``delta`` and ``0.5 k_t delta^2 + F0 (z_u - delta)`` above: the work done
    lifting the wheel's static load.
    """
    opt = options if options is not None else ModelOptions()
    x = np.asarray(x, dtype=float)
    q = x[..., :7]
    dq = x[..., 7:]
    m = model.mass_matrix(p)
    ks = model.stiffness_matrix(p) - np.diag(np.concatenate([np.zeros(3), p.tyre_stiffness]))
    kin = 0.5 * np.einsum("...i,ij,...j->...", dq, m, dq)
    pot = 0.5 * np.einsum("...i,ij,...j->...", q, ks, q)
    zu = q[..., 3:7]
    kt = p.tyre_stiffness
    if opt.tyre == "unilateral":
        f0 = p.static_tyre_load
        delta = f0 / kt
        tyre = np.where(zu <= delta, 0.5 * kt * zu**2, 0.5 * kt * delta**2 + f0 * (zu - delta))
    else:
        tyre = 0.5 * kt * zu**2
    pot = pot + tyre.sum(axis=-1)
    if opt.bump_stops:
        d = q[..., :3] @ model.corner_matrix(p).T - zu
        over = np.maximum(np.abs(d) - opt.travel_limit, 0.0)
        pot = pot + (0.5 * opt.bump_stiffness * over**2).sum(axis=-1)
    return kin + pot


def random_state(rng: np.random.Generator) -> np.ndarray:
    """A random initial state (14,) of realistic size: cm of travel, m/s of wheel speed."""
    q = rng.normal(0.0, [0.05, 0.02, 0.02, 0.03, 0.03, 0.03, 0.03])
    dq = rng.normal(0.0, [0.3, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0])
    return np.concatenate([q, dq])


def zero_crossing_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """Frequency [Hz] of an oscillation from its zero crossings (linear interpolation)."""
    s = np.signbit(y)
    idx = np.nonzero(s[:-1] != s[1:])[0]
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return 0.5 * (len(tc) - 1) / (tc[-1] - tc[0])
