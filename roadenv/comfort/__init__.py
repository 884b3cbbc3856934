"""ISO 2631-1 frequency weightings and whole-body vibration ride metrics.

Offline analysis (:mod:`roadenv.comfort.iso2631`) and a causal, batched streaming
filter for the environment's reward (:mod:`roadenv.comfort.streaming`) share one
digital design, :func:`weighting_sos`. See ``docs/comfort.md``.
"""

from roadenv.comfort.iso2631 import (
    COMFORT_BANDS,
    KINDS,
    LOWPASS_MAX_FRACTION,
    MIN_FS_OVER_F4,
    WD,
    WK,
    RideComfort,
    WeightingParameters,
    comfort_band,
    comfort_bands,
    comfort_metrics,
    crest_factor,
    min_sampling_rate,
    mtvv,
    running_rms,
    vdv,
    vdv_of_weighted,
    weighted_acceleration,
    weighted_rms,
    weighting_parameters,
    weighting_response,
    weighting_sos,
)
from roadenv.comfort.streaming import StreamingWeighting, sos_filter_batch, sos_filter_sample

__all__ = [
    "COMFORT_BANDS",
    "KINDS",
    "LOWPASS_MAX_FRACTION",
    "MIN_FS_OVER_F4",
    "WD",
    "WK",
    "RideComfort",
    "StreamingWeighting",
    "WeightingParameters",
    "comfort_band",
    "comfort_bands",
    "comfort_metrics",
    "crest_factor",
    "min_sampling_rate",
    "mtvv",
    "running_rms",
    "sos_filter_batch",
    "sos_filter_sample",
    "vdv",
    "vdv_of_weighted",
    "weighted_acceleration",
    "weighted_rms",
    "weighting_parameters",
    "weighting_response",
    "weighting_sos",
]
