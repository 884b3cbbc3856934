"""Action repeat: the network acts every ``k`` control steps and its action is held.

:class:`ActionRepeatVecEnv` is the outermost wrapper under ``VecNormalize`` (outside
the residual's law and the input-driven baseline), so one of its steps is ``k`` steps
of the env below: the law under a residual policy still acts at every control step
on the held correction. Its reward is the sum of the ``k`` rewards and its
observation the last one. SB3 counts its steps, so a run's timesteps, ``n_steps`` and
evaluation and checkpoint periods are in decisions of ``k`` env steps each, and the
discount ``gamma`` is per decision.

A decision ends early at the step where any env's episode ends (that env's terminal
observation and info are the ones of that step), so no episode is stepped past its
end; SB3 discounts a decision cut short by the whole per-decision ``gamma`` all the
same. :class:`agents.SB3Policy`, which drives an env at evaluation, holds the
network's action for ``k`` steps from each episode's start, env by env. The two rules
agree while no episode ends early: the episodes of ``RoadRide-v0`` have a fixed
length, and with ``k`` dividing it every env's episodes end on a decision's last
step. An episode that terminates early (a wheel off the road, an over-travel) cuts
every env's decision short, and puts that env's later episodes out of step with the
others', whose decisions each of its episode ends then cuts short too. So on
conditions where episodes terminate early (rough roads at speed) training holds the
action for fewer than ``k`` steps at times, while evaluation always holds it ``k``;
the SB3 VecEnv steps its envs in lock step, so the wrapper cannot hold per env.

Why: the reward's difference between two damper commands held for one 10 ms step is
small against the return a critic estimates, and grows with the time a command is
held (Tallec et al. 2019, "Making deep Q-learning methods robust to time
discretization").
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from roadenv.rundir import check_action_repeat


class ActionRepeatVecEnv(VecEnvWrapper):
    """``venv`` stepped ``k`` times per action (see the module docstring)."""

    def __init__(self, venv: VecEnv, k: int) -> None:
        self.k = check_action_repeat(k)
        super().__init__(venv)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.array(actions, copy=True)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait called before step_async")
        total = np.zeros(self.num_envs, dtype=np.float64)
        for _ in range(self.k):
            self.venv.step_async(self._actions)
            obs, rewards, dones, infos = self.venv.step_wait()
            total += rewards
            if np.any(dones):
                break
        self._actions = None
        return obs, total.astype(np.float32), np.asarray(dones, dtype=bool), infos
