"""``roadenv evaluate``: classical laws and trained policies on the same roads, with statistics.

Examples::

    roadenv evaluate --agents all --episodes 50 --seed 0 \\
        --conditions C:70,B:100,D:50 --out results/baselines
    roadenv evaluate --agents passive,skyhook --model runs/ppo_0 --episodes 20 --out results/ppo
    roadenv evaluate --agents skyhook --road-class C --speed-kmh 70 \\
        --road-class D --speed-kmh 50 --out results/x
    roadenv evaluate --agents all --model models/ppo --road-file scan.crg --speed-kmh 50 \\
        --episodes 50 --out results/scan
    roadenv evaluate --agents passive,lqr --model ppo=models/ppo-seeds/* --out results/seeds
    roadenv evaluate --agents passive --model mine=my_model.zip --model-algo sac \\
        --model-env obs_mode=full --out results/mine

Conditions: ``--conditions CLASS:KMH,...`` or repeated ``--road-class``/``--speed-kmh``
(paired in order; a single value of one pairs with every value of the other); default
the paper's C at 70 km/h. ``--road-file PATH`` (repeatable) drives a measured road
(.crg, or a measured .csv/.npz) instead, at each ``--speed-kmh`` (default 70): episode
i of every agent starts at the same offset on it, drawn from seed + i. Every name,
model path, road file and option is checked before any episode runs: a bad one is a
one-line error (exit 2) and nothing is written.
Writes OUT/results.md, results.csv, results.json, episodes.csv and the figures,
each atomically, and prints the markdown tables; ``--objectives`` adds each agent's
MORoadRide-v0 objectives (objectives.md, objectives.csv) and every agent on the
comfort / tyre-load objective plane (objectives_comfort_vs_tyre.png).

Several runs of one recipe (``train.py --seeds 0,1,2,3,4`` writes ``RUN_DIR/seed<S>``)
are one agent, a seed group: ``--model [NAME=]PATH [PATH ...]`` takes every path after
the option (a shell-expanded glob), a quoted glob (expanded here), or a directory that
holds ``seed*/`` run directories. Paths beside the runs that are not run directories
(a ``seeds.md``) are skipped; a glob that matches no run is an error. The group's runs
are sorted by path (numbers in order: seed2 before seed10), whatever form named them;
the group is named after the directory that holds them unless ``NAME=`` is given. Each
run drives the same roads; the tables show the interquartile mean over the runs with
its 95 % bootstrap interval over runs and roads, and the runs one by one
(:class:`roadenv.evaluation.harness.SeedGroup`). One run is a plain agent, as before.

A plain SB3 ``model.save()`` zip with no ``config.json`` beside it needs what that
file would hold: ``--model-algo`` (ppo, sac, tqc, crossq) and a ``--model-env
KEY=VALUE`` for each RoadRide-v0 option it trained with (its observation layout); a
``vecnormalize.pkl`` beside it normalises its observations.

``oracle`` among the agents adds the non-causal semi-active optimum on every road
(:mod:`roadenv.evaluation.oracle`, warm-started from ``--oracle-warm-start``, tuned
``lqr`` by default), each agent's ``gap_closed``, and OUT/oracle_actions.npz::

    roadenv evaluate --agents passive,skyhook,lqr,oracle --episodes 20 --out results/oracle

``--oracle-from DIR`` replays the oracle saved in an earlier run's DIR instead of
solving it again (minutes per road), on the same roads and car; the observation's
options (``sensor_noise``, ``preview_noise``, the layout) may differ::

    roadenv evaluate --agents passive,preview_lqr_kf,oracle --oracle-from results/oracle \
        --env-kwarg sensor_noise=0.02 --episodes 20 --out results/noisy
"""

from __future__ import annotations

import argparse
import glob
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roadenv.evaluation.harness import (
    DEFAULT_CONDITIONS,
    ActiveBound,
    check_conditions,
    parse_conditions,
)
from roadenv.evaluation.oracle import DEFAULT_MAXITER, DEFAULT_WARM_START, ORACLE
from roadenv.evaluation.results import is_road_file
from roadenv.evaluation.seeds import check_evaluation_seeds
from roadenv.rundir import ALGOS, CONFIG_JSON, bare_model_zip


def active_bound_function() -> ActiveBound | None:
    """The active limit per condition for results.json's ``active_bound_reward``:
    :func:`agents.active_limit.active_bound_reward` (the optimal active suspension with the
    shipped policies' 3 m preview, in closed form for the condition's ISO spectrum)."""
    from agents.active_limit import active_bound_reward

    return active_bound_reward


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``evaluate`` subcommand."""
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate classical laws and trained policies on the same roads",
        description=(
            "Drive every agent over the same N roads per condition (env i seeded SEED + i), "
            "then write per-condition tables (mean, 95 % CI, change vs nominal passive, paired "
            "t-test), a summary table, CSV, JSON and figures."
        ),
    )
    from agents.registry import AGENTS

    p.add_argument(
        "--agents",
        default="",
        help=f"comma-separated laws of the registry ({', '.join(AGENTS)}) or 'all', and 'oracle' "
        "(the non-causal semi-active optimum on each road; not in 'all'); passive is "
        "always included",
    )
    p.add_argument(
        "--oracle-warm-start",
        default=DEFAULT_WARM_START,
        metavar="AGENT",
        help=f"the agent whose commands start the oracle's optimisation: a law or a --model "
        f"name ({DEFAULT_WARM_START})",
    )
    p.add_argument(
        "--oracle-maxiter",
        type=int,
        default=DEFAULT_MAXITER,
        help=f"L-BFGS-B iterations of the oracle per road ({DEFAULT_MAXITER})",
    )
    p.add_argument(
        "--oracle-from",
        metavar="DIR",
        help="replay the oracle saved by an earlier evaluation (its --out DIR) instead of "
        "solving it: the same roads and car, observation options may differ; 'oracle' "
        "must be among --agents",
    )
    p.add_argument(
        "--model",
        action="append",
        nargs="+",
        default=[],
        metavar="[NAME=]PATH",
        help="a trained SB3 policy: run directory or its model.zip (repeatable), or a "
        "plain model.save() zip with --model-algo and --model-env; named "
        "after the run directory unless NAME= is given. Several paths, a glob (quoted or "
        "expanded by the shell) or a directory of seed*/ runs make one agent of the runs "
        "(a seed group: IQM and 95 %% bootstrap interval over the runs and roads), named "
        "after the directory that holds them",
    )
    p.add_argument(
        "--model-algo",
        choices=ALGOS,
        default=None,
        help="the algorithm of a --model that is a plain SB3 model.save() zip, with no "
        "config.json beside it",
    )
    p.add_argument(
        "--model-env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a RoadRide-v0 option such a zip trained with (its observation layout), "
        "typed as train.py's --env-kwarg (repeatable), e.g. obs_mode=full, "
        "preview_points=10; both options stand for the zip's config.json",
    )
    p.add_argument("--episodes", type=int, default=50, help="roads per agent and condition (50)")
    p.add_argument("--seed", type=int, default=0, help="road seed of episode 0 (0); not 1000-1999")
    p.add_argument(
        "--conditions",
        default=None,
        help="CLASS:KMH pairs, comma-separated, e.g. C:70,B:100,D:50",
    )
    p.add_argument("--road-class", action="append", default=[], help="ISO 8608 class (repeatable)")
    p.add_argument(
        "--speed-kmh", action="append", default=[], type=float, help="speed (repeatable)"
    )
    p.add_argument(
        "--road-file",
        action="append",
        default=[],
        metavar="PATH",
        help="a measured road (.crg, or a measured .csv/.npz) instead of the random one, "
        "driven at each --speed-kmh (repeatable); not with --road-class or --conditions",
    )
    p.add_argument(
        "--episode-seconds",
        type=float,
        default=None,
        help="episode length [s] (env default 10)",
    )
    p.add_argument(
        "--env-kwarg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an extra RoadRide-v0 option for every agent, laws and models alike (repeatable), "
        "e.g. sensor_noise=0.02, preview_noise=0.002, payload_kg=300, damper_lag=0.02; the "
        "value is read as JSON (a number, true/false, a list for a range), else as a string. "
        "Not the agents' own layout options (obs_mode, preview_*, observe_speed, control_hz) "
        "nor the conditions' (road_class, speed_kmh, road_file)",
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--objectives",
        action="store_true",
        help="also write each agent's MORoadRide-v0 objectives (objectives.md, objectives.csv) "
        "and the figure of every agent on the comfort / tyre-load objective plane",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def conditions_from_args(args: argparse.Namespace) -> list[tuple[str, float]]:
    """The (class, speed) pairs of ``--conditions`` or ``--road-class``/``--speed-kmh``."""
    classes = [str(c) for c in args.road_class]  # either case: the env's config checks them
    speeds = [float(v) for v in args.speed_kmh]
    files = [str(f) for f in args.road_file]
    if files:
        if classes or args.conditions is not None:
            raise ValueError("give either --road-file or --road-class/--conditions, not both")
        for f in files:
            if not is_road_file(f):
                raise ValueError(f"--road-file must end in .crg, .csv or .npz, got {f!r}")
        speeds = speeds or [DEFAULT_CONDITIONS[0][1]]
        return check_conditions([(f, v) for f in files for v in speeds])
    if args.conditions is not None:
        if classes or speeds:
            raise ValueError("give either --conditions or --road-class/--speed-kmh, not both")
        return parse_conditions(args.conditions)
    if not classes and not speeds:
        return list(DEFAULT_CONDITIONS)
    if not classes:
        classes = [DEFAULT_CONDITIONS[0][0]]
    if not speeds:
        speeds = [DEFAULT_CONDITIONS[0][1]]
    if len(classes) == 1:
        classes = classes * len(speeds)
    if len(speeds) == 1:
        speeds = speeds * len(classes)
    if len(classes) != len(speeds):
        raise ValueError(
            f"--road-class and --speed-kmh pair in order: got {len(classes)} classes and "
            f"{len(speeds)} speeds"
        )
    return check_conditions(list(zip(classes, speeds, strict=True)))


def env_kwargs_from_args(pairs: list[str]) -> dict[str, Any]:
    """The options of ``--env-kwarg KEY=VALUE`` (JSON values, else strings; lists as tuples).

    Raises:
        ValueError: a pair without ``=``, a key given twice, or a key that an agent's layout
            or a condition sets (naming the option that sets it instead).
    """
    import json

    from roadenv.envs.observation import LAYOUT_OPTIONS
    from roadenv.evaluation.harness import CONDITION_KEYS

    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = str(pair).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--env-kwarg must be KEY=VALUE, e.g. sensor_noise=0.02; got {pair!r}")
        if key in out:
            raise ValueError(f"--env-kwarg {key} is given twice")
        if key in LAYOUT_OPTIONS:
            raise ValueError(
                f"--env-kwarg {key}: the observation layout is each agent's own (a law's default "
                "options, a model's training options) and stays fixed; evaluate under noise, "
                "payload or damper options instead"
            )
        if key in CONDITION_KEYS:
            raise ValueError(f"--env-kwarg {key}: set by the conditions; use --conditions")
        if key == "episode_seconds":
            raise ValueError("--env-kwarg episode_seconds: use --episode-seconds")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        out[key] = tuple(value) if isinstance(value, list) else value
    return out


def agent_names_from_args(text: str) -> list[str]:
    """Names of ``--agents`` ('all' = every classical law; 'oracle'), checked against the registry."""
    from agents.registry import AGENTS, check_agent_name

    names: list[str] = []
    for part in str(text).split(","):
        name = part.strip()
        if not name:
            continue
        if name == ORACLE:
            if name not in names:
                names.append(name)
            continue
        for n in list(AGENTS) if name == "all" else [check_agent_name(name)]:
            if n not in names:
                names.append(n)
    return names


@dataclass(frozen=True)
class ModelSpec:
    """One ``--model``: the agent's name and its runs, (run name, path) sorted by path.

    One run is a plain agent; two or more are a seed group
    (:class:`roadenv.evaluation.harness.SeedGroup`).
    """

    name: str
    runs: tuple[tuple[str, str], ...]
    #: The config document of the runs that are plain model zips (``--model-algo``).
    config: dict[str, Any] | None = None

    @property
    def is_group(self) -> bool:
        return len(self.runs) > 1

    def config_of(self, path: str) -> dict[str, Any] | None:
        """The config document to load the run ``path`` with: this spec's for a plain
        model zip, None for a run with its own config."""
        return self.config if bare_model_zip(path) else None


def _natural_key(path: Path) -> list[Any]:
    """Sort key of a path with its numbers in order (seed2 before seed10)."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(path))]


def _is_run(path: Path) -> bool:
    """Whether ``path`` is laid out as a run (a model zip, or a directory with a model, a
    config.json or rl-zoo3's files); a broken run is one too (its check names the fault)."""
    from roadenv.rundir import CONFIG_JSON, MODEL_ZIP, RunDirError, find_zoo_run

    if path.is_file():
        return path.suffix.lower() == ".zip"
    if not path.is_dir():
        return False
    if (path / MODEL_ZIP).is_file() or (path / CONFIG_JSON).is_file():
        return True
    try:
        return find_zoo_run(path) is not None
    except RunDirError:
        return True


def _seed_runs(path: Path) -> list[Path]:
    """The ``seed*/`` run directories in ``path`` (as ``train.py --seeds`` writes them)."""
    if not path.is_dir() or _is_run(path):
        return []
    return sorted((d for d in path.glob("seed*") if d.is_dir() and _is_run(d)), key=_natural_key)


def _nested_group_error(path: str, pattern: str | None = None) -> ValueError:
    where = f" (matched by {pattern!r})" if pattern is not None else ""
    return ValueError(
        f"--model: {path!r}{where} is a directory of seed runs; give it as a --model of its own"
    )


def model_config_from_args(args: argparse.Namespace) -> dict[str, Any] | None:
    """The config document of ``--model-algo`` and ``--model-env`` (None without them)."""
    if args.model_algo is None:
        if args.model_env:
            raise ValueError("--model-env needs --model-algo (the zip's algorithm)")
        return None
    from roadenv.training.config import parse_env_kwargs

    try:
        env_kwargs = parse_env_kwargs(list(args.model_env))
    except TypeError as exc:  # an unknown option
        raise ValueError(f"--model-env: {exc}") from exc
    return {"algo": args.model_algo, "env_kwargs": env_kwargs}


def _bare_zip_error(path: Path) -> ValueError:
    return ValueError(
        f"--model {str(path)!r} is a model zip with no {CONFIG_JSON} beside it (a plain SB3 "
        "model.save() file): give its algorithm and the RoadRide-v0 options it trained "
        "with, --model-algo ALGO --model-env KEY=VALUE ..., or write "
        f"{path.parent / CONFIG_JSON} holding "
        '{"algo": "ppo", "env_kwargs": {"obs_mode": "full", "preview_points": 10}} '
        "with its algorithm and options (env_kwargs {} for the default env)"
    )


def expand_model(tokens: list[str], config: dict[str, Any] | None = None) -> ModelSpec:
    """The :class:`ModelSpec` of one ``--model [NAME=]PATH [PATH ...]``, every run checked
    (not loaded yet).

    A path with glob characters (that does not exist as it is) is expanded (sorted);
    several paths, or a glob's matches, keep the runs and skip what is not laid out as
    a run (a ``seeds.md`` beside them); a lone directory holding ``seed*/`` runs means
    all of them.

    Raises:
        ValueError: a glob matching no run, no run at all, a run given twice, a
            directory of seed runs among other paths, runs in different directories
            without ``NAME=``; FileNotFoundError / ValueError from the run checks.
    """
    from agents.policy import check_policy_path, resolve_run

    if not tokens:
        raise ValueError("--model needs a path")
    name, sep, first = tokens[0].partition("=")
    if not sep:
        name, first = "", tokens[0]
    if not first:
        raise ValueError(f"--model {tokens[0]!r}: give a path after NAME=")
    paths = [first, *tokens[1:]]
    several = len(paths) > 1
    found: list[Path] = []
    seed_parent: Path | None = None
    expanded = several
    for text in paths:
        if glob.has_magic(text) and not Path(text).exists():  # run[1] may be a name
            expanded = True
            matches = [Path(m) for m in sorted(glob.glob(text))]
            for m in matches:
                if not _is_run(m) and _seed_runs(m):
                    raise _nested_group_error(str(m), text)
            runs = [m for m in matches if _is_run(m)]
            if not runs:
                raise ValueError(
                    f"--model: the pattern {text!r} matches no run directory or model zip"
                )
            found += runs
            continue
        path = Path(text)
        if _is_run(path) or not path.exists():
            found.append(path)  # a missing path fails its check below, naming it
        elif several:
            if _seed_runs(path):
                raise _nested_group_error(text)
            # not a run (a seeds.md beside the runs of a shell-expanded glob): skipped
        elif _seed_runs(path):
            seed_parent = path
            found += _seed_runs(path)
        else:
            found.append(path)  # fails its check below (not a run directory)
    if not found:
        raise ValueError(f"--model {' '.join(tokens)}: none of these paths holds a run")
    runs_by_dir: dict[Path, str] = {}
    for path in found:
        bare = bare_model_zip(path)
        if bare and config is None:
            raise _bare_zip_error(path)
        check_policy_path(path, config if bare else None)
        # A plain zip is a run of its own (several may lie in one directory).
        run_dir = (path.with_suffix("") if bare else resolve_run(path)[0]).resolve()
        if run_dir in runs_by_dir:
            raise ValueError(f"--model: the run {str(run_dir)!r} is given twice")
        runs_by_dir[run_dir] = str(path)
    dirs = sorted(runs_by_dir, key=_natural_key)
    if not name:
        if not expanded and seed_parent is None:
            name = dirs[0].name  # one plain path, named as before
        elif seed_parent is not None:
            name = seed_parent.resolve().name
        elif len({d.parent for d in dirs}) == 1:
            name = dirs[0].parent.name
        else:
            raise ValueError(
                f"--model {' '.join(tokens)}: the runs lie in different directories; name "
                "the agent with --model NAME=PATH ..."
            )
    if len(dirs) == 1:
        return ModelSpec(name, ((dirs[0].name, runs_by_dir[dirs[0]]),), config)
    common = Path(os.path.commonpath([str(d) for d in dirs]))
    run_names = [d.relative_to(common).as_posix() for d in dirs]
    if len(set(run_names)) < len(run_names) or "." in run_names:
        run_names = [d.as_posix() for d in dirs]
    runs = tuple(zip(run_names, (runs_by_dir[d] for d in dirs), strict=True))
    return ModelSpec(name, runs, config)


def models_from_args(
    specs: list[list[str]] | list[str], taken: list[str], config: dict[str, Any] | None = None
) -> list[ModelSpec]:
    """The :class:`ModelSpec` of each ``--model`` (see :func:`expand_model`), the runs
    checked (not loaded yet) and the names distinct from ``taken`` and from each other.
    ``config``: the document of the runs that are plain model zips
    (:func:`model_config_from_args`); an error if no run is one."""
    out: list[ModelSpec] = []
    for spec in specs:
        model = expand_model([spec] if isinstance(spec, str) else list(spec), config)
        if model.name in taken or model.name in (m.name for m in out):
            raise ValueError(f"agent name {model.name!r} is given twice; use --model NAME=PATH")
        out.append(model)
    if config is not None and not any(bare_model_zip(p) for m in out for _, p in m.runs):
        raise ValueError(
            f"--model-algo and --model-env are for a --model that is a model zip with no "
            f"{CONFIG_JSON} beside it, and no --model is one"
        )
    return out


def run(args: argparse.Namespace) -> int:
    """Check everything, load the agents, evaluate, write the files, print the tables."""
    names = agent_names_from_args(args.agents)
    models = models_from_args(list(args.model), names, model_config_from_args(args))
    if not names and not models:
        raise ValueError("nothing to evaluate: give --agents and/or --model")
    check_evaluation_seeds(args.seed, args.episodes)
    conditions = conditions_from_args(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory, got the file {str(out)!r}")
    env_options: dict[str, Any] = env_kwargs_from_args(list(args.env_kwarg))
    if args.episode_seconds is not None:
        env_options["episode_seconds"] = args.episode_seconds
    from agents import check_agent_name, default_env_options, load_policy, make_agent
    from roadenv.envs.config import make_config
    from roadenv.evaluation import Oracle, SeedGroup, evaluate, save, to_markdown
    from roadenv.evaluation.harness import sensor_options
    from roadenv.evaluation.oracle import SavedOracle

    make_config(**env_options, **({"preview_points": 1} if "preview_noise" in env_options else {}))
    # (a bad option fails here; preview_noise is checked as the previewing agents' option)
    warm = str(args.oracle_warm_start)
    model_names = [m.name for m in models]
    if ORACLE in names and warm not in model_names:
        check_agent_name(warm)
    for m in models:
        if ORACLE in names and m.name == warm and m.is_group:
            raise ValueError(
                f"--oracle-warm-start {warm!r} is a seed group of {len(m.runs)} runs; start "
                "the oracle from a law or a --model of one run"
            )
    if isinstance(args.oracle_maxiter, bool) or args.oracle_maxiter < 1:
        raise ValueError(f"--oracle-maxiter must be an integer >= 1, got {args.oracle_maxiter}")
    # Each law is bound to the layout its channels come in (the harness re-binds it to
    # every condition's env).
    pool: dict[str, Any] = {
        name: make_agent(
            name, make_config(**sensor_options({**env_options, **default_env_options(name)}))
        )
        for name in names
        if name != ORACLE
    }
    for m in models:
        if m.is_group:
            pool[m.name] = SeedGroup(
                {
                    run: load_policy(path, name=f"{m.name}/{run}", config=m.config_of(path))
                    for run, path in m.runs
                }
            )
        else:
            path = m.runs[0][1]
            pool[m.name] = load_policy(path, name=m.name, config=m.config_of(path))
    if args.oracle_from is not None and ORACLE not in names:
        raise ValueError("--oracle-from replays the oracle: add 'oracle' to --agents")
    if args.oracle_from is not None:
        pool[ORACLE] = SavedOracle(args.oracle_from)
    elif ORACLE in names:
        pool[ORACLE] = Oracle(
            warm_start=pool[warm] if warm in model_names else warm,
            maxiter=args.oracle_maxiter,
        )
    result = evaluate(
        pool,
        episodes=args.episodes,
        seed=args.seed,
        conditions=conditions,
        env_options=env_options,
        progress=not args.no_progress,
        active_bound=active_bound_function(),
    )
    written = save(result, out, plots=not args.no_plots, objectives=args.objectives)
    print(to_markdown(result))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
