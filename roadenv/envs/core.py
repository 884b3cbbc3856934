"""The batched RoadRide core: B episodes stepped at once by one fused numba kernel.

:class:`RideCore` owns every per-episode array (vehicle state, road buffers,
comfort-filter state, counters) and steps them all in one compiled call. The single
env (B = 1), the Gymnasium vector env and the SB3 VecEnv are thin adapters over it,
so there is exactly one implementation of the physics, the reward and the
observation. The equations of motion are those of :mod:`roadenv.vehicle.core`
(called from the kernel, not copied); the comfort filter is
:func:`roadenv.comfort.streaming.sos_filter_sample`, the road under the wheels
:mod:`roadenv.road.lookup`, the damper command map :mod:`roadenv.vehicle.damper` and
the static start :func:`roadenv.vehicle.model.static_road_gain`.

Randomness: each episode draws its road class, speed, payload, sensor-noise seed,
road (on a measured road: its start offset instead) and then the obstacles' positions
and sides (in that order, each only when it varies) from the generator of its own
env slot, so env ``i`` of a batch seeded ``s + i`` and a single env seeded ``s + i``
see the same episodes, and a config without a measured road or obstacles draws what
it drew before they existed.

Roads. The random road is one periodic buffer per env (``road[b]``, two float32
tracks over the episode's length: about 4,000 samples each at the defaults, 32 kB per
env), which dominates the per-env memory. A measured road (``road_file``) is loaded
once, made periodic by :func:`roadenv.road.loop.loop_road` (a raised-cosine joint),
and shared: ``road`` is then a read-only view of one (2, M) copy with a zero stride
over the envs (the kernels read the same memory as one row,
:attr:`RideCore.kernel_road`), and each episode starts at its own offset ``start[b]``
on it. With
obstacles on a measured road every env needs its own copy (B x 8 M bytes). The
obstacles are sampled on the grid of the buffer, relative to the episode's start
(:meth:`RideCore._place_obstacles`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba as nb
import numpy as np

from roadenv._numba import announce_compilation, serial_and_parallel
from roadenv.comfort.iso2631 import weighting_sos
from roadenv.comfort.streaming import sos_filter_sample
from roadenv.envs.config import OBSTACLE_MARGIN, RideConfig, check_obstacle_reach
from roadenv.envs.observation import (
    FULL_DAMPING,
    FULL_FILTER,
    FULL_ROAD,
    FULL_STATE,
    N_FULL_BASE,
    N_SENSORS,
    OBS_BODY_ACC,
    OBS_BODY_VEL,
    OBS_DAMPING,
    OBS_DEFLECTION,
    OBS_DEFLECTION_RATE,
    OBS_PITCH_RATE,
    OBS_ROLL_RATE,
    SENSOR_CHANNELS,
    observation_channels,
)
from roadenv.road.io import load_four_wheel_road
from roadenv.road.iso8608 import RoadSpectrum
from roadenv.road.lookup import track_at, wheel_heights
from roadenv.road.loop import loop_road
from roadenv.road.obstacles import Obstacle, obstacle_tracks
from roadenv.road.profile import FourWheelRoad
from roadenv.road.synthesis import prepare_lr_synthesis
from roadenv.vehicle import core as vc
from roadenv.vehicle import damper
from roadenv.vehicle.damper import action_to_damping_kernel, normalised_damping_kernel
from roadenv.vehicle.model import static_road_gain

# --- reward terms and raw signals per env (columns of RideCore.terms) -----------------
T_REWARD = 0  # the reward: minus the sum of the weighted terms below
T_COMFORT = 1  # comfort * (a_w / comfort_ref)^2
T_ROLL = 2  # roll * (roll / roll_ref)^2
T_TYRE = 3  # tyre * mean((F_t / F_static)^2) / tyre_ref^2
T_TRAVEL = 4  # travel * mean((d / travel_limit)^2) / travel_ref^2
T_BUMP = 5  # bump * number of wheels on a bump stop
T_TERMINAL = 6  # terminal penalty (only on a terminating step)
T_WEIGHTED_ACC = 7  # raw: Wk-weighted heave acceleration a_w [m/s^2]
N_TERMS = 8
TERM_NAMES = ("comfort", "roll", "tyre", "travel", "bump", "terminal")

# --- flags per env ---------------------------------------------------------------------
F_TERMINATED, F_TRUNCATED, F_LIFTOFF, F_OVERTRAVEL = 0, 1, 2, 3
N_FLAGS = 4

# --- counters per env -----------------------------------------------------------------
K_STEP, K_AIRBORNE = 0, 1

# --- constants vector -----------------------------------------------------------------
(
    C_DT,
    C_H,
    C_NSUB,
    C_CMIN,
    C_CMAX,
    C_WHEELBASE,
    C_DX,
    C_W_COMFORT,
    C_W_ROLL,
    C_W_TYRE,
    C_W_TRAVEL,
    C_W_BUMP,
    C_REF_COMFORT,
    C_REF_ROLL,
    C_REF_TYRE,
    C_REF_TRAVEL,
    C_OVERTRAVEL,
    C_LIFT_STEPS,
    C_NSTEPS,
    C_OBS_FULL,
    C_NPREVIEW,
    C_PREVIEW_D,
    C_PREVIEW_REAR,
    C_NOISE,
    C_TERMINAL,
    C_OBS_SPEED,
    C_PREVIEW_NOISE,
) = range(27)
N_CONST = 27

#: Penalty per remaining control step when an episode terminates on a physical failure:
#: three times the nominal passive cost per step, so that ending an episode early never
#: pays.
TERMINAL_PENALTY_PER_STEP = 3.0

# --- observation layout (names and indices: roadenv.envs.observation) ---------------------
_SENSOR_SCALE = np.array([s for _, _, s in SENSOR_CHANNELS])


# ======================================================================================
# Kernel
# ======================================================================================
@nb.njit(cache=True, inline="always")
def _road_row(road, b):  # type: ignore[no-untyped-def]
    """The row of ``road`` env ``b`` drives on: its own, or row 0 of a shared road."""
    return b if road.shape[0] > 1 else 0


@nb.njit(cache=True, inline="always")
def _gauss(noise, b, stream):  # type: ignore[no-untyped-def]
    """A standard normal from env b's own xorshift64* stream ``stream`` (Box-Muller).

    Stream 0 is the sensors' noise, stream 1 the preview sensor's: independent, so
    turning one on leaves the other's draws as they were.
    """
    s = noise[b, stream]
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    u1 = ((s * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    u2 = ((s * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    noise[b, stream] = s
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@nb.njit(cache=True)
def _observe(b, state, c_act, pos, wk, params, k, road, out, obs, noise, scale):  # type: ignore[no-untyped-def]
    """Write env b's observation from its state and the outputs row ``out[b]``."""
    o = obs[b]
    r = out[b]
    cmin = k[C_CMIN]
    cmax = k[C_CMAX]
    if k[C_OBS_FULL] != 0.0:
        for j in range(14):
            o[FULL_STATE + j] = state[b, j]
        for i in range(4):
            o[FULL_ROAD + i] = r[vc.OUT_ROAD + i]
            o[FULL_DAMPING + i] = normalised_damping_kernel(c_act[b, i], cmin, cmax)
        nsec = wk.shape[1]
        for j in range(nsec):
            o[FULL_FILTER + 2 * j] = wk[b, j, 0]
            o[FULL_FILTER + 2 * j + 1] = wk[b, j, 1]
        base = N_FULL_BASE + 2 * nsec
    else:
        for i in range(4):
            o[OBS_BODY_ACC + i] = r[vc.OUT_CORNER_ACC + i]
            o[OBS_BODY_VEL + i] = r[vc.OUT_CORNER_VEL + i]
            o[OBS_DEFLECTION + i] = r[vc.OUT_DEFLECTION + i]
            o[OBS_DEFLECTION_RATE + i] = r[vc.OUT_DEFLECTION_RATE + i]
            o[OBS_DAMPING + i] = normalised_damping_kernel(c_act[b, i], cmin, cmax)
        o[OBS_PITCH_RATE] = state[b, vc.STATE_PITCH_RATE]
        o[OBS_ROLL_RATE] = state[b, vc.STATE_ROLL_RATE]
        sigma = k[C_NOISE]
        if sigma > 0.0:
            for j in range(N_SENSORS):
                if scale[j] > 0.0:
                    o[j] += sigma * scale[j] * _gauss(noise, b, 0)
        base = N_SENSORS
    n_prev = int(k[C_NPREVIEW])
    if n_prev > 0:
        rb = _road_row(road, b)
        step = k[C_PREVIEW_D] / n_prev
        for j in range(n_prev):
            xa = pos[b, 0] + (j + 1) * step
            o[base + j] = track_at(road[rb, 0], k[C_DX], xa)
            o[base + n_prev + j] = track_at(road[rb, 1], k[C_DX], xa)
            if k[C_PREVIEW_REAR] != 0.0:
                xr = xa - k[C_WHEELBASE]
                o[base + 2 * n_prev + j] = track_at(road[rb, 0], k[C_DX], xr)
                o[base + 3 * n_prev + j] = track_at(road[rb, 1], k[C_DX], xr)
        sigma = k[C_PREVIEW_NOISE]
        if sigma > 0.0:  # a preview sensor's height error, on its own stream
            n_sides = 4 if k[C_PREVIEW_REAR] != 0.0 else 2
            for j in range(n_sides * n_prev):
                o[base + j] += sigma * _gauss(noise, b, 1)
    if k[C_OBS_SPEED] != 0.0:  # the last channel (SPEED_CHANNEL)
        o[o.shape[0] - 1] = pos[b, 1]


@nb.njit(cache=True, inline="always")
def _end_of_step(
    b, state, pos, wk, cnt, params, opts, k, sos, road, c_act, out, obs, terms, flags, noise, scale
):  # type: ignore[no-untyped-def]
    """Reward terms, episode end and observation of env b after its physics step."""
    r = out[b]
    p = params[b]
    aw = sos_filter_sample(sos, wk, b, r[vc.OUT_HEAVE_ACC])  # ISO 2631-1 Wk, causal
    t = terms[b]
    t[T_WEIGHTED_ACC] = aw
    t[T_COMFORT] = k[C_W_COMFORT] * (aw / k[C_REF_COMFORT]) ** 2
    t[T_ROLL] = k[C_W_ROLL] * (state[b, vc.STATE_ROLL] / k[C_REF_ROLL]) ** 2
    tyre = 0.0
    travel = 0.0
    bump = 0.0
    airborne = False
    over = False
    limit = opts[vc.O_LIMIT]
    for i in range(4):
        ft = r[vc.OUT_TYRE_FORCE + i]
        f0 = p[vc.P_STATIC_LOAD + i]
        tyre += (ft / f0) ** 2
        d = r[vc.OUT_DEFLECTION + i]
        travel += (d / limit) ** 2
        if r[vc.OUT_BUMP_FORCE + i] != 0.0:
            bump += 1.0
        if ft <= -f0:
            airborne = True
        if abs(d) > limit + k[C_OVERTRAVEL]:
            over = True
    t[T_TYRE] = k[C_W_TYRE] * 0.25 * tyre / k[C_REF_TYRE] ** 2
    t[T_TRAVEL] = k[C_W_TRAVEL] * 0.25 * travel / k[C_REF_TRAVEL] ** 2
    t[T_BUMP] = k[C_W_BUMP] * bump
    # Episode end.
    cnt[b, K_STEP] += 1
    if airborne:
        cnt[b, K_AIRBORNE] += 1
    else:
        cnt[b, K_AIRBORNE] = 0
    liftoff = cnt[b, K_AIRBORNE] >= k[C_LIFT_STEPS]
    terminated = liftoff or over
    flags[b, F_LIFTOFF] = liftoff
    flags[b, F_OVERTRAVEL] = over
    flags[b, F_TERMINATED] = terminated
    flags[b, F_TRUNCATED] = (not terminated) and cnt[b, K_STEP] >= k[C_NSTEPS]
    t[T_TERMINAL] = k[C_TERMINAL] * (k[C_NSTEPS] - cnt[b, K_STEP]) if terminated else 0.0
    t[T_REWARD] = -(t[T_COMFORT] + t[T_ROLL] + t[T_TYRE] + t[T_TRAVEL] + t[T_BUMP] + t[T_TERMINAL])
    _observe(b, state, c_act, pos, wk, params, k, road, out, obs, noise, scale)


#: Entries of :func:`reward_gradient`'s output: dr/d(a_w), dr/d(roll), dr/dF_t (4), dr/dd (4).
G_AW, G_ROLL, G_TYRE, G_DEFLECTION = 0, 1, 2, 6
N_GRAD = 10


@nb.njit(cache=True)
def reward_gradient(aw, roll, tyre_force, deflection, p, opts, k, g):  # type: ignore[no-untyped-def]
    """Gradient of one step's reward (:func:`_end_of_step`) with respect to its signals.

    aw the Wk-weighted heave acceleration, roll the roll angle, tyre_force (4) the
    dynamic tyre forces, deflection (4) the suspension deflections, p the car's
    parameter row, opts the vehicle options, k the constants vector. Writes g
    (N_GRAD,) at :data:`G_AW`, :data:`G_ROLL`, :data:`G_TYRE` and :data:`G_DEFLECTION`.
    The bump term counts wheels on a stop and the terminal term is a constant: both
    are piecewise constant, so their derivative is zero almost everywhere.
    """
    g[G_AW] = -2.0 * k[C_W_COMFORT] * aw / k[C_REF_COMFORT] ** 2
    g[G_ROLL] = -2.0 * k[C_W_ROLL] * roll / k[C_REF_ROLL] ** 2
    limit = opts[vc.O_LIMIT]
    for i in range(4):
        f0 = p[vc.P_STATIC_LOAD + i]
        g[G_TYRE + i] = -k[C_W_TYRE] * 0.5 * tyre_force[i] / (f0 * f0 * k[C_REF_TYRE] ** 2)
        g[G_DEFLECTION + i] = (
            -k[C_W_TRAVEL] * 0.5 * deflection[i] / (limit * limit * k[C_REF_TRAVEL] ** 2)
        )


# Not inlined into the loops below: the serial and the threaded loop call one compiled
# block, which saves about a third of their compile time (the threaded loop's parfor
# passes no longer see the whole step) at no measurable cost (one call per BLOCK envs).
@nb.njit(cache=True)
def _step_block(
    blk,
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
    action,
    out,
    obs,
    terms,
    flags,
    noise,
    scale,
):  # type: ignore[no-untyped-def]
    """One control step of the envs of block ``blk`` (BLOCK envs, SIMD over the block)."""
    n_sub = int(k[C_NSUB])
    h = k[C_H]
    cmin = k[C_CMIN]
    cmax = k[C_CMAX]
    dx = k[C_DX]
    wheelbase = k[C_WHEELBASE]
    b0 = blk * vc.BLOCK
    n = min(vc.BLOCK, state.shape[0] - b0)
    xb, cb, pb, ccb, rb, ob, w = vc.new_block(2 * n_sub + 1)
    vc.load_block(state, c_act, params, b0, n, xb, cb, pb)
    for j in range(n):
        b = b0 + j
        for i in range(4):  # action in [-1, 1] (clipped) -> coefficient in [c_min, c_max]
            ccb[i, j] = action_to_damping_kernel(action[b, i], cmin, cmax)
        # Road under the wheels at every RK4 stage time; rear wheels one wheelbase back.
        v = pos[b, 1]
        for s in range(2 * n_sub + 1):
            xs = pos[b, 0] + 0.5 * s * h * v
            rb[s, 0, j], rb[s, 1, j], rb[s, 2, j], rb[s, 3, j] = wheel_heights(
                road[_road_row(road, b)], dx, xs, wheelbase
            )
    vc.advance_block(xb, cb, pb, opts, ccb, rb, h, n_sub, w, ob, n)
    vc.store_block(state, c_act, out, b0, n, xb, cb, ob)
    for j in range(n):
        b = b0 + j
        pos[b, 0] += n_sub * h * pos[b, 1]
        _end_of_step(
            b,
            state,
            pos,
            wk,
            cnt,
            params,
            opts,
            k,
            sos,
            road,
            c_act,
            out,
            obs,
            terms,
            flags,
            noise,
            scale,
        )


def _step_blocks(
    state, c_act, pos, wk, cnt, params, opts, k, sos, road, action, out, obs, terms, flags,
    noise, scale,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """One control step of every env: the loop over blocks, compiled twice below."""
    for blk in nb.prange((state.shape[0] + vc.BLOCK - 1) // vc.BLOCK):
        # prange's index is unsigned in the threaded loop: cast, for one block signature.
        _step_block(
            np.int64(blk), state, c_act, pos, wk, cnt, params, opts, k, sos, road, action,
            out, obs, terms, flags, noise, scale,
        )  # fmt: skip


#: The step of small batches (one thread) and of batches of at least
#: ``vc.PARALLEL_MIN_BATCH`` envs (numba threads over the blocks), from one source.
_step_serial, _step_parallel = serial_and_parallel(_step_blocks)


@nb.njit(cache=True)
def _reset_observe(
    idx, state, c_act, pos, wk, params, opts, k, road, static_gain, out, obs, noise, scale
):  # type: ignore[no-untyped-def]
    """Place each car of ``idx`` in static equilibrium on its road and observe it.

    The static deflection under road offsets z_r is q = K^-1 [0; K_t] z_r
    (``static_gain`` of :func:`roadenv.vehicle.model.static_road_gain`, independent of
    the payload); the car starts at rest.
    """
    zr = np.empty(4)
    for b in idx:
        zr[0], zr[1], zr[2], zr[3] = wheel_heights(
            road[_road_row(road, b)], k[C_DX], pos[b, 0], k[C_WHEELBASE]
        )
        for j in range(7):
            acc = 0.0
            for i in range(4):
                acc += static_gain[j, i] * zr[i]
            state[b, j] = acc
        vc.outputs(state[b], c_act[b], params[b], opts, zr, out[b])
        _observe(b, state, c_act, pos, wk, params, k, road, out, obs, noise, scale)


# ======================================================================================
# The batched core
# ======================================================================================
class RideCore:
    """B RoadRide-v0 episodes in flat arrays, stepped by one compiled kernel.

    Not a Gym env itself: :class:`roadenv.envs.RoadRideEnv`,
    :class:`roadenv.envs.RoadRideVectorEnv` and :class:`roadenv.envs.RoadRideSB3VecEnv`
    wrap it. After :meth:`reset` or :meth:`step` the public arrays hold the latest
    values: ``obs`` (B, obs_dim) float32, ``terms`` (B, N_TERMS) (``terms[:, T_REWARD]``
    is the reward), ``flags`` (B, N_FLAGS) and ``out`` (B, N_OUT) vehicle outputs.
    """

    def __init__(self, config: RideConfig, batch_size: int) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
        cfg = config
        self.config = cfg
        self.batch_size = b = int(batch_size)
        self._sos = np.ascontiguousarray(weighting_sos("k", cfg.control_hz))
        n_sec = self._sos.shape[0]
        self.channels = observation_channels(cfg)
        self.obs_dim = len(self.channels)
        #: The measured road (periodic, its tracks as one read-only (2, M) float32 array),
        #: or None for the random road.
        self.measured: np.ndarray | None = None
        #: The kernels' (1, 2, M) array of a shared measured road; ``measured`` is a
        #: read-only view of its row (one copy in memory).
        self._shared_road: np.ndarray | None = None
        if cfg.road_file is not None:
            looped = measured_road(cfg)
            self._share(np.stack([looped.left, looped.right]).astype(np.float32))
            self.n_road = int(looped.n_samples)
        else:
            self.n_road = _road_samples(cfg.road_length, cfg.road_dx)
        self._opts = vc.pack_options(cfg.model_options)
        self._base_row = vc.param_row(cfg.vehicle)
        self._k = self._constants()
        self._scale = _SENSOR_SCALE.copy()
        # Static deflection under road offsets: q = K^-1 [0; K_t] z_road (any payload).
        self._static_gain = static_road_gain(cfg.vehicle)
        self._synthesis = (
            []
            if self.measured is not None
            else [
                prepare_lr_synthesis(
                    RoadSpectrum.from_class(c),
                    cfg.coherence,
                    self.n_road,
                    cfg.road_dx,
                    cfg.compensate,
                    road_class=c,
                    track=cfg.vehicle.track,
                )
                for c in cfg.road_classes
            ]
        )
        # Per-env arrays.
        self.state = np.zeros((b, vc.N_STATE))
        self.c_act = np.zeros((b, 4))
        self.pos = np.zeros((b, 2))  # front-axle distance [m], speed [m/s]
        self.wk = np.zeros((b, n_sec, 2))
        self.counters = np.zeros((b, 2), dtype=np.int64)
        self.params = np.tile(self._base_row, (b, 1))
        self.road = self._road_buffers()
        self.start = np.zeros(b)  # front-axle distance at the episode's start [m]
        #: The obstacles of each env's episode (positions from its start), as placed.
        self.episode_obstacles: list[tuple[Obstacle, ...]] = [() for _ in range(b)]
        #: The noise generators' states: (B, 2), the sensors' and the preview's streams.
        self.noise = np.ones((b, 2), dtype=np.uint64)
        self.road_class_index = np.zeros(b, dtype=np.int64)
        self.payload = np.zeros(b)
        self.out = np.zeros((b, vc.N_OUT))
        self.obs = np.zeros((b, self.obs_dim), dtype=np.float32)
        self.terms = np.zeros((b, N_TERMS))
        self.flags = np.zeros((b, N_FLAGS), dtype=np.bool_)
        self._action = np.zeros((b, 4))
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(b)]
        # Kernels not yet checked against numba's on-disk cache (announce_compilation).
        self._unchecked = {"reset", "step"}

    # ----------------------------------------------------------------------------------
    def _constants(self) -> np.ndarray:
        return kernel_constants(self.config)

    @property
    def road_period(self) -> float:
        """Period of the road buffer [m] (the road repeats after it)."""
        return self.n_road * self.config.road_dx

    @property
    def kernel_road(self) -> np.ndarray:
        """The road array the kernels read: :attr:`road`, or for a shared measured road
        its one (1, 2, M) row, which every env reads (``_road_row``).

        Always C-contiguous and writable float32, so the kernels compile one signature
        for the random and the measured road, one env or many.
        """
        if self.measured is None or self.config.obstacles:
            return self.road
        assert self._shared_road is not None
        return self._shared_road

    def road_row(self, b: int) -> np.ndarray:
        """The (2, M) tracks env ``b`` drives on, as the kernels read them."""
        road = self.kernel_road
        return road[b if road.shape[0] > 1 else 0]

    def _share(self, tracks: np.ndarray) -> None:
        """Hold the measured (2, M) tracks once: the kernels' writable (1, 2, M) array,
        and :attr:`measured` a read-only view of its row."""
        self._shared_road = np.array(tracks[None], dtype=np.float32)
        view = self._shared_road[0]
        view.setflags(write=False)
        self.measured = view

    def _road_buffers(self) -> np.ndarray:
        """The (B, 2, n_road) float32 road of every env: own buffers, or the shared view."""
        b = self.batch_size
        if self.measured is None:
            return np.zeros((b, 2, self.n_road), dtype=np.float32)
        if self.config.obstacles:
            return np.empty((b, 2, self.n_road), dtype=np.float32)
        return np.broadcast_to(self.measured, (b, 2, self.n_road))

    def _place_obstacles(self, i: int) -> None:
        """Draw env i's obstacles and add them to its road, relative to its start.

        Each obstacle's position (if a range) and side (if ``"random"``) are drawn in
        the order of ``config.obstacles``. The closed forms of
        :mod:`roadenv.road.obstacles` are sampled at the grid points of the periodic
        buffer, at their distance past the start, (x_k - start) mod period, so the
        front wheels meet an obstacle at ``position`` past the start and the rear
        wheels, reading the same tracks a wheelbase back, ``position + wheelbase``. A
        step comes back to the road's level over the first half of the
        :data:`OBSTACLE_MARGIN` metre before the stretch the rear wheels start on (the
        road stays periodic; no wheel reaches it within an episode, and the rear
        wheels start at least half a metre from it).
        """
        cfg = self.config
        rng = self.rngs[i]
        placed: list[Obstacle] = []
        returns: list[Obstacle] = []
        period = self.road_period
        back = period - cfg.vehicle.wheelbase - OBSTACLE_MARGIN
        for spec in cfg.obstacles:
            lo, hi = spec.position_range
            position = rng.uniform(lo, hi) if hi > lo else lo
            side = ("left", "right")[int(rng.integers(2))] if spec.side == "random" else spec.side
            ob = spec.obstacle(position, side)
            placed.append(ob)
            if ob.kind == "step":
                returns.append(Obstacle("step", back, -ob.height, 0.5 * OBSTACLE_MARGIN, side))
        x = np.mod(cfg.road_dx * np.arange(self.n_road) - self.start[i], period)
        extra = obstacle_tracks(x, placed + returns)
        base = self.measured if self.measured is not None else self.road[i]
        self.road[i] = (base.astype(np.float64) + extra).astype(np.float32)
        self.episode_obstacles[i] = tuple(placed)

    def __getstate__(self) -> dict[str, object]:
        state = self.__dict__.copy()
        if self.measured is not None and not self.config.obstacles:
            state["road"] = None  # the shared view: rebuilt, not copied B times
        state["_shared_road"] = None  # rebuilt from measured, of which it is the owner
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        if self.measured is not None:
            self._share(self.measured)
        else:
            self._shared_road = None
        if self.road is None:
            self.road = self._road_buffers()

    # ----------------------------------------------------------------------------------
    def reset(self, indices: Sequence[int] | np.ndarray | None = None) -> None:
        """Start new episodes in the given env slots (all by default).

        Draws from ``self.rngs[i]`` in a fixed order: road class, speed, payload,
        noise seed, then the road itself (on a measured road: the start offset,
        uniform over its period), then each obstacle's position and side (those
        that vary).
        """
        cfg = self.config
        idx = np.arange(self.batch_size) if indices is None else np.asarray(indices, dtype=np.int64)
        if idx.size == 0:
            return
        classes = cfg.road_classes
        v_lo, v_hi = cfg.speed_range_kmh
        m_lo, m_hi = cfg.payload_range_kg
        for i in idx:
            rng = self.rngs[i]
            self.road_class_index[i] = rng.integers(len(classes)) if len(classes) > 1 else 0
            self.pos[i, 1] = (rng.uniform(v_lo, v_hi) if v_hi > v_lo else v_lo) / 3.6
            self.payload[i] = rng.uniform(m_lo, m_hi) if m_hi > m_lo else m_lo
            self.noise[i] = _noise_streams(int(rng.integers(1, 2**63)))
        for ci, synthesis in enumerate(self._synthesis):
            group = idx[self.road_class_index[idx] == ci]
            if group.size:
                self.road[group] = synthesis.generate([self.rngs[i] for i in group], np.float32)
        if self.measured is not None:
            for i in idx:
                self.start[i] = self.rngs[i].uniform(0.0, self.road_period)
        if cfg.obstacles:
            for i in idx:
                self._place_obstacles(int(i))
        for i in idx:
            if self.payload[i] != 0.0:
                self.params[i] = vc.param_row(cfg.vehicle.with_payload(float(self.payload[i])))
            else:
                self.params[i] = self._base_row
        self.pos[idx, 0] = self.start[idx]
        self.counters[idx] = 0
        self.wk[idx] = 0.0
        self.c_act[idx] = cfg.vehicle.passive_damping
        self.flags[idx] = False
        self.terms[idx] = 0.0
        self.state[idx] = 0.0
        if "reset" in self._unchecked:
            announce_compilation(_reset_observe)
            self._unchecked.discard("reset")
        _reset_observe(
            idx, self.state, self.c_act, self.pos, self.wk, self.params, self._opts, self._k,
            self.kernel_road, self._static_gain, self.out, self.obs, self.noise, self._scale,
        )  # fmt: skip

    def step(self, actions: np.ndarray) -> None:
        """Advance every env by one control step under ``actions`` (B, 4) in [-1, 1].

        Values outside the box are clipped; any other shape, NaN or infinite values
        raise ValueError (an array is never reshaped: a (4, 2) array for two envs
        would scramble the corners).
        """
        a = np.asarray(actions)
        if a.shape != (self.batch_size, 4):
            raise ValueError(
                f"actions must have shape ({self.batch_size}, 4), one row of four damper "
                f"commands (FL, FR, RL, RR) per env; got shape {a.shape}"
            )
        self._action[:] = a  # the kernel's float64 copy; the state is untouched until it runs
        if not _all_finite(self._action):
            raise ValueError("action must be finite: NaN or infinite damper command given")
        fn = _step_parallel if self.batch_size >= vc.PARALLEL_MIN_BATCH else _step_serial
        if "step" in self._unchecked:
            announce_compilation(fn)
            self._unchecked.discard("step")
        fn(
            self.state, self.c_act, self.pos, self.wk, self.counters, self.params, self._opts,
            self._k, self._sos, self.kernel_road, self._action, self.out, self.obs, self.terms,
            self.flags, self.noise, self._scale,
        )  # fmt: skip

    # ----------------------------------------------------------------------------------
    @property
    def reward(self) -> np.ndarray:
        return self.terms[:, T_REWARD]

    @property
    def terminated(self) -> np.ndarray:
        return self.flags[:, F_TERMINATED]

    @property
    def truncated(self) -> np.ndarray:
        return self.flags[:, F_TRUNCATED]

    def damping(self) -> np.ndarray:
        """Actual damper coefficients (B, 4) [N s/m]."""
        return self.c_act

    def action_to_damping(self, action: np.ndarray) -> np.ndarray:
        """The coefficient [N s/m] a normalised action in [-1, 1] commands (clipped to the
        box): :func:`roadenv.vehicle.damper.action_to_damping` for this config's car."""
        v = self.config.vehicle
        return damper.action_to_damping(np.asarray(action), v.c_min, v.c_max)

    def damping_to_action(self, damping: np.ndarray) -> np.ndarray:
        """The normalised action that commands ``damping`` [N s/m] (clipped to the box):
        :func:`roadenv.vehicle.damper.damping_to_action` for this config's car."""
        v = self.config.vehicle
        return damper.damping_to_action(np.asarray(damping, dtype=float), v.c_min, v.c_max)


#: Up to this many values, a Python loop checks them faster than a numpy reduction.
_FEW_VALUES = 64


def _all_finite(x: np.ndarray) -> bool:
    """Whether every value of the float64 array ``x`` is finite (neither NaN nor infinite)."""
    if x.size <= _FEW_VALUES:  # a single env's four commands: no numpy call per step
        return all(map(math.isfinite, x.ravel().tolist()))
    return bool(np.isfinite(x).all())


def kernel_constants(config: RideConfig) -> np.ndarray:
    """The constants vector (N_CONST,) the kernels read (``C_*``) for one configuration."""
    cfg = config
    w = cfg.reward
    k = np.zeros(N_CONST)
    k[C_DT] = cfg.dt
    k[C_H] = cfg.h
    k[C_NSUB] = cfg.substeps
    k[C_CMIN] = cfg.vehicle.c_min
    k[C_CMAX] = cfg.vehicle.c_max
    k[C_WHEELBASE] = cfg.vehicle.wheelbase
    k[C_DX] = cfg.road_dx
    k[C_W_COMFORT] = w.comfort
    k[C_W_ROLL] = w.roll
    k[C_W_TYRE] = w.tyre
    k[C_W_TRAVEL] = w.travel
    k[C_W_BUMP] = w.bump
    k[C_REF_COMFORT] = w.comfort_ref
    k[C_REF_ROLL] = w.roll_ref
    k[C_REF_TYRE] = w.tyre_ref
    k[C_REF_TRAVEL] = w.travel_ref
    k[C_OVERTRAVEL] = cfg.overtravel
    k[C_LIFT_STEPS] = max(1, int(round(cfg.liftoff_seconds * cfg.control_hz)))
    k[C_NSTEPS] = cfg.n_steps
    k[C_OBS_FULL] = 1.0 if cfg.obs_mode == "full" else 0.0
    k[C_NPREVIEW] = cfg.preview_points
    k[C_PREVIEW_D] = cfg.preview_distance
    k[C_PREVIEW_REAR] = 1.0 if cfg.preview_rear else 0.0
    k[C_NOISE] = cfg.sensor_noise
    k[C_TERMINAL] = TERMINAL_PENALTY_PER_STEP
    k[C_OBS_SPEED] = 1.0 if cfg.observe_speed else 0.0
    k[C_PREVIEW_NOISE] = cfg.preview_noise
    return k


def measured_road(config: RideConfig) -> FourWheelRoad:
    """The measured road of ``config.road_file`` as the env drives it: periodic, on its grid.

    The file is read by :func:`roadenv.road.io.load_four_wheel_road` at the env's
    ``road_dx`` for the car's wheelbase and track (a .crg is evaluated at v =
    +-track/2), then made periodic with a raised-cosine joint of ``road_joint`` metres
    (:func:`roadenv.road.loop.loop_road`; a periodic .crg is kept as it is).

    Raises:
        ValueError: naming ``road_file`` (and the file): unreadable, bad or too short;
            or naming ``obstacles[i]`` if one does not fit on its period.
    """
    cfg = config
    if cfg.road_file is None:
        raise ValueError("config.road_file is None: the config drives the random road")
    try:
        road = load_four_wheel_road(
            cfg.road_file, wheelbase=cfg.vehicle.wheelbase, track=cfg.vehicle.track, dx=cfg.road_dx
        )
        looped = loop_road(road, cfg.road_joint)
    except ValueError as exc:
        raise ValueError(f"road_file: {exc}") from exc
    check_obstacle_reach(
        cfg.obstacles,
        looped.period - cfg.vehicle.wheelbase - OBSTACLE_MARGIN,
        f"the measured road's period {looped.period:g} m less one wheelbase and "
        f"{OBSTACLE_MARGIN:g} m",
    )
    return looped


def _noise_streams(seed: int) -> np.ndarray:
    """The two noise streams' start states from one drawn seed: the sensors' stream starts
    at the seed itself (as before the preview stream existed), the preview's at its
    SplitMix64 hash (never 0, which xorshift cannot leave)."""
    mask = (1 << 64) - 1
    z = (seed + 0x9E3779B97F4A7C15) & mask
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    z ^= z >> 31
    return np.array([seed, z or 1], dtype=np.uint64)


def _road_samples(length: float, dx: float) -> int:
    """Samples of a periodic road of at least ``length`` metres, a fast FFT size."""
    from scipy.fft import next_fast_len

    return int(next_fast_len(int(math.ceil(length / dx)), real=True))
