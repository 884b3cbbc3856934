"""Training callbacks used by sweeps: signals outside the main thread, the validation hook."""

from __future__ import annotations

import io
import signal
import threading
from pathlib import Path

import pytest

from roadenv.training import RunOptions, make_train_config, train
from roadenv.training.callbacks import VALIDATION_CSV, SignalStop, read_csv


def test_signal_stop_outside_the_main_thread_installs_nothing() -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    seen: list[object] = []

    def body() -> None:
        try:
            with SignalStop() as stop:
                seen.append((signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)))
                seen.append(stop.received)
        except Exception as exc:  # noqa: BLE001 - the test reports it
            seen.append(exc)

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == [before, None]
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_signal_stop_in_the_main_thread_catches_and_restores() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with SignalStop() as stop:
        assert signal.getsignal(signal.SIGTERM) != before
        signal.raise_signal(signal.SIGTERM)
        assert stop.received == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) == before


@pytest.mark.integration
def test_train_reports_every_validation_to_the_hook(tmp_path: Path) -> None:
    cfg = make_train_config(
        "ppo", "ppo-fast", timesteps=2048, n_envs=4, env_kwargs={"episode_seconds": 1.0}
    )
    opts = RunOptions(
        eval_freq=1024, eval_val_episodes=2, eval_episodes=0, checkpoint_freq=0, progress_bar=False
    )
    calls: list[tuple[int, dict[str, float]]] = []
    train(
        cfg,
        opts,
        tmp_path / "run",
        log=io.StringIO(),
        on_validation=lambda n, r: calls.append((n, r)),
    )
    val = read_csv(tmp_path / "run" / VALIDATION_CSV)
    assert [n for n, _ in calls] == [1024, 2048] == val["timesteps"].astype(int).tolist()
    for (_, row), reward in zip(calls, val["mean_reward"], strict=True):
        assert float(f"{row['mean_reward']:.6g}") == reward  # the CSV keeps 6 digits
