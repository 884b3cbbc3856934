"""Loading SB3 runs: model.zip + config.json + optional vecnormalize.pkl; clear errors."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from agents import load_policy
from agents.policy import check_policy_path
from roadenv.envs.config import make_config
from roadenv.envs.observation import observation_names
from roadenv.rundir import RunDirError

pytest.importorskip("stable_baselines3")


def _make_run(root: Path, algo: str = "ppo", normalize: bool = True) -> Path:
    """A tiny untrained run directory as train.py would write it."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from roadenv.envs.sb3 import RoadRideSB3VecEnv

    env_kwargs = {"episode_seconds": 0.5}
    venv = RoadRideSB3VecEnv(2, **env_kwargs)
    run = root / f"{algo}_run"
    run.mkdir()
    if normalize:
        venv = VecNormalize(venv, norm_reward=False, clip_obs=5.0)
        venv.reset()
        for _ in range(20):  # gather observation statistics
            venv.step(np.zeros((2, 4), dtype=np.float32))
        venv.save(str(run / "vecnormalize.pkl"))
    if algo == "ppo":
        model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, seed=0, device="cpu")
    else:
        model = SAC("MlpPolicy", venv, buffer_size=100, learning_starts=0, seed=0, device="cpu")
    model.save(str(run / "model.zip"))
    hyper = {"normalize": {"norm_obs": normalize}}
    doc = {"algo": algo, "env_kwargs": env_kwargs, "hyperparameters": hyper}
    (run / "config.json").write_text(json.dumps(doc))
    return run


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    return _make_run(tmp_path_factory.mktemp("runs"))


def test_load_run_directory_and_zip(ppo_run: Path) -> None:
    import pickle

    pol = load_policy(ppo_run)
    assert pol.name == "ppo_run"
    assert pol.train_env_kwargs == {"episode_seconds": 0.5}
    assert pol.env_options["obs_mode"] == "sensors" and pol.env_options["preview_points"] == 0
    assert pol.observation_names == observation_names(make_config())
    assert pol.vecnormalize is not None
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, 22)).astype(np.float32) * 3.0
    actions, state = pol.predict(obs)
    assert actions.shape == (5, 4) and actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1.0)
    # The same as SB3's own VecNormalize + model.predict.
    with open(ppo_run / "vecnormalize.pkl", "rb") as fh:
        vn = pickle.load(fh)
    want, _ = pol.model.predict(vn.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(actions, np.clip(want, -1, 1), rtol=1e-6)
    # A single observation acts as a batch of one. (Not as row 0 of the batch of 5:
    # torch's matmul may round a 1-row and a 5-row product differently in the last
    # bits, depending on the thread split, which once failed CI by 4e-9.)
    single, _ = pol.predict(obs[0])
    assert single.shape == (4,)
    one, _ = pol.predict(obs[:1])
    np.testing.assert_allclose(single, one[0], rtol=1e-6)
    again = load_policy(ppo_run / "model.zip", name="ppo")
    assert again.name == "ppo"
    np.testing.assert_array_equal(again.predict(obs)[0], actions)


def test_sac_without_vecnormalize(tmp_path: Path) -> None:
    run = _make_run(tmp_path, algo="sac", normalize=False)
    pol = load_policy(run)
    assert pol.vecnormalize is None
    obs = np.zeros((3, 22), dtype=np.float32)
    actions, _ = pol.predict(obs)
    assert actions.shape == (3, 4) and actions.dtype == np.float32


def test_policy_in_the_harness(ppo_run: Path) -> None:
    from roadenv.evaluation import evaluate

    res = evaluate(
        {"ppo": load_policy(ppo_run)},
        episodes=2,
        env_options={"episode_seconds": 0.5},
        progress=False,
    )
    cond = res.conditions[0]
    assert cond.roads_match
    assert cond.per_episode["ppo"]["mean_reward"].shape == (2,)


def test_bad_paths_are_clear_errors(tmp_path: Path, ppo_run: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_policy(tmp_path / "nope")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no model.zip"):
        load_policy(empty)
    # Corrupted zip: not a zip at all.
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "model.zip").write_bytes(b"not a zip file")
    (bad / "config.json").write_text('{"algo": "ppo", "env_kwargs": {}}')
    with pytest.raises(ValueError, match=str(bad / "model.zip").replace("\\", "\\\\")):
        load_policy(bad)
    # A zip that is not an SB3 model.
    (bad / "model.zip").unlink()
    with zipfile.ZipFile(bad / "model.zip", "w") as zf:
        zf.writestr("hello.txt", "hi")
    with pytest.raises(ValueError, match="cannot load"):
        load_policy(bad)
    # No or malformed config.
    (bad / "config.json").unlink()
    with pytest.raises(RunDirError, match="a model zip with no config.json beside it") as info:
        check_policy_path(bad)
    assert str(info.value).endswith(f"or write them to {bad / 'config.json'}")
    (bad / "config.json").write_text('{"algo": "dqn"}')
    with pytest.raises(ValueError, match="'algo' must be one of ppo, sac"):
        check_policy_path(bad)
    (bad / "config.json").write_text("{oops")
    with pytest.raises(ValueError, match="not valid JSON"):
        check_policy_path(bad)
    with pytest.raises(ValueError, match=r"\.zip"):
        load_policy(ppo_run / "config.json")


def test_missing_normalisation_statistics_are_refused(tmp_path: Path) -> None:
    run = _make_run(tmp_path, normalize=True)
    (run / "vecnormalize.pkl").unlink()
    with pytest.raises(RunDirError, match=r"normalised observations.*vecnormalize.pkl is missing"):
        load_policy(run)
    with pytest.raises(RunDirError, match="vecnormalize.pkl is missing"):
        check_policy_path(run)


def test_policy_refuses_another_layout(ppo_run: Path) -> None:
    pol = load_policy(ppo_run)
    with pytest.raises(ValueError, match="trained on an observation of 22 channels"):
        pol.predict(np.zeros((2, 28), dtype=np.float32))
    # sensors + 3 preview points and full are both 28 wide: the names tell them apart.
    with pytest.raises(ValueError, match="trained on a 22-channel observation"):
        pol.bind(make_config(obs_mode="full"))
    assert pol.bind(make_config(episode_seconds=2.0)) is pol
    # The same channels under another control rate mean other things: refused.
    with pytest.raises(
        ValueError, match=r"trained with control_hz=100.0; the env has control_hz=200.0"
    ):
        pol.bind(make_config(control_hz=200.0))
    assert pol.bind(make_config(preview_distance=5.0)) is pol  # it reads no preview
    from roadenv.evaluation import evaluate

    class Relabelled:
        """The policy with a layout option that adds a preview: the harness must refuse it."""

        name = "relabelled"
        env_options = {**pol.env_options, "preview_points": 3}
        observation_names = pol.observation_names

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return pol.predict(obs, state, episode_start, deterministic)

    with pytest.raises(ValueError, match="agent 'relabelled': bound to a 22-channel"):
        evaluate({"relabelled": Relabelled()}, episodes=2, progress=False)


def test_config_with_a_model_of_another_width_is_refused(tmp_path: Path) -> None:
    run = _make_run(tmp_path, normalize=False)
    doc = json.loads((run / "config.json").read_text())
    doc["env_kwargs"]["obs_mode"] = "full"
    (run / "config.json").write_text(json.dumps(doc))
    with pytest.raises(RunDirError, match=r"observes shape \(22,\).*28 channels"):
        load_policy(run)


@pytest.mark.integration
def test_frame_stack_acts_as_sb3s_vec_frame_stack() -> None:
    """A policy trained on VecFrameStack(VecNormalize(env)) acts the same when SB3Policy
    normalises and stacks the raw observations itself, across episode ends."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    from agents.policy import SB3Policy
    from roadenv.envs.sb3 import RoadRideSB3VecEnv

    kw = {"episode_seconds": 0.3}  # 30-step episodes
    venv = VecNormalize(RoadRideSB3VecEnv(2, **kw), norm_reward=False)
    venv.reset()
    for _ in range(20):
        venv.step(np.zeros((2, 4), dtype=np.float32))
    venv.training = False
    stacked = VecFrameStack(venv, n_stack=3)
    model = PPO("MlpPolicy", stacked, n_steps=8, batch_size=8, seed=0, device="cpu")
    policy = SB3Policy(model, kw, vecnormalize=venv, frame_stack=3)
    stacked.seed(5)
    obs = stacked.reset()
    raw = RoadRideSB3VecEnv(2, **kw)
    raw.seed(5)
    o = raw.reset()
    state, start, ends = None, np.ones(2, dtype=bool), 0
    for _ in range(70):
        want, _ = model.predict(obs, deterministic=True)
        got, state = policy.predict(o, state=state, episode_start=start)
        np.testing.assert_allclose(got, np.clip(want, -1, 1), rtol=1e-5, atol=1e-6)
        obs, _, _, _ = stacked.step(want)
        o, _, start, _ = raw.step(got)
        ends += int(start.sum())
    assert ends >= 4  # both envs crossed two episode ends
    with pytest.raises(ValueError, match="frame_stack must be an integer >= 1"):
        SB3Policy(model, kw, frame_stack=0)


def test_stack_frames_rolls_like_a_deque_in_place_or_not() -> None:
    """The compiled roll against the rule written out: per env, the last ``depth``
    observations oldest first, zeros before an episode's first, whether the stack is
    rolled in place (``out`` is the state, the loops' case) or copied; float64 input,
    a list of flags and a strided batch are accepted, wrong flags refused by name."""
    from agents.policy import stack_frames

    rng = np.random.default_rng(3)
    n, d, depth = 3, 5, 3
    history: list[list[np.ndarray]] = [[] for _ in range(n)]
    in_place = copied = None
    for step in range(12):
        obs = rng.standard_normal((n, 2 * d))[:, ::2]  # float64, not contiguous
        start = [step == 0, step % 4 == 2, False]
        for i in range(n):
            history[i] = ([] if start[i] else history[i])[-(depth - 1) :] + [obs[i]]
        want = np.zeros((n, d * depth), dtype=np.float32)
        for i in range(n):
            frames = np.concatenate(history[i]).astype(np.float32)
            want[i, want.shape[1] - frames.size :] = frames
        buf = np.empty((n, d * depth), dtype=np.float32) if in_place is None else in_place
        x, in_place = stack_frames(obs, in_place, start, depth, out=buf)
        assert x is buf and in_place is buf
        y, copied = stack_frames(obs, copied, np.array(start), depth)
        np.testing.assert_array_equal(x, want)
        np.testing.assert_array_equal(y, want)
    one, stack = stack_frames(obs[0], None, None, depth)
    assert one.shape == (d * depth,) and stack.shape == (1, d * depth)
    np.testing.assert_array_equal(one[-d:], obs[0].astype(np.float32))
    with pytest.raises(ValueError, match="frame stack: episode_start must have one flag"):
        stack_frames(obs, copied, [True], depth)
    for depth_ in (0, 1.5, True):
        with pytest.raises(ValueError, match="depth must be an integer >= 1"):
            stack_frames(obs, None, None, depth_)
    for out in (np.zeros((n + 1, d * depth), np.float32), np.zeros((n, d * depth)),
                np.zeros((d * depth, n), np.float32).T):  # fmt: skip
        with pytest.raises(ValueError, match=r"out must be a writable float32 C-contiguous"):
            stack_frames(obs, None, None, depth, out=out)
    with pytest.raises(ValueError, match=r"obs must be one observation \(d,\) or a batch"):
        stack_frames(obs[None], None, None, depth)
