"""Two time scales for an off-policy actor-critic: the actor learns slower than its critic.

SB3's SAC (and sb3-contrib's TQC and CrossQ) give the actor, the critics and the
entropy coefficient one learning rate. Two time scales, the actor slower than its
critic, are the classical condition under which an actor-critic follows the critic's
gradient averaged over many critic updates (Borkar 1997; Konda and Tsitsiklis 2000).
On RoadRide-v0's residual recipes it did not stop residual SAC's drift from its law:
with the actor at a tenth or a third of the critics' 3e-4 it drifts as with one rate,
while the whole learner at 1e-4 drifts later (docs/training.md, the trials). It was
the preset field ``actor_lr_ratio`` of those trials (README.md here); the product's
presets no longer have it, and the class is kept here with the trials as their record.

:func:`two_timescale` derives, from an algorithm class, one whose actor learns at
``actor_lr_ratio`` times the schedule's rate; everything else is the base class's. The
ratio is a model attribute (saved with the model, so a resumed run keeps it). A model
saved by the derived class loads with its base class: the weights are the same.
"""

from __future__ import annotations

import functools
from typing import Any

from stable_baselines3.common.utils import update_learning_rate


@functools.cache
def two_timescale(cls: type) -> type:
    """``cls`` (an SB3 off-policy actor-critic with ``self.actor``) with a slower actor.

    Set ``model.actor_lr_ratio`` in (0, 1] on the model; 1 is the base class exactly.
    """

    class TwoTimescale(cls):  # type: ignore[misc, valid-type]
        actor_lr_ratio: float = 1.0

        def _update_learning_rate(self, optimizers: Any) -> None:
            super()._update_learning_rate(optimizers)
            if self.actor_lr_ratio != 1.0:
                lr = self.lr_schedule(self._current_progress_remaining) * self.actor_lr_ratio
                update_learning_rate(self.actor.optimizer, lr)
                self.logger.record("train/actor_learning_rate", lr)

    name = f"TwoTimescale{cls.__name__}"
    TwoTimescale.__name__ = TwoTimescale.__qualname__ = name
    # A module attribute under its name, so that pickle finds the class (a model sent
    # to another process, e.g. by multiprocessing or Ray).
    globals()[name] = TwoTimescale
    return TwoTimescale
