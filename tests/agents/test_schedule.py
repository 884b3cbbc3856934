"""Speed scheduling (agents.schedule): the grid, the binding, and the scheduled law is
the law designed for each env's speed, command for command, through episode ends."""

from __future__ import annotations

import numpy as np
import pytest

from agents import make_agent
from agents.kalman import PreviewLQRKF
from agents.residual import LEAD_CHANNEL, ROUGHNESS_CHANNEL, ROUGHNESS_SECONDS, ResidualBase
from agents.schedule import ScheduledLaw, ScheduleState, is_scheduled, schedule_speeds
from roadenv.envs.config import make_config
from roadenv.envs.vector import RoadRideVectorEnv

PREVIEW = {"preview_points": 4, "preview_distance": 1.0, "preview_rear": True}
# Three designs (60, 65, 70 km/h) and 0.3 s episodes: every env crosses episode ends.
DRAWN = {**PREVIEW, "speed_kmh": (60.0, 70.0), "observe_speed": True, "episode_seconds": 0.3}


def test_the_grid_holds_both_ends_and_the_multiples_of_the_step_between() -> None:
    assert schedule_speeds(40.0, 110.0) == tuple(float(v) for v in range(40, 111, 5))
    assert schedule_speeds(42.0, 58.0) == (42.0, 45.0, 50.0, 55.0, 58.0)
    assert schedule_speeds(42.0, 44.0) == (42.0, 44.0)
    assert schedule_speeds(50.0, 50.0) == (50.0,)
    assert schedule_speeds(40.0, 110.0, step=10.0) == tuple(float(v) for v in range(40, 111, 10))
    with pytest.raises(ValueError, match="step"):
        schedule_speeds(40.0, 110.0, step=0.0)
    with pytest.raises(ValueError, match="low <= high"):
        schedule_speeds(80.0, 60.0)


@pytest.mark.integration
def test_make_agent_schedules_a_speed_dependent_law_only_when_the_speed_is_observed() -> None:
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))
    assert isinstance(law, ScheduledLaw) and law.name == "preview_lqr_kf"
    assert law.speeds == (60.0, 65.0, 70.0)
    assert law.reads[-1] == "speed"
    assert law.env_options is not None and law.env_options["observe_speed"] is True
    assert isinstance(law.bind(make_config(**DRAWN)), ScheduledLaw)
    # A fixed speed, observed or not: the law itself.
    fixed = {**DRAWN, "speed_kmh": 65.0}
    assert isinstance(make_agent("preview_lqr_kf", make_config(**fixed)), PreviewLQRKF)
    assert not is_scheduled(make_config(**fixed))
    # A drawn speed it cannot see: refused, naming the option that gives it.
    with pytest.raises(ValueError, match="observe_speed=True"):
        make_agent("preview_lqr_kf", make_config(**{**DRAWN, "observe_speed": False}))
    # A law that does not depend on the speed is not scheduled.
    assert not isinstance(make_agent("skyhook", make_config(**DRAWN)), ScheduledLaw)
    with pytest.raises(ValueError, match="observe_speed"):
        ScheduledLaw(PreviewLQRKF, make_config(**fixed))


@pytest.mark.integration
def test_each_env_runs_the_design_of_its_speed_command_for_command() -> None:
    """A batch of envs at drawn speeds: every env's commands are those of the law designed
    at the slowest grid speed at or above its own, run alone on that env, through new
    episodes and speeds."""
    n = 4
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))
    alone = {
        v: make_agent("preview_lqr_kf", make_config(**{**DRAWN, "speed_kmh": v}))
        for v in law.speeds
    }
    venv = RoadRideVectorEnv(n, **DRAWN)
    obs, info = venv.reset(seed=4)
    state, start = None, np.ones(n, dtype=bool)
    own: list[tuple[float, object]] = [(0.0, None)] * n
    used: set[float] = set()
    for _ in range(100):  # about three episodes per env
        actions, state = law.predict(obs, state, start)
        assert isinstance(state, ScheduleState)
        for i in range(n):
            if start[i]:
                v = min(s for s in law.speeds if s >= obs[i, -1] * 3.6 - 0.01)
                own[i] = (v, None)
                used.add(v)
            v, memory = own[i]
            a, memory = alone[v].predict(obs[i : i + 1], memory, start[i : i + 1])
            own[i] = (v, memory)
            np.testing.assert_array_equal(actions[i], a[0])
        obs, _, term, trunc, info = venv.step(actions)
        start = term | trunc
    assert len(used) >= 2  # the batch mixed designs


def _drive_beside_own_design(
    law: ScheduledLaw, kmh: float, n: int, steps: int
) -> tuple[np.ndarray, ScheduleState]:
    """Drive n envs at ``kmh`` with ``law``, asserting at every step that its commands are
    those of the law designed for ``kmh``; the last observation and the law's state."""
    at = {**DRAWN, "speed_kmh": kmh}
    own = make_agent("preview_lqr_kf", make_config(**at))
    venv = RoadRideVectorEnv(n, **at)
    obs, _ = venv.reset(seed=0)
    s1 = s2 = None
    start = np.ones(n, dtype=bool)
    for _ in range(steps):
        a1, s1 = law.predict(obs, s1, start)
        a2, s2 = own.predict(obs, s2, start)
        np.testing.assert_array_equal(a1, a2)
        obs, _, term, trunc, _ = venv.step(a1)
        start = term | trunc
    return obs, s1


def test_at_a_grid_speed_it_is_the_law_designed_for_that_speed() -> None:
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))
    _drive_beside_own_design(law, 65.0, n=3, steps=60)


def test_an_episode_runs_the_slowest_design_at_or_above_its_speed() -> None:
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))  # designs at 60, 65, 70 km/h
    kmh = np.array([60.0, 60.004, 60.5, 64.99, 65.0, 69.0, 70.0, 70.004])
    speed = (kmh / 3.6).astype(np.float32)  # as the observation holds it
    np.testing.assert_array_equal(law.design_index(speed), [0, 0, 1, 1, 1, 2, 2, 2])


@pytest.mark.integration
def test_a_speed_outside_the_range_gets_a_design_of_its_own() -> None:
    """30 and 72 km/h, outside 60..70: designs at 30 and 75 km/h, built once, and each is
    the law designed for that speed; 59.995 km/h is 60's."""
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))
    speed = (np.array([30.0, 72.0, 59.995, 30.0]) / 3.6).astype(np.float32)
    np.testing.assert_array_equal(law.design_index(speed), [3, 4, 0, 3])
    assert len(law.speeds) == 3  # the grid is unchanged
    obs, state = _drive_beside_own_design(law, 30.0, n=2, steps=40)
    np.testing.assert_allclose(law.design_lead(obs, state), 0.0, atol=1e-6)


@pytest.mark.integration
def test_below_a_low_end_off_the_step_the_low_end_is_the_design() -> None:
    """Range 42..58: 41 km/h runs the 42 design (at or above it), 38 km/h one of its own
    at 40; design_speeds lists every design built."""
    law = make_agent("preview_lqr_kf", make_config(**{**DRAWN, "speed_kmh": (42.0, 58.0)}))
    assert law.speeds == (42.0, 45.0, 50.0, 55.0, 58.0)
    speed = (np.array([41.0, 38.0, 58.0, 59.0]) / 3.6).astype(np.float32)
    np.testing.assert_array_equal(law.design_index(speed), [0, 5, 4, 6])
    assert law.design_speeds == (42.0, 45.0, 50.0, 55.0, 58.0, 40.0, 60.0)


def test_a_fresh_state_starts_every_episode() -> None:
    """new_state(n) holds no design: the first predict picks each env's, as state=None."""
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))
    venv = RoadRideVectorEnv(4, **DRAWN)
    obs, _ = venv.reset(seed=2)
    fresh = law.new_state(4)
    assert (fresh.design == -1).all()
    a1, s1 = law.predict(obs, fresh, np.zeros(4, dtype=bool))
    a2, s2 = law.predict(obs, None, None)
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_array_equal(s1.design, s2.design)
    assert (s1.design >= 0).all()


def test_a_bad_state_or_a_memoryless_call_is_refused() -> None:
    law = make_agent("preview_lqr_kf", make_config(**DRAWN))
    venv = RoadRideVectorEnv(2, **DRAWN)
    obs, _ = venv.reset(seed=0)
    _, state = law.predict(obs)
    with pytest.raises(ValueError, match="batch of 1 .*got a ScheduleState of 2 envs"):
        law.predict(obs[:1], state, np.zeros(1, dtype=bool))
    with pytest.raises(ValueError, match="ScheduleState"):
        law.design_lead(obs[0], state)
    with pytest.raises(ValueError, match="episode_start"):
        law.predict(obs, state, np.zeros(3, dtype=bool))
    with pytest.raises(TypeError, match="predict"):
        law.damper_coefficients(obs)


def test_a_residual_on_a_scheduled_law_cannot_observe_its_estimate() -> None:
    with pytest.raises(ValueError, match="one speed"):
        ResidualBase("preview_lqr_kf", make_config(**DRAWN), observe="estimate")
    base = ResidualBase("preview_lqr_kf", make_config(**DRAWN), observe="change")
    assert isinstance(base.law, ScheduledLaw)


@pytest.mark.integration
def test_a_residual_sees_its_scheduled_designs_lead_on_the_speed() -> None:
    """The last network channel is v_design / v - 1: 0 at a grid speed, else the lead of
    the slowest design at or above the speed; one observation or a batch."""
    base = ResidualBase("preview_lqr_kf", make_config(**DRAWN), observe="change")
    assert base.extra_names[-1] == LEAD_CHANNEL
    col = base.network_names.index(LEAD_CHANNEL)
    assert not ResidualBase("preview_lqr_kf", make_config(**PREVIEW)).scheduled
    venv = RoadRideVectorEnv(6, **DRAWN)
    for seed in (0, 1):
        obs, info = venv.reset(seed=seed)
        actions, memory = base.law_actions(obs, None, np.ones(6, dtype=bool))
        lead = base.augment(obs, actions, memory)[:, col]
        v = np.asarray(info["speed_kmh"])
        design = np.array([min(s for s in (60.0, 65.0, 70.0) if s >= x - 0.01) for x in v])
        np.testing.assert_allclose(lead, design / v - 1.0, rtol=1e-5, atol=1e-6)
        assert (lead >= 0).all() and (lead < 5.0 / 60.0).all()
    one, mem1 = base.law_actions(obs[0], None, np.ones(1, dtype=bool))
    assert base.augment(obs[0], one, mem1)[col] == pytest.approx(lead[0], abs=1e-6)
    at65 = RoadRideVectorEnv(2, **{**DRAWN, "speed_kmh": 65.0})
    obs, _ = at65.reset(seed=0)
    actions, memory = base.law_actions(obs, None, np.ones(2, dtype=bool))
    np.testing.assert_allclose(base.augment(obs, actions, memory)[:, col], 0.0, atol=1e-6)


@pytest.mark.integration
def test_a_residual_can_see_the_roads_roughness_from_the_preview() -> None:
    """roughness=True: the last channel is log10 of the mean squared slope between adjacent front
    preview points, averaged with the time constant ROUGHNESS_SECONDS, restarted at each
    episode; it tells class D from class B; refused without a front preview of two points."""
    base = ResidualBase("preview_lqr_kf", make_config(**DRAWN), observe="change", roughness=True)
    assert base.extra_names[-2:] == (LEAD_CHANNEL, ROUGHNESS_CHANNEL)
    col = base.network_names.index(ROUGHNESS_CHANNEL)
    names = base.observation_names
    left = [names.index(f"preview_left_{j}") for j in range(4)]
    right = [names.index(f"preview_right_{j}") for j in range(4)]
    dx = DRAWN["preview_distance"] / 4
    rate = 1.0 / (ROUGHNESS_SECONDS * 100.0)

    def slope2(o: np.ndarray) -> np.ndarray:
        h = np.stack([o[:, left], o[:, right]], axis=1).astype(np.float64)
        return np.mean((np.diff(h, axis=2) / dx) ** 2, axis=(1, 2))

    venv = RoadRideVectorEnv(3, **DRAWN)
    obs, _ = venv.reset(seed=1)
    memory, start = None, np.ones(3, dtype=bool)
    mean = slope2(obs)
    starts = 0
    for _ in range(70):  # crosses an episode end (30 steps)
        actions, memory = base.law_actions(obs, memory, start)
        mean = np.where(start, slope2(obs), mean + rate * (slope2(obs) - mean))
        got = base.augment(obs, actions, memory)[:, col]
        np.testing.assert_allclose(got, np.log10(mean), rtol=1e-5)
        obs, _, term, trunc, _ = venv.step(actions)
        start = term | trunc
        starts += int(start.sum())
    assert starts >= 3

    def rough(cls: str) -> float:
        env = RoadRideVectorEnv(4, **{**DRAWN, "road_class": cls, "episode_seconds": 2.0})
        o, _ = env.reset(seed=0)
        m, s = None, np.ones(4, dtype=bool)
        for _ in range(150):
            a, m = base.law_actions(o, m, s)
            o, *_ = env.step(a)
            s = np.zeros(4, dtype=bool)
        return float(np.mean(base.augment(o, a, m)[:, col]))

    # Class D's displacement spectrum is 16 times class B's: about 1.2 decades.
    assert rough("D") - rough("B") > 0.8
    assert ROUGHNESS_CHANNEL not in ResidualBase("preview_lqr_kf", make_config(**DRAWN)).extra_names
    no_preview = {**DRAWN, "preview_points": 1, "preview_rear": False}
    with pytest.raises(ValueError, match=r"residual.roughness needs .*preview_points >= 2"):
        ResidualBase("preview_lqr_kf", make_config(**no_preview), roughness=True)
    with pytest.raises(ValueError, match="residual.roughness must be true or false"):
        ResidualBase("preview_lqr_kf", make_config(**DRAWN), roughness=1)  # type: ignore[arg-type]
