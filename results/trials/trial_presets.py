"""The trial recipes of docs/training.md's tables, as train.py presets.

Each trial is a preset varied with ``dataclasses.replace``; this registers them and
runs train.py's command line with them, e.g.

    python results/trials/trial_presets.py --preset res-bl-chg-g99l98 --timesteps 4000000 \\
        --eval-freq 500000 --run-dir runs/trial-res-bl-chg-g99l98

The runs' ``config.json`` (every hyperparameter), ``validation.csv`` and, for the runs
that finished, the final evaluation are kept beside this file, one directory per trial.

The first trials (``res-a`` ... ``cq-est``) vary the first residual recipe, ``V1``
below (``ppo-default`` and ``sac-default`` until the input-driven baseline): a residual
over preview_lqr_kf seeing the law's command, on the plain reward, PPO at gamma 0.98.
The later ones (``res-bl`` ...) add the baseline (``residual_baseline``), the command's
change (``residual_observe="change"``) and the horizon, which became ``ppo-default``.
"""

from __future__ import annotations

import dataclasses
import sys

from roadenv.training import cli, presets
from roadenv.training.presets import REALISTIC_ENV, get_preset

_V1 = {"residual": "preview_lqr_kf", "residual_scale": 0.5, "env": dict(REALISTIC_ENV)}
_PPO = dataclasses.replace(get_preset("ppo-full"), name="ppo-v1", timesteps=6_000_000, **_V1)
_SAC = dataclasses.replace(get_preset("sac-full"), name="sac-v1", **_V1)
_CROSSQ = dataclasses.replace(
    get_preset("crossq-default"), residual_observe="command", residual_baseline=False, **_V1
)
_BL = {"residual_baseline": True}
_CHG = {"residual_baseline": True, "residual_observe": "change"}


def _ppo(name: str, **kw: object) -> presets.PPOPreset:
    return dataclasses.replace(_PPO, name=name, **kw)  # type: ignore[arg-type]


TRIALS = {
    "res-a": _ppo("res-a", residual_scale=1.0, log_std_init=-1.5),
    "res-b": _ppo("res-b"),
    "res-est": _ppo("res-est", residual_scale=1.0, residual_observe="estimate", log_std_init=-1.5),
    "res-sac": dataclasses.replace(_SAC, name="res-sac", residual_scale=1.0),
    "cq-est": dataclasses.replace(
        _CROSSQ, name="cq-est", residual_scale=1.0, residual_observe="estimate"
    ),
    # The input-driven baseline, then the command's change, then the horizon.
    "res-bl": _ppo("res-bl", **_BL),
    "res-bl-est": _ppo("res-bl-est", **_BL, residual_observe="estimate"),
    "res-fs2": _ppo("res-fs2", frame_stack=2),
    "res-bl-fs2": _ppo("res-bl-fs2", **_BL, frame_stack=2),
    "res-bl-chg": _ppo("res-bl-chg", **_CHG),
    "res-bl-chg-ls": _ppo("res-bl-chg-ls", **_CHG, log_std_init=-2.0),
    "res-bl-chg-g90": _ppo("res-bl-chg-g90", **_CHG, gamma=0.9, gae_lambda=0.9),
    "res-bl-chg-g95": _ppo("res-bl-chg-g95", **_CHG, gamma=0.95, gae_lambda=0.9),
    "res-bl-chg-g995": _ppo("res-bl-chg-g995", **_CHG, gamma=0.995, gae_lambda=0.95),
    "res-bl-chg-g99l98": _ppo("res-bl-chg-g99l98", **_CHG, gamma=0.99, gae_lambda=0.98),
    "res-bl-chg-g995l98": _ppo("res-bl-chg-g995l98", **_CHG, gamma=0.995, gae_lambda=0.98),
    "res-bl-chg-g998l99": _ppo("res-bl-chg-g998l99", **_CHG, gamma=0.998, gae_lambda=0.99),
    "res-bl-chg-g99l98-ls15": _ppo(
        "res-bl-chg-g99l98-ls15", **_CHG, gamma=0.99, gae_lambda=0.98, log_std_init=-1.5
    ),
    "sac-bl-chg": dataclasses.replace(_SAC, name="sac-bl-chg", **_CHG),
    "sac-bl-chg-g995-te8": dataclasses.replace(
        _SAC, name="sac-bl-chg-g995-te8", **_CHG, gamma=0.995, target_entropy=-8.0
    ),
    "cq-bl-chg": dataclasses.replace(_CROSSQ, name="cq-bl-chg", **_CHG),
    "tqc-bl-chg": dataclasses.replace(get_preset("tqc-default"), name="tqc-bl-chg", **_CHG),
    # n-step returns: the tyre cost of a softer damper reaches the critic sooner.
    "sac-bl-chg-n10": dataclasses.replace(_SAC, name="sac-bl-chg-n10", **_CHG, n_step=10),
}
for _p in TRIALS.values():
    assert _p.env == REALISTIC_ENV
# One policy for many roads: ppo-general with a wider network.
TRIALS["general-256"] = dataclasses.replace(
    get_preset("ppo-general"), name="general-256", net_arch=(256, 256), residual_roughness=False
)
# ... and with the road's roughness: ppo-general's recipe (models/ppo-general), as
# trained under this name before ppo-general took the wider network.
TRIALS["general-rough-256"] = dataclasses.replace(
    get_preset("ppo-general"), name="general-rough-256", net_arch=(256, 256)
)

# ppo-default before it acted every 2 control steps: the network at every step, 5 M
# steps, gamma 0.99, lambda 0.98 (its five seeds: results/trials/
# ppo-default-v3-seeds).
_DEFAULT_V3 = dataclasses.replace(
    get_preset("ppo-default"), action_repeat=1, timesteps=5_000_000, gamma=0.99, gae_lambda=0.98
)
# That recipe with its learning rate decayed linearly to 0 over the budget, from its
# 3e-4 and from twice that.
TRIALS["default-lin"] = dataclasses.replace(_DEFAULT_V3, name="default-lin", lr_schedule="linear")
TRIALS["default-lin6"] = dataclasses.replace(
    _DEFAULT_V3, name="default-lin6", lr_schedule="linear", learning_rate=6e-4
)

# A diagnostic, not a car's recipe: residual SAC over preview_lqr on the full state
# (and the same preview). If the off-policy drift comes from the critic's partial
# observation, this one does not drift.
TRIALS["sac-fullstate-bl-chg"] = dataclasses.replace(
    _SAC,
    name="sac-fullstate-bl-chg",
    **_CHG,
    residual="preview_lqr",
    env={**REALISTIC_ENV, "obs_mode": "full"},
)

# Action repeat: the SAC residual acts every 4 control steps (25 Hz) or every 2, its
# law at every step; SB3 counts decisions, so the same budget, warm-up and gradient
# steps per transition as sac-bl-chg, with the same horizon in seconds (gamma per
# decision).
TRIALS["sac-bl-chg-ar4"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-ar4", **_CHG, action_repeat=4, gamma=0.99**4
)
TRIALS["sac-bl-chg-ar2"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-ar2", **_CHG, action_repeat=2, gamma=0.99**2
)

# Almost no entropy bonus: if the drift comes from the policy's noise (a mean pushed
# toward the clipped end, where the noise is cut off), a fixed small entropy
# coefficient stops it.
TRIALS["sac-bl-chg-ent1e-5"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-ent1e-5", **_CHG, ent_coef=1e-5
)
TRIALS["sac-bl-chg-ent1e-3"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-ent1e-3", **_CHG, ent_coef=1e-3
)

# The actor held near the law: the training reward prices the correction,
# residual_penalty * mean(r^2).
for _w in (0.02, 0.1):
    TRIALS[f"sac-bl-chg-pen{_w:g}"] = dataclasses.replace(
        _SAC, name=f"sac-bl-chg-pen{_w:g}", **_CHG, residual_penalty=_w
    )

# The main command's recipe acting every 2 control steps (its law at every step) on
# the old default's 5 M env steps: 2.5 M decisions (ppo-default's 4 M but for the budget).
TRIALS["default-ar2"] = dataclasses.replace(
    get_preset("ppo-default"), name="default-ar2", timesteps=2_500_000
)

# Longer returns and a slower learner, two readings of the drift to test: the
# critic's myopia (a delayed tyre cost the bootstrapped target sees too late), or the
# actor chasing the critic's noise.
TRIALS["sac-bl-chg-n30"] = dataclasses.replace(_SAC, name="sac-bl-chg-n30", **_CHG, n_step=30)
TRIALS["sac-bl-chg-n10-lr1e-4"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-n10-lr1e-4", **_CHG, n_step=10, learning_rate=1e-4
)
TRIALS["sac-bl-chg-n30-lr1e-4"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-n30-lr1e-4", **_CHG, n_step=30, learning_rate=1e-4
)

# Two time scales (roadenv.training.timescale): the critics at 3e-4, the actor at a
# tenth or a third of it.
for _tag, _ratio in (("slow10", 0.1), ("slow3", 1 / 3)):
    TRIALS[f"sac-bl-chg-n10-{_tag}"] = dataclasses.replace(
        _SAC, name=f"sac-bl-chg-n10-{_tag}", **_CHG, n_step=10, actor_lr_ratio=_ratio
    )

# The critic's targets unscaled. The hypothesis it tests: VecNormalize divides the
# rewards by the running std of the discounted return, which with the baseline might
# shrink as the policy nears its law, so that the targets' scale would grow over
# training and the clip at 10 would cut the rare large costs. (It drifted as the
# scaled run did: docs/training.md.)
_RAW = presets.NormalizePreset(norm_reward=False)
TRIALS["sac-bl-chg-n10-raw"] = dataclasses.replace(
    _SAC, name="sac-bl-chg-n10-raw", **_CHG, n_step=10, normalize=_RAW
)

if __name__ == "__main__":
    presets.PRESETS.update(TRIALS)
    sys.exit(cli.main(sys.argv[1:]))
