"""The two knobs of the SAC drift trials still do what the trials relied on.

Run with ``python -m pytest experiments/sac_drift_knobs``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from correction_penalty import CorrectionPenaltyVecEnv
from two_timescale import two_timescale

from roadenv.envs.sb3 import make_sb3_vec_env

SHORT = {"episode_seconds": 0.5}


def test_the_correction_penalty_prices_the_clipped_correction() -> None:
    n = 2
    plain = make_sb3_vec_env(n, seed=4, monitor=False, **SHORT)
    penalised = CorrectionPenaltyVecEnv(make_sb3_vec_env(n, seed=4, monitor=False, **SHORT), 0.3)
    plain.reset()
    penalised.reset()
    a = np.array([[0.5, -0.5, 2.0, 0.0], [0.1, 0.2, -0.3, -3.0]], dtype=np.float32)
    _, rew, _, _ = plain.step(a)
    _, rew_p, _, _ = penalised.step(a)
    cost = 0.3 * np.array([(0.25 + 0.25 + 1.0) / 4, (0.01 + 0.04 + 0.09 + 1.0) / 4])
    np.testing.assert_allclose(rew - rew_p, cost, rtol=1e-5)


def test_a_slower_actor_learns_at_its_ratio_and_loads_with_the_plain_class(
    tmp_path: Path,
) -> None:
    from stable_baselines3 import SAC

    lr = 3e-4
    model = two_timescale(SAC)(
        "MlpPolicy",
        make_sb3_vec_env(2, seed=0, **SHORT),
        learning_rate=lr,
        learning_starts=100,
        batch_size=32,
        policy_kwargs={"net_arch": [16, 16]},
        seed=0,
        device="cpu",
    )
    model.actor_lr_ratio = 0.25
    model.learn(300)
    model.save(str(tmp_path / "model"))
    loaded = SAC.load(str(tmp_path / "model.zip"), device="cpu")
    assert loaded.actor_lr_ratio == 0.25
    # The optimizers' rates are those of the last gradient step.
    rates = [
        opt.param_groups[0]["lr"]
        for opt in (model.actor.optimizer, model.critic.optimizer, model.ent_coef_optimizer)
    ]
    assert rates == pytest.approx([0.25 * lr, lr, lr])
