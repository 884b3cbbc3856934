"""Sweeps on Ray Tune: seeds, reward weights and hyperparameters, from a laptop to a cluster.

    from roadenv.sweep import load_spec, run_sweep
    res = run_sweep("sweep.toml", "runs/sweep")            # a local Ray instance
    res = run_sweep("sweep.toml", "/shared/sweep", address="head:6379")  # a cluster
    res = run_sweep("sweep.toml", "runs/sweep", resume=True)  # after an interruption

``roadenv sweep SPEC.toml --out DIR`` is the command line. Each trial is one ordinary
``train.py`` run (:func:`roadenv.training.train_and_evaluate`) in ``DIR/trials/NAME``;
the spec format is in :mod:`roadenv.sweep.spec`, one trial in a Ray worker in
:mod:`roadenv.sweep.trial`, the files in :mod:`roadenv.sweep.results`, their figures
in :mod:`roadenv.sweep.plots` and the driver in :mod:`roadenv.sweep.driver`;
``docs/sweep.md`` has the whole story.
Importing this package does not import Ray; :func:`run_sweep` does.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from roadenv.sweep.spec import SpecError, SweepError, SweepSpec, load_spec, parse_spec

if TYPE_CHECKING:
    from roadenv.sweep.driver import SweepResult

__all__ = ["SpecError", "SweepError", "SweepSpec", "load_spec", "parse_spec", "run_sweep"]


def run_sweep(
    spec: SweepSpec | str | os.PathLike[str], out: str | os.PathLike[str], **kwargs: Any
) -> SweepResult:
    """Run a sweep with Ray Tune; see :func:`roadenv.sweep.driver.run_sweep`.

    Raises:
        SweepError: Ray Tune is not installed (``pip install -e ".[sweep]"``).
    """
    if not isinstance(spec, SweepSpec):
        load_spec(spec)  # a bad spec is an error before Ray is even imported
    try:
        from roadenv.sweep import driver
    except ImportError as exc:
        raise SweepError(
            f"roadenv sweep needs Ray Tune and optuna: pip install -e '.[sweep]' ({exc})"
        ) from exc
    return driver.run_sweep(spec, out, **kwargs)
