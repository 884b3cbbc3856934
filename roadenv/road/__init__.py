"""Road models: ISO 8608 spectra and four-wheel coherent random roads (seed paper, sections 2-6).

Public API (see ``docs/road.md``):

- :mod:`roadenv.road.iso8608`: :class:`RoadSpectrum`, the ISO class table.
- :mod:`roadenv.road.coherence`: Ammon's left/right coherence, :func:`resolve_coherence`.
- :mod:`roadenv.road.synthesis`: the inverse-FFT left/right tracks (eqs. 3-6, 13-20),
  :func:`prepare_lr_synthesis`, :class:`LRSynthesis`, :func:`generate_lr_tracks_batch`.
- :mod:`roadenv.road.harmonic`: harmonic superposition, the reference the IFFT is
  checked against (:func:`harmonic_lr_tracks`).
- :mod:`roadenv.road.profile`: the containers :class:`FourWheelRoad` (tracks in space)
  and :class:`FourWheelProfile` (wheel inputs in time), the wheel order :data:`WHEELS`.
- :mod:`roadenv.road.generate`: :func:`generate_road`, :func:`generate_profile`.
- :mod:`roadenv.road.obstacles`: discrete obstacles on a road (bump, speed hump,
  pothole, step).
- :mod:`roadenv.road.estimate`: estimators (PSD, coherence, front/rear delay, RMS);
  :mod:`roadenv.road.iri`: the International Roughness Index.
- :mod:`roadenv.road.io`, :mod:`roadenv.road.crg`: road files (.npz, .csv; OpenCRG);
  :mod:`roadenv.road.loop`: a measured road made periodic; :mod:`roadenv.road.rig`:
  four-poster rig inputs.
- :mod:`roadenv.road.lookup`: the heights under the wheels, compiled with numba.
"""

from roadenv.road.coherence import AMMON_PARAMETERS, ammon_coherence, resolve_coherence
from roadenv.road.generate import generate_profile, generate_road
from roadenv.road.harmonic import harmonic_lr_tracks
from roadenv.road.iso8608 import ISO_CLASS_GD_N0, ISO_CLASSES, RoadSpectrum
from roadenv.road.profile import WHEELS, FourWheelProfile, FourWheelRoad
from roadenv.road.synthesis import (
    LRSynthesis,
    generate_lr_tracks,
    generate_lr_tracks_batch,
    generate_track,
    prepare_lr_synthesis,
)

__all__ = [
    "AMMON_PARAMETERS",
    "ISO_CLASSES",
    "ISO_CLASS_GD_N0",
    "WHEELS",
    "FourWheelProfile",
    "FourWheelRoad",
    "LRSynthesis",
    "RoadSpectrum",
    "ammon_coherence",
    "generate_lr_tracks",
    "generate_lr_tracks_batch",
    "generate_profile",
    "generate_road",
    "generate_track",
    "harmonic_lr_tracks",
    "prepare_lr_synthesis",
    "resolve_coherence",
]
