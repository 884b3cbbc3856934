"""Train PPO, SAC, TQC or CrossQ on RoadRide-v0 and evaluate the policy: ``python train.py --help``.

A thin entry point; everything lives in :mod:`roadenv.training` (presets and preset
files, config, checkpoints, callbacks, the trainer and the final evaluation, joined by
:func:`roadenv.training.train_and_evaluate`). See ``docs/training.md``.
"""

from __future__ import annotations

import sys

from roadenv.training.cli import main

if __name__ == "__main__":
    sys.exit(main())
