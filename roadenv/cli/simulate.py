"""``roadenv simulate``: drive the 7-DOF car over a road file with fixed dampers.

Writes the response (``t``, ``body_acc``, ``pitch``, ``roll``, ``tire_force`` 4 x N,
``deflection`` 4 x N, and a few more arrays) to an .npz and, optionally, the ride
metrics of :func:`roadenv.vehicle.simulate.ride_metrics` to a JSON file. Every
argument is checked and the whole simulation is done before anything is written;
both files are written atomically.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from roadenv._io import atomic_path, atomic_write_text
from roadenv._validation import check_nonnegative
from roadenv.comfort.metrics import RIDE_METRICS
from roadenv.road.io import check_road_path, load_road
from roadenv.vehicle.params import CORNERS, ModelOptions, VehicleParams
from roadenv.vehicle.simulate import check_damping, ride_metrics, simulate

#: Arrays of the response .npz (the first six are the documented interface).
NPZ_ARRAYS: tuple[str, ...] = (
    "t",
    "body_acc",
    "pitch",
    "roll",
    "tire_force",
    "deflection",
    "deflection_rate",
    "damper_force",
    "road",
    "damper_energy",
)


def parse_damping(text: str) -> np.ndarray:
    """``"C"`` or ``"C_FL,C_FR,C_RL,C_RR"`` [N s/m] -> four coefficients (ValueError if bad)."""
    parts = [s.strip() for s in str(text).split(",")]
    if len(parts) not in (1, 4):
        raise ValueError(
            f"damping must be one value or four comma-separated values "
            f"({','.join(CORNERS)}) in N s/m, got {text!r}"
        )
    try:
        values = [float(s) for s in parts]
    except ValueError as exc:
        raise ValueError(f"damping must be numbers in N s/m, got {text!r}") from exc
    return check_damping(values[0] if len(values) == 1 else values)


def _check_suffix(name: str, path: str, suffix: str) -> Path:
    p = Path(path)
    if p.suffix.lower() != suffix:
        raise ValueError(f"{name} must end in {suffix}, got {path!r}")
    if p.is_dir():
        raise ValueError(f"{name} must be a file path, got the directory {path!r}")
    return p


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        "simulate",
        help="drive the 7-DOF car over a road file (.npz/.csv/.crg) with fixed dampers",
        description=(
            "Integrate the seed paper's 7-DOF ride model (eqs. 21-23, Table 1) over a "
            "four-wheel road file (t,x,FL,FR,RL,RR), a four-poster rig input (t,FL,FR,RL,RR, "
            "no x), a measured profile (x,z_left,z_right, needs --speed-kmh) or an OpenCRG "
            "road (.crg, needs --speed-kmh) with fixed damper coefficients; write the "
            "response (.npz) and optionally the ride metrics (.json)."
        ),
    )
    p.add_argument(
        "--road",
        required=True,
        help="road file: .npz or .csv (profile, rig input or measured), .crg (OpenCRG)",
    )
    p.add_argument(
        "--damping",
        required=True,
        help="damper coefficient(s) [N s/m]: C for all four, or C_FL,C_FR,C_RL,C_RR "
        "(nominal passive: 2300,2300,2400,2400)",
    )
    p.add_argument(
        "--tyre",
        choices=("linear", "unilateral"),
        default="linear",
        help="tyre model: linear (paper) or unilateral (cannot pull; the wheel may lift off)",
    )
    p.add_argument(
        "--speed-kmh",
        type=float,
        default=None,
        help="speed [km/h] for a measured x,z_left,z_right profile or a .crg road "
        "(ignored for t,x,FL.. and t,FL.. files)",
    )
    p.add_argument(
        "--lateral-offset",
        type=float,
        default=0.0,
        help="[.crg] shift of both wheel tracks to the left [m] (0: v = +-track/2)",
    )
    p.add_argument(
        "--skip",
        type=float,
        default=0.0,
        help="initial seconds left out of the metrics (transient) (0)",
    )
    p.add_argument("--out", required=True, help="response file RESP.npz")
    p.add_argument("--json", default=None, help="ride metrics file METRICS.json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check everything, simulate, compute the metrics, then write the files."""
    out = _check_suffix("--out", args.out, ".npz")
    json_path = _check_suffix("--json", args.json, ".json") if args.json else None
    damping = parse_damping(args.damping)
    skip = check_nonnegative("skip", args.skip)
    check_road_path(args.road)
    profile = load_road(args.road, speed_kmh=args.speed_kmh, lateral_offset=args.lateral_offset)
    params = VehicleParams()
    response = simulate(profile, damping, params, ModelOptions(tyre=args.tyre))
    metrics = ride_metrics(response, skip=skip)
    metrics.update(road=str(args.road), damping=damping.tolist(), tyre=args.tyre, units=_UNITS)
    text = json.dumps(metrics, indent=2) + "\n"
    with atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{name: getattr(response, name) for name in NPZ_ARRAYS})
    if json_path is not None:
        atomic_write_text(json_path, text)
    print(
        f"wrote {out}: {response.n_samples} samples, {response.duration:g} s; "
        f"body acc RMS {metrics['body_acc_rms']:.4f} m/s^2 "
        f"(Wk {metrics['body_acc_weighted_rms']:.4f}), pitch RMS {metrics['pitch_rms']:.3e} "
        f"rad, roll RMS {metrics['roll_rms']:.3e} rad"
        + (f"; metrics in {json_path}" if json_path else "")
    )
    return 0


_UNITS = {
    **{name: unit for name, (unit, _) in RIDE_METRICS.items()},
    "body_acc_weighted_rms": "m/s^2 (ISO 2631-1 Wk)",
    "tire_force_rms": "N (dynamic)",
    "duration": "s",
    "fs": "Hz",
    "skip": "s",
    "damping": "N s/m",
}
