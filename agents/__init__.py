"""Controllers for RoadRide-v0: passive dampers, classical laws, MPC, trained policies.

The classical semi-active laws (:mod:`agents.laws`: skyhook, groundhook, ADD and
their hybrids; :mod:`agents.lqr`, :mod:`agents.preview`, :mod:`agents.kalman`: the
clipped LQR, with a road preview, fed by a Kalman filter; :mod:`agents.schedule`: a
law scheduled on the speed), the receding-horizon MPC (:mod:`agents.mpc`), trained
SB3 policies (:mod:`agents.policy`; residual ones over a law: :mod:`agents.residual`),
all made by name in :mod:`agents.registry`; and the active limit
(:mod:`agents.active_limit`), the expected reward of the optimal active suspension.

Every controller is bound to the observation layout it reads, by channel name, and has
SB3's ``predict(observation, state=None, episode_start=None, deterministic=True) ->
(actions, state)`` on one observation or a batch, a ``name``, its ``observation_names``
and the ``env_options`` that reproduce them::

    import gymnasium as gym
    from agents import make_agent, load_policy

    env = gym.make("RoadRide-v0")
    sky = make_agent("skyhook", env)              # tuned gains from agents/tuned_gains.json
    sky = make_agent("skyhook", env, c_sky=3000)
    lqr = make_agent("lqr", gym.make("RoadRide-v0", obs_mode="full"))
    kf = make_agent("preview_lqr_kf", gym.make("RoadRide-v0", preview_points=10,
                    preview_distance=3.0, preview_rear=True))  # stateful: pass predict's state
    mpc = make_agent("preview_mpc", gym.make("RoadRide-v0", obs_mode="full",
                     preview_points=10, preview_distance=3.0, preview_rear=True))
    ppo = load_policy("runs/ppo_seed0")           # bound to the layout it was trained on
    # A residual policy (agents.residual) rebuilds its law and carries its memory in
    # predict's state, like preview_lqr_kf.

Laws: see ``docs/baselines.md``. The active limit of a condition (the optimal active
suspension with the same preview): :func:`agents.active_limit.active_bound_reward`.
"""

from agents.active_limit import ActiveBound, active_bound, active_bound_reward
from agents.base import (
    Controller,
    Policy,
    bind_channels,
    layout_options_from_names,
    resolve_layout,
)
from agents.kalman import LQRKF, KalmanDesign, PreviewLQRKF, design_kalman
from agents.laws import (
    ADD,
    Groundhook,
    Hard,
    Hybrid,
    PassiveController,
    Skyhook,
    SkyhookADD,
    SkyhookOnOff,
    Soft,
)
from agents.lqr import ClippedLQR, LQRDesign, design_lqr
from agents.mpc import MPC, PlanState, PreviewMPC, PreviewMPCKF, RecedingHorizon
from agents.onnx_policy import OnnxPolicy
from agents.policy import PolicyState, SB3Policy, check_policy_path, load_policy
from agents.preview import PreviewDesign, PreviewLQR, design_preview_lqr
from agents.registry import (
    AGENTS,
    GAIN_NAMES,
    TUNED_GAINS_PATH,
    check_agent_name,
    default_env_options,
    make_agent,
    tuned_gains,
)
from agents.residual import ResidualBase

__all__ = [
    "ADD",
    "AGENTS",
    "GAIN_NAMES",
    "LQRKF",
    "MPC",
    "OnnxPolicy",
    "PlanState",
    "PreviewMPC",
    "PreviewMPCKF",
    "RecedingHorizon",
    "TUNED_GAINS_PATH",
    "ActiveBound",
    "ClippedLQR",
    "Controller",
    "Groundhook",
    "Hard",
    "Hybrid",
    "KalmanDesign",
    "LQRDesign",
    "PassiveController",
    "Policy",
    "PolicyState",
    "PreviewDesign",
    "PreviewLQR",
    "PreviewLQRKF",
    "ResidualBase",
    "SB3Policy",
    "Skyhook",
    "SkyhookADD",
    "SkyhookOnOff",
    "Soft",
    "active_bound",
    "active_bound_reward",
    "bind_channels",
    "check_agent_name",
    "check_policy_path",
    "default_env_options",
    "design_kalman",
    "design_lqr",
    "design_preview_lqr",
    "layout_options_from_names",
    "load_policy",
    "make_agent",
    "resolve_layout",
    "tuned_gains",
]
