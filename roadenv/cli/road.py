"""``roadenv road``: generate a four-wheel ISO 8608 road and save it (.npz / .csv / .crg).

An .npz or .csv output is the time profile the car drives (--speed-kmh, --duration,
--fs); a .crg output is the spatial road as an OpenCRG file (--length-m, --dx,
--crg-format). Discrete obstacles (--bump, --hump, --pothole, --step) go on top of
either.
"""

from __future__ import annotations

import argparse

from roadenv.road import WHEELS, RoadSpectrum, generate_profile, generate_road
from roadenv.road.coherence import AMMON_PARAMETERS, TRACK_DEFAULT
from roadenv.road.crg import CRG_FORMATS, save_crg
from roadenv.road.estimate import rms_height
from roadenv.road.io import check_road_path, save_profile
from roadenv.road.iso8608 import ISO_CLASSES
from roadenv.road.obstacles import (
    OBSTACLE_KINDS,
    add_obstacles,
    add_obstacles_to_profile,
    parse_obstacle,
)
from roadenv.road.profile import WHEELBASE_DEFAULT

#: Options of a time profile (.npz / .csv) and their defaults.
PROFILE_OPTIONS: dict[str, float] = {"speed_kmh": 70.0, "duration": 10.0, "fs": 1000.0}
#: Options of a spatial .crg road and their defaults.
CRG_OPTIONS: dict[str, object] = {"length_m": 1000.0, "dx": 0.05, "crg_format": "KDBI"}
#: Help of the obstacle options.
_OBSTACLE_HELP = {
    "bump": "half-sine bump POS,HEIGHT,LENGTH[,SIDE] [m] (repeatable)",
    "hump": "cosine speed hump POS,HEIGHT,LENGTH[,SIDE] [m] (repeatable)",
    "pothole": "rectangular pothole on one side POS,DEPTH,LENGTH,SIDE [m] (repeatable)",
    "step": "step (transverse joint) POS,HEIGHT[,RAMP][,SIDE] [m], HEIGHT < 0 steps down "
    "(repeatable)",
}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``road`` subcommand."""
    p = subparsers.add_parser(
        "road",
        help="generate a four-wheel ISO 8608 road (.npz or .csv profile, .crg OpenCRG road)",
        description=(
            "Generate an ISO 8608 random road (inverse FFT, Ammon left/right coherence, the "
            "paper's frequency compensation, rear wheels one wheelbase behind), optionally "
            "with discrete obstacles. .npz/.csv: the four wheel inputs FL, FR, RL, RR as time "
            "signals at a constant speed. .crg: the left and right tracks as an OpenCRG "
            "road at v = +-track/2 (needs the crg extra, PyOpenCRG)."
        ),
    )
    p.add_argument(
        "--road-class",
        type=str.upper,  # either case, as RoadRide-v0's road_class
        choices=ISO_CLASSES,
        default="C",
        help="ISO 8608 class, either case (C)",
    )
    p.add_argument("--speed-kmh", type=float, default=None, help="[.npz/.csv] speed [km/h] (70)")
    p.add_argument("--duration", type=float, default=None, help="[.npz/.csv] length [s] (10)")
    p.add_argument("--fs", type=float, default=None, help="[.npz/.csv] sampling rate [Hz] (1000)")
    p.add_argument("--length-m", type=float, default=None, help="[.crg] road length [m] (1000)")
    p.add_argument("--dx", type=float, default=None, help="[.crg] grid spacing [m] (0.05)")
    p.add_argument(
        "--crg-format",
        choices=CRG_FORMATS,
        default=None,
        help="[.crg] OpenCRG data format: KDBI binary float64 (default), KRBI float32, "
        "LDFI / LRFI text",
    )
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
    for kind in OBSTACLE_KINDS:
        p.add_argument(
            f"--{kind}", action="append", default=[], metavar="SPEC", help=_OBSTACLE_HELP[kind]
        )
    p.add_argument("--out", required=True, help="output file, .npz or .csv (profile), .crg (road)")
    p.set_defaults(func=run)


def _resolve_options(args: argparse.Namespace, crg: bool) -> None:
    """Fill the defaults of the output's options; refuse the other output's options."""
    mine, other = (CRG_OPTIONS, PROFILE_OPTIONS) if crg else (PROFILE_OPTIONS, CRG_OPTIONS)
    given = [k for k in other if getattr(args, k) is not None]
    if given:
        flags = ", ".join("--" + k.replace("_", "-") for k in given)
        kind = "a time profile (.npz/.csv)" if crg else "a .crg road"
        verb = "applies" if len(given) == 1 else "apply"
        raise ValueError(f"{flags} {verb} to {kind}, not to --out {args.out}")
    for key, default in mine.items():
        if getattr(args, key) is None:
            setattr(args, key, default)


def _crg_comments(args: argparse.Namespace, spectrum: RoadSpectrum) -> list[str]:
    """Header lines: how the road was made, its target spectrum and coherence."""
    lines = [
        f"generated by roadenv road: seed {args.seed}, length {args.length_m:g} m, "
        f"dx {args.dx:g} m",
        f"target spectrum: ISO 8608 class {args.road_class}, Gd(n) = Gd(n0) (n/n0)^-w, "
        f"Gd(n0) = {spectrum.gd_n0:g} m^3, n0 = 0.1 cycles/m, w = {spectrum.waviness:g}, "
        f"band {spectrum.n_min:g} to {spectrum.n_max:g} cycles/m",
    ]
    coh = f"left/right coherence: {args.coherence}"
    if args.coherence == "ammon":
        omega_p, p_exp, a = AMMON_PARAMETERS[args.road_class]
        coh += (
            f" [1 + (Omega B^a / Omega_p)^w]^-p, Omega_p = {omega_p:g} rad/m, p = {p_exp:g}, "
            f"a = {a:g}, B = {args.track:g} m"
        )
    comp = "without" if args.no_compensation else "with"
    lines.append(f"{coh}; {comp} the frequency compensation of eq. (20)")
    return lines


def run(args: argparse.Namespace) -> int:
    """Generate and save the road; print a one-line summary."""
    out = check_road_path(args.out)  # bad extension fails before any work
    crg = out.suffix.lower() == ".crg"
    _resolve_options(args, crg)
    obstacles = [
        parse_obstacle(kind, text) for kind in OBSTACLE_KINDS for text in getattr(args, kind)
    ]
    common = {
        "coherence": args.coherence,
        "compensate": not args.no_compensation,
        "wheelbase": args.wheelbase,
        "track": args.track,
    }
    comp = "uncompensated" if args.no_compensation else "compensated"
    n_obs = f", {len(obstacles)} obstacle(s)" if obstacles else ""
    if crg:
        spectrum = RoadSpectrum.from_class(args.road_class)
        road = generate_road(
            args.seed, road_class=args.road_class, length_m=args.length_m, dx=args.dx, **common
        )
        if obstacles:
            road = add_obstacles(road, obstacles)
        save_crg(out, road, fmt=args.crg_format, comments=_crg_comments(args, spectrum))
        rms = f"left {1000 * rms_height(road.left):.2f}, right {1000 * rms_height(road.right):.2f}"
        print(
            f"wrote {out}: class {args.road_class}, {road.n_samples} samples every {road.dx:g} m "
            f"({road.period:g} m, {args.crg_format}), coherence {args.coherence} ({comp})"
            f"{n_obs}; RMS mm: {rms}"
        )
        return 0
    profile = generate_profile(
        args.seed, args.road_class, args.speed_kmh, args.duration, args.fs, **common
    )
    if obstacles:
        profile = add_obstacles_to_profile(profile, obstacles, args.wheelbase)
    save_profile(out, profile)
    rms = ", ".join(
        f"{w} {1000 * rms_height(profile.heights[i]):.2f}" for i, w in enumerate(WHEELS)
    )
    print(
        f"wrote {out}: class {args.road_class}, {args.speed_kmh:g} km/h, {profile.n_samples} "
        f"samples at {args.fs:g} Hz, coherence {args.coherence} ({comp}){n_obs}; RMS mm: {rms}"
    )
    return 0
