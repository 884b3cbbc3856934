"""One RoadRide-v0 episode as a function of its damper commands, with its exact gradient.

:class:`EpisodeGradient` fixes an episode (a configuration and a road seed) and maps a
sequence of actions ``a`` (n_steps, 4) to the episode's reward ``R(a) = sum_k r_k``
and to ``dR/da``, for the non-causal optimum of :mod:`roadenv.evaluation.oracle`.
The same three compiled pieces (:func:`record_forward`, :func:`stage_roads`,
:func:`reverse_sweep`) serve any window of an episode from any state: the receding
horizon of :mod:`agents.mpc` runs them on the road it predicts, from the state it
knows, over its horizon.

Forward: the env's own step kernel (:func:`roadenv.envs.core._step_serial`, the physics
of :mod:`roadenv.vehicle.core` and the reward of ``_end_of_step``) run from the state
``reset(seed)`` leaves, in a compiled loop that records, before every step, the state
x_k, the actual damper coefficients c_k and the position, and after it the outputs and
reward terms. ``R(a)`` is therefore the reward the env pays for ``a``, to the last bit.

Backward (the discrete adjoint): with lambda_k the adjoint (gradient of R) of the
step-k state (x_k, c_k, w_k; w the Wk filter state), step k's map
``(x_{k+1}, c_{k+1}) = Phi(x_k, c_k, u_k)`` (:func:`roadenv.vehicle.core.advance_one`),
``y_k = h(x_{k+1}, c_{k+1})`` (heave acceleration, tyre forces, deflections),
``(a_w,k, w_{k+1}) = S(w_k, y_k)`` (:func:`roadenv.comfort.streaming.sos_filter_sample`)
and ``r_k = rho(a_w,k, roll_{k+1}, F_t, d)`` give the reverse sweep, k = K-1 .. 0::

    lambda_w   <- S_w^T lambda_w + S_w^T-part of rho_aw          (sos_filter_sample_vjp)
    lambda_x,c <- lambda_x,c + h_x,c^T (rho_y + S_y^T [rho_aw, lambda_w])
    (lambda_x, lambda_c, g_u) <- Phi_x,c,u^T lambda_x,c          (advance_vjp)
    dR/da_k = g_u (c_max - c_min) / 2

started from lambda = 0 after the last step K (the episode's end: truncation, or the
terminating step). The pieces are the derivatives next to the equations they
differentiate: :func:`roadenv.vehicle.core.derivative_jacobian`,
:func:`roadenv.vehicle.core.advance_vjp`, :func:`roadenv.envs.core.reward_gradient`
and :func:`roadenv.comfort.streaming.sos_filter_sample_vjp`.

Non-smooth parts take their derivative almost everywhere: the unilateral tyre and the
bump stops switch on a set of measure zero (see ``derivative_jacobian``); the bump
count, the lift-off counter and the termination are piecewise constant in the actions
(zero derivative, the episode length held at its value), and the clip of the action
to [-1, 1] has derivative 1 inside the box (and at its faces, from inside), 0 outside.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from roadenv.comfort.streaming import sos_filter_sample_vjp
from roadenv.envs import core as ec
from roadenv.envs.config import RideConfig
from roadenv.road.lookup import wheel_heights
from roadenv.vehicle import core as vc
from roadenv.vehicle.damper import action_to_damping


@nb.njit(cache=True)
def record_forward(
    actions,
    init,
    state,
    c_act,
    pos,
    wk,
    cnt,
    params,
    opts,
    k,
    sos,
    road,
    act,
    out,
    obs,
    terms,
    flags,
    noise,
    scale,
    rec_x,
    rec_c,
    rec_pos,
    rec_out,
    rec_terms,
):  # type: ignore[no-untyped-def]
    """Run one episode of a batch of one from its reset state; return its length.

    ``init`` holds the arrays after reset (state, c_act, pos, wk, cnt, out, obs, terms,
    flags, noise), copied into the work arrays first, so every call starts the same
    episode. Records x, c (before step k at row k, after the last at row K) and the
    front-axle position before each step, the outputs and reward terms after it.
    """
    s0, c0, p0, w0, n0, o0, b0, t0, f0, z0 = init
    state[:] = s0
    c_act[:] = c0
    pos[:] = p0
    wk[:] = w0
    cnt[:] = n0
    out[:] = o0
    obs[:] = b0
    terms[:] = t0
    flags[:] = f0
    noise[:] = z0
    n = actions.shape[0]
    for t in range(n):
        rec_x[t] = state[0]
        rec_c[t] = c_act[0]
        rec_pos[t] = pos[0, 0]
        act[0] = actions[t]
        ec._step_serial(
            state, c_act, pos, wk, cnt, params, opts, k, sos, road, act, out, obs, terms,
            flags, noise, scale,
        )  # fmt: skip
        rec_out[t] = out[0]
        rec_terms[t] = terms[0]
        rec_x[t + 1] = state[0]
        rec_c[t + 1] = c_act[0]
        if flags[0, ec.F_TERMINATED] or flags[0, ec.F_TRUNCATED]:
            return t + 1
    return n


@nb.njit(cache=True)
def stage_roads(road_b, k, rec_pos, speed, n_run, out):  # type: ignore[no-untyped-def]
    """Road heights under the four wheels at every RK4 stage time of every step.

    The stage times of step t are those of ``_step_block``: front axle at
    ``pos_t + s h v / 2``, s = 0 .. 2 n_sub, the rear wheels one wheelbase back.
    """
    h = k[ec.C_H]
    for t in range(n_run):
        for s in range(out.shape[1]):
            xs = rec_pos[t] + 0.5 * s * h * speed
            zr = wheel_heights(road_b, k[ec.C_DX], xs, k[ec.C_WHEELBASE])
            for i in range(4):
                out[t, s, i] = zr[i]


@nb.njit(cache=True)
def reverse_sweep(n_run, rec_x, rec_c, rec_out, rec_terms, cmd, stage_road, p, opts, k, sos, grad):  # type: ignore[no-untyped-def]
    """The reverse sweep of the module docstring: grad (n, 4) = dR/da for steps < n_run."""
    h = k[ec.C_H]
    n_sub = int(k[ec.C_NSUB])
    half_span = 0.5 * (k[ec.C_CMAX] - k[ec.C_CMIN])
    gx = np.zeros(vc.N_STATE)
    gc = np.zeros(4)
    gw = np.zeros((sos.shape[0], 2))
    gu = np.zeros(4)
    g = np.empty(ec.N_GRAD)
    jx = np.empty((vc.N_STATE, vc.N_STATE))
    jc = np.empty((vc.N_STATE, 4))
    jt = np.empty((4, vc.N_STATE))
    jd = np.empty((4, vc.N_STATE))
    for t in range(grad.shape[0]):
        for i in range(4):
            grad[t, i] = 0.0
    for t in range(n_run - 1, -1, -1):
        r = rec_out[t]
        ec.reward_gradient(
            rec_terms[t, ec.T_WEIGHTED_ACC],
            rec_x[t + 1, vc.STATE_ROLL],
            r[vc.OUT_TYRE_FORCE : vc.OUT_TYRE_FORCE + 4],
            r[vc.OUT_DEFLECTION : vc.OUT_DEFLECTION + 4],
            p,
            opts,
            k,
            g,
        )
        g_acc = sos_filter_sample_vjp(sos, gw, g[ec.G_AW])
        vc.derivative_jacobian(
            rec_x[t + 1], p, rec_c[t + 1], r[vc.OUT_ROAD : vc.OUT_ROAD + 4], opts, jx, jc, jt, jd
        )
        for m in range(vc.N_STATE):
            acc = g_acc * jx[vc.STATE_HEAVE_RATE, m]  # the heave acceleration's row
            for i in range(4):
                acc += g[ec.G_TYRE + i] * jt[i, m] + g[ec.G_DEFLECTION + i] * jd[i, m]
            gx[m] += acc
        gx[vc.STATE_ROLL] += g[ec.G_ROLL]
        for i in range(4):
            gc[i] += g_acc * jc[vc.STATE_HEAVE_RATE, i]
            gu[i] = 0.0
        vc.advance_vjp(rec_x[t], rec_c[t], p, opts, cmd[t], stage_road[t], h, n_sub, gx, gc, gu)
        for i in range(4):
            grad[t, i] = gu[i] * half_span


class EpisodeGradient:
    """The reward of one RoadRide-v0 episode as a function of its actions, and its gradient.

    Args:
        config: the env's configuration (road class, speed, reward, ...). The episode
            must be reproducible from its seed: a speed or payload range is drawn from
            the seed like the env does, so any configuration works.
        seed: the road seed (``env.reset(seed=seed)``).

    Attributes:
        n_steps: control steps of a full episode (the rows of an action sequence).
        steps: length of the episode of the last call (shorter if it terminated).
        terminated: whether the episode of the last call ended on a physical failure.
        rewards: (steps,) per-step rewards of the last call.
    """

    def __init__(self, config: RideConfig, seed: int) -> None:
        from roadenv.envs.ride_env import RoadRideEnv

        if not isinstance(config, RideConfig):
            raise TypeError(f"config must be a RideConfig, got {type(config).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        env = RoadRideEnv(config=config)
        env.reset(seed=int(seed))
        core = env.core
        self.config = config
        self.seed = int(seed)
        self.n_steps = int(config.n_steps)
        self._core = core
        self._init = tuple(
            getattr(core, name).copy()
            for name in ("state", "c_act", "pos", "wk", "counters", "out", "obs", "terms")
        ) + (core.flags.copy(), core.noise.copy())
        self._work = {
            name: getattr(core, name).copy()
            for name in ("state", "c_act", "pos", "wk", "counters", "out", "obs", "terms", "flags")
        }
        self._work["noise"] = core.noise.copy()
        n = self.n_steps
        self._act = np.zeros((1, 4))
        self._rec_x = np.zeros((n + 1, vc.N_STATE))
        self._rec_c = np.zeros((n + 1, 4))
        self._rec_pos = np.zeros(n)
        self._rec_out = np.zeros((n, vc.N_OUT))
        self._rec_terms = np.zeros((n, ec.N_TERMS))
        self._params = core.params[0].copy()
        self._stage_road = np.zeros((n, 2 * config.substeps + 1, 4))
        self._stage_rows = 0
        self.steps = 0
        self.terminated = False
        self.rewards = np.zeros(0)

    # ----------------------------------------------------------------------------------
    def _check(self, actions: Any) -> np.ndarray:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.n_steps, 4):
            raise ValueError(
                f"actions must have shape ({self.n_steps}, 4), one row of damper commands "
                f"(FL, FR, RL, RR) per control step; got shape {a.shape}"
            )
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite: NaN or infinite damper command given")
        return np.ascontiguousarray(a)

    def _run(self, a: np.ndarray) -> float:
        core, w = self._core, self._work
        steps = record_forward(
            a, self._init, w["state"], w["c_act"], w["pos"], w["wk"], w["counters"],
            core.params, core._opts, core._k, core._sos, core.kernel_road, self._act, w["out"],
            w["obs"], w["terms"], w["flags"], w["noise"], core._scale, self._rec_x,
            self._rec_c, self._rec_pos, self._rec_out, self._rec_terms,
        )  # fmt: skip
        self.steps = int(steps)
        self.terminated = bool(w["flags"][0, ec.F_TERMINATED])
        self.rewards = self._rec_terms[: self.steps, ec.T_REWARD].copy()
        return float(self.rewards.sum())

    def reward(self, actions: Any) -> float:
        """The episode's reward (sum over its steps) under ``actions`` (n_steps, 4)."""
        return self._run(self._check(actions))

    def reward_and_gradient(self, actions: Any) -> tuple[float, np.ndarray]:
        """The episode's reward and its gradient (n_steps, 4) with respect to ``actions``.

        Rows after a terminating step are zero (those commands are never applied), and
        so are the entries of actions outside [-1, 1] (the env clips them).
        """
        a = self._check(actions)
        total = self._run(a)
        n_run = self.steps
        if self._stage_rows < n_run:  # the road under the wheels does not depend on a
            stage_roads(
                self._core.kernel_road[0], self._core._k, self._rec_pos, self._init[2][0, 1],
                n_run, self._stage_road,
            )  # fmt: skip
            self._stage_rows = n_run
        v = self.config.vehicle
        cmd = np.ascontiguousarray(action_to_damping(a, v.c_min, v.c_max))
        grad = np.empty((self.n_steps, 4))
        reverse_sweep(
            n_run, self._rec_x, self._rec_c, self._rec_out, self._rec_terms, cmd,
            self._stage_road, self._params, self._core._opts, self._core._k, self._core._sos,
            grad,
        )  # fmt: skip
        grad[np.abs(a) > 1.0] = 0.0
        return total, grad

    def states(self) -> np.ndarray:
        """The states x_k (steps + 1, 14) of the last call, k = 0 (reset) .. steps."""
        return self._rec_x[: self.steps + 1].copy()
