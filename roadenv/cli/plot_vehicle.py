"""``roadenv plot-vehicle``: write the vehicle figures (body-acceleration PSD, transmissibility)."""

from __future__ import annotations

import argparse

from roadenv._validation import check_positive


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plot-vehicle`` subcommand."""
    p = subparsers.add_parser(
        "plot-vehicle",
        help="write the vehicle figures (body acceleration PSD, transmissibility) as PNGs",
        description=(
            "PSD of the body heave acceleration (plain and ISO 2631-1 Wk) over a class C "
            "road at 70 km/h against the spectral prediction, and Bode plots of heave "
            "acceleration, pitch, roll and tyre force from the state-space model with "
            "simulated points."
        ),
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="road seed (0)")
    p.add_argument("--duration", type=float, default=300.0, help="road length for the PSD [s]")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the figures and list them."""
    from roadenv.plots.vehicle_plots import VehicleFigureCase, write_vehicle_figures

    duration = check_positive("duration", args.duration)
    if duration < 20.0:
        raise ValueError(f"duration must be >= 20 s for the PSD, got {duration:g}")
    paths = write_vehicle_figures(args.out, VehicleFigureCase(seed=args.seed, duration=duration))
    print(f"wrote {len(paths)} figures to {args.out}: " + ", ".join(p.name for p in paths))
    return 0
