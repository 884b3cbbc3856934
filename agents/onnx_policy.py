"""A policy exported by ``roadenv export`` (ONNX), run without torch or SB3.

What a damper ECU runs: the network as one graph from the frame-stacked observation to
the four clipped commands (the observation normalisation inside it), and the frame
stack kept here in a numpy buffer between calls, in SB3's ``state``. The graph carries
what binding needs in its metadata (:func:`roadenv.training.export.export_onnx` writes
it): the observation's channel names, the env options that reproduce them and the
frame-stack depth. Two runtimes read the same file (the ``onnx`` extra):

- ``runtime="onnxruntime"`` (the default): onnxruntime on ``threads`` intra-op threads,
  any graph;
- ``runtime="compiled"``: the graph's layers as arrays and one compiled (numba) loop
  over them, as an ECU's generated code runs a network: no interpreter between the
  layers and no per-call set-up. It reads the graphs ``roadenv export`` writes (an
  optional ``Sub``, ``Mul``, ``Clip`` normalisation, then ``Gemm`` layers each with an
  optional ``Relu`` or ``Tanh``, then an optional ``Clip``) and refuses any other, by
  operator. Its actions equal onnxruntime's and the policy's to 1e-5 on the tested
  episodes (``tests/training/test_export.py``, ``tests/agents/test_onnx_policy.py``).

::

    from agents import OnnxPolicy
    policy = OnnxPolicy("student.onnx").bind(env)   # refuses another layout
    action, state = policy.predict(obs, state, episode_start)
    ecu = OnnxPolicy("student.onnx", runtime="compiled").bind(env)
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from agents.base import LayoutSource
from agents.policy import check_same_layout, stack_frames

#: Keys of the graph's metadata (``metadata_props``) written at export.
META_OBSERVATION_NAMES = "roadenv.observation_names"
META_ENV_OPTIONS = "roadenv.env_options"
META_FRAME_STACK = "roadenv.frame_stack"

RUNTIMES = ("onnxruntime", "compiled")

#: Activation codes of the compiled runtime's layers.
_ACTIVATIONS = {"Relu": 1, "Tanh": 2}


class OnnxPolicy:
    """An exported actor on onnxruntime (``threads`` intra-op threads; one: an ECU) or
    on the compiled runtime (the caller's thread; ``threads`` must be 1).

    Attributes:
        name: display name (the file's stem by default).
        runtime: ``"onnxruntime"`` or ``"compiled"``.
        observation_names: the layout the policy reads.
        env_options: the layout options that reproduce it.
        frame_stack: observations the graph sees at once, oldest first (zeros before an
            episode's first), as SB3's ``VecFrameStack`` stacks them.

    Raises:
        ValueError: ``runtime`` unknown, ``threads`` not an integer >= 1 (not 1 on the
            compiled runtime), ``path`` a run directory or model zip, the file not a
            graph written by ``roadenv export`` (its metadata, its input and output
            names, or a width other than the metadata's), or (compiled) a graph with
            operators it does not run.
        FileNotFoundError: no file at ``path``.
    """

    def __init__(
        self,
        path: str | Path,
        name: str | None = None,
        threads: int = 1,
        runtime: str = "onnxruntime",
    ) -> None:
        if runtime not in RUNTIMES:
            raise ValueError(f"runtime must be one of {', '.join(RUNTIMES)}; got {runtime!r}")
        if type(threads) is not int or threads < 1:
            raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
        if runtime == "compiled" and threads != 1:
            raise ValueError(
                f"threads must be 1 on the compiled runtime (one call, the caller's thread); "
                f"got {threads!r}"
            )
        path = Path(path)
        if path.is_dir() or path.suffix.lower() == ".zip":
            raise ValueError(
                f"{str(path)!r} is a run or a model, not an exported graph: write one with "
                "roadenv export RUN --out FILE.onnx, or load the run with agents.load_policy"
            )
        if not path.is_file():
            raise FileNotFoundError(f"no ONNX file at {str(path)!r}")
        self.session: Any = None
        self.layers: Layers | None = None
        if runtime == "onnxruntime":
            import onnxruntime as ort

            opts = ort.SessionOptions()
            opts.intra_op_num_threads = threads
            opts.inter_op_num_threads = 1
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
            meta = self.session.get_modelmeta().custom_metadata_map
        else:
            import onnx

            model = onnx.load(str(path))
            meta = {p.key: p.value for p in model.metadata_props}
        missing = [k for k in (META_OBSERVATION_NAMES, META_ENV_OPTIONS, META_FRAME_STACK)
                   if k not in meta]  # fmt: skip
        if missing:
            raise ValueError(
                f"{str(path)!r} lacks the metadata {', '.join(missing)}: export it with "
                "roadenv export RUN --out FILE.onnx"
            )
        self.observation_names: list[str] = json.loads(meta[META_OBSERVATION_NAMES])
        self.env_options: dict[str, Any] = json.loads(meta[META_ENV_OPTIONS])
        self.frame_stack = int(meta[META_FRAME_STACK])
        if self.frame_stack < 1:
            raise ValueError(f"{str(path)!r}: the frame stack must be >= 1, got {self.frame_stack}")
        width = len(self.observation_names) * self.frame_stack
        if runtime == "compiled":
            self.layers = read_layers(model, str(path))
            shape = (int(self.layers.sizes[0]), int(self.layers.sizes[-1]))
        else:
            ins = {i.name: i.shape for i in self.session.get_inputs()}
            outs = {o.name: o.shape for o in self.session.get_outputs()}
            if "observation" not in ins or "action" not in outs:
                raise ValueError(
                    f"{str(path)!r}: the graph's input must be named 'observation' and its "
                    f"output 'action' (it has {list(ins)} and {list(outs)}), as roadenv "
                    "export writes them"
                )
            dims = (ins["observation"], outs["action"])
            shape = tuple(d[1] if len(d) == 2 and isinstance(d[1], int) else None for d in dims)
        if shape != (width, 4):
            raise ValueError(
                f"{str(path)!r}: the graph's observation is (batch, {shape[0]}) and its action "
                f"(batch, {shape[1]}); its metadata say {len(self.observation_names)} channels "
                f"x {self.frame_stack} frames, and 4 commands"
            )
        self.name = name or path.stem
        self.path = path
        self.runtime = runtime
        self._bound: tuple[np.ndarray, np.ndarray, Callable[[], Any]] | None = None

    def bind(self, env: LayoutSource) -> OnnxPolicy:
        """This policy, after checking that ``env`` has its layout (ValueError if not)."""
        check_same_layout(self.name, self.observation_names, self.env_options, env)
        return self

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The commands for one observation or a batch; ``state`` is the frame stack.

        The stack lives in a buffer the runtime reads in place (made once per batch
        size), and the returned state is that buffer: pass back the state the last call
        returned, as SB3's loops do (any other state, or None, is copied in), and copy it
        to keep it, since the next call overwrites it.
        """
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim not in (1, 2) or obs.shape[-1] != len(self.observation_names):
            raise ValueError(
                f"policy {self.name!r}: reads an observation of {len(self.observation_names)} "
                f"channels; got shape {obs.shape}"
            )
        batch = obs[None, :] if obs.ndim == 1 else obs
        x, y, run = self._buffers(batch.shape[0])
        stack_frames(batch, state, episode_start, self.frame_stack, out=x)
        run()
        return (y[0].copy() if obs.ndim == 1 else y.copy()), x

    def _buffers(self, n: int) -> tuple[np.ndarray, np.ndarray, Callable[[], Any]]:
        """The input and output buffers of a batch of ``n`` and the call that fills the
        output from the input."""
        if self._bound is None or self._bound[0].shape[0] != n:
            x = np.zeros((n, len(self.observation_names) * self.frame_stack), np.float32)
            y = np.zeros((n, 4), np.float32)
            if self.layers is None:
                import onnxruntime as ort

                binding = self.session.io_binding()
                binding.bind_cpu_input("observation", x)
                binding.bind_ortvalue_output("action", ort.OrtValue.ortvalue_from_numpy(y))
                run = partial(self.session.run_with_iobinding, binding)
            else:
                layers = self.layers
                work = np.zeros((2, int(layers.sizes.max())), np.float32)
                run = partial(_forward, x, *layers, work, y)
            self._bound = (x, y, run)
        return self._bound

    def __repr__(self) -> str:
        return f"OnnxPolicy({self.name!r}, path={str(self.path)!r}, runtime={self.runtime!r})"


class Layers(NamedTuple):
    """An exported actor as the compiled runtime reads it.

    The input ``x`` (width ``sizes[0]``) is normalised as ``clip((x - mean) * scale,
    -clip_obs, clip_obs)`` (zeros, ones and infinity when the graph has no
    normalisation); layer ``l`` maps ``sizes[l]`` to ``sizes[l + 1]`` values with the
    weights at ``weights[offsets[l]:]`` (``sizes[l + 1]`` rows of ``sizes[l]``, row-major)
    then the biases, then the activation ``activations[l]`` (0 none, 1 ReLU, 2 tanh);
    the output is clipped to ``[low, high]``.
    """

    mean: np.ndarray
    scale: np.ndarray
    clip_obs: np.float32
    weights: np.ndarray
    offsets: np.ndarray
    sizes: np.ndarray
    activations: np.ndarray
    low: np.float32
    high: np.float32


def read_layers(model: Any, source: str = "graph") -> Layers:
    """The layers of an ONNX ``model`` as ``roadenv export`` writes it: a chain of nodes
    from the input ``observation`` (batch, width) to the output ``action``.

    Raises:
        ValueError: naming ``source`` and the first node (or input) the chain does not
            allow, before any array is made.
    """
    from onnx import helper, numpy_helper

    consts = {t.name: numpy_helper.to_array(t) for t in model.graph.initializer}
    for node in model.graph.node:
        if node.op_type == "Constant":
            value = [
                a for a in node.attribute if a.name in ("value", "value_float", "value_floats")
            ]
            if value:
                got = helper.get_attribute_value(value[0])
                consts[node.output[0]] = (
                    numpy_helper.to_array(got) if value[0].name == "value" else np.asarray(got)
                )
    width = _input_width(model, source)
    outputs = [o.name for o in model.graph.output]
    if "action" not in outputs:
        raise ValueError(f"{source}: the graph has no output named 'action' (it has {outputs})")
    current = "observation"
    mean: np.ndarray | None = None  # no normalisation unless the graph has one
    scale: np.ndarray | None = None
    clip_obs, low, high = np.inf, -np.inf, np.inf
    # The chain's stages in order: input, centred (Sub), scaled (Mul), clipped (Clip),
    # layers (Gemm, each with its activation), output (Clip).
    stage = "input"
    layers: list[tuple[np.ndarray, np.ndarray]] = []
    activations: list[int] = []

    def refuse(node: Any, why: str) -> ValueError:
        return ValueError(
            f"{source}: the compiled runtime runs the graphs roadenv export writes "
            f"(Sub, Mul, Clip, then Gemm layers with Relu or Tanh, then Clip); node "
            f"{node.name or node.op_type!r} ({node.op_type}) {why}; use "
            "runtime='onnxruntime'"
        )

    def per_channel(node: Any, value: np.ndarray) -> np.ndarray:
        """A Sub's or Mul's constant as (width,): a scalar, (width,) or (1, width)."""
        v = np.asarray(value, dtype=np.float32)
        while v.ndim > 1 and v.shape[0] == 1:
            v = v[0]
        if v.shape not in ((), (1,), (width,)):
            raise refuse(node, f"has a constant of shape {np.shape(value)} for {width} channels")
        return np.broadcast_to(v, (width,)).copy()

    for node in model.graph.node:
        op = node.op_type
        if op == "Constant":
            continue
        if not node.input or node.input[0] != current:
            raise refuse(node, "does not continue the chain")
        others = [None if name == "" else consts.get(name, ...) for name in node.input[1:]]
        if any(o is ... for o in others):
            raise refuse(node, "takes a second input that is not a constant")
        attrs = {a.name: helper.get_attribute_value(a) for a in node.attribute}
        if op == "Sub" and stage == "input" and len(others) == 1 and others[0] is not None:
            mean = per_channel(node, others[0])
            stage = "centred"
        elif (
            op == "Mul"
            and stage in ("input", "centred")
            and len(others) == 1
            and others[0] is not None
        ):
            scale = per_channel(node, others[0])
            stage = "scaled"
        elif op == "Clip" and stage != "output" and len(others) <= 2:
            bounds = others + [None] * (2 - len(others))  # an omitted bound: none
            if any(b is not None and np.size(b) != 1 for b in bounds):
                raise refuse(node, "has a bound that is not a scalar")
            lo = -np.inf if bounds[0] is None else float(np.reshape(bounds[0], ()))
            hi = np.inf if bounds[1] is None else float(np.reshape(bounds[1], ()))
            if stage == "layers":
                low, high = lo, hi
                stage = "output"
            elif lo != -hi or stage == "clipped":
                raise refuse(node, "clips the input unevenly or twice")
            else:
                clip_obs = hi
                stage = "clipped"
        elif op == "Gemm" and stage != "output":
            if (
                attrs.get("alpha", 1.0) != 1.0
                or attrs.get("beta", 1.0) != 1.0
                or attrs.get("transA", 0)
                or len(others) != 2
                or others[1] is None
            ):
                raise refuse(node, "is not x @ W + b")  # fmt: skip
            w, b = (np.asarray(o, dtype=np.float32) for o in others)
            if w.ndim != 2:
                raise refuse(node, f"has weights of shape {w.shape}")
            w = w if attrs.get("transB", 0) else w.T  # (out, in)
            w_in = width if not layers else layers[-1][0].shape[0]
            if w.shape[1] != w_in:
                raise refuse(node, f"has weights {w.shape} (out, in) for an input of {w_in}")
            if b.shape not in ((w.shape[0],), (1, w.shape[0])):
                raise refuse(node, f"has a bias of shape {b.shape} for {w.shape[0]} outputs")
            layers.append((w, b.reshape(-1)))
            activations.append(0)
            stage = "layers"
        elif op in _ACTIVATIONS and stage == "layers" and activations[-1] == 0:
            activations[-1] = _ACTIVATIONS[op]
        else:
            raise refuse(node, "is not allowed here")
        current = node.output[0]
    if not layers or current != "action":
        raise ValueError(f"{source}: the chain of Gemm layers does not end in the output 'action'")
    return pack_layers(layers, activations, mean, scale, clip_obs, low, high)


def pack_layers(
    layers: list[tuple[np.ndarray, np.ndarray]],
    activations: list[int],
    mean: np.ndarray | None = None,
    scale: np.ndarray | None = None,
    clip_obs: float = np.inf,
    low: float = -np.inf,
    high: float = np.inf,
) -> Layers:
    """:class:`Layers` of the dense layers ``(W (out, in), b (out,))`` with their
    activation codes (0 none, 1 ReLU, 2 tanh), in the types the compiled runtime's
    kernel takes (one signature for every network); no normalisation by default."""
    width = layers[0][0].shape[1]
    sizes = np.array([width] + [w.shape[0] for w, _ in layers], dtype=np.int64)
    blocks = [np.concatenate([np.reshape(w, -1), b]) for w, b in layers]
    offsets = np.cumsum([0] + [blk.size for blk in blocks[:-1]]).astype(np.int64)
    return Layers(
        np.zeros(width, np.float32) if mean is None else np.asarray(mean, np.float32),
        np.ones(width, np.float32) if scale is None else np.asarray(scale, np.float32),
        np.float32(clip_obs),
        np.concatenate(blocks).astype(np.float32),
        offsets,
        sizes,
        np.array(activations, dtype=np.int64),
        np.float32(low),
        np.float32(high),
    )


def _input_width(model: Any, source: str) -> int:
    """The width of the graph's input ``observation`` (batch, width), fixed (ValueError
    otherwise)."""
    inputs = {i.name: i for i in model.graph.input}
    if "observation" not in inputs:
        raise ValueError(
            f"{source}: the graph has no input named 'observation' (it has {list(inputs)})"
        )
    dims = inputs["observation"].type.tensor_type.shape.dim
    if len(dims) != 2 or not dims[1].dim_value:
        raise ValueError(f"{source}: the input is not (batch, width) with a fixed width")
    return int(dims[1].dim_value)


#: Floating-point freedoms of the compiled runtime: sums may be reordered (vectorised)
#: and fused, as a BLAS's are; no assumption that values are finite (the input clip of
#: a graph without normalisation is infinite).
_FAST = {"reassoc", "contract", "nsz"}


@nb.njit(cache=True, nogil=True, fastmath=_FAST)
def _forward(
    x: np.ndarray,
    mean: np.ndarray,
    scale: np.ndarray,
    clip_obs: float,
    weights: np.ndarray,
    offsets: np.ndarray,
    sizes: np.ndarray,
    activations: np.ndarray,
    low: float,
    high: float,
    work: np.ndarray,
    y: np.ndarray,
) -> None:
    """``y[i]`` = the network of :class:`Layers` on ``x[i]``, row by row; ``work`` holds
    two rows of the widest layer (each layer reads one and writes the other)."""
    n_layers = activations.shape[0]
    for i in range(x.shape[0]):
        for j in range(sizes[0]):
            work[0, j] = min(max((x[i, j] - mean[j]) * scale[j], -clip_obs), clip_obs)
        src = 0
        for layer in range(n_layers):
            _layer(work[src], weights, offsets[layer], sizes[layer], sizes[layer + 1],
                   activations[layer], work[1 - src])  # fmt: skip
            src = 1 - src
        for k in range(sizes[n_layers]):
            y[i, k] = min(max(work[src, k], low), high)


@nb.njit(cache=True, nogil=True, fastmath=_FAST)
def _layer(
    a: np.ndarray,
    weights: np.ndarray,
    start: int,
    n_in: int,
    n_out: int,
    activation: int,
    b: np.ndarray,
) -> None:
    """``b[:n_out]`` = activation(W @ a[:n_in] + bias), W the (n_out, n_in) rows at
    ``weights[start:]`` and the biases after them: one dot product per output."""
    w = weights[start : start + n_out * n_in].reshape((n_out, n_in))
    bias = start + n_out * n_in
    for k in range(n_out):
        acc = np.float32(0.0)
        for j in range(n_in):
            acc += w[k, j] * a[j]
        acc += weights[bias + k]
        if activation == 1:
            acc = max(acc, np.float32(0.0))
        elif activation == 2:
            acc = np.tanh(acc)
        b[k] = acc
