"""agents.OnnxPolicy's two runtimes on graphs built here: the compiled one reads the
chain ``roadenv export`` writes and gives onnxruntime's actions; anything else is
refused by name."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from onnx import TensorProto, helper, numpy_helper  # noqa: E402

from agents.onnx_policy import (  # noqa: E402
    META_ENV_OPTIONS,
    META_FRAME_STACK,
    META_OBSERVATION_NAMES,
    OnnxPolicy,
)

CHANNELS, STACK = 3, 2
WIDTH = CHANNELS * STACK


def _save(path: Path, nodes: list, initializers: list, last: str) -> Path:
    graph = helper.make_graph(
        nodes,
        "actor",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["batch", WIDTH])],
        [helper.make_tensor_value_info(last, TensorProto.FLOAT, ["batch", 4])],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for key, value in (
        (META_OBSERVATION_NAMES, json.dumps([f"c{i}" for i in range(CHANNELS)])),
        (META_ENV_OPTIONS, json.dumps({})),
        (META_FRAME_STACK, str(STACK)),
    ):
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(path))
    return path


def _tensor(name: str, value: np.ndarray) -> object:
    return numpy_helper.from_array(np.asarray(value, dtype=np.float32), name)


def _constant(name: str, value: float) -> object:
    return helper.make_node("Constant", [], [name], value=_tensor(name + "_v", np.array(value)))


def _network(rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        "mean": rng.standard_normal(WIDTH),
        "scale": rng.uniform(0.5, 2.0, WIDTH),
        "W0": rng.standard_normal((8, WIDTH)),  # (out, in): the Gemm with transB=1
        "b0": rng.standard_normal(8),
        "W1": rng.standard_normal((8, 4)),  # (in, out): the Gemm with transB=0
        "b1": rng.standard_normal(4),
    }


def _export_like(path: Path, p: dict[str, np.ndarray], last_op: str = "Clip") -> Path:
    """Sub, Mul, Clip(+-5), Gemm(transB=1), Tanh, Gemm(transB=0), then ``last_op``."""
    nodes = [
        helper.make_node("Sub", ["observation", "mean"], ["centred"]),
        helper.make_node("Mul", ["centred", "scale"], ["scaled"]),
        _constant("lo", -5.0),
        _constant("hi", 5.0),
        helper.make_node("Clip", ["scaled", "lo", "hi"], ["clipped"]),
        helper.make_node("Gemm", ["clipped", "W0", "b0"], ["g0"], transB=1),
        helper.make_node("Tanh", ["g0"], ["h0"]),
        helper.make_node("Gemm", ["h0", "W1", "b1"], ["g1"]),
        _constant("one_lo", -1.0),
        _constant("one_hi", 1.0),
    ]
    if last_op == "Clip":
        nodes.append(helper.make_node("Clip", ["g1", "one_lo", "one_hi"], ["action"]))
    else:
        nodes.append(helper.make_node(last_op, ["g1"], ["action"]))
    return _save(path, nodes, [_tensor(k, v) for k, v in p.items()], "action")


def _reference(p: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    z = np.clip((x - p["mean"]) * p["scale"], -5, 5)
    h = np.tanh(z @ p["W0"].T + p["b0"])
    return np.clip(h @ p["W1"] + p["b1"], -1, 1)


def test_the_compiled_runtime_gives_onnxruntimes_actions(tmp_path: Path) -> None:
    """Over 40 steps of a batch of 3, with restarts, the frame stack rolled in place:
    both runtimes against the network in float64 numpy, and against each other."""
    rng = np.random.default_rng(0)
    p = _network(rng)
    path = _export_like(tmp_path / "actor.onnx", p)
    runtimes = {r: OnnxPolicy(path, runtime=r) for r in ("onnxruntime", "compiled")}
    layers = runtimes["compiled"].layers
    assert layers is not None and list(layers.sizes) == [WIDTH, 8, 4]
    assert list(layers.activations) == [2, 0] and layers.clip_obs == 5.0
    states: dict[str, object] = dict.fromkeys(runtimes)
    history = np.zeros((3, WIDTH))
    for step in range(40):
        obs = rng.standard_normal((3, CHANNELS)) * 3
        start = np.array([step == 0, step % 7 == 3, False])
        history[start] = 0.0
        history = np.concatenate([history[:, CHANNELS:], obs], axis=1)
        want = _reference(p, history.astype(np.float32))
        got = {}
        for r, policy in runtimes.items():
            got[r], states[r] = policy.predict(obs, states[r], start)
            np.testing.assert_allclose(got[r], want, atol=1e-5)
        np.testing.assert_allclose(got["compiled"], got["onnxruntime"], atol=1e-5)
    single, _ = runtimes["compiled"].predict(obs[0], None, None)
    assert single.shape == (4,)


def test_the_compiled_runtime_refuses_what_it_does_not_run(tmp_path: Path) -> None:
    p = _network(np.random.default_rng(1))
    sigmoid = _export_like(tmp_path / "sigmoid.onnx", p, last_op="Sigmoid")
    OnnxPolicy(sigmoid)  # onnxruntime runs any graph
    with pytest.raises(ValueError, match=r"\(Sigmoid\) is not allowed here.*onnxruntime"):
        OnnxPolicy(sigmoid, runtime="compiled")
    scaled = _save(
        tmp_path / "alpha.onnx",
        [helper.make_node("Gemm", ["observation", "W", "b"], ["action"], alpha=2.0, transB=1)],
        [_tensor("W", np.ones((4, WIDTH))), _tensor("b", np.zeros(4))],
        "action",
    )
    with pytest.raises(ValueError, match="is not x @ W \\+ b"):
        OnnxPolicy(scaled, runtime="compiled")
    with pytest.raises(ValueError, match="runtime must be one of onnxruntime, compiled"):
        OnnxPolicy(sigmoid, runtime="tvm")
