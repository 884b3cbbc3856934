"""Preset files (``train.py --preset-file``): TOML presets, each a variant of a shipped one."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from roadenv.training import PRESETS, ResidualPreset, get_preset
from roadenv.training.cli import build_parser, main, resolve
from roadenv.training.preset_file import PresetFileError, load_preset_file
from roadenv.training.presets import preset_from_dict

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT_FILES = sorted(
    p.relative_to(ROOT).as_posix() for p in ROOT.glob("experiments/*/presets.toml")
)
#: Presets of the experiments whose run directory recorded another name: (dir, name).
RECORDED_AS = {
    "default-v3": ("ppo-default-v3-seeds/seed0", "ppo-default"),
    "default-lin6": ("ppo-default-lin6-seeds/seed0", "ppo-default"),
}


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "presets.toml"
    path.write_text(text)
    return path


def test_a_preset_varies_its_base_and_merges_its_tables(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        """
[v1]
base = "ppo-full"
timesteps = 6_000_000
env = { obs_mode = "sensors", preview_points = 10 }
residual = { law = "preview_lqr_kf", scale = 0.5 }

[v1-wide]
base = "v1"
net_arch = [256, 256]
env = { preview_distance = 3.0 }
residual = { observe = "change" }
normalize = { norm_reward = false }
""",
    )
    presets = load_preset_file(path)
    assert list(presets) == ["v1", "v1-wide"]
    full = get_preset("ppo-full")
    v1 = presets["v1"]
    assert v1 == dataclasses.replace(
        full,
        name="v1",
        timesteps=6_000_000,
        env={"obs_mode": "sensors", "preview_points": 10},
        residual=ResidualPreset("preview_lqr_kf", 0.5),
    )
    wide = presets["v1-wide"]
    assert wide.net_arch == (256, 256) and wide.timesteps == 6_000_000
    assert wide.env == {"obs_mode": "sensors", "preview_points": 10, "preview_distance": 3.0}
    assert wide.residual == ResidualPreset("preview_lqr_kf", 0.5, observe="change")
    assert not wide.normalize.norm_reward and wide.normalize.norm_obs
    assert "v1" not in PRESETS  # the registry is never changed


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('[ppo-default]\nbase = "ppo-full"\n', r"\[ppo-default\]: is a shipped preset"),
        ('[x]\nbase = "ppo-fullx"\n', r"\[x\]: base must name a shipped preset or one above"),
        ('[x]\nbase = "y"\n[y]\nbase = "ppo-full"\n', r"\[x\]: base must name .*got 'y'"),
        ("[x]\ngamma = 0.9\n", r"\[x\]: base must name"),
        ('[x]\nbase = "ppo-full"\ngama = 0.9\n', r"\[x\]: unknown ppo hyperparameter\(s\) gama"),
        ('[x]\nbase = "ppo-full"\ngamma = 1.5\n', r"\[x\]: gamma must be in \(0, 1\]"),
        ('[x]\nbase = "ppo-full"\nname = "y"\n', r"\[x\]: the table's name is the preset's"),
        ('[x]\nbase = "ppo-full"\nresidual = { scale = 0.5 }\n', r"\[x\]: residual: .*'law'"),
        ('[x]\nbase = "ppo-default"\nresidual = { scale = 5.0 }\n', r"residual.scale must be in"),
        ("x = 1\n", r"x\]: a preset is a table of its fields"),
        ("", "defines no preset"),
        ("[x\n", "not valid TOML"),
    ],
)
def test_a_bad_preset_file_is_a_one_line_error(tmp_path: Path, text: str, match: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(PresetFileError, match=match) as info:
        load_preset_file(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_train_py_takes_a_preset_of_the_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = _write(tmp_path, '[quick]\nbase = "ppo-fast"\ngamma = 0.97\n')
    args = build_parser().parse_args(["--preset-file", str(path), "--preset", "quick"])
    config, _, run_dir, resume = resolve(args)
    assert config.preset == dataclasses.replace(get_preset("ppo-fast"), name="quick", gamma=0.97)
    assert run_dir == Path("runs/quick-seed0") and not resume
    # A shipped preset is still there, and a file needs --preset.
    args = build_parser().parse_args(["--preset-file", str(path), "--preset", "sac-fast"])
    assert resolve(args)[0].preset == get_preset("sac-fast")
    for argv, match in (
        (["--preset-file", str(path)], "needs --preset NAME, one of its presets: quick"),
        (["--preset-file", str(path), "--preset", "quik"], "unknown preset 'quik'; valid .*quick"),
        (["--preset-file", str(tmp_path / "none.toml"), "--preset", "x"], "no such preset file"),
        (["--preset", "quick"], "unknown preset 'quick'"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("train.py: error: ") and len(err.strip().splitlines()) == 1
        assert __import__("re").search(match, err), err


@pytest.mark.parametrize("path", EXPERIMENT_FILES)
def test_every_experiment_preset_is_the_recipe_its_run_recorded(path: str) -> None:
    """Each preset of experiments/*/presets.toml that has a run directory in
    results/trials rebuilds the hyperparameters that run recorded: every one, the env
    options as the RoadRide-v0 configuration they make (the first trials' preset left
    the default obs_mode out) and the preset's default budget aside (those runs gave
    theirs with --timesteps, config.json's top-level timesteps)."""
    from roadenv.envs.config import make_config

    checked = 0
    for name, preset in load_preset_file(ROOT / path).items():
        sub, recorded = RECORDED_AS.get(name, (None, name))
        candidates = [sub] if sub else [f"trial-{name}", name]
        runs = [ROOT / "results" / "trials" / c for c in candidates]
        run = next((r for r in runs if (r / "config.json").is_file()), None)
        if run is None:
            continue  # a base of other trials
        doc = json.loads((run / "config.json").read_text())
        assert doc["preset"] == recorded
        saved = preset_from_dict(doc["algo"], doc["hyperparameters"])
        assert make_config(**saved.env) == make_config(**preset.env), name
        if saved.timesteps != preset.timesteps:
            assert doc["timesteps"] == preset.timesteps, name
        same = dataclasses.replace(saved, name=name, timesteps=preset.timesteps, env=preset.env)
        assert same == preset, name
        checked += 1
    assert checked >= 2
