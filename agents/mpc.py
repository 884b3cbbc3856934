"""Semi-active model predictive control with road preview: ``preview_mpc``, ``mpc``, ``preview_mpc_kf``.

At every control step the controller chooses the next ``horizon`` damper commands
``a_0 .. a_H-1`` in ``[-1, 1]^4`` that maximise the sum of the env's own rewards over
that window, applies ``a_0`` and keeps the rest, shifted by one step, as the next
solve's warm start (Canale et al. 2006; Göhrle et al. 2013; with a Kalman filter, Kim
et al. 2023). Horizon one is the clipped-optimal law (Giorgetti et al. 2006); a longer
window plans around the passivity constraint, and the preview lets it plan for the
road ahead.

**Model.** The env's own discrete step: the RK4 core, the damper lag, the Wk filter and
the reward terms, run from the state the controller knows over the road it predicts,
and its exact gradient, both by the compiled pieces of :mod:`roadenv.envs.adjoint`
(:func:`~roadenv.envs.adjoint.record_forward`, :func:`~roadenv.envs.adjoint.stage_roads`,
:func:`~roadenv.envs.adjoint.reverse_sweep`) that the oracle uses for whole episodes.
The window stops where the episode does: the controller counts its steps, so the last
commands of an episode are planned over what is left of it. The car is the bound
env's nominal car (a payload the car does not know stays unknown to the model).

**The predicted road** (a local two-track buffer on the env's grid, ``road_dx``): the
heights the observation holds, each at its distance from the front axle (the road under
the four wheels at 0 and ``-L``, the front preview at ``d (j + 1) / N``, the rear
preview at the same distances less the wheelbase), linear between them; beyond the last
previewed height the road holds it. Held road is the least-squares prediction of a
random walk, which ISO 8608's waviness 2 makes the road's height (white road
velocity): the road model that needs no parameter. Without the rear preview in the
observation, the controller remembers the road under the front wheels as it passes
(in its ``state``) and the rear wheels drive that.

**What the observation holds.** ``preview_mpc`` and ``mpc`` read the ``full``
observation: the 14 states, the road under the wheels, the damper coefficients and the
Wk filter's states. ``preview_mpc_kf`` reads the ``sensors`` observation and the
preview through the steady-state Kalman filter of ``preview_lqr_kf``
(:mod:`agents.kalman`): the car's state relative to the road under its wheels and the
road register from the rear wheels to the preview horizon, which give the absolute
state (``q = xi + G z``) and the predicted road; the damper coefficients it reads
(``damping_*``), and the Wk filter it propagates itself from the measured body
acceleration, as ``preview_lqr_kf`` does.

**Solver.** Spectral projected gradient (Birgin, Martínez & Raydan 2000) on the box:
a projected step along the gradient, its length from the Barzilai-Borwein quotient of
the last two iterates (carried from one control step to the next), and an Armijo
backtracking that only accepts a better plan, so a solve is never worse than its warm
start. ``iterations`` counts gradient evaluations. Every env of a batch is solved in
one compiled call, in parallel over the envs (numba threads).

The commands are mostly saturated (the optimum of a bilinear damper force over a box is
near bang-bang), which is where projected gradient steps are cheapest: a command that
sits on its bound with the gradient pushing outwards costs nothing more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from agents.base import (
    Controller,
    LayoutSource,
    corner_channels,
    resolve_layout,
    restart_flags,
)
from agents.kalman import FilterState, KalmanLaw
from agents.preview import preview_channel_names
from agents.road_model import fixed_speed
from roadenv._numba import serial_and_parallel
from roadenv._validation import check_nonnegative, check_positive_int
from roadenv.comfort.iso2631 import weighting_sos
from roadenv.envs import core as ec
from roadenv.envs.adjoint import record_forward, reverse_sweep, stage_roads
from roadenv.envs.config import RideConfig
from roadenv.envs.observation import N_FULL_BASE, PREVIEW_SIDES, STATE_NAMES, n_filter_states
from roadenv.vehicle import core as vc
from roadenv.vehicle.damper import action_to_damping, action_to_damping_kernel, damping_to_action
from roadenv.vehicle.model import static_road_gain

#: Default horizon [control steps] and gradient evaluations per control step, chosen on
#: six tuning roads at C 70 (``experiments/mpc_tuning``): 0.4 s and 5 evaluations gave
#: -0.492 per step, within 0.6 % of the best pair tried (0.4 s, 12: -0.486) at half its
#: cost; 0.2 s gave -0.53, and 0.5 s no better than 0.4 s.
DEFAULT_HORIZON = 40
DEFAULT_ITERATIONS = 5
#: Road kept behind the rear wheels in the local buffer [m].
_BEHIND = 1.0
#: Armijo constant and backtracking halvings of a line search.
_ARMIJO = 1e-4
_BACKTRACKS = 6


# ======================================================================================
# The compiled solver
# ======================================================================================
@nb.njit(cache=True)
def _value(a, init, ws, rec, params, opts, k, sos, road, scale):  # type: ignore[no-untyped-def]
    """The window's reward under commands ``a`` (H, 4) and its length (steps run)."""
    steps = record_forward(
        a, init, ws[0], ws[1], ws[2], ws[3], ws[4], params, opts, k, sos, road, ws[5], ws[6],
        ws[7], ws[8], ws[9], ws[10], scale, rec[0], rec[1], rec[2], rec[3], rec[4],
    )  # fmt: skip
    total = 0.0
    for t in range(steps):
        total += rec[4][t, ec.T_REWARD]
    return total, steps


@nb.njit(cache=True)
def _gradient(a, steps, rec, stage, p, opts, k, sos, cmd, grad):  # type: ignore[no-untyped-def]
    """d(window reward)/da (H, 4) of the last :func:`_value` call, into ``grad``."""
    cmin = k[ec.C_CMIN]
    cmax = k[ec.C_CMAX]
    for t in range(a.shape[0]):
        for i in range(4):
            cmd[t, i] = action_to_damping_kernel(a[t, i], cmin, cmax)
    reverse_sweep(steps, rec[0], rec[1], rec[3], rec[4], cmd, stage, p, opts, k, sos, grad)


@nb.njit(cache=True)
def solve_window(
    plan,
    x0,
    c0,
    w0,
    step0,
    road,
    x_front,
    speed,
    params,
    opts,
    k,
    sos,
    scale,
    iterations,
    alpha,
    grad,
):  # type: ignore[no-untyped-def]  # noqa: E501
    """Improve one window's plan in place; return (reward, warm-start reward, step, evaluations).

    plan (H, 4) commands in [-1, 1] (the warm start on entry, the best plan found on
    return); x0 (14,), c0 (4,) [N s/m], w0 (sections, 2) the car's state, damper
    coefficients and Wk filter state; step0 the control steps of the episode so far
    (the window ends with the episode); road (1, 2, M) float32 the predicted tracks on
    the grid ``k[C_DX]``, with the front axle at ``x_front`` [m] and ``speed`` [m/s];
    params (1, N_PARAM), opts, k (:func:`roadenv.envs.core.kernel_constants`), sos and
    scale as the env's kernel takes them. ``iterations`` gradient evaluations after the
    warm start's; ``alpha`` the first step length (<= 0: one that moves the largest
    gradient entry by a full unit). ``grad`` (H, 4) receives the gradient at the
    returned plan. With ``iterations = 0`` this is the window's reward and gradient.
    """
    h_len = plan.shape[0]
    n_sec = sos.shape[0]
    obs_dim = N_FULL_BASE + 2 * n_sec
    s0 = np.empty((1, vc.N_STATE))
    s0[0] = x0
    ca = np.empty((1, 4))
    ca[0] = c0
    p0 = np.empty((1, 2))
    p0[0, 0] = x_front
    p0[0, 1] = speed
    wa = np.empty((1, n_sec, 2))
    wa[0] = w0
    n0 = np.zeros((1, 2), dtype=np.int64)
    n0[0, 0] = step0
    init = (
        s0,
        ca,
        p0,
        wa,
        n0,
        np.zeros((1, vc.N_OUT)),
        np.zeros((1, obs_dim), dtype=np.float32),
        np.zeros((1, ec.N_TERMS)),
        np.zeros((1, ec.N_FLAGS), dtype=np.bool_),
        np.ones((1, 2), dtype=np.uint64),
    )
    ws = (
        s0.copy(),
        ca.copy(),
        p0.copy(),
        wa.copy(),
        n0.copy(),
        np.zeros((1, 4)),
        np.zeros((1, vc.N_OUT)),
        np.zeros((1, obs_dim), dtype=np.float32),
        np.zeros((1, ec.N_TERMS)),
        np.zeros((1, ec.N_FLAGS), dtype=np.bool_),
        np.ones((1, 2), dtype=np.uint64),
    )
    rec = (
        np.zeros((h_len + 1, vc.N_STATE)),
        np.zeros((h_len + 1, 4)),
        np.zeros(h_len),
        np.zeros((h_len, vc.N_OUT)),
        np.zeros((h_len, ec.N_TERMS)),
    )
    stage = np.zeros((h_len, 2 * int(k[ec.C_NSUB]) + 1, 4))
    cmd = np.empty((h_len, 4))
    p = params[0]
    a = np.empty((h_len, 4))
    for t in range(h_len):
        for i in range(4):
            a[t, i] = min(1.0, max(-1.0, plan[t, i]))
    f, steps = _value(a, init, ws, rec, params, opts, k, sos, road, scale)
    stage_roads(road[0], k, rec[2], speed, steps, stage)
    staged = steps
    _gradient(a, steps, rec, stage, p, opts, k, sos, cmd, grad)
    f_warm = f
    evals = 0
    if alpha <= 0.0:
        g_max = 0.0
        for t in range(h_len):
            for i in range(4):
                g_max = max(g_max, abs(grad[t, i]))
        alpha = 1.0 / g_max if g_max > 0.0 else 1.0
    d = np.empty((h_len, 4))
    cand = np.empty((h_len, 4))
    g_old = np.empty((h_len, 4))
    for _ in range(iterations):
        gd = 0.0
        for t in range(h_len):
            for i in range(4):
                d[t, i] = min(1.0, max(-1.0, a[t, i] + alpha * grad[t, i])) - a[t, i]
                gd += grad[t, i] * d[t, i]
        if gd <= 1e-14 * (1.0 + abs(f)):
            break  # a stationary point of the box
        lam = 1.0
        accepted = False
        for _ls in range(_BACKTRACKS):
            for t in range(h_len):
                for i in range(4):
                    cand[t, i] = a[t, i] + lam * d[t, i]
            fc, sc = _value(cand, init, ws, rec, params, opts, k, sos, road, scale)
            if fc >= f + _ARMIJO * lam * gd:
                accepted = True
                break
            lam *= 0.5
        if not accepted:
            break
        if sc > staged:
            stage_roads(road[0], k, rec[2], speed, sc, stage)
            staged = sc
        g_old[:, :] = grad
        _gradient(cand, sc, rec, stage, p, opts, k, sos, cmd, grad)
        evals += 1
        ss = 0.0
        sy = 0.0
        for t in range(h_len):
            for i in range(4):
                s = cand[t, i] - a[t, i]
                ss += s * s
                sy += s * (grad[t, i] - g_old[t, i])
        if sy < 0.0:  # curvature along the step (a maximisation: concave means sy < 0)
            alpha = min(1e6, max(1e-8, ss / -sy))
        else:
            alpha = min(1e6, 2.0 * alpha)
        a[:, :] = cand
        f = fc
    for t in range(h_len):
        for i in range(4):
            plan[t, i] = a[t, i]
    return f, f_warm, alpha, evals


def _solve_batch(
    plans, x0, c0, w0, step0, roads, x_front, speeds, params, opts, k, sos, scale, iterations,
    alphas, values, warm_values, evals,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """:func:`solve_window` for every env of a batch (compiled serially and over threads)."""
    for b in nb.prange(plans.shape[0]):
        grad = np.empty((plans.shape[1], 4))
        f, f0, al, ne = solve_window(
            plans[b], x0[b], c0[b], w0[b], step0[b], roads[b : b + 1], x_front, speeds[b],
            params, opts, k, sos, scale, iterations, alphas[b], grad,
        )  # fmt: skip
        values[b] = f
        warm_values[b] = f0
        alphas[b] = al
        evals[b] = ne


_solve_serial, _solve_parallel = serial_and_parallel(_solve_batch)


@nb.njit(cache=True)
def fill_roads(px, pz, count, x_front, dx, roads):  # type: ignore[no-untyped-def]
    """The predicted tracks of each env on the local grid, from its known heights.

    px (n, P) the heights' distances from the front axle [m], ascending over the first
    ``count[b]`` entries of row b; pz (n, 2, P) the left and right heights there [m].
    roads (n, 2, M) receives, at grid point ``i`` (``i dx - x_front`` from the front
    axle), the height linear between the known points, the first one before them and
    the last one beyond them (the road held at its last known height).
    """
    n, _, m = roads.shape
    for b in range(n):
        c = count[b]
        j = 0
        for i in range(m):
            r = i * dx - x_front
            while j + 1 < c and px[b, j + 1] <= r:
                j += 1
            for s in range(2):
                if c == 1 or r <= px[b, 0]:
                    roads[b, s, i] = pz[b, s, 0]
                elif j + 1 >= c:
                    roads[b, s, i] = pz[b, s, c - 1]
                else:
                    span = px[b, j + 1] - px[b, j]
                    f = (r - px[b, j]) / span if span > 1e-12 else 1.0
                    roads[b, s, i] = (1.0 - f) * pz[b, s, j] + f * pz[b, s, j + 1]


# ======================================================================================
# The receding horizon, shared by the three controllers
# ======================================================================================
@dataclass
class PlanState:
    """Per-env memory of a receding horizon (part of SB3's ``state``).

    Attributes:
        plan: (n, H, 4) the commands planned from the next step on (the warm start).
        step: (n,) control steps of the episode so far.
        alpha: (n,) the solver's step length, carried to the next solve.
        memory_x: (n, K) distance behind the front axle of the remembered road [m]
            (NaN: empty slot); memory_z (n, K, 2) its left and right heights.
        reward: (n,) the predicted window reward of the last solve; warm_reward that of
            its warm start.
    """

    plan: np.ndarray
    step: np.ndarray
    alpha: np.ndarray
    memory_x: np.ndarray
    memory_z: np.ndarray
    reward: np.ndarray
    warm_reward: np.ndarray


class RecedingHorizon:
    """The window problem of one configuration and its batched solve.

    Args:
        config: the env's configuration (car, reward, control rate, road grid, episode).
        horizon: window length [control steps], >= 1.
        iterations: gradient evaluations per solve after the warm start's, >= 0.
    """

    def __init__(self, config: RideConfig, horizon: int, iterations: int) -> None:
        self.horizon = check_positive_int("horizon", horizon)
        if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)):
            raise ValueError(f"iterations must be an integer >= 0, got {iterations!r}")
        if iterations < 0:
            raise ValueError(f"iterations must be an integer >= 0, got {iterations!r}")
        self.iterations = int(iterations)
        self.config = config
        k = ec.kernel_constants(config)
        # The window's own kernel constants: the full observation without preview,
        # speed or noise (the observation the kernel writes is not read).
        k[ec.C_OBS_FULL] = 1.0
        k[ec.C_NPREVIEW] = 0.0
        k[ec.C_PREVIEW_REAR] = 0.0
        k[ec.C_NOISE] = 0.0
        k[ec.C_PREVIEW_NOISE] = 0.0
        k[ec.C_OBS_SPEED] = 0.0
        self.k = k
        self.params = vc.param_row(config.vehicle)[None, :].copy()
        self.opts = vc.pack_options(config.model_options)
        self.sos = np.ascontiguousarray(weighting_sos("k", config.control_hz))
        self.scale = ec._SENSOR_SCALE.copy()
        self.x_front = config.vehicle.wheelbase + _BEHIND
        v = config.vehicle
        self.passive_action = damping_to_action(v.passive_damping, v.c_min, v.c_max)

    def new_state(self, batch: int, memory: int = 0) -> PlanState:
        plan = np.broadcast_to(self.passive_action, (batch, self.horizon, 4)).copy()
        return PlanState(
            plan,
            np.zeros(batch, dtype=np.int64),
            np.zeros(batch),
            np.full((batch, memory), np.nan),
            np.zeros((batch, memory, 2)),
            np.zeros(batch),
            np.zeros(batch),
        )

    def restart(self, st: PlanState, start: np.ndarray) -> None:
        """Forget the episodes that restart (``start`` True): passive plan, empty memory."""
        if start.any():
            st.plan[start] = self.passive_action
            st.step[start] = 0
            st.alpha[start] = 0.0
            st.memory_x[start] = np.nan

    def grid_points(self, speeds: np.ndarray) -> int:
        """Points of the local road buffer for the batch's fastest car."""
        reach = self.x_front + self.horizon * self.config.dt * float(np.max(speeds)) + 1.0
        return int(math.ceil(reach / self.config.road_dx)) + 2

    def roads(self, px: np.ndarray, pz: np.ndarray, speeds: np.ndarray) -> np.ndarray:
        """(n, 2, M) float32 predicted tracks from known heights (see :func:`fill_roads`).

        px (n, P) distances from the front axle (NaN: no height), pz (n, 2, P).
        """
        px = np.where(np.isfinite(px), px, np.inf)
        order = np.argsort(px, axis=1, kind="stable")
        sx = np.take_along_axis(px, order, axis=1)
        sz = np.take_along_axis(pz, order[:, None, :], axis=2)
        count = np.isfinite(sx).sum(axis=1)
        roads = np.empty((px.shape[0], 2, self.grid_points(speeds)), dtype=np.float32)
        fill_roads(
            np.ascontiguousarray(sx), np.ascontiguousarray(sz), count, self.x_front,
            self.config.road_dx, roads,
        )  # fmt: skip
        return roads

    def act(
        self,
        st: PlanState,
        x0: np.ndarray,
        c0: np.ndarray,
        w0: np.ndarray,
        px: np.ndarray,
        pz: np.ndarray,
        speeds: np.ndarray,
    ) -> np.ndarray:
        """The first commands (n, 4) float32 from the known state and road heights:
        :meth:`roads`, then :meth:`solve`; ``w0`` (n, filter states) the Wk filter's."""
        n = x0.shape[0]
        roads = self.roads(px, pz, speeds)
        w = np.asarray(w0).reshape(n, self.sos.shape[0], 2)
        return self.solve(st, x0, c0, w, roads, speeds).astype(np.float32)

    def solve(
        self,
        st: PlanState,
        x0: np.ndarray,
        c0: np.ndarray,
        w0: np.ndarray,
        roads: np.ndarray,
        speeds: np.ndarray,
    ) -> np.ndarray:
        """Solve every env's window from its state; return the first commands (n, 4).

        ``st.plan`` holds the warm starts on entry and the shifted plans on return;
        ``st.step`` counts the step.
        """
        n = x0.shape[0]
        values = np.empty(n)
        warm = np.empty(n)
        evals = np.empty(n, dtype=np.int64)
        fn = _solve_parallel if n >= 2 else _solve_serial
        fn(
            st.plan, np.ascontiguousarray(x0, dtype=np.float64),
            np.ascontiguousarray(c0, dtype=np.float64), np.ascontiguousarray(w0, dtype=np.float64),
            st.step, roads, self.x_front, np.ascontiguousarray(speeds, dtype=np.float64),
            self.params, self.opts, self.k, self.sos, self.scale, self.iterations, st.alpha,
            values, warm, evals,
        )  # fmt: skip
        st.reward = values
        st.warm_reward = warm
        first = st.plan[:, 0].copy()
        st.plan[:, :-1] = st.plan[:, 1:]
        st.step += 1
        return first


@dataclass
class MPCState:
    """SB3's ``state`` of ``preview_mpc_kf``: the Kalman filter's and the plan's memory."""

    filter: FilterState
    plan: PlanState


def _check_preview(owner: str, preview: float | None, available: float) -> float:
    """The preview [m] the controller uses: all the observation's (None) or up to it."""
    if preview is None:
        return available
    d = check_nonnegative("preview", preview)
    if d > available + 1e-9:
        raise ValueError(
            f"{owner}: preview must be in [0, {available:g}] m, the observation's preview "
            f"reach (preview_distance with preview_points >= 1); got {d:g}"
        )
    return d


class _HorizonOptions:
    """The receding horizon's options as attributes of a controller that holds one."""

    horizon_solver: RecedingHorizon

    @property
    def horizon(self) -> int:
        return self.horizon_solver.horizon

    @property
    def iterations(self) -> int:
        return self.horizon_solver.iterations


class PreviewMPC(_HorizonOptions, Controller):
    """Semi-active preview MPC on the ``full`` observation (module docstring).

    Args:
        env: what the controller is bound to (a fixed speed, or the ``speed`` channel).
        horizon: window [control steps] (default :data:`DEFAULT_HORIZON`).
        iterations: gradient evaluations per control step (default
            :data:`DEFAULT_ITERATIONS`).
        preview: metres of the observation's preview to use (None: all of it).

    Raises:
        ValueError: a horizon < 1, iterations < 0, a preview beyond the observation's,
            a speed range without the ``speed`` channel, or a layout without a channel
            it reads (naming it and the options that give it).
    """

    name = "preview_mpc"
    reads: tuple[str, ...] = (*STATE_NAMES, *corner_channels("road", "damping"))
    default_env_options: dict[str, Any] = {
        "obs_mode": "full",
        "preview_points": 10,
        "preview_distance": 3.0,
        "preview_rear": True,
    }

    def __init__(
        self,
        env: LayoutSource,
        horizon: int = DEFAULT_HORIZON,
        iterations: int = DEFAULT_ITERATIONS,
        preview: float | None = None,
    ) -> None:
        names, config = resolve_layout(env)
        cfg = config if config is not None else RideConfig()
        wk = tuple(f"comfort_filter_{j}" for j in range(n_filter_states(cfg.control_hz)))
        speed = ("speed",) if "speed" in names else ()
        self.reads = (*type(self).reads, *wk, *preview_channel_names(names), *speed)
        super().__init__(env)
        self.horizon_solver = RecedingHorizon(self.design_config, horizon, iterations)
        points = sum(1 for n in names if n.startswith("preview_left_"))
        reach = cfg.preview_distance if points else 0.0
        self.preview = _check_preview(self.name, preview, reach)
        self._preview_arg = preview
        self._speed = None if speed else fixed_speed(self.design_config, self.name)
        self._rear_preview = any(n.startswith("preview_rear_left_") for n in names)
        self._n_filter = len(wk)
        self._known = self._known_points(points, cfg.preview_distance)
        lw = self.params.wheelbase
        v_lo = self.design_config.speed_range_kmh[0] / 3.6
        self._memory = 0 if self._rear_preview else int(math.ceil((lw + 0.5) / (v_lo * cfg.dt))) + 2

    def gains(self) -> dict[str, Any]:
        out: dict[str, Any] = {"horizon": self.horizon, "iterations": self.iterations}
        if self._preview_arg is not None:
            out["preview"] = self._preview_arg
        return out

    def _known_points(self, points: int, distance: float) -> tuple[np.ndarray, np.ndarray]:
        """(slots (2, P) in :attr:`reads`, positions (P,) from the front axle) of the heights read."""
        lw = self.params.wheelbase
        step = distance / points if points else 0.0
        slots: list[list[int]] = [[], []]
        pos: list[float] = []
        for side, (front, rear) in enumerate((("FL", "RL"), ("FR", "RR"))):
            slots[side] += [self._slot[f"road_{front}"], self._slot[f"road_{rear}"]]
        pos += [0.0, -lw]
        for j in range(points):
            x = step * (j + 1)
            if x > self.preview + 1e-9:
                continue
            for side in (0, 1):
                slots[side].append(self._slot[f"preview_{PREVIEW_SIDES[side]}_{j}"])
            pos.append(x)
            if self._rear_preview:
                for side in (0, 1):
                    slots[side].append(self._slot[f"preview_{PREVIEW_SIDES[2 + side]}_{j}"])
                pos.append(x - lw)
        return np.array(slots), np.array(pos)

    def _speeds(self, read: np.ndarray) -> np.ndarray:
        if self._speed is not None:
            return np.full(read.shape[0], self._speed)
        return read[:, self._slot["speed"]].astype(np.float64)

    def check_state(
        self, state: Any, batch: int, episode_start: Any
    ) -> tuple[PlanState, np.ndarray]:
        if state is None:
            return self.horizon_solver.new_state(batch, self._memory), np.ones(batch, dtype=bool)
        if not isinstance(state, PlanState) or state.plan.shape[0] != batch:
            raise ValueError(
                f"{self.name}: state must be the PlanState this controller returned for a batch "
                f"of {batch} (or None at the first step), got {type(state).__name__}"
            )
        return state, restart_flags(self.name, episode_start, batch)

    def known_road(
        self, read: np.ndarray, st: PlanState, speeds: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The heights known now: distances (n, P) from the front axle and heights (n, 2, P)."""
        slots, pos = self._known
        n = read.shape[0]
        px = np.broadcast_to(pos, (n, pos.size))
        pz = np.stack([read[:, slots[0]], read[:, slots[1]]], axis=1)
        if self._memory:
            # The road under the front wheels, remembered as it passes behind them.
            mx, mz = st.memory_x, st.memory_z
            mx[:, 1:] = mx[:, :-1] + (speeds * self.design_config.dt)[:, None]
            mz[:, 1:] = mz[:, :-1]
            mx[:, 0] = 0.0
            mz[:, 0, 0] = read[:, self._slot["road_FL"]]
            mz[:, 0, 1] = read[:, self._slot["road_FR"]]
            px = np.concatenate([px, -mx[:, 1:]], axis=1)
            pz = np.concatenate([pz, np.moveaxis(mz[:, 1:], 2, 1)], axis=2)
        return px, pz

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction with memory: actions (4,) or (n, 4) float32 and the plan.

        ``state`` is None at the first call or the :class:`PlanState` the last call
        returned; ``episode_start`` (n,) marks the envs whose observation is the first of
        an episode (their plan and memory restart).
        """
        batch, single = self.check_observation(observation)
        read = batch[:, self._columns]
        st, start = self.check_state(state, read.shape[0], episode_start)
        self.horizon_solver.restart(st, start)
        speeds = self._speeds(read)
        x0 = read[:, :14]
        c0 = action_to_damping(self.signals(read, "damping"), self.c_min, self.c_max)
        k0 = self._slot["comfort_filter_0"]
        w0 = read[:, k0 : k0 + self._n_filter]
        px, pz = self.known_road(read, st, speeds)
        a = self.horizon_solver.act(st, x0, c0, w0, px, pz, speeds)
        return (a[0] if single else a), st

    def damping(self, read: np.ndarray) -> np.ndarray:
        raise TypeError(
            f"{self.name} has memory (its plan): call predict(observation, state, "
            "episode_start), which carries it"
        )


class MPC(PreviewMPC):
    """``preview_mpc`` without preview: the ``full`` observation, the rear wheels on the
    road the front wheels passed (remembered), the road ahead of the front wheels held."""

    name = "mpc"
    default_env_options: dict[str, Any] = {"obs_mode": "full"}


class PreviewMPCKF(_HorizonOptions, KalmanLaw):
    """``preview_mpc`` fed by ``preview_lqr_kf``'s Kalman filter, on the ``sensors`` observation.

    Args:
        env: what the controller is bound to (a fixed speed; one road class, whose ISO
            8608 spectrum the filter's road model takes).
        horizon, iterations: as :class:`PreviewMPC`.

    Raises:
        ValueError: as :class:`PreviewMPC`, or a speed range (the filter's register runs
            at one speed).
    """

    name = "preview_mpc_kf"
    speed_dependent = False
    tracks_comfort_filter = True
    default_env_options: dict[str, Any] = {
        "obs_mode": "sensors",
        "preview_points": 10,
        "preview_distance": 3.0,
        "preview_rear": True,
    }

    def __init__(
        self,
        env: LayoutSource,
        horizon: int = DEFAULT_HORIZON,
        iterations: int = DEFAULT_ITERATIONS,
    ) -> None:
        names, config = resolve_layout(env)
        cfg = config if config is not None else RideConfig()
        fixed_speed(cfg, self.name)
        solver = RecedingHorizon(cfg, horizon, iterations)  # options checked before the design
        super().__init__(env, comfort_gain=1.0, control_weight=0.01)
        self.horizon_solver = solver
        model = self.kalman.model
        reg = model.register
        self._speed = reg.dx / cfg.dt
        idx = model.index
        n_inc = reg.n_increments
        # Register heights relative to the front wheels' mean at t_k: r_side = d0 (+-) + C delta.
        h = reg.behind
        cum = np.zeros((reg.behind + reg.ahead + 1, n_inc))
        for j in range(-h, reg.ahead + 1):
            row = cum[j + h]
            if j > 0:
                row[h : h + j] = 1.0
            elif j < 0:
                row[h + j : h] = -1.0
        self._reg_pos = reg.positions
        self._reg = (cum, idx["delta_L"], idx["delta_R"], idx["d0"].start)
        self._zeta = model.zeta.T  # (n, 4): the wheels' road heights
        self._gain = static_road_gain(self.params).T  # q = xi + z @ G^T

    def gains(self) -> dict[str, Any]:
        return {"horizon": self.horizon, "iterations": self.iterations}

    def bind(self, env: LayoutSource) -> PreviewMPCKF:
        return type(self)(env, **self.gains())

    def estimate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(state (n, 14), road distances (n, P), heights (n, 2, P)) from the filter's estimate."""
        z = x @ self._zeta
        state = x[:, :14].copy()
        state[:, :7] += z @ self._gain
        cum, left, right, d0 = self._reg
        dl = x[:, left] @ cum.T + x[:, d0, None]
        dr = x[:, right] @ cum.T - x[:, d0, None]
        px = np.broadcast_to(self._reg_pos, (x.shape[0], self._reg_pos.size))
        return state, px, np.stack([dl, dr], axis=1)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction with memory: actions and the :class:`MPCState`."""
        batch, single = self.check_observation(observation)
        read = batch[:, self._columns]
        n = read.shape[0]
        if state is None:
            st = MPCState(self.new_state(n), self.horizon_solver.new_state(n))
            start = np.ones(n, dtype=bool)
        elif not isinstance(state, MPCState) or state.plan.plan.shape[0] != n:
            raise ValueError(
                f"{self.name}: state must be the MPCState this controller returned for a batch "
                f"of {n} (or None at the first step), got {type(state).__name__}"
            )
        else:
            st = state
            start = restart_flags(self.name, episode_start, n)
        x, _ = self.filter_step(read, st.filter, start)
        w = self.comfort_filter_step(read, st.filter, start)
        self.horizon_solver.restart(st.plan, start)
        x0, px, pz = self.estimate(x)
        c0 = action_to_damping(read[:, self._damp], self.c_min, self.c_max)
        a = self.horizon_solver.act(st.plan, x0, c0, w, px, pz, np.full(n, self._speed))
        return (a[0] if single else a), st
