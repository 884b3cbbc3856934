"""Approximate MPC: a small network that copies the preview MPC, learnt by DAgger.

A damper ECU cannot run an optimiser every 10 ms; it can run a two-layer network. The
recipe (``python train.py --preset mpc-student``), after Ross et al. (2011):

1. **Label.** Round 0: the teacher (``preview_mpc`` on the true state, :mod:`agents.mpc`)
   drives ``episodes`` training roads; every step is recorded with the student's own
   observation (the ``sensors`` channels and the preview, a stack of ``frame_stack``
   frames) and the teacher's command. Rounds 1 ..: the student of the round before
   drives, and every step it visits is labelled with the teacher's command there
   (the teacher plans along the student's trajectory). The teacher and the student
   see twin envs, seeded alike and stepped with the same actions: the same car on the
   same road, observed in two layouts.
2. **Fit.** The student is fitted on every label so far (the aggregate), warm-started
   from the round before.
3. The last round's student is written as an SB3 PPO run directory (``model.zip``,
   ``config.json``), so :func:`agents.load_policy`, ``roadenv evaluate --model`` and
   PPO's own ``learn`` (a fine-tune) all take it, and is evaluated on the test roads.

**Output and loss.** The teacher's commands sit on their bounds most of the time (a
bilinear damper force over a box: near bang-bang). The network's output ``z`` is linear
and the env clips it to ``[-1, 1]`` (SB3's ``predict`` does the same), so a command on a
bound is reached by any ``z`` beyond it with finite weights. The loss is the squared
distance from ``z`` to the set of outputs the env maps to the teacher's command:
``(z - a)^2`` inside the box, ``max(0, 1 - z)^2`` for a command at +1 and
``max(0, z + 1)^2`` at -1. It is convex in ``z``, zero wherever the env would apply the
teacher's command, and never flat on the wrong side of a bound (the gradient of a
clipped output would be).

**Labelling** is the slow part (the teacher solves a window every step). It runs in
jobs of ``batch_episodes`` roads, on local processes (one per core) or on Ray workers
(``workers="ray"``, a cluster with ``address``). Each job writes its labels to
``labels/round{r}/batch{j}.npz`` through a temporary file and a rename, so a worker
lost mid-run loses only its own unfinished job; a resumed run labels only the jobs
whose file is missing and fits only the rounds whose student is missing.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from roadenv._io import atomic_path
from roadenv.training.presets import REALISTIC_ENV

#: Road seeds of the training roads: round r, episode i of a run seeded s drives road
#: ``TRAIN_SEED + 100_000 s + 1_000 r + i`` (far from the test and tuning seeds).
TRAIN_SEED = 2_000_000
#: The run's own record of its recipe and progress.
IMITATION_JSON = "imitation.json"
#: Environment variable that makes a labelling job die (tests): ``ROUND:BATCH``.
FAULT_ENV = "ROADENV_LABEL_FAULT"


@dataclass(frozen=True)
class ImitationPreset:
    """A DAgger recipe (module docstring).

    Attributes:
        name: the preset's name.
        teacher: the registry name of the teacher (a law with ``predict``).
        teacher_gains: its options (e.g. horizon, iterations).
        teacher_env: the teacher's observation layout.
        env: the student's observation layout (what a car measures).
        train_env: the training roads' options (class, speed, payload, noise...).
        frame_stack: observations the student sees at once (its history).
        net_arch: hidden layer widths (ReLU).
        rounds: labelling rounds (round 0: the teacher drives; then the student).
        episodes: training roads per round; batch_episodes: roads per labelling job.
        epochs, minibatch, learning_rate: the fit of each round (Adam).
    """

    name: str
    teacher: str = "preview_mpc"
    teacher_gains: dict[str, Any] = field(default_factory=dict)
    # The shipped preview (10 points over 3 m, rear preview): the teacher on the true
    # state, the student on the sensors (the realistic layout of models/ppo).
    teacher_env: dict[str, Any] = field(
        default_factory=lambda: {**REALISTIC_ENV, "obs_mode": "full"}
    )
    env: dict[str, Any] = field(default_factory=lambda: dict(REALISTIC_ENV))
    train_env: dict[str, Any] = field(
        default_factory=lambda: {"road_class": "C", "speed_kmh": 70.0}
    )
    frame_stack: int = 3
    net_arch: tuple[int, ...] = (256, 256)
    rounds: int = 4
    episodes: int = 32
    batch_episodes: int = 8
    epochs: int = 30
    minibatch: int = 1024
    learning_rate: float = 1e-3

    def __post_init__(self) -> None:
        from roadenv._validation import check_positive, check_positive_int

        for name in ("frame_stack", "rounds", "episodes", "batch_episodes", "epochs", "minibatch"):
            check_positive_int(name, getattr(self, name))
        check_positive("learning_rate", self.learning_rate)
        if not self.net_arch or any(
            isinstance(w, bool) or not isinstance(w, int) or w < 1 for w in self.net_arch
        ):
            raise ValueError(f"net_arch must be positive layer widths, got {self.net_arch!r}")

    @property
    def batches(self) -> int:
        """Labelling jobs per round."""
        return math.ceil(self.episodes / self.batch_episodes)

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["net_arch"] = list(self.net_arch)
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> ImitationPreset:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"imitation preset: unknown field(s) {', '.join(unknown)}")
        vals = dict(values)
        if "net_arch" in vals:
            vals["net_arch"] = tuple(vals["net_arch"])
        return cls(**vals)

    def student_env(self) -> dict[str, Any]:
        return {**self.train_env, **self.env}

    def teacher_env_kwargs(self) -> dict[str, Any]:
        """The teacher's env: the student's roads and car, the teacher's layout (without the
        sensors' noise, which only the student's observation has)."""
        out = {**self.train_env, **self.teacher_env}
        out.pop("sensor_noise", None)
        if isinstance(self.train_env.get("speed_kmh"), (tuple, list)):
            out["observe_speed"] = True  # the teacher plans at the episode's speed
        return out


#: The shipped recipes.
IMITATION_PRESETS: dict[str, ImitationPreset] = {
    p.name: p
    for p in (
        ImitationPreset(name="mpc-student"),
        ImitationPreset(
            name="mpc-student-general",
            env={**REALISTIC_ENV, "observe_speed": True},
            train_env={
                "road_class": ("B", "C", "D"),
                "speed_kmh": (40.0, 110.0),
                "payload_kg": (0.0, 300.0),
            },
            rounds=4,
            episodes=48,
        ),
    )
}


# ======================================================================================
# The student: an MLP whose input normalisation is part of its first layer
# ======================================================================================
@dataclass
class Student:
    """The network's weights (numpy): ``z = W_L relu(... relu(W_1 x + b_1) ...) + b_L``,
    the input normalisation folded into ``W_1, b_1``; the action is ``clip(z, -1, 1)``."""

    weights: list[np.ndarray]
    biases: list[np.ndarray]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float32)
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w.T + b
            if k < len(self.weights) - 1:
                h = np.maximum(h, 0.0)
        return np.clip(h, -1.0, 1.0).astype(np.float32)

    def save(self, path: Path) -> None:
        arrays = {f"w{k}": w for k, w in enumerate(self.weights)}
        arrays.update({f"b{k}": b for k, b in enumerate(self.biases)})
        with atomic_path(path) as tmp:
            np.savez(tmp, **arrays)

    @classmethod
    def load(cls, path: Path) -> Student:
        with np.load(path) as f:
            n = sum(1 for k in f.files if k.startswith("w"))
            return cls([f[f"w{k}"] for k in range(n)], [f[f"b{k}"] for k in range(n)])


def set_distance_loss(z: Any, target: Any) -> Any:
    """Squared distance from outputs ``z`` to the preimage of ``target`` under the clip
    (module docstring); torch tensors of equal shape, elementwise."""
    import torch

    upper = target >= 1.0 - 1e-6
    lower = target <= -1.0 + 1e-6
    inside = (z - target) ** 2
    return torch.where(
        upper, torch.relu(1.0 - z) ** 2, torch.where(lower, torch.relu(z + 1.0) ** 2, inside)
    )


def _network(n_in: int, net_arch: Sequence[int]) -> Any:
    import torch

    layers: list[Any] = []
    width = n_in
    for h in net_arch:
        layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
        width = h
    layers.append(torch.nn.Linear(width, 4))
    return torch.nn.Sequential(*layers)


def fit_student(
    x: np.ndarray,
    y: np.ndarray,
    preset: ImitationPreset,
    seed: int,
    init: Student | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[Student, dict[str, float]]:
    """Fit the student on inputs ``x`` (n, width) and teacher commands ``y`` (n, 4).

    The inputs are standardised (per channel, from ``x``; a constant channel keeps its
    scale) and the standardisation folded into the first layer of the returned weights.
    ``init`` warm-starts the network (its weights are unfolded with the same statistics).
    Returns the student and its figures on ``x``: the loss, the RMS error of the clipped
    command and the agreement on the saturated commands' signs.
    """
    import torch

    # One thread: a small network gains nothing from more, and OpenMP's spinning threads
    # lose badly on a machine whose cores are busy (the labelling workers).
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    std = np.where(std > 1e-8, std, 1.0)
    net = _network(x.shape[1], preset.net_arch)
    linears = [m for m in net if isinstance(m, torch.nn.Linear)]
    if init is not None:
        with torch.no_grad():
            for k, lin in enumerate(linears):
                w, b = init.weights[k], init.biases[k]
                if k == 0:  # W x + b = (W std) (x - mean) / std + (b + W mean)
                    b = b + w @ mean
                    w = w * std[None, :]
                lin.weight.copy_(torch.as_tensor(w))
                lin.bias.copy_(torch.as_tensor(b))
    xs = torch.as_tensor(((x - mean) / std).astype(np.float32))
    ys = torch.as_tensor(y.astype(np.float32))
    opt = torch.optim.Adam(net.parameters(), lr=preset.learning_rate)
    n = xs.shape[0]
    for epoch in range(preset.epochs):
        order = torch.as_tensor(rng.permutation(n))
        total = 0.0
        for start in range(0, n, preset.minibatch):
            idx = order[start : start + preset.minibatch]
            loss = set_distance_loss(net(xs[idx]), ys[idx]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        if progress is not None and (epoch + 1) % 10 == 0:
            progress(f"  fit epoch {epoch + 1}/{preset.epochs}: loss {total / n:.5f}")
    weights, biases = [], []
    with torch.no_grad():
        for k, lin in enumerate(linears):
            w = lin.weight.numpy().astype(np.float64)
            b = lin.bias.numpy().astype(np.float64)
            if k == 0:
                w = w / std[None, :]
                b = b - w @ mean
            weights.append(w.astype(np.float32))
            biases.append(b.astype(np.float32))
        z = net(xs)
        loss = float(set_distance_loss(z, ys).mean())
    student = Student(weights, biases)
    a = student(x)
    sat = np.abs(y) >= 1.0 - 1e-6
    figures = {
        "loss": loss,
        "rms_error": float(np.sqrt(np.mean((a - y) ** 2))),
        "saturated_sign_agreement": float(np.mean(np.sign(a[sat]) == np.sign(y[sat])))
        if sat.any()
        else 1.0,
        "saturated_fraction": float(sat.mean()),
    }
    return student, figures


# ======================================================================================
# Labelling
# ======================================================================================
@dataclass(frozen=True)
class LabelJob:
    """One labelling job: roads ``first_seed ..`` of ``round`` driven by ``student``
    (None: the teacher drives), written to ``out``."""

    preset: dict[str, Any]
    round: int
    index: int
    first_seed: int
    episodes: int
    student: str | None
    out: str


def label_batch(job: LabelJob) -> str:
    """Drive and label one job's roads (module docstring); write its npz; return its path.

    The file holds, per step and road (steps, roads, ...): ``x`` the student's input
    (the frame stack), ``obs`` the student's observation, ``teacher`` the teacher's
    command, ``action`` the command applied, ``reward`` and ``valid`` (False after an
    episode ended early), and ``last_obs`` (roads, d), ``seeds`` (roads,).
    """
    import numba

    numba.set_num_threads(1)
    fault = os.environ.get(FAULT_ENV)
    from agents import make_agent
    from agents.policy import stack_frames
    from roadenv.envs.vector import RoadRideVectorEnv

    preset = ImitationPreset.from_dict(job.preset)
    n = job.episodes
    teacher_env = RoadRideVectorEnv(n, **preset.teacher_env_kwargs())
    student_env = RoadRideVectorEnv(n, **preset.student_env())
    teacher = make_agent(preset.teacher, teacher_env, **preset.teacher_gains)
    student = Student.load(Path(job.student)) if job.student else None
    obs_t, _ = teacher_env.reset(seed=job.first_seed)
    obs_s, _ = student_env.reset(seed=job.first_seed)
    steps = teacher_env.config.n_steps
    d = obs_s.shape[1]
    rec = {
        "x": np.zeros((steps, n, d * preset.frame_stack), np.float32),
        "obs": np.zeros((steps, n, d), np.float32),
        "teacher": np.zeros((steps, n, 4), np.float32),
        "action": np.zeros((steps, n, 4), np.float32),
        "reward": np.zeros((steps, n)),
        "valid": np.zeros((steps, n), bool),
    }
    alive = np.ones(n, dtype=bool)
    stack = None
    t_state = None
    for k in range(steps):
        if fault == f"{job.round}:{job.index}" and k == steps // 2:
            os._exit(17)  # a worker lost mid-job (tests)
        start = np.full(n, k == 0)
        x, stack = stack_frames(obs_s, stack, start, preset.frame_stack)
        a_teacher, t_state = teacher.predict(obs_t, t_state, start)
        action = a_teacher if student is None else student(x)
        rec["x"][k], rec["obs"][k] = x, obs_s
        rec["teacher"][k], rec["action"][k] = a_teacher, action
        rec["valid"][k] = alive
        obs_t, _, term_t, trunc_t, _ = teacher_env.step(action)
        obs_s, reward, term, trunc, _ = student_env.step(action)
        rec["reward"][k] = np.where(alive, reward, 0.0)
        alive &= ~(term | trunc)
        if not alive.any():
            break
    out = Path(job.out)
    with atomic_path(out) as tmp:
        np.savez(
            tmp,
            **rec,
            last_obs=obs_s,
            seeds=np.arange(job.first_seed, job.first_seed + n),
        )
    return str(out)


def _label_local(jobs: list[LabelJob], workers: int, say: Callable[[str], None]) -> None:
    """Run the jobs on local processes, at most ``workers`` at once, each job a process of
    its own (spawned: it imports the library afresh), so a process that dies loses its
    own job only: the others run on and write their labels.

    Raises:
        RuntimeError: after every job has run, naming the jobs whose process died.
    """
    import multiprocessing as mp

    if workers <= 1:
        for i, job in enumerate(jobs):
            label_batch(job)
            say(f"  labels {i + 1}/{len(jobs)}: {job.out}")
        return
    ctx = mp.get_context("spawn")
    waiting = list(jobs)
    running: list[tuple[Any, LabelJob]] = []
    failed: list[str] = []
    done = 0
    while waiting or running:
        while waiting and len(running) < workers:
            job = waiting.pop(0)
            proc = ctx.Process(target=label_batch, args=(job,))
            proc.start()
            running.append((proc, job))
        proc, job = running[0]
        for p, j in running:  # the first to end
            if not p.is_alive():
                proc, job = p, j
                break
        proc.join(timeout=None if len(running) == 1 else 0.2)
        if proc.exitcode is None:
            continue
        running.remove((proc, job))
        done += 1
        if proc.exitcode == 0 and Path(job.out).is_file():
            say(f"  labels {done}/{len(jobs)}: {job.out}")
        else:
            failed.append(f"round {job.round} job {job.index} (exit code {proc.exitcode})")
            say(f"  labels {done}/{len(jobs)}: {job.out} FAILED (exit code {proc.exitcode})")
    if failed:
        raise RuntimeError(
            f"labelling: the process of {', '.join(failed)} died; its labels are missing, the "
            "others are written; --resume labels only the missing jobs"
        )


def _label_ray(jobs: list[LabelJob], address: str | None, say: Callable[[str], None]) -> None:
    """Run the jobs as Ray tasks (one CPU each), locally or on the cluster at ``address``."""
    import ray

    if not ray.is_initialized():
        ray.init(
            address=address,
            include_dashboard=False,
            log_to_driver=False,
            **({} if address else {"_node_ip_address": "127.0.0.1"}),
        )
    task = ray.remote(num_cpus=1, max_retries=0)(label_batch)
    pending = [task.remote(job) for job in jobs]
    done = 0
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        done += 1
        say(f"  labels {done}/{len(jobs)}: {ray.get(ready[0])}")


def load_labels(paths: Sequence[Path]) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """The valid (input, teacher command) pairs of label files, and their driving figures
    (reward per step of the policy that drove, labels)."""
    xs, ys, rewards = [], [], []
    for p in paths:
        with np.load(p) as f:
            valid = f["valid"]
            xs.append(f["x"][valid])
            ys.append(f["teacher"][valid])
            rewards.append(f["reward"][valid])
    r = np.concatenate(rewards)
    return (
        np.concatenate(xs),
        np.concatenate(ys),
        {"labels": int(r.size), "reward": float(r.mean())},
    )


# ======================================================================================
# The run
# ======================================================================================
@dataclass
class ImitationRun:
    """One DAgger run in ``run_dir`` (see :func:`run_imitation`)."""

    run_dir: Path
    preset: ImitationPreset
    seed: int

    def labels_dir(self, r: int) -> Path:
        return self.run_dir / "labels" / f"round{r}"

    def label_path(self, r: int, j: int) -> Path:
        return self.labels_dir(r) / f"batch{j:03d}.npz"

    def student_path(self, r: int) -> Path:
        return self.run_dir / "students" / f"round{r}.npz"

    def jobs(self, r: int) -> list[LabelJob]:
        p = self.preset
        out = []
        for j in range(p.batches):
            first = j * p.batch_episodes
            count = min(p.batch_episodes, p.episodes - first)
            out.append(
                LabelJob(
                    preset=p.to_dict(),
                    round=r,
                    index=j,
                    first_seed=TRAIN_SEED + 100_000 * self.seed + 1_000 * r + first,
                    episodes=count,
                    student=str(self.student_path(r - 1)) if r > 0 else None,
                    out=str(self.label_path(r, j)),
                )
            )
        return out


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")


def run_imitation(
    preset: ImitationPreset,
    run_dir: Path,
    seed: int = 0,
    resume: bool = False,
    workers: int | str = "local",
    address: str | None = None,
    n_procs: int | None = None,
    say: Callable[[str], None] = print,
) -> ImitationRun:
    """Run (or resume) the DAgger recipe of ``preset`` in ``run_dir``.

    Args:
        workers: ``"local"`` (processes, ``n_procs`` of them, default one per core) or
            ``"ray"`` (Ray tasks; ``address`` a cluster's, None for a local Ray).
        resume: continue the run in ``run_dir`` (its recipe must be ``preset``'s).

    Raises:
        ValueError: ``run_dir`` holds another run (without ``resume``) or another recipe.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if workers not in ("local", "ray"):
        raise ValueError(f"workers must be 'local' or 'ray', got {workers!r}")
    record = run_dir / IMITATION_JSON
    doc = {"preset": preset.to_dict(), "seed": seed}
    if record.is_file():
        saved = json.loads(record.read_text())
        if not resume:
            raise ValueError(
                f"{run_dir} holds a run already; resume it with --resume {run_dir}, or give "
                "another --run-dir"
            )
        if saved.get("preset") != doc["preset"] or saved.get("seed") != seed:
            raise ValueError(f"{record}: the run was started with another recipe or seed")
        doc = saved
    elif resume:
        raise ValueError(f"--resume {run_dir}: no {IMITATION_JSON} there")
    doc.setdefault("rounds", [])
    _write_json(record, doc)
    run = ImitationRun(run_dir, preset, seed)
    procs = n_procs if n_procs is not None else (os.cpu_count() or 1)
    student: Student | None = None
    for r in range(preset.rounds):
        if run.student_path(r).is_file():
            student = Student.load(run.student_path(r))
            continue
        todo = [job for job in run.jobs(r) if not Path(job.out).is_file()]
        who = "the teacher" if r == 0 else f"the round-{r - 1} student"
        say(
            f"round {r + 1}/{preset.rounds}: {who} drives {preset.episodes} roads "
            f"({len(todo)} of {preset.batches} labelling jobs to run)"
        )
        t0 = time.perf_counter()
        if todo:
            if workers == "ray":
                _label_ray(todo, address, say)
            else:
                _label_local(todo, procs, say)
        label_s = time.perf_counter() - t0
        paths = [run.label_path(q, j) for q in range(r + 1) for j in range(preset.batches)]
        x, y, _ = load_labels(paths)
        _, _, this = load_labels([run.label_path(r, j) for j in range(preset.batches)])
        t1 = time.perf_counter()
        student, figures = fit_student(x, y, preset, seed + r, init=student, progress=say)
        fit_s = time.perf_counter() - t1
        student.save(run.student_path(r))
        entry = {
            "round": r,
            "driver": "teacher" if r == 0 else f"student{r - 1}",
            "driver_reward_per_step": this["reward"],
            "labels": this["labels"],
            "aggregate_labels": int(len(y)),
            "label_seconds": label_s,
            "fit_seconds": fit_s,
            **figures,
        }
        doc["rounds"] = [e for e in doc["rounds"] if e["round"] != r] + [entry]
        _write_json(record, doc)
        say(
            f"round {r + 1}: {who} drove {this['reward']:.4f}/step; fitted on "
            f"{len(y):,} labels: RMS error {figures['rms_error']:.3f}, saturated signs "
            f"{100 * figures['saturated_sign_agreement']:.1f} % "
            f"({label_s:.0f} s labelling, {fit_s:.0f} s fitting)"
        )
    assert student is not None
    write_sb3_run(run_dir, student, preset, seed)
    return run


# ======================================================================================
# The student as an SB3 run directory
# ======================================================================================
def write_sb3_run(run_dir: Path, student: Student, preset: ImitationPreset, seed: int) -> Path:
    """Write ``model.zip`` (an SB3 PPO whose actor is the student) and ``config.json``.

    The actor's mean is the student's ``z`` (SB3's deterministic ``predict`` clips it to
    the action box, as the env does); the critic is untrained (a PPO fine-tune learns it).
    """
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    from roadenv.envs.config import make_config
    from roadenv.envs.observation import observation_names

    width = len(observation_names(make_config(**preset.student_env()))) * preset.frame_stack

    class _Spaces(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (width,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)

        def reset(self, *, seed=None, options=None):  # type: ignore[no-untyped-def]
            return np.zeros(width, np.float32), {}

        def step(self, action):  # type: ignore[no-untyped-def]
            return np.zeros(width, np.float32), 0.0, False, False, {}

    model = PPO(
        "MlpPolicy",
        _Spaces(),
        seed=seed,
        device="cpu",
        policy_kwargs={
            "net_arch": {"pi": list(preset.net_arch), "vf": [64, 64]},
            "activation_fn": torch.nn.ReLU,
            "log_std_init": -3.0,
        },
    )
    pi = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for lin, w, b in zip(
            [*pi, model.policy.action_net], student.weights, student.biases, strict=True
        ):
            lin.weight.copy_(torch.as_tensor(w))
            lin.bias.copy_(torch.as_tensor(b))
    run_dir.mkdir(parents=True, exist_ok=True)
    with atomic_path(run_dir / "model.zip") as tmp:
        model.save(str(tmp))
    config = {
        "config_version": 1,
        "algo": "ppo",
        "preset": preset.name,
        "hyperparameters": {
            "name": preset.name,
            "net_arch": list(preset.net_arch),
            "activation": "relu",
            "normalize": None,
            "frame_stack": preset.frame_stack,
            "action_repeat": 1,
            "env": dict(preset.env),
            "imitation": preset.to_dict(),
        },
        "env_kwargs": dict(preset.env),
        "seed": seed,
    }
    _write_json(run_dir / "config.json", config)
    return run_dir
