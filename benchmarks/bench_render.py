"""Time to record one RoadRide-v0 episode as a video, and the video's length.

Records one default episode (10 s at 100 Hz, 1,000 frames) with Gymnasium's
``RecordVideo`` over ``render_mode="rgb_array"`` (moviepy encodes the mp4), with
passive dampers, and prints the wall time split into env steps plus drawing and the
encoding at the episode's end, the time per frame, and the duration of the video
read back from the file (frames / fps). Target on a 2-core machine: under 30 s for
the episode, and a video as long as the episode (real time).

    python benchmarks/bench_render.py [--episode-seconds S] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import gymnasium as gym
import numpy as np

import roadenv  # noqa: F401  (registers RoadRide-v0)


def record(episode_seconds: float, folder: str) -> dict[str, float]:
    env = gym.make("RoadRide-v0", render_mode="rgb_array", episode_seconds=episode_seconds)
    env.reset(seed=0)  # compile / load the kernels outside the timing
    env = gym.wrappers.RecordVideo(env, folder, episode_trigger=lambda e: True, disable_logger=True)
    action = env.unwrapped.core.damping_to_action(env.unwrapped.config.vehicle.passive_damping)
    action = np.asarray(action, dtype=np.float32)
    t0 = time.perf_counter()
    env.reset(seed=1)
    frames = 1
    done = False
    while not done:
        _, _, te, tr, _ = env.step(action)
        frames += 1
        done = te or tr
    t_steps = time.perf_counter() - t0
    env.close()  # RecordVideo writes the mp4 at the episode's end / on close
    t_total = time.perf_counter() - t0
    fps = float(env.metadata["render_fps"])
    videos = [os.path.join(folder, p) for p in os.listdir(folder) if p.endswith(".mp4")]
    from moviepy import VideoFileClip

    with VideoFileClip(videos[0]) as clip:
        video_s = float(clip.duration)
    return {
        "frames": frames,
        "steps_and_drawing_s": t_steps,
        "total_s": t_total,
        "ms_per_frame": 1e3 * t_steps / frames,
        "fps": fps,
        "video_s": video_s,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episode-seconds", type=float, default=10.0)
    ap.add_argument("--out", default=None, help="keep the video in this folder")
    args = ap.parse_args()
    if args.out is not None:
        r = record(args.episode_seconds, args.out)
    else:
        with tempfile.TemporaryDirectory(prefix="roadenv_video_") as tmp:
            r = record(args.episode_seconds, os.path.join(tmp, "videos"))
    print(
        f"one {args.episode_seconds:g} s episode, {r['frames']} frames at {r['fps']:g} fps: "
        f"{r['total_s']:.1f} s in all ({r['steps_and_drawing_s']:.1f} s stepping and drawing, "
        f"{r['ms_per_frame']:.1f} ms a frame; the rest encoding); video {r['video_s']:.2f} s "
        f"long; os.cpu_count() = {os.cpu_count()}"
    )
    print(
        f"target: < 30 s in all, video {args.episode_seconds:g} s long  ->  "
        f"{'met' if r['total_s'] < 30 and abs(r['video_s'] - args.episode_seconds) < 0.05 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
