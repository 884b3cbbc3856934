"""Where an exported student's decision time goes, on one core, a batch of one.

For a run exported by ``roadenv export`` (default ``models/mpc-student``), the median
wall time of each piece of ``agents.OnnxPolicy.predict``, hot (called back to back) and
cold (after one env step, as a control loop and ``bench_mpc.py`` call it):

- onnxruntime's run of the graph through its I/O binding, and of an identity graph
  (its fixed per-call cost);
- the frame stack (``agents.policy.stack_frames``);
- the compiled runtime's forward pass (``agents.onnx_policy._forward``);
- ``predict`` whole, on each runtime.

    python benchmarks/bench_policy_call.py [--run models/mpc-student] [--calls 3000]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable

import numba
import numpy as np

from agents import load_policy
from agents.onnx_policy import RUNTIMES, OnnxPolicy
from agents.policy import stack_frames
from roadenv.envs.vector import RoadRideVectorEnv
from roadenv.training.export import export_onnx


def timed(piece: Callable[[], object], env: RoadRideVectorEnv | None, calls: int) -> float:
    """Median wall time [µs] of ``piece()``; with ``env``, after one of its steps each."""
    env_action = np.zeros((1, 4), dtype=np.float32)
    if env is not None:
        env.reset(seed=0)
    piece()
    times = np.empty(calls)
    for k in range(calls):
        if env is not None:
            _, _, term, trunc, _ = env.step(env_action)
            if term[0] or trunc[0]:
                env.reset(seed=k)
        t0 = time.perf_counter()
        piece()
        times[k] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def identity_session(width: int):
    """An onnxruntime session of an identity graph of ``width`` floats, bound in place."""
    import onnxruntime as ort
    from onnx import TensorProto, helper

    graph = helper.make_graph(
        [helper.make_node("Identity", ["x"], ["y"])],
        "identity",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, width])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, width])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    session = ort.InferenceSession(
        model.SerializeToString(), opts, providers=["CPUExecutionProvider"]
    )
    x = np.zeros((1, width), np.float32)
    binding = session.io_binding()
    binding.bind_cpu_input("x", x)
    binding.bind_ortvalue_output("y", ort.OrtValue.ortvalue_from_numpy(np.zeros_like(x)))
    return lambda: session.run_with_iobinding(binding)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", default="models/mpc-student", help="a run that exports to ONNX")
    ap.add_argument("--calls", type=int, default=3000, help="timed calls per figure")
    args = ap.parse_args()
    if args.calls < 10:
        ap.error(f"--calls must be at least 10, got {args.calls}")
    numba.set_num_threads(1)
    print(f"os.cpu_count() = {os.cpu_count()}; one thread; medians of {args.calls} calls [µs]")
    policy = load_policy(args.run)
    env = RoadRideVectorEnv(1, road_class="C", speed_kmh=70.0, **(policy.env_options or {}))
    with tempfile.TemporaryDirectory() as tmp:
        path = export_onnx(args.run, f"{tmp}/policy.onnx")
        runtimes = {r: OnnxPolicy(path, runtime=r) for r in RUNTIMES}
    obs, _ = env.reset(seed=0)
    start = np.zeros(1, dtype=bool)
    pieces: dict[str, Callable[[], object]] = {}
    ort_policy, compiled = runtimes["onnxruntime"], runtimes["compiled"]
    _, state = ort_policy.predict(obs, None, None)
    pieces["onnxruntime run (I/O binding)"] = ort_policy._buffers(1)[2]
    pieces["onnxruntime run, identity graph"] = identity_session(state.shape[1])
    pieces["frame stack (stack_frames)"] = lambda: stack_frames(
        obs, state, start, ort_policy.frame_stack, out=state
    )
    compiled.predict(obs, None, None)
    pieces["compiled forward pass"] = compiled._buffers(1)[2]
    for name, policy_ in runtimes.items():
        holder = [None]

        def whole(p: OnnxPolicy = policy_, h: list = holder) -> None:
            _, h[0] = p.predict(obs, h[0], start)

        pieces[f"predict, {name}"] = whole
    layers = compiled.layers
    print(f"network: {' -> '.join(map(str, layers.sizes))}, {layers.weights.size:,} weights")
    print(f"{'piece':<34}{'hot':>8}{'after a step':>14}")
    for name, piece in pieces.items():
        print(f"{name:<34}{timed(piece, None, args.calls):8.1f}"
              f"{timed(piece, env, args.calls):14.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
