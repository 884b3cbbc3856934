"""The road as a disturbance of the model-based laws: an ISO 8608 shaping filter per axle pair.

The laws that model the road (the Kalman filters of :mod:`agents.kalman`, the active
limit of :mod:`agents.active_limit`) need it as a linear system driven by white noise. In
space (x = distance along the road [m], ``w`` white noise of unit intensity):

- One wheel track, waviness 2 (ISO 8608, seed paper eq. 1 with w = 2): the slope is
  white, ``dz/dx = pi sqrt(2 a) w``, which gives the one-sided spectrum
  ``G(n) = a / n^2`` with ``a = Gd(n0) n0^2`` [m]; seen at speed V the road velocity
  ``dz/dt = V dz/dx`` is white noise (eq. 2).
- Left and right (section 4 of the paper, eq. 7): the synthesis gives the right track
  the cross-spectrum ``coh G`` with the left (:mod:`roadenv.road.synthesis`, eq. 20),
  real, so the half-sum ``m = (z_L + z_R) / 2`` and half-difference
  ``d = (z_L - z_R) / 2`` are independent with ``G_m = G (1 + coh) / 2`` and
  ``G_d = G (1 - coh) / 2``.
- A first-order coherence ``coh1(n) = n_c^2 / (n^2 + n_c^2)`` makes both rational::

      d:  dd/dx = -lam d + pi sqrt(a) w_d                       G_d = (a/2) / (n^2 + n_c^2)
      m:  dm/dx = pi sqrt(a) (w_m + (sqrt(2) - 1) lam y),
          dy/dx = -lam y + w_m                                   G_m = a / n^2 - G_d

  with ``lam = 2 pi n_c``: each track keeps exactly the ISO spectrum ``a / n^2`` and
  the pair has the coherence ``coh1``. Ammon's coherence (eq. 8,
  :func:`roadenv.road.coherence.ammon_coherence`) is ``[1 + (Omega B / Omega_p)^2]^-p``
  at waviness 2, i.e. ``1 - p (Omega B / Omega_p)^2`` at low frequency; ``coh1`` has
  the same curvature for ``lam = Omega_p / (B sqrt(p))`` (class C, B = 1.61 m:
  n_c = 0.26 cycles/m). That choice reproduces the static roll of the env's roads
  under the car: 2.35 mrad RMS at class C against 2.33 mrad measured on 20 env roads.
  ``coherence="none"`` (independent tracks) is the same model with n_c at the band's
  lower end n_min; ``"full"`` (identical tracks) has d = 0 and m a single track.

The model has no band limits: it puts road power below n_min = 0.011 and above
n_max = 2.83 cycles/m, where the env's roads have none (section 2 of the paper). Its
front-rear relation is the env's: the rear wheels run on the front tracks one wheelbase
later (a delay, eq. 10), which the laws handle in their road registers
(:mod:`agents.preview`), not here. The right track must be the compensated one (eq. 20,
the env's default): uncompensated, its spectrum is ``coh^2 G``, not ISO.

:meth:`RoadModel.discrete` gives the exact discrete-time model over one control step
``dx = V dt`` (the matrix exponential and Van Loan's integral of the noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from roadenv._validation import check_choice, check_positive
from roadenv.envs.config import RideConfig
from roadenv.road.coherence import AMMON_PARAMETERS
from roadenv.road.iso8608 import ISO_CLASSES, N0, N_MIN_DEFAULT, RoadSpectrum

#: Coherence models the shaping filter represents (the env's ``coherence`` options).
ROAD_COHERENCE_MODELS = ("ammon", "none", "full")


@dataclass(frozen=True)
class DiscreteRoad:
    """The shaping filter over one step of ``dx`` metres: ``s' = Phi s + e``, ``E[e e^T] = Q``.

    ``s = [m, y, d]``: half-sum of the two tracks [m], the half-sum's lag state
    [m^0.5], half-difference [m]. ``Phi[0, 0] = 1`` (m has white-noise increments
    plus ``Phi[0, 1] y``), so the model is written in increments of m by the laws.
    """

    dx: float
    Phi: np.ndarray
    Q: np.ndarray

    @property
    def increment_lag(self) -> float:
        """``Phi[0, 1]``: the increment of m over a step is ``Phi[0, 1] y + e_m``."""
        return float(self.Phi[0, 1])

    @property
    def lag_decay(self) -> float:
        """``Phi[1, 1] = exp(-lam dx)``."""
        return float(self.Phi[1, 1])

    @property
    def difference_decay(self) -> float:
        """``Phi[2, 2] = exp(-lam dx)`` (0 with coherence "full")."""
        return float(self.Phi[2, 2])


@dataclass(frozen=True)
class RoadModel:
    """The shaping filter of the module docstring for one ISO class and coherence.

    Attributes:
        road_class: ISO 8608 class.
        a: ``Gd(n0) n0^2`` [m]: the track spectrum is ``a / n^2``.
        coherence: ``"ammon"``, ``"none"`` or ``"full"``.
        n_c: corner of the first-order coherence [cycles/m] (inf for ``"full"``).
    """

    road_class: str
    a: float
    coherence: str
    n_c: float

    @property
    def lam(self) -> float:
        """``2 pi n_c`` [rad/m]."""
        return 2.0 * math.pi * self.n_c

    def track_psd(self, n: np.ndarray) -> np.ndarray:
        """One-sided spectrum of one track ``a / n^2`` [m^3] (n in cycles/m)."""
        n = np.asarray(n, dtype=np.float64)
        return self.a / n**2

    def model_coherence(self, n: np.ndarray) -> np.ndarray:
        """``coh1(n) = n_c^2 / (n^2 + n_c^2)`` (1 for "full")."""
        n = np.asarray(n, dtype=np.float64)
        if math.isinf(self.n_c):
            return np.ones_like(n)
        return self.n_c**2 / (n**2 + self.n_c**2)

    def continuous(self) -> tuple[np.ndarray, np.ndarray]:
        """``ds/dx = A s + B [w_m, w_d]`` for ``s = [m, y, d]``."""
        root = math.pi * math.sqrt(self.a)
        if math.isinf(self.n_c):  # identical tracks: d = 0, m one track (slope pi sqrt(2a) w)
            a_mat = np.diag([0.0, -1.0, -1.0])
            b_mat = np.array([[math.sqrt(2.0) * root, 0.0], [0.0, 0.0], [0.0, 0.0]])
            return a_mat, b_mat
        lam = self.lam
        a_mat = np.array(
            [[0.0, root * (math.sqrt(2.0) - 1.0) * lam, 0.0], [0.0, -lam, 0.0], [0.0, 0.0, -lam]]
        )
        b_mat = np.array([[root, 0.0], [1.0, 0.0], [0.0, root]])
        return a_mat, b_mat

    def discrete(self, dx: float) -> DiscreteRoad:
        """The exact model over one step of ``dx`` metres (Van Loan's method)."""
        dx = check_positive("dx", dx)
        a_mat, b_mat = self.continuous()
        n = a_mat.shape[0]
        van = np.zeros((2 * n, 2 * n))
        van[:n, :n] = -a_mat
        van[:n, n:] = b_mat @ b_mat.T
        van[n:, n:] = a_mat.T
        e = expm(van * dx)
        phi = e[n:, n:].T
        q = phi @ e[:n, n:]
        return DiscreteRoad(dx, phi, 0.5 * (q + q.T))


def road_model(road_class: str, coherence: str = "ammon", track: float = 1.61) -> RoadModel:
    """The shaping filter of ISO class ``road_class`` with the env's coherence model.

    Args:
        road_class: ISO 8608 class A..H (the geometric-mean Gd(n0) of the class).
        coherence: ``"ammon"`` (Ammon's eq. 8 with the class's parameters, matched at
            low frequency), ``"none"`` or ``"full"``.
        track: wheel track B [m] (the car's, as the env's synthesis uses it).
    """
    c = check_choice("road_class", road_class, ISO_CLASSES)
    model = check_choice("coherence", coherence, ROAD_COHERENCE_MODELS)
    b = check_positive("track", track)
    a = RoadSpectrum.from_class(c).gd_n0 * N0**2
    if model == "ammon":
        omega_p, p, exponent = AMMON_PARAMETERS[c]
        # 1 - coh ~ p (Omega B^exponent / Omega_p)^2 at low Omega; coh1 = 1 - (Omega / lam)^2.
        lam = omega_p / (b**exponent * math.sqrt(p))
        n_c = lam / (2.0 * math.pi)
    elif model == "none":
        n_c = N_MIN_DEFAULT
    else:
        n_c = math.inf
    return RoadModel(c, a, model, n_c)


def road_model_for(config: RideConfig, owner: str = "road model") -> RoadModel:
    """The shaping filter of an env configuration with one road class.

    Raises:
        ValueError: the configuration draws its class from several, or its right track
            is not compensated (its spectrum is then not ISO 8608's).
    """
    if len(config.road_classes) != 1:
        raise ValueError(
            f"{owner}: the road model is designed for one ISO class; the env draws "
            f"road_class from {config.road_classes}; bind it to an env with one class"
        )
    if not config.compensate:
        raise ValueError(
            f"{owner}: the road model assumes the compensated right track (compensate=True, "
            "eq. 20); with compensate=False its spectrum is coh^2 G, not ISO 8608's"
        )
    return road_model(config.road_classes[0], config.coherence, config.vehicle.track)


def fixed_speed(config: RideConfig, owner: str) -> float:
    """The configuration's speed [m/s]; a speed drawn from a range is refused.

    A law with a road register (or a road model) is designed for one speed: the
    preview is sampled in space, the register runs in time. Without the ``speed``
    channel (``observe_speed``) the observation does not give the episode's speed, so
    the law cannot pick a design per episode; with it, :mod:`agents.schedule` does.
    """
    lo, hi = config.speed_range_kmh
    if hi > lo:
        raise ValueError(
            f"{owner}: designed for one speed (its road register runs at the control rate, "
            f"the preview is sampled in space); the env draws speed_kmh from ({lo:g}, {hi:g}) "
            "and the observation does not give the episode's speed; bind it to an env with "
            "a fixed speed_kmh, or with observe_speed=True for a law scheduled on the speed "
            "(agents.schedule)"
        )
    return lo / 3.6
