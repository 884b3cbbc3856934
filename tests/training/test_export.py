"""``roadenv export`` (ONNX) and ``roadenv dataset`` (Minari) round trips on a small student."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents.onnx_policy import RUNTIMES, OnnxPolicy
from roadenv.cli.main import main
from roadenv.training.imitation import ImitationPreset, run_imitation

#: These runs label, train or drive many roads: the integration tier.
pytestmark = pytest.mark.integration

SMALL = ImitationPreset(
    name="small",
    teacher_gains={"horizon": 8, "iterations": 1},
    train_env={"road_class": "C", "speed_kmh": 70.0, "episode_seconds": 0.5},
    frame_stack=3,
    net_arch=(16,),
    rounds=1,
    episodes=3,
    batch_episodes=3,
    epochs=5,
    minibatch=64,
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("student")
    run_imitation(SMALL, d, seed=0, n_procs=1, say=lambda s: None)
    return d


def test_onnxruntime_gives_the_policys_actions(run_dir: Path, tmp_path: Path, capsys) -> None:
    import onnxruntime as ort

    from agents import load_policy
    from roadenv.envs.vector import RoadRideVectorEnv

    out = tmp_path / "student.onnx"
    assert main(["export", str(run_dir), "--out", str(out)]) == 0
    policy = load_policy(run_dir)
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    env = RoadRideVectorEnv(2, episode_seconds=0.5, **SMALL.env)
    # The graph alone (the frame stack done here), and agents.OnnxPolicy, which reads
    # the layout and the stack's depth from the graph's metadata and keeps the stack.
    runtime = OnnxPolicy(out).bind(env)
    other = OnnxPolicy(out)
    compiled = OnnxPolicy(out, runtime="compiled").bind(env)
    assert runtime.frame_stack == policy.frame_stack
    assert runtime.observation_names == list(policy.observation_names)
    assert runtime.env_options == policy.env_options
    obs, _ = env.reset(seed=3)
    state, stack, runtime_state, compiled_state = None, None, None, None
    for k in range(50):
        start = np.full(2, k == 0)
        action, state = policy.predict(obs, state, start)
        x, stack = policy.stack(policy.normalize(obs), stack, start)
        (onnx_action,) = session.run(None, {"observation": x})
        np.testing.assert_allclose(onnx_action, action, atol=1e-5)
        # One env alone, on another runtime, from the batch's stack before this step
        # (copied in: a state the runtime did not return).
        before = None if runtime_state is None else runtime_state[:1].copy()
        single, _ = other.predict(obs[0], before, start[:1])
        np.testing.assert_allclose(single, action[0], atol=1e-5)
        # The batch, its stack rolled in place from the state the last call returned.
        runtime_action, runtime_state = runtime.predict(obs, runtime_state, start)
        np.testing.assert_allclose(runtime_action, action, atol=1e-5)
        # The compiled runtime on the same file.
        compiled_action, compiled_state = compiled.predict(obs, compiled_state, start)
        np.testing.assert_allclose(compiled_action, action, atol=1e-5)
        obs, *_ = env.step(action)
    with pytest.raises(ValueError, match="channel"):
        runtime.bind(RoadRideVectorEnv(1))


@pytest.mark.parametrize("run", ["models/ppo-full", "models/mpc-student"])
def test_a_shipped_policy_exports_and_runs_on_both_runtimes(tmp_path: Path, run: str) -> None:
    """``models/ppo-full`` (plain PPO, VecNormalize's statistics, tanh layers: the graph
    holds the normalisation and its clip) and the student (ReLU, three frames, no
    normalisation): both runtimes give the policy's actions over a 2 s episode of three
    roads."""
    from agents import load_policy
    from roadenv.envs.config import make_config
    from roadenv.envs.vector import RoadRideVectorEnv

    out = tmp_path / "policy.onnx"
    assert main(["export", run, "--out", str(out)]) == 0
    policy = load_policy(run)
    runtimes = {r: OnnxPolicy(out, runtime=r) for r in RUNTIMES}
    layers = runtimes["compiled"].layers
    vn = policy.vecnormalize
    assert layers is not None
    assert layers.clip_obs == (vn.clip_obs if vn is not None and vn.norm_obs else np.inf)
    env = RoadRideVectorEnv(3, episode_seconds=2.0, **policy.env_options)
    for runtime in runtimes.values():
        assert runtime.bind(env) is runtime
        # The same channel names over another preview distance: refused.
        with pytest.raises(
            ValueError, match="preview_distance=3.0; the env has preview_distance=5.0"
        ):
            runtime.bind(make_config(**{**policy.env_options, "preview_distance": 5.0}))
    states, state = dict.fromkeys(runtimes), None
    obs, _ = env.reset(seed=11)
    for k in range(env.config.n_steps):
        start = np.full(3, k == 0)
        action, state = policy.predict(obs, state, start)
        for r, runtime in runtimes.items():
            got, states[r] = runtime.predict(obs, states[r], start)
            np.testing.assert_allclose(got, action, atol=1e-5)
        obs, *_ = env.step(action)
    # roadenv compile's policy group compiles the very signatures predict uses: one each.
    # (_layer is compiled inside _forward: it holds no signature of its own.)
    from agents.onnx_policy import _forward
    from agents.policy import _push_frame
    from roadenv.cli.compile import GROUPS

    next(g for g in GROUPS if g.name == "policy").run()
    assert [len(k.signatures) for k in (_push_frame, _forward)] == [1, 1]


@pytest.mark.parametrize("runtime", ["onnxruntime", "compiled"])
def test_a_graph_without_the_layout_is_refused(tmp_path: Path, runtime: str) -> None:
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph(
        [helper.make_node("Identity", ["observation"], ["action"])],
        "bare",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, [1, 4])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, [1, 4])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnx.save(model, str(tmp_path / "bare.onnx"))
    with pytest.raises(ValueError, match="roadenv export"):
        OnnxPolicy(tmp_path / "bare.onnx", runtime=runtime)


def test_export_refuses_a_residual_policy_and_a_bad_name(tmp_path: Path, capsys) -> None:
    assert main(["export", "models/ppo", "--out", str(tmp_path / "p.onnx")]) == 2
    assert "residual" in capsys.readouterr().err
    assert main(["export", "models/ppo", "--out", str(tmp_path / "p.txt")]) == 2
    assert ".onnx" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_minari_dataset_written_loaded_and_replayed_pays_its_rewards(
    run_dir: Path, tmp_path: Path, monkeypatch
) -> None:
    import gymnasium as gym

    import roadenv  # noqa: F401

    assert (
        main(["dataset", str(run_dir), "--out", str(tmp_path), "--dataset-id", "roadenv/t-v0"]) == 0
    )
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    import minari

    data = minari.load_dataset("roadenv/t-v0")
    assert data.total_episodes == 3
    env = gym.make("RoadRide-v0", **SMALL.student_env())
    for ep in data.iterate_episodes():
        obs, _ = env.reset(seed=int(ep.infos["road_seed"][0]))
        np.testing.assert_array_equal(obs, ep.observations[0])
        rewards = [env.step(a)[1] for a in ep.actions]
        np.testing.assert_array_equal(rewards, ep.rewards)
        assert ep.truncations[-1] and not ep.terminations.any()
        np.testing.assert_array_equal(ep.actions, ep.infos["teacher_action"][:-1])  # round 0
