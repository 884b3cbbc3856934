"""Rendering: one frame per control step at render_fps = control_hz, frames redrawn cleanly."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import roadenv  # noqa: F401
from roadenv.envs.render import RideRenderer
from roadenv.envs.ride_env import RoadRideEnv
from roadenv.envs.vector import RoadRideVectorEnv


@pytest.mark.parametrize("hz", [100.0, 125.0])
def test_render_fps_is_the_control_rate(hz: float) -> None:
    assert RoadRideEnv(control_hz=hz).metadata["render_fps"] == hz
    assert RoadRideVectorEnv(2, control_hz=hz).metadata["render_fps"] == hz
    wrapped = gym.make("RoadRide-v0", render_mode="rgb_array", control_hz=hz)
    assert wrapped.metadata["render_fps"] == hz


def test_recorded_video_plays_in_real_time(tmp_path: os.PathLike) -> None:
    from moviepy import VideoFileClip

    seconds = 0.3
    env = gym.make("RoadRide-v0", render_mode="rgb_array", episode_seconds=seconds)
    folder = os.path.join(tmp_path, "videos")
    env = gym.wrappers.RecordVideo(env, folder, episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    frames = 1
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(4, dtype=np.float32))
        frames += 1
        done = te or tr
    env.close()
    (video,) = [p for p in os.listdir(folder) if p.endswith(".mp4")]
    with VideoFileClip(os.path.join(folder, video)) as clip:
        # 31 frames (the reset's and one per step) at 100 fps: the episode's 0.3 s, to a frame.
        assert clip.fps == 100
        assert abs(clip.duration - frames / 100.0) <= 1.0 / 100.0
        assert abs(clip.duration - seconds) <= 1.5 / 100.0


def test_frames_are_redrawn_from_a_clean_background() -> None:
    # Blitting restores the static figure before each frame: a state drawn again after
    # another gives the same pixels, and frames of different states differ.
    env = RoadRideEnv(render_mode="rgb_array", road_class="D")
    env.reset(seed=0)
    renderer = RideRenderer(env.config)
    first = renderer.draw(env.core, 0)
    saved = {k: getattr(env.core, k).copy() for k in ("state", "c_act", "pos", "out", "counters")}
    for _ in range(40):
        env.step(np.full(4, 0.8, dtype=np.float32))
    later = renderer.draw(env.core, 0)
    assert first.shape == later.shape == (360, 640, 3) and first.dtype == np.uint8
    assert np.count_nonzero(np.any(first != later, axis=-1)) > 1000
    for k, v in saved.items():
        getattr(env.core, k)[...] = v
    again = renderer.draw(env.core, 0)
    np.testing.assert_array_equal(again, first)
    assert env.render().shape == (360, 640, 3)
