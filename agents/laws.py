"""The classical semi-active damper laws, per corner, on the ``sensors`` observation.

Notation (domain facts, section 5), per corner i: ``v_s`` body velocity above the
wheel, ``v_u`` wheel velocity, ``v_r = v_s - v_u`` damper (deflection) rate, + in
extension, ``a_s`` body acceleration above the wheel. The damper's strut force is
``f = c v_r``: it pulls the body down and the wheel up when the strut extends
(``roadenv.vehicle.core.derivative``), so the force on the body is ``-c v_r`` and
on the wheel ``+c v_r``. A law can only ask for ``c`` in ``[c_min, c_max]``; a
desired force ``f*`` is realisable only where ``f* v_r >= 0`` (the damper
dissipates). ``v_u`` is not measured directly: ``v_u = v_s - v_r`` from the
observation's body velocity and deflection rate. Each law names the channels it reads
(:attr:`~agents.base.Controller.reads`) and is bound to the env's layout by name.

See ``docs/baselines.md`` for the formulas and the tuned gains.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.base import Controller, LayoutSource, SensorLaw, clipped_ratio, corner_channels
from roadenv._validation import check_in_range, check_nonnegative, check_positive


class PassiveController(Controller):
    """Fixed coefficients: nominal passive (2300 front, 2400 rear N s/m) by default.

    Reads no channel, so it binds to any layout.

    Args:
        env: what the controller is bound to (its car gives the nominal damping).
        damping: four coefficients FL, FR, RL, RR [N s/m], or one for all; default
            the car's ``passive_damping``.
    """

    name = "passive"
    reads = ()
    default_env_options: dict[str, Any] = {}

    def __init__(self, env: LayoutSource, damping: float | Sequence[float] | None = None) -> None:
        super().__init__(env)
        self._damping_arg = damping
        c = self.nominal() if damping is None else damping
        arr = np.broadcast_to(np.asarray(c, dtype=np.float64), (4,)).copy()
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"damping must be four finite values >= 0 N s/m, got {damping!r}")
        self.coefficients = arr
        # The observation is not read: any layout works, so no option is imposed.
        self.env_options = {}

    def nominal(self) -> np.ndarray:
        """The coefficients used when none are given."""
        return self.params.passive_damping

    def gains(self) -> dict[str, Any]:
        return {"damping": self._damping_arg}

    def damping(self, read: np.ndarray) -> np.ndarray:
        return np.tile(self.coefficients, (read.shape[0], 1))


class Soft(PassiveController):
    """Every damper at the car's c_min."""

    name = "soft"

    def nominal(self) -> np.ndarray:
        return np.full(4, self.params.c_min)


class Hard(PassiveController):
    """Every damper at the car's c_max."""

    name = "hard"

    def nominal(self) -> np.ndarray:
        return np.full(4, self.params.c_max)


class SkyhookOnOff(SensorLaw):
    """Two-state skyhook (Karnopp 1974): ``c_max if v_s v_r >= 0 else c_min``."""

    name = "skyhook_onoff"

    def damping(self, read: np.ndarray) -> np.ndarray:
        v_s, v_r = self.signals(read, "body_vel"), self.signals(read, "deflection_rate")
        return np.where(v_s * v_r >= 0.0, self.c_max, self.c_min)


class Skyhook(SensorLaw):
    """Continuous (clipped) skyhook: ``c = clip(c_sky v_s / v_r, c_min, c_max)`` if
    ``v_s v_r > 0``, else ``c_min``.

    Args:
        env: what the controller is bound to.
        c_sky: skyhook coefficient [N s/m], the damping of an ideal damper between the
            body and an inertial "sky".
    """

    name = "skyhook"

    def __init__(self, env: LayoutSource, c_sky: float = 2500.0) -> None:
        super().__init__(env)
        self.c_sky = check_positive("c_sky", c_sky)

    def gains(self) -> dict[str, Any]:
        return {"c_sky": self.c_sky}

    def damping(self, read: np.ndarray) -> np.ndarray:
        v_s, v_r = self.signals(read, "body_vel"), self.signals(read, "deflection_rate")
        return clipped_ratio(self.c_sky * v_s, v_r, self.c_min, self.c_max, v_s * v_r > 0.0)


class Groundhook(SensorLaw):
    """Groundhook (Valasek 1997), for road holding.

    On-off (``c_gnd=None``, domain facts section 5): ``c_max if -v_u v_r >= 0 else
    c_min``. Continuous (a number): ``c = clip(c_gnd (-v_u) / v_r, c_min, c_max)`` if
    ``-v_u v_r > 0``, else ``c_min`` (an ideal damper between the wheel and the ground).

    Args:
        env: what the controller is bound to.
        c_gnd: groundhook coefficient [N s/m], or None for the on-off law.
    """

    name = "groundhook"

    def __init__(self, env: LayoutSource, c_gnd: float | None = None) -> None:
        super().__init__(env)
        self.c_gnd = None if c_gnd is None else check_positive("c_gnd", c_gnd)

    def gains(self) -> dict[str, Any]:
        return {"c_gnd": self.c_gnd}

    def damping(self, read: np.ndarray) -> np.ndarray:
        v_s, v_r = self.signals(read, "body_vel"), self.signals(read, "deflection_rate")
        v_u = v_s - v_r
        if self.c_gnd is None:
            return np.where(-v_u * v_r >= 0.0, self.c_max, self.c_min)
        return clipped_ratio(-self.c_gnd * v_u, v_r, self.c_min, self.c_max, -v_u * v_r > 0.0)


class Hybrid(SensorLaw):
    """Hybrid skyhook-groundhook (Ahmadian 2004): a blend of the two demands.

    ``sigma_sky = v_s`` if ``v_s v_r > 0`` else 0, ``sigma_gnd = -v_u`` if
    ``-v_u v_r > 0`` else 0, desired strut force ``f = G (alpha sigma_sky +
    (1 - alpha) sigma_gnd)``, ``c = clip(f / v_r, c_min, c_max)``. Each active term
    has the sign of v_r, so the demand is always dissipative; with no active term,
    c = c_min. alpha = 1 is continuous skyhook with c_sky = G, alpha = 0 continuous
    groundhook with c_gnd = G.

    Args:
        env: what the controller is bound to.
        alpha: weight of skyhook (comfort) against groundhook (road holding), in [0, 1].
        gain: G [N s/m].
    """

    name = "hybrid"

    def __init__(self, env: LayoutSource, alpha: float = 0.8, gain: float = 2500.0) -> None:
        super().__init__(env)
        self.alpha = check_in_range("alpha", alpha, 0.0, 1.0)
        self.gain = check_positive("gain", gain)

    def gains(self) -> dict[str, Any]:
        return {"alpha": self.alpha, "gain": self.gain}

    def damping(self, read: np.ndarray) -> np.ndarray:
        v_s, v_r = self.signals(read, "body_vel"), self.signals(read, "deflection_rate")
        v_u = v_s - v_r
        sky = np.where(v_s * v_r > 0.0, v_s, 0.0)
        gnd = np.where(-v_u * v_r > 0.0, -v_u, 0.0)
        force = self.gain * (self.alpha * sky + (1.0 - self.alpha) * gnd)
        return clipped_ratio(force, v_r, self.c_min, self.c_max, force != 0.0)


class ADD(SensorLaw):
    """Acceleration-driven damper (Savaresi et al. 2005): ``c_max if a_s v_r > 0 else c_min``."""

    name = "add"
    reads = corner_channels("body_acc", "deflection_rate")

    def damping(self, read: np.ndarray) -> np.ndarray:
        a_s, v_r = self.signals(read, "body_acc"), self.signals(read, "deflection_rate")
        return np.where(a_s * v_r > 0.0, self.c_max, self.c_min)


class SkyhookADD(SensorLaw):
    """Mixed SH-ADD (Savaresi & Spelta 2007): ADD above the crossover frequency, skyhook below.

    ``c_max`` if ``(a_s^2 - alpha^2 v_s^2 <= 0 and v_s v_r > 0)`` or
    ``(a_s^2 - alpha^2 v_s^2 > 0 and a_s v_r > 0)``, else ``c_min``. For a harmonic
    body motion of angular frequency w, ``|a_s| = w |v_s|``: the test picks the
    skyhook branch below ``w = alpha`` and the ADD branch above.

    Args:
        env: what the controller is bound to.
        alpha: crossover angular frequency [rad/s] (2 pi f_cross).
    """

    name = "sh_add"
    reads = corner_channels("body_acc", "body_vel", "deflection_rate")

    def __init__(self, env: LayoutSource, alpha: float = 2.0 * np.pi * 1.5) -> None:
        super().__init__(env)
        self.alpha = check_nonnegative("alpha", alpha)

    def gains(self) -> dict[str, Any]:
        return {"alpha": self.alpha}

    def damping(self, read: np.ndarray) -> np.ndarray:
        a_s = self.signals(read, "body_acc")
        v_s, v_r = self.signals(read, "body_vel"), self.signals(read, "deflection_rate")
        low = a_s**2 - self.alpha**2 * v_s**2 <= 0.0
        hard_ = np.where(low, v_s * v_r > 0.0, a_s * v_r > 0.0)
        return np.where(hard_, self.c_max, self.c_min)
