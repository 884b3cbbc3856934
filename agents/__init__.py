"""Controllers for RoadRide-v0: passive dampers, the classical semi-active laws, trained policies.

Every agent has SB3's ``predict(observation, state=None, episode_start=None,
deterministic=True) -> (actions, state)`` on one observation or a batch, a ``name``
and ``env_options`` (the observation mode it needs)::

    from agents import make_agent, load_policy
    sky = make_agent("skyhook")            # tuned gains from agents/tuned_gains.json
    sky = make_agent("skyhook", c_sky=3000)
    ppo = load_policy("runs/ppo_seed0")    # run directory or its model.zip

Laws: see ``docs/baselines.md``.
"""

from agents.base import Controller, Policy, action_to_damping, damping_to_action
from agents.laws import (
    ADD,
    Groundhook,
    Hybrid,
    PassiveController,
    Skyhook,
    SkyhookADD,
    SkyhookOnOff,
)
from agents.lqr import ClippedLQR, LQRDesign, design_lqr
from agents.policy import SB3Policy, check_policy_path, load_policy
from agents.registry import AGENTS, GAIN_NAMES, check_agent_name, make_agent, tuned_gains

__all__ = [
    "ADD",
    "AGENTS",
    "GAIN_NAMES",
    "ClippedLQR",
    "Controller",
    "Groundhook",
    "Hybrid",
    "LQRDesign",
    "PassiveController",
    "Policy",
    "SB3Policy",
    "Skyhook",
    "SkyhookADD",
    "SkyhookOnOff",
    "action_to_damping",
    "check_agent_name",
    "check_policy_path",
    "damping_to_action",
    "design_lqr",
    "load_policy",
    "make_agent",
    "tuned_gains",
]
