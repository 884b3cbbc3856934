"""Road seeds: a block reserved for tuning, kept apart from the evaluation seeds.

Env i of an evaluation batch is seeded ``seed + i`` (default ``seed = 0``, so episodes
see seeds 0..N-1). Gains are tuned on seeds of :data:`TUNING_SEEDS` only (by default
1000..1031, :data:`DEFAULT_TUNING_SEEDS`); :func:`check_evaluation_seeds` refuses an
evaluation that would reuse one of them, and :func:`check_tuning_seeds` refuses
tuning outside the block, so tuned gains are never scored on the roads they were
fitted to.
"""

from __future__ import annotations

from roadenv._validation import check_positive_int

#: Seeds reserved for gain tuning (never used by an evaluation).
TUNING_SEEDS = range(1000, 2000)
#: The tuning episodes of ``roadenv.evaluation.gain_search``: 32 roads, seeds 1000..1031.
DEFAULT_TUNING_SEEDS = range(1000, 1032)


def _check_seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return seed


def check_evaluation_seeds(seed: int, episodes: int) -> range:
    """The evaluation seeds ``seed .. seed + episodes - 1``; ValueError if any is a tuning seed."""
    s = _check_seed(seed)
    n = check_positive_int("episodes", episodes)
    seeds = range(s, s + n)
    lo, hi = max(seeds.start, TUNING_SEEDS.start), min(seeds.stop, TUNING_SEEDS.stop)
    if lo < hi:
        raise ValueError(
            f"evaluation seeds {seeds.start}..{seeds.stop - 1} overlap the tuning seeds "
            f"{TUNING_SEEDS.start}..{TUNING_SEEDS.stop - 1} (reserved for gain tuning); "
            f"choose --seed so that seed + episodes <= {TUNING_SEEDS.start} or seed >= "
            f"{TUNING_SEEDS.stop}"
        )
    return seeds


def check_tuning_seeds(seed: int, episodes: int) -> range:
    """The tuning seeds ``seed .. seed + episodes - 1``; ValueError unless all are reserved."""
    s = _check_seed(seed)
    n = check_positive_int("episodes", episodes)
    seeds = range(s, s + n)
    if seeds.start < TUNING_SEEDS.start or seeds.stop > TUNING_SEEDS.stop:
        raise ValueError(
            f"tuning seeds must lie in {TUNING_SEEDS.start}..{TUNING_SEEDS.stop - 1}, got "
            f"{seeds.start}..{seeds.stop - 1}"
        )
    return seeds
