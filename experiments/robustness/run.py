"""Robustness: the sensor-based controllers under sensor noise, preview error and payload.

    python experiments/robustness/run.py [--roads 20] [--student models/mpc-student]

At C 70 km/h on test roads 0..ROADS-1, ``preview_lqr_kf``, ``preview_mpc_kf`` and the
student drive with (a) sensor noise 0, 0.02 and 0.05 (the env's ``sensor_noise``),
(b) preview height errors of 0, 2 and 5 mm (``preview_noise``), (c) both at 0.02 and 2 mm,
and (d) a 300 kg payload the controllers do not know (their model is the nominal car).
Gap closed is against passive dampers and the oracle of the same car on the same roads
(the oracle knows the road and the car: noise does not touch it, the payload does).
Each row is written to ``results.json`` as it finishes (a rerun resumes);
``results.md`` holds the table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from agents import load_policy
from roadenv._io import atomic_path
from roadenv.evaluation import Oracle, evaluate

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--roads", type=int, default=20)
    ap.add_argument("--student", default="models/mpc-student")
    args = ap.parse_args()
    out = HERE / "results.json"
    doc = json.loads(out.read_text()) if out.exists() else {}
    if doc.get("roads") != args.roads or doc.get("student") != args.student:
        doc = {"roads": args.roads, "student": args.student, "rows": {}}
    from agents import make_agent
    from roadenv.envs.config import make_config

    oracle_rewards: dict[str, list[float]] = doc.setdefault("oracle", {})
    for label, options in SETTINGS.items():
        if label in doc["rows"]:
            continue
        car = "payload" if "payload_kg" in options else "nominal"
        student = load_policy(args.student, name="student")
        layout = student.env_options or {}
        agents = {
            "preview_lqr_kf": make_agent("preview_lqr_kf", make_config(**layout)),
            "preview_mpc_kf": make_agent("preview_mpc_kf", make_config(**layout)),
            "student": student,
        }
        if car not in oracle_rewards:
            agents["oracle"] = Oracle(warm_start="preview_mpc")
        res = evaluate(agents, episodes=args.roads, env_options=options, psd=False)
        cond = res.conditions[0]
        if car not in oracle_rewards:
            oracle_rewards[car] = [float(o.mean_reward) for o in cond.oracle]
        passive = float(np.mean(cond.per_episode["passive"]["mean_reward"]))
        oracle = float(np.mean(oracle_rewards[car]))
        row = {}
        for name in ("preview_lqr_kf", "preview_mpc_kf", "student"):
            r = float(np.mean(cond.per_episode[name]["mean_reward"]))
            row[name] = {"reward": r, "gap_closed": (r - passive) / (oracle - passive)}
        row["passive"] = passive
        row["oracle"] = oracle
        doc["rows"][label] = row
        with atomic_path(out) as tmp:
            tmp.write_text(json.dumps(doc, indent=2) + "\n")
        print(
            label,
            {k: round(v["gap_closed"], 3) for k, v in row.items() if isinstance(v, dict)},
            flush=True,
        )
    lines = [
        f"C 70 km/h, {args.roads} test roads (seeds 0..{args.roads - 1}); reward per step and, in "
        "brackets, the gap closed (passive 0, the same car's oracle 1). Student: "
        f"`{args.student}`.",
        "",
        "| condition | preview_lqr_kf | preview_mpc_kf | student |",
        "|---|---:|---:|---:|",
    ]
    for label in SETTINGS:
        row = doc["rows"][label]
        cells = [f"{row[n]['reward']:.4f} ({row[n]['gap_closed']:.2f})"
                 for n in ("preview_lqr_kf", "preview_mpc_kf", "student")]  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    with atomic_path(HERE / "results.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
