"""DAgger (roadenv.training.imitation): the loss, the fit, labels that survive a lost
worker, a resumed run, and a student that loads and drives like every shipped model."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from roadenv.training.imitation import (
    FAULT_ENV,
    ImitationPreset,
    ImitationRun,
    Student,
    load_labels,
    run_imitation,
    set_distance_loss,
)

#: These runs label, train or drive many roads: the integration tier.
pytestmark = pytest.mark.integration

SMALL = ImitationPreset(
    name="small",
    teacher_gains={"horizon": 10, "iterations": 2},
    train_env={"road_class": "C", "speed_kmh": 70.0, "episode_seconds": 1.0},
    frame_stack=2,
    net_arch=(32, 32),
    rounds=2,
    episodes=4,
    batch_episodes=2,
    epochs=40,
    minibatch=64,
)


def test_the_loss_is_the_distance_to_what_the_env_applies() -> None:
    z = torch.tensor([1.5, 0.7, -2.0, 0.2, 0.2, -0.5])
    a = torch.tensor([1.0, 1.0, -1.0, -1.0, 0.5, -0.5])
    want = torch.tensor([0.0, 0.09, 0.0, 1.44, 0.09, 0.0])
    torch.testing.assert_close(set_distance_loss(z, a), want)


def _rms(student: Student, path: Path) -> float:
    x, y, _ = load_labels([path])
    return float(np.sqrt(np.mean((student(x) - y) ** 2)))


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> ImitationRun:
    run_dir = tmp_path_factory.mktemp("dagger")
    return run_imitation(SMALL, run_dir, seed=0, n_procs=1, say=lambda s: None)


def test_dagger_reduces_the_students_error_on_its_own_states(small_run: ImitationRun) -> None:
    run = small_run
    s0 = Student.load(run.student_path(0))
    s1 = Student.load(run.student_path(1))
    doc = json.loads((run.run_dir / "imitation.json").read_text())
    assert [r["labels"] for r in doc["rounds"]] == [400, 400]
    # Round 1's labels are the teacher's commands on the states the round-0 student
    # visited: fitting them cuts the student's error there.
    for j in range(SMALL.batches):
        assert _rms(s1, run.label_path(1, j)) < 0.8 * _rms(s0, run.label_path(1, j))
    assert doc["rounds"][1]["driver"] == "student0"


def test_the_student_loads_and_drives_like_every_shipped_model(small_run: ImitationRun) -> None:
    from agents import load_policy
    from roadenv.envs.vector import RoadRideVectorEnv
    from roadenv.evaluation.rollout import rollout

    policy = load_policy(small_run.run_dir)
    assert policy.frame_stack == 2
    env = RoadRideVectorEnv(3, episode_seconds=1.0, **SMALL.env)
    r = rollout(policy, env, 0, record=False)
    assert np.all(np.isfinite(r.metrics["mean_reward"]))
    # The SB3 actor is the student: the same commands on the same stacked inputs (to the
    # float32 rounding of two summation orders).
    student = Student.load(small_run.student_path(SMALL.rounds - 1))
    x, _, _ = load_labels([small_run.label_path(1, 0)])
    a, _ = policy.model.predict(x[:50], deterministic=True)
    np.testing.assert_allclose(a, student(x[:50]), atol=5e-5)


def test_a_lost_worker_keeps_the_labels_written_and_the_run_resumes(
    tmp_path: Path, monkeypatch
) -> None:
    preset = ImitationPreset.from_dict({**SMALL.to_dict(), "rounds": 1, "epochs": 2})
    monkeypatch.setenv(FAULT_ENV, "0:1")  # the worker of round 0, job 1 dies mid-job
    with pytest.raises(RuntimeError, match="round 0 job 1"):
        run_imitation(preset, tmp_path, seed=0, n_procs=2, say=lambda s: None)
    run = ImitationRun(tmp_path, preset, 0)
    assert run.label_path(0, 0).is_file()  # the other job's labels are kept
    assert not run.label_path(0, 1).exists()
    assert not list(run.labels_dir(0).glob("*.tmp*"))  # nothing half-written
    first = run.label_path(0, 0).stat().st_mtime_ns
    monkeypatch.delenv(FAULT_ENV)
    with pytest.raises(ValueError, match="holds a run already"):
        run_imitation(preset, tmp_path, seed=0, n_procs=1, say=lambda s: None)
    run_imitation(preset, tmp_path, seed=0, resume=True, n_procs=1, say=lambda s: None)
    assert run.label_path(0, 1).is_file()
    assert run.label_path(0, 0).stat().st_mtime_ns == first  # not labelled again


@pytest.mark.parametrize(
    "field, value",
    [
        ("rounds", 0),
        ("episodes", -1),
        ("net_arch", ()),
        ("learning_rate", 0.0),
        ("frame_stack", 1.5),
    ],
)
def test_bad_recipes_are_refused(field: str, value) -> None:
    with pytest.raises(ValueError, match=field):
        ImitationPreset.from_dict({**SMALL.to_dict(), field: value})
