"""The former name of :mod:`agents.active_limit` (the active limit is no binding).

Kept only while ``roadenv/cli/evaluate.py`` imports ``agents.bound``; import
:mod:`agents.active_limit` instead. Remove this module once nothing imports it.
"""

from agents.active_limit import (
    ACTIVE_CONTROL_WEIGHT,
    PREVIEW_DISTANCE,
    TERMS,
    ActiveBound,
    active_bound,
    active_bound_reward,
    passive_terms,
    simulate_active,
)

__all__ = [
    "ACTIVE_CONTROL_WEIGHT",
    "PREVIEW_DISTANCE",
    "TERMS",
    "ActiveBound",
    "active_bound",
    "active_bound_reward",
    "passive_terms",
    "simulate_active",
]
