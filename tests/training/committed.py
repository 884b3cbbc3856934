"""The committed evaluations (``results/*/episodes.csv``) that the shipped models' tests
drive again on a few roads."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

#: The per-road values a replay must match.
METRICS = ("mean_reward", "body_acc_weighted_rms", "tire_force_rms", "bump_contacts")


def committed_episodes(
    results: Path,
    agent: str,
    cls: str = "C",
    speed: float = 70.0,
    run: str | None = None,
    metrics: tuple[str, ...] = METRICS,
) -> dict[str, np.ndarray]:
    """metric -> the committed per-road values of ``agent`` (of its seed-group ``run``,
    if given) at (cls, speed), by episode."""
    with open(results / "episodes.csv", newline="", encoding="utf-8") as f:
        rows = [
            r
            for r in csv.DictReader(f)
            if r["agent"] == agent
            and r["road_class"] == cls
            and float(r["speed_kmh"]) == speed
            and (run is None or r["run"] == run)
        ]
    rows.sort(key=lambda r: int(r["episode"]))
    return {m: np.array([float(r[m]) for r in rows]) for m in metrics}
