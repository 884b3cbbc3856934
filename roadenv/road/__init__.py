"""Road models: ISO 8608 spectra and four-wheel coherent random roads (seed paper, sections 2-6).

Public API (see ``docs/road.md``):

- :mod:`roadenv.road.iso8608`: :class:`RoadSpectrum`, the ISO class table.
- :mod:`roadenv.road.coherence`: Ammon's left/right coherence, :func:`resolve_coherence`.
- :mod:`roadenv.road.generate`: :func:`generate_road`, :func:`generate_profile`,
  :func:`generate_lr_tracks_batch`, :class:`FourWheelRoad`, :class:`FourWheelProfile`.
"""

from roadenv.road.coherence import AMMON_PARAMETERS, ammon_coherence, resolve_coherence
from roadenv.road.generate import (
    WHEELS,
    FourWheelProfile,
    FourWheelRoad,
    LRSynthesis,
    generate_lr_tracks,
    generate_lr_tracks_batch,
    generate_profile,
    generate_road,
    generate_track,
    harmonic_lr_tracks,
    prepare_lr_synthesis,
)
from roadenv.road.iso8608 import ISO_CLASS_GD_N0, ISO_CLASSES, RoadSpectrum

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
