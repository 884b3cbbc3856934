"""Road files: four-wheel profiles (.npz, .csv), measured profiles (.csv), rig inputs (.csv)
and OpenCRG roads (.crg).

Formats
-------
``.npz`` (written by :func:`save_profile`): ``t`` [s], ``x`` front-axle distance [m],
``FL``, ``FR``, ``RL``, ``RR`` heights [m], and when known ``target_n``
[cycles/m], ``target_psd`` (ISO Gd at target_n) [m^3], ``target_coherence`` [-].

``.csv`` profile: a header line ``t,x,FL,FR,RL,RR`` and one row per time sample
(same units). The targets are not stored in CSV.

``.csv`` measured profile: a header line with columns ``x,z_left,z_right``
(x [m] uniformly spaced and increasing, heights [m]; other columns are ignored).
It loads as a non-periodic :class:`FourWheelRoad` (:func:`load_four_wheel_road`),
or, given a speed, as the :class:`FourWheelProfile` the car drives
(:func:`load_road`): the front axle starts one wheelbase in, samples at fs = V / dx.

``.csv`` (or ``.npz``) rig input: columns ``t,FL,FR,RL,RR`` and no ``x`` (a
four-poster rig has no distance). :func:`load_road` returns a
:class:`~roadenv.road.rig.RigInput`; it has no spatial form.

``.crg``: an ASAM OpenCRG file in any of its four formats (KRBI, KDBI, LRFI, LDFI),
read through PyOpenCRG (see :mod:`roadenv.road.crg`): the tracks are the surface at
v = +track/2 and -track/2 (shifted by ``lateral_offset``), on a uniform grid in u.

Lines starting with ``#`` before the header are skipped. Every problem (unknown
extension, missing columns, NaN / inf, non-increasing t or x) is a ValueError raised
before any work; writing is atomic (:func:`roadenv._io.atomic_path`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from roadenv._io import atomic_path
from roadenv._validation import check_finite, check_nonnegative, check_positive
from roadenv.road.crg import read_crg_road
from roadenv.road.profile import WHEELBASE_DEFAULT, WHEELS, FourWheelProfile, FourWheelRoad
from roadenv.road.rig import RigInput

#: Columns of a four-wheel profile file.
PROFILE_COLUMNS: tuple[str, ...] = ("t", "x", *WHEELS)
#: Columns of a measured two-track profile file.
MEASURED_COLUMNS: tuple[str, ...] = ("x", "z_left", "z_right")
#: Columns of a four-poster rig input (no distance).
RIG_COLUMNS: tuple[str, ...] = ("t", *WHEELS)
#: File extensions of time profiles (:func:`save_profile`).
EXTENSIONS: tuple[str, ...] = (".npz", ".csv")
#: File extensions of road files read (:func:`load_road`) or written by ``roadenv road``.
ROAD_EXTENSIONS: tuple[str, ...] = (*EXTENSIONS, ".crg")

PathLike = str | os.PathLike[str]


def _extension(path: PathLike, allowed: tuple[str, ...] = ROAD_EXTENSIONS) -> str:
    ext = Path(path).suffix.lower()
    if ext not in allowed:
        raise ValueError(
            f"path must end in {', '.join(allowed[:-1])} or {allowed[-1]}, got {str(path)!r} "
            f"(extension {ext!r})"
        )
    return ext


def check_road_path(path: PathLike) -> Path:
    """Return ``path`` as a Path, or raise ValueError if its extension is unknown."""
    _extension(path)
    return Path(path)


def save_profile(path: PathLike, profile: FourWheelProfile) -> Path:
    """Write ``profile`` to ``path`` (.npz or .csv), atomically; return the path."""
    if Path(path).suffix.lower() == ".crg":
        raise ValueError(
            f"a FourWheelProfile is a time signal and cannot be written as .crg ({str(path)!r}): "
            "OpenCRG holds a spatial road; write the FourWheelRoad with roadenv.road.crg.save_crg"
        )
    ext = _extension(path, EXTENSIONS)
    if not isinstance(profile, FourWheelProfile):
        raise ValueError(f"profile must be a FourWheelProfile, got {type(profile).__name__}")
    target = Path(path)
    with atomic_path(target) as tmp:
        if ext == ".npz":
            arrays: dict[str, NDArray] = {"t": profile.t, "x": profile.x}
            arrays.update({w: profile.heights[i] for i, w in enumerate(WHEELS)})
            for name in ("target_n", "target_psd", "target_coherence"):
                value = getattr(profile, name)
                if value is not None:
                    arrays[name] = value
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        else:
            data = np.column_stack([profile.t, profile.x, *profile.heights])
            with open(tmp, "w") as fh:
                np.savetxt(
                    fh,
                    data,
                    delimiter=",",
                    header=",".join(PROFILE_COLUMNS),
                    comments="",
                    fmt="%.10g",
                )
    return target


def _read_csv(path: Path) -> dict[str, NDArray[np.float64]]:
    with open(path) as fh:
        header = None
        n_skip = 0
        for line in fh:
            n_skip += 1
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            header = s
            break
    if header is None:
        raise ValueError(f"{path}: empty CSV file (a header line is required)")
    names = [c.strip() for c in header.split(",")]
    try:
        [float(c) for c in names]
    except ValueError:
        pass
    else:
        raise ValueError(
            f"{path}: the first line must be a header naming the columns "
            f"({','.join(PROFILE_COLUMNS)}, {','.join(RIG_COLUMNS)} or "
            f"{','.join(MEASURED_COLUMNS)}), got numbers"
        )
    if "t" in names and "x" not in names:
        wanted = RIG_COLUMNS
    elif "t" in names or any(w in names for w in WHEELS):
        wanted = PROFILE_COLUMNS
    elif "z_left" in names or "z_right" in names:
        wanted = MEASURED_COLUMNS
    else:
        wanted = ()
    missing = [c for c in wanted if c not in names]
    if not wanted or missing:
        raise ValueError(
            f"{path}: CSV must have columns {','.join(PROFILE_COLUMNS)} (profile), "
            f"{','.join(RIG_COLUMNS)} (rig) or {','.join(MEASURED_COLUMNS)} (measured); "
            + (f"missing column(s) {', '.join(missing)}" if missing else f"got {','.join(names)}")
        )
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=n_skip, ndmin=2, comments="#")
    except ValueError as exc:
        raise ValueError(f"{path}: unreadable CSV data ({exc})") from exc
    if data.shape[0] < 2 or data.shape[1] != len(names):
        raise ValueError(
            f"{path}: CSV must hold >= 2 data rows of {len(names)} columns, got shape {data.shape}"
        )
    return {c: data[:, names.index(c)] for c in wanted}


def _read(path: PathLike) -> dict[str, NDArray[np.float64]]:
    ext = _extension(path)
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no such road file: {str(p)!r}")
    if ext == ".csv":
        return _read_csv(p)
    try:
        with np.load(p, allow_pickle=False) as npz:
            cols = {k: np.asarray(npz[k], dtype=np.float64) for k in npz.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"{p}: not a readable .npz file ({exc})") from exc
    if "z_left" in cols or "z_right" in cols:
        wanted: tuple[str, ...] = MEASURED_COLUMNS
    elif "t" in cols and "x" not in cols:
        wanted = RIG_COLUMNS
    else:
        wanted = PROFILE_COLUMNS
    missing = [c for c in wanted if c not in cols]
    if missing:
        raise ValueError(f"{p}: .npz is missing array(s) {', '.join(missing)}")
    return cols


def _check_columns(path: PathLike, cols: dict[str, NDArray[np.float64]]) -> None:
    for name, arr in cols.items():
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{path}: column {name} holds NaN or infinite values")
    for name in ("t", "x"):
        if name in cols and not np.all(np.diff(cols[name]) > 0):
            raise ValueError(f"{path}: column {name} must be strictly increasing")


def _uniform_dx(path: PathLike, x: NDArray[np.float64]) -> float:
    steps = np.diff(x)
    dx = float((x[-1] - x[0]) / (x.size - 1))
    if np.max(np.abs(steps - dx)) > 1e-6 * dx + 1e-9:
        raise ValueError(
            f"{path}: column x must be uniformly spaced (got steps "
            f"{steps.min():g} to {steps.max():g} m)"
        )
    return dx


def _is_measured(cols: dict[str, NDArray[np.float64]]) -> bool:
    return "z_left" in cols and "t" not in cols


def _is_rig(cols: dict[str, NDArray[np.float64]]) -> bool:
    return "t" in cols and "x" not in cols and "z_left" not in cols


def _check_no_offset(path: PathLike, lateral_offset: float) -> None:
    if lateral_offset != 0.0:
        raise ValueError(
            f"lateral_offset applies to a .crg road (a surface in v); {path} holds two tracks, "
            f"so lateral_offset must be 0, got {lateral_offset:g}"
        )


def _resample(
    x: NDArray[np.float64], tracks: tuple[NDArray[np.float64], ...], dx: float
) -> tuple[NDArray[np.float64], ...]:
    """Tracks sampled at x[0] + k dx (k up to the last x), by linear interpolation."""
    n = int(np.floor((x[-1] - x[0]) / dx + 1e-9)) + 1
    if n < 2:
        raise ValueError(f"dx = {dx:g} m must be at most the road's length {x[-1] - x[0]:g} m")
    xs = np.minimum(x[0] + dx * np.arange(n, dtype=np.float64), x[-1])
    return tuple(np.interp(xs, x, z) for z in tracks)


def _check_one_length(
    path: PathLike, cols: dict[str, NDArray[np.float64]], names: tuple[str, ...]
) -> None:
    sizes = {k: v.size for k, v in cols.items() if k in names}
    if len(set(sizes.values())) != 1:
        raise ValueError(f"{path}: columns {', '.join(names)} must have one length, got {sizes}")


def load_four_wheel_road(
    path: PathLike,
    *,
    wheelbase: float = WHEELBASE_DEFAULT,
    track: float = 1.61,
    dx: float | None = None,
    lateral_offset: float = 0.0,
) -> FourWheelRoad:
    """Load the spatial form of a road file as a :class:`FourWheelRoad`.

    For a ``.crg`` file the tracks are the OpenCRG surface at v = +track/2 (left)
    and -track/2 (right), shifted by ``lateral_offset``, with the file's modifiers
    and options applied (:func:`roadenv.road.crg.read_crg_road`); periodic if the
    file repeats (border_mode_u = 3), else measured. For an ``x,z_left,z_right``
    file the tracks are z_left and z_right. For a profile file (t, x, FL..RR) they
    are FL and FR against x (which must be uniformly spaced); the targets of an .npz
    are kept. The last two load as non-periodic (measured) roads.

    Args:
        path: .crg, .npz or .csv file.
        wheelbase: L [m] of the road object (a .crg must be longer than L).
        track: track width [m]: where a .crg is read; metadata for the others.
        dx: grid spacing [m]; None: the file's own (its u increment, or its x step).
            Given, a .crg surface is evaluated at u0 + k dx and a two-track file is
            linearly interpolated there.
        lateral_offset: lateral shift of both tracks [m] (positive to the left);
            .crg only.
    """
    wheelbase = check_nonnegative("wheelbase", wheelbase)
    track = check_positive("track", track)
    if dx is not None:
        dx = check_positive("dx", dx)
    lateral_offset = check_finite("lateral_offset", lateral_offset)
    if _extension(path) == ".crg":
        return read_crg_road(
            path, wheelbase=wheelbase, track=track, dx=dx, lateral_offset=lateral_offset
        )
    _check_no_offset(path, lateral_offset)
    cols = _read(path)
    if _is_rig(cols):
        raise ValueError(
            f"{path}: a rig input ({','.join(RIG_COLUMNS)}) has no distance x; it has no "
            "spatial form (load it with load_road)"
        )
    _check_columns(path, cols)
    x = cols["x"]
    step = _uniform_dx(path, x)
    if _is_measured(cols):
        left, right = cols["z_left"], cols["z_right"]
        targets: dict[str, NDArray | None] = {}
    else:
        left, right = cols["FL"], cols["FR"]
        targets = {k: cols.get(k) for k in ("target_n", "target_psd", "target_coherence")}
    if dx is not None:
        left, right = _resample(x, (left, right), dx)
        step = dx
    return FourWheelRoad(
        left,
        right,
        step,
        wheelbase=wheelbase,
        track=track,
        periodic=False,
        x0=float(x[0]),
        **targets,
    )


def load_road(
    path: PathLike,
    *,
    speed_kmh: float | None = None,
    wheelbase: float = WHEELBASE_DEFAULT,
    lateral_offset: float = 0.0,
) -> FourWheelProfile | RigInput:
    """Load a road file as the wheel inputs the car drives.

    Args:
        path: .npz, .csv or .crg: a four-wheel profile (t, x, FL, FR, RL, RR), a
            measured profile (x, z_left, z_right), an OpenCRG road (.crg) or a rig
            input (t, FL, FR, RL, RR without x, returned as a :class:`RigInput`).
        speed_kmh: vehicle speed [km/h]; required for a measured profile and a .crg
            (the car drives it at this speed, sampled at fs = V / dx, the front axle
            starting one wheelbase in); ignored for a profile or rig file, which
            already has t.
        wheelbase: L [m] used to build the rear-wheel inputs of a measured road.
        lateral_offset: lateral shift of the tracks on a .crg surface [m].
    """
    wheelbase = check_nonnegative("wheelbase", wheelbase)
    if speed_kmh is not None:
        speed_kmh = check_positive("speed_kmh", speed_kmh)
    lateral_offset = check_finite("lateral_offset", lateral_offset)
    if _extension(path) == ".crg":
        if speed_kmh is None:
            raise ValueError(
                f"{path}: a .crg road needs speed_kmh (a number > 0) to become a time signal"
            )
        road = load_four_wheel_road(path, wheelbase=wheelbase, lateral_offset=lateral_offset)
        return road.time_series(speed_kmh / 3.6)
    _check_no_offset(path, lateral_offset)
    cols = _read(path)
    if _is_rig(cols):
        _check_columns(path, cols)
        _check_one_length(path, cols, RIG_COLUMNS)
        return RigInput(cols["t"], np.stack([cols[w] for w in WHEELS]))
    if _is_measured(cols):
        if speed_kmh is None:
            raise ValueError(
                f"{path}: a measured profile (x, z_left, z_right) needs speed_kmh "
                "(a number > 0) to become a time signal"
            )
        _check_columns(path, cols)
        road = FourWheelRoad(
            cols["z_left"],
            cols["z_right"],
            _uniform_dx(path, cols["x"]),
            wheelbase=wheelbase,
            periodic=False,
            x0=float(cols["x"][0]),
        )
        return road.time_series(speed_kmh / 3.6)
    _check_columns(path, cols)
    if cols["t"].size < 2:
        raise ValueError(f"{path}: a profile needs at least 2 samples")
    _check_one_length(path, cols, PROFILE_COLUMNS)
    return FourWheelProfile(
        cols["t"],
        cols["x"],
        np.stack([cols[w] for w in WHEELS]),
        cols.get("target_n"),
        cols.get("target_psd"),
        cols.get("target_coherence"),
    )
