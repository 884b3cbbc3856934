"""The time-to-target study's helper: the first validation that meets both targets.

Run with ``python -m pytest experiments/time_to_target``.
"""

from __future__ import annotations

import json
from pathlib import Path

from time_to_target import time_to_target

from roadenv.training.callbacks import VALIDATION_FIELDS


def test_time_to_target_is_the_first_validation_meeting_both(tmp_path: Path) -> None:
    rows = [  # timesteps, comfort %, tyre %, wall s
        (1000, -10.0, 1.0, 5.0),
        (2000, -16.0, 6.0, 9.0),  # comfort met, tyre not
        (3000, -15.0, 5.0, 14.0),  # both met, at the limits
        (4000, -20.0, 0.0, 20.0),
    ]
    lines = [",".join(VALIDATION_FIELDS)]
    for n, c, t, w in rows:
        values = {"timesteps": n, "comfort_pct": c, "tyre_pct": t, "wall_s": w}
        lines.append(",".join(str(values.get(f, 0.0)) for f in VALIDATION_FIELDS))
    (tmp_path / "validation.csv").write_text("\n".join(lines) + "\n")
    assert time_to_target(tmp_path) == {"timesteps": 3000.0, "wall_s": 14.0}
    assert time_to_target(tmp_path, comfort_pct=-25.0) is None
    assert time_to_target(tmp_path / "none") is None
    # A run that acts every 4 control steps counts decisions: 4 env steps each.
    doc = {"algo": "sac", "env_kwargs": {}, "hyperparameters": {"action_repeat": 4}}
    (tmp_path / "config.json").write_text(json.dumps(doc))
    assert time_to_target(tmp_path) == {"timesteps": 12000.0, "wall_s": 14.0}
