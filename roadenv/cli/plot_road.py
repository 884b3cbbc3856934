"""``roadenv plot-road``: write the road figures (seed paper Figs. 1-3, 5-15) as PNGs."""

from __future__ import annotations

import argparse

from roadenv.road.iso8608 import ISO_CLASSES


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plot-road`` subcommand."""
    p = subparsers.add_parser(
        "plot-road",
        help="write the road figures (PSDs vs ISO, coherence, time signals) as PNGs",
        description=(
            "Reproduce the seed paper's road figures: single-track signal and PSD, target "
            "coherence, front/rear and left/right signals, four PSDs with and without "
            "frequency compensation, coh = 0 and coh = 1, and coherence target vs estimate."
        ),
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--road-class", choices=ISO_CLASSES, default="C", help="ISO class (C)")
    p.add_argument("--speed-kmh", type=float, default=70.0, help="speed [km/h] (70)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the figures and list them."""
    from roadenv.plots.road_plots import write_road_figures

    paths = write_road_figures(
        args.out, seed=args.seed, road_class=args.road_class, speed_kmh=args.speed_kmh
    )
    print(f"wrote {len(paths)} figures to {args.out}: " + ", ".join(p.name for p in paths))
    return 0
