"""The car's response over each obstacle kind, passive dampers against a semi-active law.

Drives RoadRide-v0 over a flat measured road (written to a temporary directory) with
one obstacle of each kind of :data:`roadenv.evaluation.obstacle_response.DEFAULT_OBSTACLES`
(half-sine bump, road hump, one-sided pothole, sharp step), one episode per obstacle
and agent, and writes ``OUT/obstacle_response.png`` (body acceleration, tyre load and
deflection against distance) and prints the peaks.

    python benchmarks/obstacle_response.py --out docs/figures [--speed-kmh 40] [--agents passive,skyhook]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from agents import make_agent
from roadenv._io import atomic_path
from roadenv.envs.config import make_config
from roadenv.evaluation.obstacle_response import obstacle_response, plot_obstacle_response

FLAT_ROAD_M = 200.0  # m


def write_flat_road(path: Path, length: float = FLAT_ROAD_M, dx: float = 0.05) -> Path:
    """A flat measured road (x, z_left, z_right = 0): the response is the obstacle's alone."""
    x = dx * np.arange(int(round(length / dx)) + 1)
    rows = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    np.savetxt(path, rows, delimiter=",", header="x,z_left,z_right", comments="", fmt="%.6g")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/figures", help="output directory (docs/figures)")
    ap.add_argument("--speed-kmh", type=float, default=40.0, help="speed [km/h] (40)")
    ap.add_argument(
        "--agents", default="passive,skyhook", help="laws, comma-separated (passive,skyhook)"
    )
    args = ap.parse_args()
    names = [n.strip() for n in args.agents.split(",") if n.strip()]
    agents = {n: make_agent(n, make_config()) for n in names}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        road = write_flat_road(Path(tmp) / "flat.csv")
        print(f"driving {', '.join(names)} over 4 obstacles at {args.speed_kmh:g} km/h ...")
        traces = obstacle_response(agents, {"road_file": str(road)}, speed_kmh=args.speed_kmh)
    for t in traces:
        print(
            f"  {t.obstacle:8s} {t.agent:10s} peak |acc| {t.peak_acc:6.2f} m/s^2  "
            f"peak tyre-load loss {t.tyre_load_loss:5.3f}  "
            f"peak |deflection| {1e3 * np.abs(t.deflection).max():5.1f} mm"
        )
    fig = plot_obstacle_response(traces, make_config().vehicle.wheelbase)
    target = out / "obstacle_response.png"
    with atomic_path(target) as tmp_path:
        fig.savefig(tmp_path, dpi=110, format="png")
    print(f"wrote {target} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
