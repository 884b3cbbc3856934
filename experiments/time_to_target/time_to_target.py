"""Time to target: env steps and wall time to first reach the issue's targets.

For each group of training runs (one run per seed, as ``train.py --seeds`` writes
them), the first periodic validation (``validation.csv``) at or below -15 % Wk and at
most +5 % tyre load against passive on the validation roads, per seed and as the
median over the seeds. A run that met the targets at its *first* validation is
marked ``<=``: its true time is at most that (a residual policy starts at its law's
score), so compare such groups by their validation period, not as measured times.

    python experiments/time_to_target/time_to_target.py ppo=runs/ppo-seeds sac=runs/sac-seeds \\
        [--out docs/time_to_target.md]

The study of ``docs/training.md``'s "Time to target" (README.md here); its helpers
(:func:`time_to_target`, :func:`env_steps_per_step`) are this study's own.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from roadenv._io import atomic_write_text
from roadenv.rundir import CONFIG_JSON, action_repeat_of, read_run_config
from roadenv.training.callbacks import VALIDATION_CSV, read_csv
from roadenv.training.final_evaluation import COMFORT_TARGET_PCT, TYRE_TARGET_PCT


def env_steps_per_step(run_dir: str | Path) -> int:
    """Env steps per step SB3 counts in ``run_dir`` (``validation.csv``,
    ``training.json``): its ``action_repeat`` from ``config.json``, 1 without one."""
    path = Path(run_dir)
    return action_repeat_of(read_run_config(path)) if (path / CONFIG_JSON).is_file() else 1


def time_to_target(
    run_dir: str | Path, comfort_pct: float = COMFORT_TARGET_PCT, tyre_pct: float = TYRE_TARGET_PCT
) -> dict[str, float] | None:
    """The first validation of a run at or below both targets: its env steps and wall
    time [s] (``validation.csv``), or None if no validation reached them. The env
    steps are the validation's step count times the run's ``action_repeat``
    (``config.json``; SB3 counts decisions)."""
    val = read_csv(Path(run_dir) / VALIDATION_CSV)
    if not val or "comfort_pct" not in val:
        return None
    hit = np.flatnonzero((val["comfort_pct"] <= comfort_pct) & (val["tyre_pct"] <= tyre_pct))
    if hit.size == 0:
        return None
    i = int(hit[0])
    return {
        "timesteps": env_steps_per_step(run_dir) * float(val["timesteps"][i]),
        "wall_s": float(val["wall_s"][i]),
    }


def seed_runs(path: Path) -> list[Path]:
    """The run directories of a group: ``path/seed*/`` (sorted), or ``path`` itself."""
    runs = sorted(p for p in path.glob("seed*") if (p / VALIDATION_CSV).is_file())
    if runs:
        return runs
    if (path / VALIDATION_CSV).is_file():
        return [path]
    raise FileNotFoundError(f"no run with a {VALIDATION_CSV} in {str(path)!r} or its seed*/")


def group_rows(name: str, path: Path) -> tuple[list[str], str]:
    """(per-seed table rows, the group's median row) in markdown."""
    rows, steps, walls, bound = [], [], [], False
    for run in seed_runs(path):
        val = read_csv(run / VALIDATION_CSV)
        hit = time_to_target(run)  # in env steps
        # validation.csv counts SB3's steps: decisions of action_repeat env steps each.
        k = env_steps_per_step(run)
        if hit is None:
            last = k * int(val["timesteps"][-1]) if val else 0
            rows.append(f"| {name} | {run.name} | not reached in {last:,} | |")
            steps.append(np.inf)
            walls.append(np.inf)
            continue
        first = bool(val) and hit["timesteps"] == k * float(val["timesteps"][0])
        bound |= first
        mark = "<= " if first else ""
        rows.append(
            f"| {name} | {run.name} | {mark}{hit['timesteps']:,.0f} | {mark}{hit['wall_s']:.0f} s |"
        )
        steps.append(hit["timesteps"])
        walls.append(hit["wall_s"])
    med_steps, med_wall = float(np.median(steps)), float(np.median(walls))
    mark = "<= " if bound else ""
    if np.isfinite(med_steps):
        median = f"| **{name}** | median of {len(steps)} | {mark}{med_steps:,.0f} | {mark}{med_wall:.0f} s |"
    else:
        median = f"| **{name}** | median of {len(steps)} | not reached | |"
    return rows, median


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("groups", nargs="+", metavar="NAME=DIR", help="a group of seed runs")
    ap.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = ap.parse_args(argv)
    pairs = []
    for item in args.groups:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            ap.error(f"groups are NAME=DIR, got {item!r}")
        pairs.append((name, Path(path)))
    lines = [
        "| recipe | run | env steps to target | wall time to target |",
        "|---|---|---:|---:|",
    ]
    try:
        for name, path in pairs:
            rows, median = group_rows(name, path)
            lines += [*rows, median]
    except FileNotFoundError as exc:
        print(f"time_to_target: {exc}", file=sys.stderr)
        return 2
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out is not None:
        atomic_write_text(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
