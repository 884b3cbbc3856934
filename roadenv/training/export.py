"""A trained policy as an ECU toolchain takes it (ONNX), and labelled data as offline-RL
users take it (a Minari dataset).

- :func:`export_onnx`: the deterministic actor of a PPO run (a student of
  :mod:`roadenv.training.imitation` among them) as one ONNX graph from the frame-stacked
  observation to the four clipped commands, with the run's observation normalisation
  (if any) inside the graph. A residual policy (a law plus a network) is refused: its law
  is not a network.
- :func:`export_minari`: the episodes of an imitation run's labelling rounds as a Minari
  dataset (observations, the commands applied, rewards, terminations and truncations;
  the teacher's command and the road seed in ``infos``). In round 0 the teacher drove, so
  the actions are the teacher's. Replaying an episode's actions in
  ``gym.make("RoadRide-v0", **env_kwargs)`` reset with its seed pays its rewards.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from roadenv._io import atomic_path


def _actor_module(policy: Any) -> Any:
    """torch module: stacked observation (n, width) -> clip(mean action, -1, 1) (n, 4)."""
    import torch

    from roadenv.rundir import RunDirError

    if policy.residual is not None:
        raise RunDirError(
            f"{policy.path}: a residual policy (over {policy.residual.law_name}) is a law plus "
            "a network; only a plain network exports to ONNX"
        )
    if policy.action_repeat != 1:
        raise RunDirError(f"{policy.path}: a policy with an action repeat has memory; not exported")
    model = policy.model
    if not hasattr(model.policy, "mlp_extractor"):
        raise RunDirError(f"{policy.path}: only PPO's actor exports (got {type(model).__name__})")
    vn = policy.vecnormalize
    frames = policy.frame_stack

    class Actor(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.extractor = model.policy.mlp_extractor.policy_net
            self.action_net = model.policy.action_net
            # Without a normalisation the graph has no (identity) nodes for one.
            self.norm = vn is not None and getattr(vn, "norm_obs", False)
            self.clip = float(vn.clip_obs) if self.norm else None
            if self.norm:
                mean = np.tile(vn.obs_rms.mean, frames)
                scale = 1.0 / np.sqrt(np.tile(vn.obs_rms.var, frames) + vn.epsilon)
                self.register_buffer("mean", torch.as_tensor(mean.astype(np.float32)))
                self.register_buffer("scale", torch.as_tensor(scale.astype(np.float32)))

        def forward(self, obs: Any) -> Any:
            x = obs
            if self.norm:
                x = torch.clamp((obs - self.mean) * self.scale, -self.clip, self.clip)
            return torch.clamp(self.action_net(self.extractor(x)), -1.0, 1.0)

    return Actor().eval()


def export_onnx(run: str | Path, out: str | Path) -> Path:
    """Write the run's deterministic actor to ``out`` (.onnx); return the path.

    The graph's input ``observation`` is (batch, width) float32: the frame stack of the
    run's observation layout (the newest frame last, zeros before an episode's first);
    its output ``action`` (batch, 4) the commands in [-1, 1].

    Raises:
        ValueError / RunDirError: not a run, a residual or SAC policy, ``out`` not .onnx.
    """
    target = Path(out)
    if target.suffix.lower() != ".onnx":
        raise ValueError(f"out (--out) must be a .onnx file, got {str(target)!r}")
    import torch

    from agents import load_policy

    policy = load_policy(run)
    actor = _actor_module(policy)
    width = policy.network_width * policy.frame_stack
    example = torch.zeros((1, width), dtype=torch.float32)
    with atomic_path(target) as tmp:
        torch.onnx.export(
            actor,
            (example,),
            str(tmp),
            input_names=["observation"],
            output_names=["action"],
            dynamic_axes={"observation": {0: "batch"}, "action": {0: "batch"}},
            opset_version=17,
            dynamo=False,
        )
        _write_metadata(tmp, policy)
    return target


def _write_metadata(path: Path, policy: Any) -> None:
    """The layout and the frame stack in the graph's metadata, for
    :class:`agents.onnx_policy.OnnxPolicy` to bind and stack without the run."""
    import json

    import onnx

    from agents.onnx_policy import META_ENV_OPTIONS, META_FRAME_STACK, META_OBSERVATION_NAMES

    model = onnx.load(str(path))
    for key, value in (
        (META_OBSERVATION_NAMES, json.dumps(list(policy.observation_names))),
        (META_ENV_OPTIONS, json.dumps(policy.env_options)),
        (META_FRAME_STACK, str(policy.frame_stack)),
    ):
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(path))


def _episodes(paths: list[Path], n_steps: int) -> list[Any]:
    """Minari episode buffers from imitation label files (see :mod:`roadenv.training.imitation`)."""
    from minari.data_collector import EpisodeBuffer

    out = []
    for p in paths:
        with np.load(p) as f:
            valid, obs, last = f["valid"], f["obs"], f["last_obs"]
            for b, seed in enumerate(f["seeds"]):
                t = int(valid[:, b].sum())
                final = last[b] if t == obs.shape[0] else obs[t, b]
                trunc = np.zeros(t, dtype=bool)
                term = np.zeros(t, dtype=bool)
                (trunc if t == n_steps else term)[-1] = True
                teacher = np.concatenate([f["teacher"][:t, b], np.full((1, 4), np.nan, np.float32)])
                out.append(
                    EpisodeBuffer(
                        seed=int(seed),
                        observations=np.concatenate([obs[:t, b], final[None]]),
                        actions=f["action"][:t, b].astype(np.float32),
                        rewards=f["reward"][:t, b],
                        terminations=term,
                        truncations=trunc,
                        infos={
                            "teacher_action": teacher,
                            "road_seed": np.full(t + 1, int(seed), dtype=np.int64),
                        },
                    )
                )
    return out


def export_minari(
    run: str | Path,
    out: str | Path,
    dataset_id: str = "roadenv/mpc-teacher-v0",
    rounds: tuple[int, ...] = (0,),
) -> Path:
    """Write the labelled episodes of ``rounds`` of the imitation run ``run`` as the Minari
    dataset ``dataset_id`` under ``out`` (Minari's datasets root); return its folder."""
    import json

    import gymnasium as gym

    from roadenv.training.imitation import IMITATION_JSON, ImitationPreset, ImitationRun

    run_dir = Path(run)
    record = run_dir / IMITATION_JSON
    if not record.is_file():
        raise FileNotFoundError(f"{run_dir} is not an imitation run (no {IMITATION_JSON})")
    doc = json.loads(record.read_text())
    preset = ImitationPreset.from_dict(doc["preset"])
    im = ImitationRun(run_dir, preset, int(doc["seed"]))
    paths = []
    for r in rounds:
        found = sorted(im.labels_dir(r).glob("batch*.npz"))
        if not found:
            raise ValueError(f"{run_dir}: round {r} has no labels")
        paths += found
    kwargs = preset.student_env()
    env = gym.make("RoadRide-v0", **kwargs)
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root.resolve())
    try:
        import minari

        buffers = _episodes(paths, env.unwrapped.config.n_steps)
        minari.create_dataset_from_buffers(
            dataset_id=dataset_id,
            buffer=buffers,
            env=env,
            algorithm_name=f"{preset.teacher} (rounds {', '.join(map(str, rounds))} of {preset.name})",
            author="roadenv",
            code_permalink="roadenv.training.export.export_minari",
            description=(
                "RoadRide-v0 episodes labelled by the preview MPC: actions are the commands "
                "applied (the teacher's in round 0), infos['teacher_action'] the teacher's, "
                "infos['road_seed'] the seed to reset the env with for a replay."
            ),
        )
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
    return root / dataset_id
