"""Robustness: the sensor-based controllers under sensor noise, preview error and payload.

    python experiments/robustness/run.py [--roads 50] [--student mpc-student=models/mpc-student]
        [--oracle-from results/mpc-student]

At C 70 km/h on test roads 0..ROADS-1, ``preview_lqr_kf``, ``preview_mpc_kf`` and each
student drive with (a) sensor noise 0, 0.02 and 0.05 (the env's ``sensor_noise``),
(b) preview height errors of 0, 2 and 5 mm (``preview_noise``), (c) both at 0.02 and 2 mm,
and (d) a 300 kg payload the controllers do not know (their model is the nominal car).
Gap closed is against passive dampers and the oracle of the same car on the same roads:
noise does not touch the oracle (it reads no observation), so the nominal car's oracle is
replayed from ``--oracle-from`` (an evaluation that solved it on these roads); the
payload changes the car, so its oracle would have to be solved again (about 40 minutes
for 50 roads on 2 cores): with ``--payload-oracle`` it is (warm-started from
``preview_mpc``), otherwise the payload row gives each controller's reward and its gain
over passive dampers on the loaded car, without a gap closed. Each row is written to ``results.json`` as it finishes (a rerun
resumes); ``results.md`` holds the table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from agents import load_policy
from roadenv._io import atomic_path
from roadenv.evaluation import Oracle, evaluate
from roadenv.evaluation.oracle import SavedOracle

HERE = Path(__file__).parent
SETTINGS = {
    "nominal": {},
    "sensor noise 0.02": {"sensor_noise": 0.02},
    "sensor noise 0.05": {"sensor_noise": 0.05},
    "preview error 2 mm": {"preview_noise": 0.002},
    "preview error 5 mm": {"preview_noise": 0.005},
    "sensor noise 0.02 + preview error 2 mm": {"sensor_noise": 0.02, "preview_noise": 0.002},
    "payload 300 kg": {"payload_kg": 300.0},
}
LAWS = ("preview_lqr_kf", "preview_mpc_kf")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--roads", type=int, default=50)
    ap.add_argument(
        "--student", action="append", default=None, metavar="NAME=PATH",
        help="a student run (repeatable; default mpc-student=models/mpc-student)",
    )  # fmt: skip
    ap.add_argument("--oracle-from", default="results/mpc-student")
    ap.add_argument("--payload-oracle", action="store_true", help="solve the loaded car's oracle")
    args = ap.parse_args()
    students = dict(
        s.partition("=")[::2] for s in (args.student or ["mpc-student=models/mpc-student"])
    )
    out = HERE / "results.json"
    doc = json.loads(out.read_text()) if out.exists() else {}
    if doc.get("roads") != args.roads or doc.get("students") != students:
        doc = {"roads": args.roads, "students": students, "rows": {}}
    from agents import make_agent
    from roadenv.envs.config import make_config

    names = [*LAWS, *students]
    for label, options in SETTINGS.items():
        if label in doc["rows"]:
            continue
        pool = {name: load_policy(path, name=name) for name, path in students.items()}
        layout = next(iter(pool.values())).env_options or {}
        agents = {law: make_agent(law, make_config(**layout)) for law in LAWS} | pool
        if "payload_kg" not in options:
            agents["oracle"] = SavedOracle(args.oracle_from)
        elif args.payload_oracle:
            agents["oracle"] = Oracle(warm_start="preview_mpc")
        res = evaluate(agents, episodes=args.roads, env_options=options, psd=False)
        cond = res.conditions[0]
        passive = float(np.mean(cond.per_episode["passive"]["mean_reward"]))
        oracle = float(np.mean([o.mean_reward for o in cond.oracle])) if cond.oracle else None
        row = {}
        for name in names:
            r = float(np.mean(cond.per_episode[name]["mean_reward"]))
            gap = None if oracle is None else (r - passive) / (oracle - passive)
            row[name] = {
                "reward": r,
                "gap_closed": gap,
                "vs_passive_pct": 100 * (r - passive) / abs(passive),
            }
        row["passive"] = passive
        row["oracle"] = oracle
        doc["rows"][label] = row
        with atomic_path(out) as tmp:
            tmp.write_text(json.dumps(doc, indent=2) + "\n")
        print(
            label,
            {k: v["reward"] for k, v in row.items() if isinstance(v, dict)},
            flush=True,
        )
    lines = [
        f"C 70 km/h, {args.roads} test roads (seeds 0..{args.roads - 1}); reward per step and, in "
        "brackets, the gap closed (passive 0, the same car's oracle 1; where the loaded "
        "car's oracle was not solved, the change of the reward on passive's, positive is better). Students: "
        + ", ".join(f"{n} = `{p}`" for n, p in students.items())
        + ".",
        "",
        "| condition | " + " | ".join(names) + " |",
        "|---|" + "---:|" * len(names),
    ]
    for label in [k for k in SETTINGS if k in doc["rows"]]:
        row = doc["rows"][label]
        cells = [
            f"{row[n]['reward']:.4f} ("
            + (f"{row[n]['gap_closed']:.2f}" if row[n]["gap_closed"] is not None
               else f"{row[n]['vs_passive_pct']:+.1f} % on passive")
            + ")"
            for n in names
        ]  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    with atomic_path(HERE / "results.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
