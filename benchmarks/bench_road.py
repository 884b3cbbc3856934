"""Road generation speed: inverse FFT vs harmonic superposition, and the batched reset.

Run:  python benchmarks/bench_road.py  [--repeats 5] [--harmonic-repeats 3]

1. A compensated four-wheel road (left, right, and the two rear tracks one wheelbase
   behind) of 2^20 samples per track, class C, dx = 0.05 m (52 km), by the FFT method
   (:func:`generate_road` + :meth:`FourWheelRoad.heights` on the grid).
2. The same spectrum and coherence by harmonic superposition, 1000 cosines per track,
   at the same 2^20 points (rear tracks by interpolation, as for a measured road).
3. The environment's batched reset: 1024 left/right pairs of 4096 samples, float32.

Prints the median of the repeats, the FFT / harmonic ratio and ``os.cpu_count()``.
Targets (2 cores): FFT road < 0.3 s and >= 100x faster than harmonic superposition;
batched reset well under 0.2 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from roadenv.road.generate import generate_road
from roadenv.road.harmonic import harmonic_lr_tracks
from roadenv.road.iso8608 import RoadSpectrum
from roadenv.road.profile import FourWheelRoad
from roadenv.road.synthesis import prepare_lr_synthesis

N = 2**20
DX = 0.05
N_COMPONENTS = 1000


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def fft_road(seed: int = 0) -> np.ndarray:
    """Four tracks (4, N) by the FFT method."""
    road = generate_road(seed, road_class="C", length_m=N * DX, dx=DX)
    return road.heights(road.x)


def harmonic_road(seed: int = 0) -> np.ndarray:
    """Four tracks (4, N) by harmonic superposition."""
    x = np.arange(N) * DX
    lr = harmonic_lr_tracks(seed, RoadSpectrum.from_class("C"), x, n_components=N_COMPONENTS)
    road = FourWheelRoad(lr[0], lr[1], DX, periodic=False)
    xf = np.clip(x, road.wheelbase, road.x_end)
    return road.heights(xf)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="FFT / batch repeats (7)")
    parser.add_argument("--harmonic-repeats", type=int, default=3, help="harmonic repeats (3)")
    args = parser.parse_args()

    fft_road()  # warm-up (imports, FFT plans)
    t_fft = _median_time(fft_road, args.repeats)
    t_harm = _median_time(harmonic_road, args.harmonic_repeats)

    synth = prepare_lr_synthesis("C", "ammon", 4096, 0.025)
    rngs = [np.random.default_rng(i) for i in range(1024)]
    synth.generate(rngs)
    t_batch = _median_time(lambda: synth.generate(rngs), args.repeats)
    t_batch_full = _median_time(
        lambda: prepare_lr_synthesis("C", "ammon", 4096, 0.025).generate(rngs), args.repeats
    )

    print(f"cpu_count: {os.cpu_count()}")
    print(
        f"FFT four-wheel road, 2^20 samples/track, compensated: {t_fft:.3f} s (median of {args.repeats})"
    )
    print(
        f"harmonic superposition, {N_COMPONENTS} cosines, same 2^20 samples: {t_harm:.2f} s "
        f"(median of {args.harmonic_repeats})"
    )
    print(f"ratio harmonic / FFT: {t_harm / t_fft:.0f}x")
    print(
        f"batched reset, 1024 envs x 4096 samples (float32): {t_batch * 1000:.1f} ms "
        f"(prepared), {t_batch_full * 1000:.1f} ms (including preparation)"
    )


if __name__ == "__main__":
    main()
