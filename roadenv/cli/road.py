"""``roadenv road``: generate a four-wheel ISO 8608 road profile and save it (.npz / .csv)."""

from __future__ import annotations

import argparse

from roadenv.road.coherence import TRACK_DEFAULT
from roadenv.road.estimate import rms_height
from roadenv.road.generate import generate_profile
from roadenv.road.io import check_road_path, save_profile
from roadenv.road.iso8608 import ISO_CLASSES
from roadenv.road.profile import WHEELBASE_DEFAULT, WHEELS


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``road`` subcommand."""
    p = subparsers.add_parser(
        "road",
        help="generate a four-wheel ISO 8608 road profile (.npz or .csv)",
        description=(
            "Generate the four wheel inputs FL, FR, RL, RR of an ISO 8608 random road "
            "(inverse FFT, Ammon left/right coherence, the paper's frequency compensation, "
            "rear wheels one wheelbase behind) as time signals at a constant speed."
        ),
    )
    p.add_argument("--road-class", choices=ISO_CLASSES, default="C", help="ISO 8608 class (C)")
    p.add_argument("--speed-kmh", type=float, default=70.0, help="vehicle speed [km/h] (70)")
    p.add_argument("--duration", type=float, default=10.0, help="signal length [s] (10)")
    p.add_argument("--fs", type=float, default=1000.0, help="sampling frequency [Hz] (1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument(
        "--coherence",
        choices=("ammon", "none", "full"),
        default="ammon",
        help="left/right coherence: ammon (eq. 8), none (independent), full (identical)",
    )
    p.add_argument(
        "--no-compensation",
        action="store_true",
        help="omit the frequency compensation of eq. (20) (right tracks fall below ISO)",
    )
    p.add_argument("--wheelbase", type=float, default=WHEELBASE_DEFAULT, help="L [m] (2.97)")
    p.add_argument("--track", type=float, default=TRACK_DEFAULT, help="track width [m] (1.61)")
    p.add_argument("--out", required=True, help="output file, .npz or .csv")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Generate and save the profile; print a one-line summary."""
    out = check_road_path(args.out)  # bad extension fails before any work
    profile = generate_profile(
        args.seed,
        args.road_class,
        args.speed_kmh,
        args.duration,
        args.fs,
        coherence=args.coherence,
        compensate=not args.no_compensation,
        wheelbase=args.wheelbase,
        track=args.track,
    )
    save_profile(out, profile)
    rms = ", ".join(
        f"{w} {1000 * rms_height(profile.heights[i]):.2f}" for i, w in enumerate(WHEELS)
    )
    comp = "uncompensated" if args.no_compensation else "compensated"
    print(
        f"wrote {out}: class {args.road_class}, {args.speed_kmh:g} km/h, {profile.n_samples} "
        f"samples at {args.fs:g} Hz, coherence {args.coherence} ({comp}); RMS mm: {rms}"
    )
    return 0
