"""Sweep specs: what a spec means, and one-line errors (exit code 2) before Ray starts."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from roadenv.sweep import SpecError, load_spec, parse_spec
from roadenv.sweep.spec import Axis, point_digest
from tests.sweep.conftest import TINY_TRAIN, write_spec

ROOT = Path(__file__).resolve().parents[2]


def _doc(**top: object) -> dict:
    doc: dict = {
        "seeds": [0, 1],
        "train": {"preset": "ppo-fast", "timesteps": 4096, "eval_episodes": 2},
    }
    doc.update(top)
    return doc


def test_grid_trials_are_every_combination_with_every_seed() -> None:
    spec = parse_spec(
        _doc(grid={"env.reward.tyre": [0.3, 0.6], "learning_rate": [1e-4, 3e-4, 1e-3]})
    )
    trials = spec.trials()
    assert len(trials) == 2 * 3 * 2
    assert [t.name for t in trials[:4]] == ["c000-s0", "c000-s1", "c001-s0", "c001-s1"]
    assert trials[0].point == {"env.reward.tyre": 0.3, "learning_rate": 1e-4}
    assert trials[-1].point == {"env.reward.tyre": 0.6, "learning_rate": 1e-3}
    assert {t.seed for t in trials} == {0, 1}
    assert spec.swept_keys == ["env.reward.tyre", "learning_rate"]


def test_build_applies_swept_and_fixed_options() -> None:
    spec = parse_spec(
        _doc(
            train={
                "preset": "ppo-fast",
                "timesteps": 4096,
                "n_envs": 4,
                "gamma": 0.97,
                "eval_freq": 1024,
                "eval_episodes": 3,
                "env": {"obs_mode": "full", "reward": {"roll": 0.2}, "speed_kmh": 50},
            },
            grid={"env.reward.tyre": [0.6], "net_arch": [[32, 32]], "env.road_class": [["B", "C"]]},
        )
    )
    cfg, opts = spec.build(spec.points()[0], seed=1)
    assert cfg.algo == "ppo" and cfg.seed == 1 and cfg.timesteps == 4096 and cfg.n_envs == 4
    assert cfg.preset.name == "ppo-fast" and cfg.preset.gamma == 0.97
    assert cfg.preset.net_arch == (32, 32)
    rc = cfg.ride_config
    assert rc.reward.tyre == 0.6 and rc.reward.roll == 0.2 and rc.obs_mode == "full"
    assert rc.speed_kmh == 50.0 and rc.road_class == ("B", "C")
    assert opts.eval_freq == 1024 and opts.eval_episodes == 3 and not opts.progress_bar


def test_the_presets_residual_is_set_in_its_table_and_swept_by_its_fields() -> None:
    from roadenv.training.presets import ResidualPreset, get_preset

    spec = parse_spec(
        _doc(
            train={"preset": "ppo-default", "eval_episodes": 2, "residual": {"observe": "command"}},
            grid={"residual.scale": [0.25, 1.0]},
        )
    )
    default = get_preset("ppo-default").residual
    assert default is not None
    built = [spec.build(p, seed=0)[0].preset.residual for p in spec.points()]
    assert built == [
        ResidualPreset(default.law, scale, observe="command", baseline=default.baseline)
        for scale in (0.25, 1.0)
    ]
    # A preset without a law gets one from the table.
    spec = parse_spec(_doc(train={"preset": "ppo-fast", "residual": {"law": "skyhook"}}))
    cfg, _ = spec.build({}, seed=0)
    assert cfg.preset.residual == ResidualPreset("skyhook")


def test_random_search_is_seeded_and_inside_the_bounds() -> None:
    doc = _doc(
        search="random",
        samples=20,
        search_seed=4,
        space={
            "learning_rate": {"low": 1e-4, "high": 1e-3, "log": True},
            "n_epochs": {"low": 2, "high": 5},
            "env.reward.tyre": {"values": [0.3, 0.6]},
        },
    )
    a, b = parse_spec(doc).points(), parse_spec(doc).points()
    assert a == b and len(a) == 20
    assert all(1e-4 <= p["learning_rate"] <= 1e-3 for p in a)
    assert {p["n_epochs"] for p in a} <= {2, 3, 4, 5} and all(
        isinstance(p["n_epochs"], int) for p in a
    )
    assert {p["env.reward.tyre"] for p in a} == {0.3, 0.6}
    # Log-uniform: the median of log(lr) is near the middle of [log 1e-4, log 1e-3].
    logs = sorted(math.log10(p["learning_rate"]) for p in a)
    assert -3.8 < logs[10] < -3.2
    c = parse_spec({**doc, "search_seed": 5}).points()
    assert c != a


def test_axis_sampling_log_uniform_distribution() -> None:
    import numpy as np

    ax = Axis("learning_rate", low=1e-4, high=1e-2, log=True)
    rng = np.random.default_rng(0)
    x = np.log10([ax.sample(rng) for _ in range(4000)])
    # log10 uniform on [-4, -2]: mean -3, sd 2 / sqrt(12) = 0.577 (4000 draws: SE 0.009).
    assert x.mean() == pytest.approx(-3.0, abs=0.04) and x.std() == pytest.approx(0.577, abs=0.02)


def test_optuna_trials_are_named_by_configuration_and_seed() -> None:
    spec = parse_spec(
        _doc(
            search="optuna",
            samples=3,
            train={"preset": "ppo-fast", "timesteps": 4096, "eval_freq": 2048, "eval_episodes": 2},
            space={"learning_rate": {"low": 1e-4, "high": 1e-3, "log": True}},
        )
    )
    t = spec.optuna_trial({"learning_rate": 2e-4}, 1)
    assert t.seed == 1 and t.name == f"o{point_digest({'learning_rate': 2e-4})}-s1"
    assert spec.tune_metric == "val_reward" and spec.metric_mode == "max"


def test_seeds_only_sweep_has_one_configuration() -> None:
    spec = parse_spec({"seeds": [0, 1, 2, 3, 4], "train": {"preset": "ppo-fast"}})
    assert [t.name for t in spec.trials()] == [f"c000-s{s}" for s in range(5)]
    assert spec.max_timesteps() == 200_000


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"seed": [0]}, "unknown key 'seed'"),
        ({"seeds": []}, "seeds must be a non-empty list"),
        ({"seeds": [0, 0]}, "seeds must be distinct"),
        ({"seeds": [-1]}, r"seeds must be an integer in \[0, 1000000\)"),
        ({"search": "bayes"}, "search must be one of grid, random, optuna"),
        ({"scheduler": "pbt"}, "scheduler must be one of fifo, asha"),
        ({"metric": "return"}, "metric must be one of reward, comfort, tyre"),
        ({"samples": 3}, "samples applies to search = 'random' or 'optuna'"),
        ({"grid": {}}, r"\[grid\] is empty"),
        (
            {"grid": {"env.reward.tyre": []}},
            "'env.reward.tyre' is empty: the grid has no configuration",
        ),
        ({"grid": {"env.reward.tyre": 0.3}}, "must be a list of values"),
        (
            {"grid": {"env.reward.tyer": [0.3]}},
            "unknown key 'env.reward.tyer'; valid env.reward fields",
        ),
        ({"grid": {"env.speed": [50]}}, "unknown key 'env.speed'; valid env keys"),
        ({"grid": {"learning_rte": [1e-3]}}, "unknown key 'learning_rte'"),
        ({"grid": {"eval_episodes": [2, 4]}}, "cannot be swept"),
        ({"grid": {"action_repeat": [1, 4]}}, "'action_repeat' cannot be swept"),
        ({"grid": {"env.reward.tyre": [0.3, 0.3]}}, "lists a value twice"),
        ({"grid": {"gamma": [0.9, 1.5]}}, r"gamma=1.5: gamma must be in \(0, 1\]"),
        ({"grid": {"env.speed_kmh": [70, -10]}}, "env.speed_kmh=-10.0: .*speed"),
        ({"grid": {"buffer_size": [1000]}}, "buffer_size is not a ppo hyperparameter"),
        ({"grid": {"n_steps": [1.5]}}, "expected an integer"),
        (
            {"train": {"eval_episodes": 2}, "grid": {"preset": ["ppo-fast", "sac-fastest"]}},
            "preset='sac-fastest': unknown preset 'sac-fastest'",
        ),
        (
            {"space": {"learning_rate": {"low": 1e-4, "high": 1e-3}}},
            r"\[space\] is sampled by search",
        ),
        ({"search": "random"}, r"needs a \[space\]"),
        ({"asha": {"grace_period": 10}}, r"\[asha\] is given but scheduler = 'fifo'"),
        ({"scheduler": "asha"}, "eval_freq must be > 0 with scheduler = 'asha'"),
        (
            {"train": {"preset": "ppo-fast", "eval_episodes": 2, "seed": 3}},
            "top-level 'seeds' list",
        ),
        (
            {"train": {"preset": "ppo-fast", "eval_episodes": 0}},
            r"train.eval_episodes must be an integer >= 1",
        ),
        ({"train": {"preset": "ppo-fast", "eval_seed": 990}}, "overlap the tuning seeds"),
        ({"train": {"preset": "ppo-fast", "baselines": ["skyhok"]}}, "train.baselines"),
        (
            {"train": {"preset": "ppo-fast", "timesteps": 0}},
            "train.timesteps must be an integer >= 1",
        ),
        (
            {"train": {"preset": "ppo-fast", "env": {"obs_mod": "full"}}},
            r"\[train.env\]: unknown key 'obs_mod'",
        ),
        ({"train": {"preset": "ppo-fast", "env": {"damper_lag": -1.0}}}, "damper_lag"),
        ({"train": {"preset": "ppo-fast", "lr": 1e-3}}, "unknown key 'train.lr'"),
        (
            {
                "train": {"preset": "ppo-fast", "env": {"reward": {"tyre": 0.3}}},
                "grid": {"env.reward.tyre": [0.6]},
            },
            r"both set in \[train.env\] and swept",
        ),
        ({"grid": {"residual.scale": [0.5]}}, "'ppo-fast' has no residual law: set residual.law"),
        (
            {"grid": {"residual.scal": [0.5]}},
            "unknown key 'residual.scal'; valid keys: .*residual.scale",
        ),
        (
            {"train": {"preset": "ppo-default", "eval_episodes": 2, "residual": {"lag": 1}}},
            r"\[train.residual\]: unknown key 'lag'",
        ),
        (
            {
                "train": {"preset": "ppo-default", "residual": {"scale": 0.5}},
                "grid": {"residual.scale": [1.0]},
            },
            r"both set in \[train.residual\] and swept",
        ),
        (
            {"grid": {"residual.scale": [0.5, 3.0]}, "train": {"preset": "ppo-default"}},
            r"residual.scale must be in \(0, 2\]",
        ),
    ],
)
def test_bad_spec(change: dict, match: str) -> None:
    doc = {"seeds": [0], "train": {"preset": "ppo-fast", "eval_episodes": 2}}
    doc.update(change)
    with pytest.raises(SpecError, match=match) as info:
        parse_spec(doc, source="bad.toml")
    msg = str(info.value)
    assert msg.startswith("bad.toml") and "\n" not in msg


@pytest.mark.parametrize(
    ("top", "match"),
    [
        (
            {
                "search": "optuna",
                "grid": {"gamma": [0.9]},
                "space": {"learning_rate": {"low": 1e-4, "high": 1e-3}},
            },
            "optuna proposes every value",
        ),
        (
            {"search": "random", "space": {"learning_rate": {"low": 1e-3, "high": 1e-4}}},
            "low < high",
        ),
        (
            {
                "search": "random",
                "space": {"learning_rate": {"low": 0.0, "high": 1e-3, "log": True}},
            },
            "needs low > 0",
        ),
        (
            {"search": "random", "space": {"learning_rate": {"low": 1e-4}}},
            "needs both low and high",
        ),
        (
            {
                "search": "random",
                "space": {"learning_rate": {"low": 1e-4, "high": 1e-3, "step": 2}},
            },
            "unknown key 'step'",
        ),
        (
            {"search": "random", "space": {"n_steps": {"low": 64.5, "high": 128}}},
            "integer low and high",
        ),
        ({"search": "random", "space": {"activation": {"low": 0, "high": 1}}}, "is not a number"),
        ({"search": "random", "space": {"gamma": {"low": 0.5, "high": 1.2}}}, "gamma must be in"),
        (
            {"search": "optuna", "space": {"net_arch": {"values": [[64], [128]]}}},
            "optuna takes single values",
        ),
    ],
)
def test_bad_space(top: dict, match: str) -> None:
    doc = {"seeds": [0], "train": {"preset": "ppo-fast", "eval_episodes": 2, "eval_freq": 1000}}
    doc.update(top)
    with pytest.raises(SpecError, match=match):
        parse_spec(doc, source="bad.toml")


def test_bad_toml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("seeds = [0\n")
    with pytest.raises(SpecError, match="not valid TOML"):
        load_spec(bad)
    with pytest.raises(SpecError, match="no such spec file"):
        load_spec(tmp_path / "missing.toml")


def test_tiny_spec_of_the_tests_is_valid(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path / "s.toml", "seeds = [0, 1]"))
    cfg, opts = spec.build({}, 0)
    assert cfg.timesteps == 2048 and opts.eval_episodes == 2 and "episode_seconds" in TINY_TRAIN


def test_the_spec_in_docs_sweep_md_is_valid(tmp_path: Path) -> None:
    import re

    text = (ROOT / "docs" / "sweep.md").read_text()
    block = re.search(r"```toml\n(.*?)```", text, re.S)
    assert block is not None
    (tmp_path / "doc.toml").write_text(block.group(1))
    spec = load_spec(tmp_path / "doc.toml")
    assert len(spec.points()) == 4 * 2 and spec.scheduler == "asha" and spec.metric == "comfort"


def test_the_example_spec_of_the_docs_is_valid() -> None:
    spec = load_spec(ROOT / "docs" / "sweeps" / "tyre_weight.toml")
    assert [t.name for t in spec.trials()][:2] == ["c000-s0", "c000-s1"] and len(spec.trials()) == 6
    cfg, _ = spec.build(spec.points()[1], 0)
    assert cfg.ride_config.reward.tyre == 0.55 and cfg.ride_config.preview_rear


def test_importing_the_package_does_not_import_ray() -> None:
    code = "import sys, roadenv.sweep, roadenv.cli.main; print('ray' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize(
    "path",
    sorted((Path(__file__).resolve().parents[2] / "docs" / "sweeps").glob("*.toml")),
    ids=str,
)
def test_the_shipped_sweeps_build_their_training_envs(path: Path) -> None:
    # Every trial of a sweep in docs/sweeps builds the env it would train on (a
    # preset's residual law must fit the sweep's observation).
    import tomllib

    from roadenv.training.run import _base_env

    spec = parse_spec(tomllib.loads(path.read_text()), str(path))
    for trial in spec.trials():
        config, _ = spec.build(trial.point, trial.seed)
        _base_env(config).close()


def test_a_spec_names_the_presets_of_its_preset_file(tmp_path: Path) -> None:
    """[train] preset_file, relative to the spec: its presets can be named and swept, and
    a Ray worker rebuilds them from the spec's JSON without the file."""
    from roadenv.sweep.spec import spec_from_json
    from roadenv.training import get_preset

    (tmp_path / "presets").mkdir()
    (tmp_path / "presets" / "p.toml").write_text('[quick]\nbase = "ppo-fast"\ngamma = 0.97\n')
    doc = _doc(grid={"preset": ["quick", "ppo-fast"]})
    doc["train"] = {"preset_file": "presets/p.toml", "timesteps": 4096, "eval_episodes": 2}
    spec = parse_spec(doc, str(tmp_path / "sweep.toml"))
    built = [spec.build(p, seed=0)[0].preset for p in spec.points()]
    assert built[0].name == "quick" and built[0].gamma == 0.97
    assert built[1] == get_preset("ppo-fast")
    (tmp_path / "presets" / "p.toml").unlink()
    again = spec_from_json(spec.to_json())
    assert again.build(spec.points()[0], seed=0)[0].preset == built[0]
    with pytest.raises(SpecError, match=r"train.preset_file: .*no such preset file"):
        parse_spec(doc, str(tmp_path / "sweep.toml"))
