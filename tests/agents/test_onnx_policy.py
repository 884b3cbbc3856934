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
    RUNTIMES,
    OnnxPolicy,
)

CHANNELS, STACK = 3, 2
WIDTH = CHANNELS * STACK


def _save(
    path: Path,
    nodes: list,
    initializers: list,
    last: str = "action",
    width: int = WIDTH,
    commands: int = 4,
    frames: int = STACK,
) -> Path:
    graph = helper.make_graph(
        nodes,
        "actor",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["batch", width])],
        [helper.make_tensor_value_info(last, TensorProto.FLOAT, ["batch", commands])],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for key, value in (
        (META_OBSERVATION_NAMES, json.dumps([f"c{i}" for i in range(CHANNELS)])),
        (META_ENV_OPTIONS, json.dumps({})),
        (META_FRAME_STACK, str(frames)),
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
        "W1": 0.3 * rng.standard_normal((8, 4)),  # (in, out): the Gemm with transB=0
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
    runtimes = {r: OnnxPolicy(path, runtime=r) for r in RUNTIMES}
    layers = runtimes["compiled"].layers
    assert layers is not None and list(layers.sizes) == [WIDTH, 8, 4]
    assert list(layers.activations) == [2, 0] and layers.clip_obs == 5.0
    states: dict[str, object] = dict.fromkeys(runtimes)
    history = np.zeros((3, WIDTH))
    inside = 0
    for step in range(40):
        obs = rng.standard_normal((3, CHANNELS)) * 3
        start = np.array([step == 0, step % 7 == 3, False])
        history[start] = 0.0
        history = np.concatenate([history[:, CHANNELS:], obs], axis=1)
        want = _reference(p, history.astype(np.float32))
        inside += int((np.abs(want) < 0.99).sum())
        got = {}
        for r, policy in runtimes.items():
            got[r], states[r] = policy.predict(obs, states[r], start)
            np.testing.assert_allclose(got[r], want, atol=1e-5)
        np.testing.assert_allclose(got["compiled"], got["onnxruntime"], atol=1e-5)
    assert inside > 240  # of 480 commands: the network, not only the clip, is compared
    # One observation, from the batch's last stack (its first row, copied in).
    before = np.asarray(states["compiled"])[:1].copy()
    single, _ = runtimes["compiled"].predict(obs[0], before, np.array([False]))
    history = np.concatenate([before[:, CHANNELS:], obs[:1]], axis=1)
    np.testing.assert_allclose(single, _reference(p, history)[0], atol=1e-5)


def _gemm(w_shape: tuple[int, int] = (4, WIDTH), **attrs: float) -> tuple[list, list]:
    nodes = [helper.make_node("Gemm", ["observation", "W", "b"], ["action"], transB=1, **attrs)]
    return nodes, [_tensor("W", np.ones(w_shape)), _tensor("b", np.zeros(w_shape[0]))]


def _before_gemm(*nodes: object, consts: dict[str, np.ndarray]) -> tuple[list, list]:
    """``nodes`` from the input to ``pre``, then one Gemm to the action."""
    w = [_tensor("W", np.ones((4, WIDTH))), _tensor("b", np.zeros(4))]
    gemm = helper.make_node("Gemm", ["pre", "W", "b"], ["action"], transB=1)
    return [*nodes, gemm], w + [_tensor(k, v) for k, v in consts.items()]


REFUSED = {
    "an operator it does not run": (
        [helper.make_node("Sigmoid", ["observation"], ["action"])],
        [],
        r"\(Sigmoid\) is not allowed here",
    ),
    "a scaled Gemm": (*_gemm(alpha=2.0), "is not x @ W \\+ b"),
    "weights of another width": (*_gemm((4, WIDTH + 1)), r"has weights \(4, 7\)"),
    "a node off the chain": (
        *_before_gemm(helper.make_node("Relu", ["elsewhere"], ["pre"]), consts={}),
        "does not continue the chain",
    ),
    "Mul before Sub": (
        *_before_gemm(
            helper.make_node("Mul", ["observation", "s"], ["m"]),
            helper.make_node("Sub", ["m", "s"], ["pre"]),
            consts={"s": np.ones(WIDTH)},
        ),
        r"\(Sub\) is not allowed here",
    ),
    "an uneven input clip": (
        *_before_gemm(
            helper.make_node("Clip", ["observation", "lo", "hi"], ["pre"]),
            consts={"lo": np.array(-1.0), "hi": np.array(2.0)},
        ),
        "clips the input unevenly",
    ),
    "a second input that is computed": (
        *_before_gemm(helper.make_node("Sub", ["observation", "observation"], ["pre"]), consts={}),
        "not a constant",
    ),
    "a constant of another width": (
        *_before_gemm(
            helper.make_node("Sub", ["observation", "m"], ["pre"]),
            consts={"m": np.ones(WIDTH + 1)},
        ),
        r"constant of shape \(7,\) for 6 channels",
    ),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_the_compiled_runtime_refuses_what_it_does_not_run(tmp_path: Path, case: str) -> None:
    nodes, initializers, message = REFUSED[case]
    path = _save(tmp_path / "graph.onnx", nodes, initializers)
    with pytest.raises(ValueError, match=message + ".*runtime='onnxruntime'"):
        OnnxPolicy(path, runtime="compiled")


def test_a_constant_of_one_row_and_omitted_clip_bounds_are_read(tmp_path: Path) -> None:
    """A (1, width) Sub constant is per channel; a Clip without bounds clips nothing."""
    mean = np.arange(WIDTH, dtype=np.float32)[None, :]
    nodes, inits = _before_gemm(
        helper.make_node("Sub", ["observation", "m"], ["c"]),
        helper.make_node("Clip", ["c"], ["pre"]),
        consts={"m": mean},
    )
    layers = OnnxPolicy(_save(tmp_path / "g.onnx", nodes, inits), runtime="compiled").layers
    assert layers is not None
    np.testing.assert_array_equal(layers.mean, mean[0])
    assert layers.clip_obs == np.inf


def test_a_graph_that_disagrees_with_its_metadata_is_refused(tmp_path: Path) -> None:
    """Both runtimes check the graph's width against the metadata and its four commands
    before a buffer is made; an unknown runtime and threads on the compiled one too."""
    wide = _save(tmp_path / "wide.onnx", *_gemm((4, WIDTH)), frames=3)
    eight = _save(tmp_path / "eight.onnx", *_gemm((8, WIDTH)), commands=8)
    zero = _save(tmp_path / "zero.onnx", *_gemm(), frames=0)
    for runtime in RUNTIMES:
        with pytest.raises(ValueError, match=r"observation is \(batch, 6\).*3 channels x 3"):
            OnnxPolicy(wide, runtime=runtime)
        with pytest.raises(ValueError, match=r"action \(batch, 8\).*and 4 commands"):
            OnnxPolicy(eight, runtime=runtime)
        with pytest.raises(ValueError, match="the frame stack must be >= 1, got 0"):
            OnnxPolicy(zero, runtime=runtime)
    with pytest.raises(ValueError, match="runtime must be one of onnxruntime, compiled"):
        OnnxPolicy(wide, runtime="tvm")
    with pytest.raises(ValueError, match="threads must be 1 on the compiled runtime"):
        OnnxPolicy(wide, runtime="compiled", threads=2)
    for threads in (0, "1", 2.5):
        with pytest.raises(ValueError, match="threads must be an integer >= 1"):
            OnnxPolicy(wide, threads=threads)


def test_a_run_a_missing_file_and_other_names_are_refused(tmp_path: Path) -> None:
    """A run directory or a model zip points to the export; a missing file is named; a
    graph whose input or output has another name is refused on both runtimes."""
    (tmp_path / "model.zip").write_bytes(b"PK")
    for run in (tmp_path, tmp_path / "model.zip"):
        with pytest.raises(ValueError, match="roadenv export RUN --out FILE.onnx, or load"):
            OnnxPolicy(run)
    with pytest.raises(FileNotFoundError, match="no ONNX file at .*absent.onnx"):
        OnnxPolicy(tmp_path / "absent.onnx", runtime="compiled")
    renamed = _save(tmp_path / "renamed.onnx", *_gemm()[:1], [], last="y")
    graph = onnx.load(str(renamed))
    graph.graph.node[0].output[0] = "y"
    graph.graph.initializer.extend(_gemm()[1])
    onnx.save(graph, str(renamed))
    with pytest.raises(
        ValueError, match="output 'action' \\(it has \\['observation'\\] and \\['y'\\]"
    ):
        OnnxPolicy(renamed)
    with pytest.raises(ValueError, match="no output named 'action'"):
        OnnxPolicy(renamed, runtime="compiled")
