"""The trial recipes of docs/training.md's table, as train.py presets.

Each trial is a preset varied with ``dataclasses.replace``; this registers them and
runs train.py's command line with them, e.g.

    python results/trials/trial_presets.py --preset res-a --timesteps 6000000 \\
        --eval-freq 1000000 --run-dir runs/trial-res-a

The runs' ``config.json`` (every hyperparameter), ``validation.csv`` and final
evaluation are kept beside this file, one directory per trial.
"""

from __future__ import annotations

import dataclasses
import sys

from roadenv.training import cli, presets
from roadenv.training.presets import REALISTIC_ENV, get_preset

_PPO = get_preset("ppo-default")
_SAC = get_preset("sac-default")
_CROSSQ = get_preset("crossq-default")

TRIALS = {
    "res-a": dataclasses.replace(_PPO, name="res-a", residual_scale=1.0, log_std_init=-1.5),
    "res-b": dataclasses.replace(_PPO, name="res-b"),
    "res-est": dataclasses.replace(
        _PPO, name="res-est", residual_scale=1.0, residual_observe="estimate", log_std_init=-1.5
    ),
    "res-sac": dataclasses.replace(_SAC, name="res-sac", residual_scale=1.0),
    "cq-est": dataclasses.replace(
        _CROSSQ, name="cq-est", residual_scale=1.0, residual_observe="estimate"
    ),
}
for _p in TRIALS.values():
    assert _p.env == REALISTIC_ENV

if __name__ == "__main__":
    presets.PRESETS.update(TRIALS)
    sys.exit(cli.main(sys.argv[1:]))
