"""OpenCRG road files (.crg) in and out, through PyOpenCRG (the optional extra ``crg``).

ASAM OpenCRG stores a road surface as a grid z(u, v) along a reference line: u is
the distance along the line, v the lateral position (positive to the left). All
four data formats are read and written: binary KRBI (float32) and KDBI (float64),
text LRFI (single precision, 10 characters a value) and LDFI (double, 20).

Reading (:func:`read_crg_road`): PyOpenCRG reads the file, its checks are run (an
error, or a header that disagrees with the data, as in a truncated file, is a
one-line ``ValueError`` naming the file), the file's modifiers are applied as
OpenCRG defines them (``$ROAD_CRG_MODS``; a file without that block gets OpenCRG's
default ones: NaN values take the last valid value of their cross section, and the
start of the reference line is moved to z = 0 at v = 0), and the surface is
evaluated by OpenCRG's rules (bilinear grid, reference-line slope and banking, the
options of ``$ROAD_CRG_OPTS`` such as the smoothing zones at the ends) on the left
and right wheel tracks v = +track/2 + lateral_offset and v = -track/2 +
lateral_offset, at u = u_start + k dx. The result is a uniformly sampled
:class:`~roadenv.road.FourWheelRoad`; the rear wheels read the same tracks one
wheelbase back. A file whose option ``border_mode_u`` is 3 (repeat) and whose
length is a whole number of steps loads as a periodic road; any other loads as a
measured (non-periodic) one.

Writing (:func:`save_crg`): a straight reference line along x (u from ``road.x0``,
increment ``road.dx``) with two long sections, exactly at v = -track/2 (right
track) and v = +track/2 (left track): OpenCRG's bilinear evaluation on a grid column
returns that column, so the tracks read back to the file's precision. A periodic
road gets one more cross section (a copy of the first) and ``border_mode_u = 3``,
so OpenCRG tools repeat it as the road does. An empty ``$ROAD_CRG_MODS`` block is
written (no modifiers): without it OpenCRG's defaults would move the surface.
The header comments say what the file holds (tracks, wheelbase, the target
spectrum and coherence).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

import numpy as np

from roadenv._io import atomic_path
from roadenv._validation import (
    check_choice,
    check_finite,
    check_nonnegative,
    check_positive,
)
from roadenv.road import FourWheelRoad

#: OpenCRG data formats: binary float32 / float64, text single / double precision.
CRG_FORMATS: tuple[str, ...] = ("KRBI", "KDBI", "LRFI", "LDFI")
#: OpenCRG's default minimal increment (option check_inc) [m]: dx must not be smaller.
CRG_MIN_INCREMENT: float = 1e-3
#: Target rows written in the header comments of a road with targets.
N_TARGET_ROWS: int = 12

PathLike = str | os.PathLike[str]


def _pyopencrg() -> ModuleType:
    try:
        import pyopencrg
    except ImportError as exc:
        raise ImportError(
            "OpenCRG (.crg) files need PyOpenCRG: pip install 'roadenv[crg]' "
            "(or pip install pyopencrg)"
        ) from exc
    return pyopencrg


def _one_line(exc: BaseException, path: Path) -> str:
    """The message of ``exc`` on one line, without a leading ``path:``."""
    text = " ".join(str(exc).split())
    for prefix in (f"{path}: ", f"{os.fspath(path)}: "):
        if text.startswith(prefix):
            text = text[len(prefix) :]
    return text or type(exc).__name__


def read_crg_road(
    path: PathLike,
    *,
    wheelbase: float,
    track: float,
    dx: float | None = None,
    lateral_offset: float = 0.0,
) -> FourWheelRoad:
    """Read an OpenCRG file as the left/right tracks of a :class:`FourWheelRoad`.

    Use :func:`roadenv.road.io.load_four_wheel_road`, which has the defaults.

    Args:
        path: a .crg file (KRBI, KDBI, LRFI or LDFI).
        wheelbase: L [m]; the road must be longer than L.
        track: track width B [m]; the tracks are at v = +B/2 (left), -B/2 (right).
        dx: road grid spacing [m]; None: the file's u increment (after its
            modifiers), i.e. its own cross sections.
        lateral_offset: shifts both tracks laterally [m] (positive to the left).
    """
    wheelbase = check_nonnegative("wheelbase", wheelbase)
    track = check_positive("track", track)
    step_req = None if dx is None else check_positive("dx", dx)
    offset = check_finite("lateral_offset", lateral_offset)
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no such road file: {str(p)!r}")
    crg = _pyopencrg()
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
        # PyOpenCRG's own warnings (and numpy's on a corrupted file's inf or NaN
        # values, silenced here) would print lines of its source before the one-line
        # error the checks below raise; on success they are re-issued, one line each.
        warnings.simplefilter("always")
        z, step, periodic, x0, notes = _surface(crg, p, wheelbase, track, step_req, offset)
    notes += [f"{p}: PyOpenCRG: {' '.join(str(w.message).split())}" for w in caught]
    for note in notes:
        warnings.warn(note, stacklevel=3)
    return FourWheelRoad(
        z["left"], z["right"], step, wheelbase=wheelbase, track=track, periodic=periodic, x0=x0
    )


def _surface(
    crg: ModuleType, p: Path, wheelbase: float, track: float, step_req: float | None, offset: float
) -> tuple[dict[str, np.ndarray], float, bool, float, list[str]]:
    """The left and right tracks of the file ``p`` (see :func:`read_crg_road`):
    (heights by side, dx, periodic, u_start, the check's warnings to issue).

    Raises:
        ValueError: a one-line message naming the file and the fault.
    """
    try:
        raw = crg.read(p, check=False)
    except (ValueError, IndexError, KeyError, TypeError, OSError) as exc:
        raise ValueError(f"{p}: not a readable OpenCRG file ({_one_line(exc, p)})") from exc
    report = crg.checks.check(raw)
    # "(reading)" warnings: the header and the data disagree (e.g. a truncated text file)
    bad = list(report.errors) + [w for w in report.warnings if w.startswith("(reading)")]
    if bad:
        raise ValueError(f"{p}: not a valid OpenCRG file: {'; '.join(bad)}")
    notes = [f"{p}: OpenCRG check: {'; '.join(report.warnings)}"] if report.warnings else []
    try:
        road = raw.apply_mods()
    except ValueError as exc:
        raise ValueError(f"{p}: bad OpenCRG modifiers ({_one_line(exc, p)})") from exc

    grid = np.asarray(road.z, dtype=np.float64)
    if np.isinf(grid).any():
        rows = np.flatnonzero(np.isinf(grid).any(axis=1))
        raise ValueError(
            f"{p}: not a valid OpenCRG file: {rows.size} cross section(s) hold an infinite "
            f"height (first at u = {road.u_start + rows[0] * road.u_inc:.3f} m; corrupted?)"
        )
    length = road.u_end - road.u_start
    if not length > wheelbase:
        raise ValueError(
            f"{p}: the road is {length:g} m long (u from {road.u_start:g} to {road.u_end:g} m), "
            f"too short for the wheelbase {wheelbase:g} m"
        )
    step = float(road.u_inc) if step_req is None else step_req
    ratio = length / step
    n = int(math.floor(ratio + 1e-9)) + 1
    if n < 2:
        raise ValueError(f"dx = {step:g} m must be at most the road's length {length:g} m ({p})")
    periodic = int(road.get_option("border_mode_u")) == 3 and abs(ratio - round(ratio)) < 1e-9
    tracks = {"left": 0.5 * track + offset, "right": -0.5 * track + offset}
    v_min, v_max = road.v_min, road.v_max
    tol = 1e-9 * max(1.0, abs(v_min), abs(v_max))
    for side, v in tracks.items():
        if not v_min - tol <= v <= v_max + tol:
            raise ValueError(
                f"{p}: the {side} track at v = {v:g} m lies outside the road's lateral range "
                f"[{v_min:g}, {v_max:g}] m (track {track:g} m, lateral_offset {offset:g} m)"
            )
    u = np.minimum(road.u_start + step * np.arange(n, dtype=np.float64), road.u_end)
    z = {}
    for side, v in tracks.items():
        zs = np.asarray(road.uv_to_z(u, np.full(n, min(max(v, v_min), v_max))), dtype=np.float64)
        if not np.all(np.isfinite(zs)):
            first = float(u[np.argmax(~np.isfinite(zs))])
            raise ValueError(
                f"{p}: the surface is NaN on the {side} track (v = {v:g} m) from u = {first:g} m "
                "(NaN values the file's modifiers leave unfilled)"
            )
        z[side] = zs[:-1] if periodic else zs
    return z, step, periodic, float(road.u_start), notes


def target_comments(road: FourWheelRoad, rows: int = N_TARGET_ROWS) -> list[str]:
    """Header lines tabulating a road's target PSD and coherence at ``rows`` band bins.

    The bins are the ones nearest to log-spaced frequencies across the band (the
    values are the road's own, not interpolated). Empty for a road without targets.
    """
    if road.target_n is None or road.target_psd is None or road.target_coherence is None:
        return []
    n = road.target_n
    want = np.geomspace(n[0], n[-1], rows)
    idx = np.unique(np.abs(n[None, :] - want[:, None]).argmin(axis=1))
    lines = ["target of the random part at band bins:", "n [cycles/m]  Gd(n) [m^3]  coherence [-]"]
    for i in idx:
        lines.append(f"{n[i]:.6g}  {road.target_psd[i]:.6g}  {road.target_coherence[i]:.6g}")
    return lines


def save_crg(
    path: PathLike,
    road: FourWheelRoad,
    *,
    fmt: str = "KDBI",
    comments: Iterable[str] = (),
) -> Path:
    """Write ``road``'s left and right tracks as an OpenCRG file, atomically; return the path.

    Args:
        path: output file, ending in .crg.
        road: the :class:`FourWheelRoad` (dx >= 1 mm, OpenCRG's minimal increment).
        fmt: ``"KDBI"`` (binary float64, default: the tracks read back to float64
            round-off), ``"KRBI"`` (float32), ``"LDFI"`` or ``"LRFI"`` (text).
        comments: more header lines (the target spectrum and coherence model, ...).
    """
    target = Path(path)
    if target.suffix.lower() != ".crg":
        raise ValueError(f"path must end in .crg, got {str(path)!r}")
    if target.is_dir():
        raise ValueError(f"path must be a file path, got the directory {str(path)!r}")
    if not isinstance(road, FourWheelRoad):
        raise TypeError(f"road must be a FourWheelRoad, got {type(road).__name__}")
    fmt = check_choice("fmt", str(fmt).upper(), CRG_FORMATS)
    if road.dx < CRG_MIN_INCREMENT * (1 - 1e-9):
        raise ValueError(
            f"road.dx = {road.dx:g} m is below OpenCRG's minimal increment "
            f"{CRG_MIN_INCREMENT:g} m; resample the road to a coarser grid"
        )
    extra = [line for c in comments for line in str(c).splitlines()]
    crg = _pyopencrg()
    half = 0.5 * road.track
    z = np.column_stack([road.right, road.left])  # v increases from right to left
    lines = [
        "four-wheel road written by roadenv (roadenv.road.crg.save_crg)",
        f"left wheel track at v = +{half:g} m, right at v = -{half:g} m (track {road.track:g} m)",
        f"wheelbase {road.wheelbase:g} m: the rear wheels read the same tracks {road.wheelbase:g} m "
        "behind the front ones",
    ]
    if road.periodic:
        z = np.vstack([z, z[:1]])
        lines.append(
            f"periodic: {road.n_samples} samples every {road.dx:g} m repeat every "
            f"{road.period:g} m; the last cross section is the first (border_mode_u = 3)"
        )
    lines += extra + target_comments(road)
    out = crg.CrgRoad(z, u_inc=road.dx, v=[-half, half], u_start=road.x0, comments=lines)
    out.mods = {}  # an empty $ROAD_CRG_MODS block: no modifiers (not OpenCRG's defaults)
    if road.periodic:
        out.set_option("border_mode_u", 3)
    with atomic_path(target) as tmp:
        out.save(tmp, fmt=fmt)
    return target
