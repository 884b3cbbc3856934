"""Atomic checkpoints of a training run, and their verified loading.

Layout inside a run directory::

    checkpoints/
        step_000100000/        one checkpoint (a directory, renamed into place)
            model.zip          the SB3 model
            vecnormalize.pkl   the VecNormalize statistics
            replay_buffer.pkl  off-policy algorithms (SAC, TQC, CrossQ) only: the replay buffer
            state.json         num_timesteps, config digest, SHA-256 of every file,
                               env and torch RNG states
        latest.json            {"checkpoint": "step_000100000", "num_timesteps": ...}

A checkpoint is written into a hidden temporary directory, which is renamed to its
final name only when every file is complete; ``latest.json`` is then replaced
atomically. A crash at any moment leaves the previous checkpoint intact and
``latest.json`` pointing at a complete one. Loading checks every file against its
recorded hash, so a truncated or altered file is a :class:`CheckpointError` naming
the file, never a silent fresh start.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from roadenv._io import atomic_write_text

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecNormalize

CHECKPOINT_DIR = "checkpoints"
LATEST = "latest.json"
STATE = "state.json"
MODEL = "model.zip"
VECNORMALIZE = "vecnormalize.pkl"
REPLAY_BUFFER = "replay_buffer.pkl"
#: Checkpoints kept on disk (older ones are deleted once a newer one is complete).
KEEP = 2
#: Bit generators an env RNG state may name (lookup table, not ``eval``).
_BIT_GENERATORS: dict[str, type[np.random.BitGenerator]] = {
    "PCG64": np.random.PCG64,
    "PCG64DXSM": np.random.PCG64DXSM,
    "MT19937": np.random.MT19937,
    "Philox": np.random.Philox,
    "SFC64": np.random.SFC64,
}


class CheckpointError(ValueError):
    """A checkpoint that is missing, incomplete, corrupted or from another config."""


def sha256(path: Path) -> str:
    """SHA-256 hex digest of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def rng_state_to_json(rng: np.random.Generator) -> dict[str, Any]:
    """A numpy Generator's bit-generator state (JSON-ready: ints and strings)."""
    return dict(rng.bit_generator.state)


def rng_from_json(state: dict[str, Any]) -> np.random.Generator:
    """A numpy Generator restored from :func:`rng_state_to_json`."""
    name = str(state.get("bit_generator", ""))
    if name not in _BIT_GENERATORS:
        raise CheckpointError(f"unknown bit generator {name!r} in the checkpoint's env RNG state")
    bg = _BIT_GENERATORS[name]()
    bg.state = state
    return np.random.Generator(bg)


def torch_rng_to_json() -> str:
    """The torch CPU RNG state, base64-encoded."""
    import torch

    return base64.b64encode(torch.get_rng_state().numpy().tobytes()).decode("ascii")


def torch_rng_from_json(text: str) -> None:
    """Restore the torch CPU RNG state saved by :func:`torch_rng_to_json`."""
    import torch

    raw = np.frombuffer(base64.b64decode(text), dtype=np.uint8).copy()
    torch.set_rng_state(torch.from_numpy(raw))


@dataclass(frozen=True)
class Checkpoint:
    """A verified checkpoint on disk.

    Attributes:
        path: its directory.
        num_timesteps: env steps trained when it was written.
        state: the parsed ``state.json``.
    """

    path: Path
    num_timesteps: int
    state: dict[str, Any]

    @property
    def model(self) -> Path:
        return self.path / MODEL

    @property
    def vecnormalize(self) -> Path:
        return self.path / VECNORMALIZE

    @property
    def replay_buffer(self) -> Path | None:
        p = self.path / REPLAY_BUFFER
        return p if REPLAY_BUFFER in self.state.get("files", {}) else None


def save_checkpoint(
    run_dir: Path,
    model: Any,
    vecnormalize: VecNormalize,
    *,
    config_digest: str,
    extra_state: dict[str, Any] | None = None,
    save_replay_buffer: bool = False,
    keep: int = KEEP,
) -> Checkpoint:
    """Write a checkpoint of ``model`` and ``vecnormalize`` atomically; return it.

    ``extra_state`` (JSON-ready) is stored in ``state.json`` (env RNG states, episode
    counters, elapsed time). Older checkpoints beyond ``keep`` are deleted after the
    new one is in place.
    """
    root = run_dir / CHECKPOINT_DIR
    root.mkdir(parents=True, exist_ok=True)
    n = int(model.num_timesteps)
    name = f"step_{n:09d}"
    tmp = root / f".tmp-{name}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        model.save(str(tmp / MODEL))
        vecnormalize.save(str(tmp / VECNORMALIZE))
        files = [MODEL, VECNORMALIZE]
        if save_replay_buffer:
            model.save_replay_buffer(str(tmp / REPLAY_BUFFER))
            files.append(REPLAY_BUFFER)
        state: dict[str, Any] = {
            "num_timesteps": n,
            "config_digest": config_digest,
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "files": {f: sha256(tmp / f) for f in files},
            "torch_rng": torch_rng_to_json(),
        }
        state.update(extra_state or {})
        (tmp / STATE).write_text(json.dumps(state, indent=1) + "\n")
        for f in [*files, STATE]:
            with open(tmp / f, "rb") as fh:
                os.fsync(fh.fileno())
        final = root / name
        if final.exists():  # a second save at the same step (e.g. a signal right after one)
            shutil.rmtree(final)
        os.rename(tmp, final)
        _fsync_dir(root)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    atomic_write_text(
        root / LATEST, json.dumps({"checkpoint": name, "num_timesteps": n}, indent=1) + "\n"
    )
    _prune(root, keep=keep, current=name)
    return Checkpoint(path=final, num_timesteps=n, state=state)


def _prune(root: Path, keep: int, current: str) -> None:
    dirs = sorted(p for p in root.glob("step_*") if p.is_dir() and p.name != current)
    for p in dirs[: max(0, len(dirs) - (keep - 1))]:
        shutil.rmtree(p, ignore_errors=True)


def latest_checkpoint(run_dir: Path) -> Checkpoint:
    """The checkpoint ``latest.json`` points at, verified file by file.

    Raises:
        CheckpointError: no checkpoint, an unreadable ``latest.json`` or ``state.json``,
            a missing file, or a file whose SHA-256 differs from the recorded one
            (each message names the file).
    """
    root = run_dir / CHECKPOINT_DIR
    latest = root / LATEST
    if not latest.is_file():
        raise CheckpointError(
            f"no checkpoint to resume from: {latest} does not exist "
            "(the run stopped before its first checkpoint; start it again without --resume)"
        )
    try:
        doc = json.loads(latest.read_text())
        name = str(doc["checkpoint"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise CheckpointError(f"corrupted checkpoint index {latest}: {exc}") from exc
    path = root / name
    state_path = path / STATE
    if not state_path.is_file():
        raise CheckpointError(f"incomplete checkpoint: {state_path} is missing")
    try:
        state = json.loads(state_path.read_text())
        n = int(state["num_timesteps"])
        files = dict(state["files"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"corrupted checkpoint state {state_path}: {exc}") from exc
    for fname, digest in files.items():
        fpath = path / fname
        if not fpath.is_file():
            raise CheckpointError(f"incomplete checkpoint: {fpath} is missing")
        if sha256(fpath) != digest:
            raise CheckpointError(
                f"corrupted checkpoint file {fpath}: its SHA-256 differs from the one "
                f"recorded in {state_path}"
            )
    return Checkpoint(path=path, num_timesteps=n, state=state)
