"""``roadenv evaluate --model NAME=DIR/*``: training runs of one recipe as one agent.

Tiny untrained SB3 runs (one per seed, as ``train.py --seeds`` lays them out) stand in
for trained ones: what is tested is which runs form the group, in which order, how it
is named, that each run scores what it scores alone, and the one-line errors.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from roadenv.cli.main import main

pytest.importorskip("stable_baselines3")

REPO = Path(__file__).resolve().parents[2]
SEEDS = (0, 1, 2, 10)  # the shell sorts seed10 before seed2; the group does not
FAST = ["--episodes", "3", "--episode-seconds", "0.5", "--no-progress"]


def _make_run(run: Path, seed: int) -> None:
    from stable_baselines3 import PPO

    from roadenv.envs.sb3 import RoadRideSB3VecEnv

    env_kwargs = {"episode_seconds": 0.5}
    venv = RoadRideSB3VecEnv(1, **env_kwargs)
    # Default (not orthogonal) initialisation: the seeds' untrained policies act apart.
    policy_kwargs = {"ortho_init": False, "net_arch": [8]}
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, seed=seed, device="cpu",
                policy_kwargs=policy_kwargs)  # fmt: skip
    run.mkdir(parents=True)
    model.save(str(run / "model.zip"))
    (run / "config.json").write_text(json.dumps({"algo": "ppo", "env_kwargs": env_kwargs}))


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """``ppo-seeds/seed{0,1,2,10}`` and a ``seeds.md`` beside them."""
    parent = tmp_path_factory.mktemp("models") / "ppo-seeds"
    for s in SEEDS:
        _make_run(parent / f"seed{s}", s)
    (parent / "seeds.md").write_text("# seeds\n")
    return parent


def _evaluate(tmp_path: Path, name: str, model_args: list[str], *extra: str) -> dict:
    out = tmp_path / name
    assert main(["evaluate", *model_args, *FAST, "--no-plots", *extra, "--out", str(out)]) == 0
    return json.loads((out / "results.json").read_text())


def _shell_glob(parent: Path) -> list[str]:
    """What ``DIR/*`` expands to in a shell: every entry, sorted as text."""
    return sorted(str(p) for p in parent.iterdir())


@pytest.fixture(scope="module")
def group_doc(runs: Path, tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("eval")
    return _evaluate(tmp, "dir", ["--model", str(runs)])


@pytest.mark.integration
def test_seed_group_in_results_json(group_doc: dict) -> None:
    agents = group_doc["conditions"][0]["agents"]
    assert list(agents) == ["passive", "ppo-seeds"]
    g = agents["ppo-seeds"]
    assert g["seeds"] == 4
    assert list(g["per_seed"]) == ["seed0", "seed1", "seed2", "seed10"]
    for m, iqm in g["iqm"].items():
        lo, hi = g["ci95_seeds"][m]
        assert lo <= iqm <= hi, m
        per = sorted(g["per_seed"][r][m] for r in g["per_seed"])
        assert iqm == pytest.approx((per[1] + per[2]) / 2.0, rel=1e-12, abs=1e-15)  # middle 2 of 4
        assert g[m]["mean"] == pytest.approx(sum(per) / 4.0, rel=1e-12, abs=1e-15)
    rewards = {g["per_seed"][r]["mean_reward"] for r in g["per_seed"]}
    assert len(rewards) == 4, "the seeds' policies must act differently for this test to mean much"
    info = group_doc["agents"]["ppo-seeds"]
    assert info["class"] == "SeedGroup"
    assert [Path(r["path"]).name for r in info["runs"].values()] == [
        "seed0",
        "seed1",
        "seed2",
        "seed10",
    ]


@pytest.mark.integration
def test_glob_quoted_glob_and_directory_agree(runs: Path, group_doc: dict, tmp_path: Path) -> None:
    shell = _evaluate(tmp_path, "shell", ["--model", *_shell_glob(runs)])  # seeds.md skipped
    quoted = _evaluate(tmp_path, "quoted", ["--model", str(runs / "*")])
    assert shell == group_doc
    assert quoted == group_doc


@pytest.mark.integration
def test_each_run_scores_what_it_scores_alone(runs: Path, group_doc: dict, tmp_path: Path) -> None:
    alone = _evaluate(
        tmp_path, "alone", [a for s in SEEDS for a in ("--model", f"s{s}={runs / f'seed{s}'}")]
    )["conditions"][0]["agents"]
    g = group_doc["conditions"][0]["agents"]["ppo-seeds"]
    for s in SEEDS:
        assert "seeds" not in alone[f"s{s}"]
        for m, v in g["per_seed"][f"seed{s}"].items():
            assert v == alone[f"s{s}"][m]["mean"], (s, m)  # bit for bit


@pytest.mark.integration
def test_one_run_stays_a_plain_agent(runs: Path, tmp_path: Path) -> None:
    plain = _evaluate(tmp_path, "plain", ["--model", str(runs / "seed2")])
    named = _evaluate(tmp_path, "named", ["--model", f"ppo={runs / 'seed2'}"])
    glob_one = _evaluate(tmp_path, "glob1", ["--model", str(runs / "seed2*")])
    a = plain["conditions"][0]["agents"]["seed2"]
    assert set(a) == set(plain["metrics"]) | {"gap_closed"}
    assert named["conditions"][0]["agents"]["ppo"] == a
    assert glob_one["conditions"][0]["agents"]["ppo-seeds"] == a  # named after its directory
    assert plain["agents"]["seed2"]["class"] == "SB3Policy"
    literal = tmp_path / "run[2]"  # glob characters in a name that exists: a path, not a pattern
    shutil.copytree(runs / "seed2", literal)
    doc = _evaluate(tmp_path, "literal", ["--model", str(literal)])
    assert doc["conditions"][0]["agents"]["run[2]"] == a


@pytest.mark.integration
def test_markdown_and_figures(runs: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "md"
    assert (
        main(
            ["evaluate", "--agents", "skyhook", "--model", f"ppo={runs}", *FAST, "--out", str(out)]
        )
        == 0
    )
    md = (out / "results.md").read_text()
    assert "| ppo (4 seeds) |" in md and "| seed10 |" in md and "| IQM [95 % CI] |" in md
    assert "| ppo (4 seeds) |" in capsys.readouterr().out
    assert {"reward_per_step.png", "metrics_vs_passive.png"} <= {p.name for p in out.iterdir()}
    header = (out / "episodes.csv").read_text().splitlines()[0].split(",")
    assert header[-1] == "run"


@pytest.mark.integration
def test_the_shell_expands_the_glob(runs: Path, group_doc: dict, tmp_path: Path) -> None:
    out = tmp_path / "sh"
    cmd = (f"{sys.executable} -m roadenv.cli.main evaluate --model {runs}/* {' '.join(FAST)} "
           f"--no-plots --out {out}")  # fmt: skip
    proc = subprocess.run(
        ["bash", "-c", cmd], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "results.json").read_text()) == group_doc


def _err_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def broken(runs: Path, tmp_path_factory) -> Path:
    """``seed0`` (a run) and ``seed1`` (a run directory without its model)."""
    parent = tmp_path_factory.mktemp("broken") / "ppo-seeds"
    shutil.copytree(runs / "seed0", parent / "seed0")
    (parent / "seed1").mkdir()
    (parent / "seed1" / "config.json").write_text('{"algo": "ppo", "env_kwargs": {}}')
    return parent


@pytest.mark.parametrize(
    "case, message",
    [
        ("nothing", "the pattern '{runs}/nothing*' matches no run directory or model zip"),
        ("only_md", "the pattern '{runs}/*.md' matches no run"),
        ("twice", "the run '{runs}/seed0' is given twice"),
        ("nested", "'{runs}' is a directory of seed runs; give it as a --model of its own"),
        ("apart", "the runs lie in different directories; name the agent"),
        ("broken", "no model.zip in the run directory '{broken}/seed1'"),
        ("broken_dir", "no model.zip in the run directory '{broken}/seed1'"),
        ("clash", "agent name 'skyhook' is given twice"),
        ("empty", "give a path after NAME="),
        ("warm", "--oracle-warm-start 'ppo' is a seed group of 4 runs"),
    ],
)
def test_errors_are_one_line_and_write_nothing(
    runs: Path, broken: Path, tmp_path: Path, capsys, case: str, message: str
) -> None:
    r = str(runs)
    argv = {
        "nothing": ["--model", f"{r}/nothing*"],
        "only_md": ["--model", f"ppo={r}/*.md"],
        "twice": ["--model", f"{r}/seed0", f"{r}/seed0"],
        "nested": ["--model", r, f"{r}/seed0"],
        "apart": ["--model", f"{r}/seed0", f"{broken}/seed0"],
        "broken": ["--model", f"{broken}/*"],
        "broken_dir": ["--model", str(broken)],
        "clash": ["--agents", "skyhook", "--model", f"skyhook={r}"],
        "empty": ["--model", "ppo="],
        "warm": ["--agents", "oracle", "--oracle-warm-start", "ppo", "--model", f"ppo={r}"],
    }[case]
    out = tmp_path / "out"
    assert main(["evaluate", *argv, *FAST, "--out", str(out)]) == 2
    err = _err_line(capsys)
    assert err.startswith("roadenv evaluate: error:")
    assert message.format(runs=runs, broken=broken) in err
    assert not out.exists()
