"""The value of preview: preview_lqr, preview_mpc and the oracle against the preview reach.

    python experiments/preview_value/run.py [--roads 10]

At C 70 km/h on test roads 0..ROADS-1, each controller drives with the road previewed
0, 1, 3, 5 and 10 m ahead of every wheel (points every 0.3 m or so, the rear wheels'
preview included); at 0 m ``preview_lqr`` is ``lqr`` (the same design without a
register: it needs a preview) and ``preview_mpc`` is ``mpc`` (it remembers the road
under the front wheels for the rear ones). The oracle (the whole road known, warm-started
from ``preview_mpc`` with 3 m) is the same at every reach. Writes ``results.json`` (one
entry per controller and reach, resumable), ``results.md`` and
``docs/figures/preview_value.png``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from agents import make_agent
from roadenv._io import atomic_path
from roadenv.envs.config import make_config
from roadenv.evaluation.oracle import Oracle
from roadenv.evaluation.rollout import env_for, rollout

HERE = Path(__file__).parent
FIGURE = HERE.parents[1] / "docs" / "figures" / "preview_value.png"
REACHES = (0.0, 1.0, 3.0, 5.0, 10.0)
CONDITION = {"road_class": "C", "speed_kmh": 70.0}


def layout(reach: float, mode: str) -> dict:
    if reach == 0.0:
        return {"obs_mode": mode}
    points = max(1, round(reach / 0.3))
    return {"obs_mode": mode, "preview_points": points, "preview_distance": reach,
            "preview_rear": True}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--roads", type=int, default=10)
    args = ap.parse_args()
    out = HERE / "results.json"
    done = json.loads(out.read_text()) if out.exists() else {}
    if done.get("roads") != args.roads:
        done = {"roads": args.roads, "rows": {}}

    def save() -> None:
        with atomic_path(out) as tmp:
            tmp.write_text(json.dumps(done, indent=2) + "\n")

    passive_env = env_for(args.roads, CONDITION)
    if "passive" not in done["rows"]:
        r = rollout(make_agent("passive", passive_env), passive_env, 0, record=False)
        done["rows"]["passive"] = [float(x) for x in r.metrics["mean_reward"]]
        save()
    if "oracle" not in done["rows"]:
        cfg = make_config(**CONDITION)
        res = Oracle(warm_start="preview_mpc").solve(cfg, range(args.roads), progress=True)
        done["rows"]["oracle"] = [float(o.mean_reward) for o in res]
        save()
    for family, zero in (("preview_lqr", "lqr"), ("preview_mpc", "mpc")):
        for reach in REACHES:
            key = f"{family}@{reach:g}"
            if key in done["rows"]:
                continue
            env = env_for(args.roads, {**CONDITION, **layout(reach, "full")})
            agent = make_agent(zero if reach == 0.0 else family, env)
            r = rollout(agent, env, 0, record=False)
            done["rows"][key] = [float(x) for x in r.metrics["mean_reward"]]
            save()
            print(f"{key}: {np.mean(done['rows'][key]):.4f}", flush=True)
    report(done)


def report(done: dict) -> None:
    rows = {k: np.array(v) for k, v in done["rows"].items()}
    passive, oracle = rows["passive"].mean(), rows["oracle"].mean()

    def gap(key: str) -> float:
        return (rows[key].mean() - passive) / (oracle - passive)

    lines = [
        f"C 70 km/h, {done['roads']} test roads (seeds 0..{done['roads'] - 1}): reward per "
        f"step (gap closed). Passive {passive:.4f}, oracle {oracle:.4f}.",
        "",
        "| preview reach [m] | preview_lqr | preview_mpc |",
        "|---:|---:|---:|",
    ]
    for reach in REACHES:
        a, b = f"preview_lqr@{reach:g}", f"preview_mpc@{reach:g}"
        lines.append(
            f"| {reach:g} | {rows[a].mean():.4f} ({gap(a):.2f}) | {rows[b].mean():.4f} ({gap(b):.2f}) |"
        )
    lines.append("")
    lines.append("At 0 m: lqr and mpc (no register, the rear wheels' road remembered by mpc).")
    with atomic_path(HERE / "results.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for family, label in (
        ("preview_lqr", "preview_lqr (0 m: lqr)"),
        ("preview_mpc", "preview_mpc (0 m: mpc)"),
    ):
        ax.plot(REACHES, [gap(f"{family}@{r:g}") for r in REACHES], "o-", label=label)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="oracle (whole road)")
    ax.axvline(3.0, color="grey", lw=0.8, ls=":", label="shipped preview (3 m)")
    ax.set_xlabel("preview reach ahead of each wheel [m]")
    ax.set_ylabel("gap closed, passive (0) to oracle (1) [-]")
    ax.set_title(f"The value of preview, C 70 km/h, {done['roads']} roads")
    ax.set_ylim(0, 1.05)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    with atomic_path(FIGURE) as tmp:
        fig.savefig(tmp, dpi=120)


if __name__ == "__main__":
    main()
