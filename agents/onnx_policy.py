"""A policy exported by ``roadenv export`` (ONNX), run by onnxruntime without torch or SB3.

What a damper ECU runs: the network as one graph from the frame-stacked observation to
the four clipped commands (the observation normalisation inside it), and the frame
stack kept here in a numpy buffer between calls, in SB3's ``state``. The graph carries
what binding needs in its metadata (:func:`roadenv.training.export.export_onnx` writes
it): the observation's channel names, the env options that reproduce them and the
frame-stack depth. Needs the ``onnx`` extra::

    from agents.onnx_policy import OnnxPolicy
    policy = OnnxPolicy("student.onnx").bind(env)   # refuses another layout
    action, state = policy.predict(obs, state, episode_start)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import LayoutSource
from agents.policy import check_same_layout, stack_frames

#: Keys of the graph's metadata (``metadata_props``) written at export.
META_OBSERVATION_NAMES = "roadenv.observation_names"
META_ENV_OPTIONS = "roadenv.env_options"
META_FRAME_STACK = "roadenv.frame_stack"


class OnnxPolicy:
    """An exported actor on onnxruntime, on ``threads`` intra-op threads (one: an ECU).

    Attributes:
        name: display name (the file's stem by default).
        observation_names: the layout the policy reads.
        env_options: the layout options that reproduce it.
        frame_stack: observations the graph sees at once, oldest first (zeros before an
            episode's first), as SB3's ``VecFrameStack`` stacks them.

    Raises:
        ValueError: the file is not a graph written by ``roadenv export``.
    """

    def __init__(self, path: str | Path, name: str | None = None, threads: int = 1) -> None:
        import onnxruntime as ort

        path = Path(path)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        meta = self.session.get_modelmeta().custom_metadata_map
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
        self.name = name or path.stem
        self.path = path
        self._bound: tuple[np.ndarray, np.ndarray, Any] | None = None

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

        The stack lives in a buffer that onnxruntime reads in place (bound once per batch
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
        x, y, binding = self._binding(batch.shape[0])
        stack_frames(batch, state, episode_start, self.frame_stack, out=x)
        self.session.run_with_iobinding(binding)
        return (y[0].copy() if obs.ndim == 1 else y.copy()), x

    def _binding(self, n: int) -> tuple[np.ndarray, np.ndarray, Any]:
        """The input and output buffers of a batch of ``n`` and their binding."""
        if self._bound is None or self._bound[0].shape[0] != n:
            import onnxruntime as ort

            x = np.zeros((n, len(self.observation_names) * self.frame_stack), np.float32)
            y = np.zeros((n, 4), np.float32)
            binding = self.session.io_binding()
            binding.bind_cpu_input("observation", x)
            binding.bind_ortvalue_output("action", ort.OrtValue.ortvalue_from_numpy(y))
            self._bound = (x, y, binding)
        return self._bound

    def __repr__(self) -> str:
        return f"OnnxPolicy({self.name!r}, path={str(self.path)!r})"
