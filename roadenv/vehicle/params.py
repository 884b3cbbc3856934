"""Parameters of the 7-DOF ride model: the seed paper's Table 1 and the model options.

Everything is a frozen dataclass with units in the field comments; derived
quantities are properties, variants are made with :func:`dataclasses.replace`.
Corner order everywhere is FL, FR, RL, RR.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from roadenv._validation import check_choice, check_nonnegative, check_positive

#: Corner names, in the order used by every array of four in the project.
CORNERS: tuple[str, str, str, str] = ("FL", "FR", "RL", "RR")

GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class VehicleParams:
    """The C-class sedan of the seed paper's Table 1, plus damping (which the paper omits).

    Table 1 lists every corner separately with left and right equal; here a front and
    a rear value stand for both sides of an axle.

    Table 1's ``w = 1.610 m`` is the full wheel track. The paper's eq. (21) writes
    ``z_fl = z - alpha l_f + beta w - z_tfl`` with the same symbol ``w``, but the roll
    moment arm of a wheel about the centre line is the *half* track, 0.805 m: using
    the full track would quadruple the roll stiffness. :attr:`half_track` is what the
    equations use.

    Damping is not published. The passive default gives a damping ratio of about
    0.3 on each corner's share of the sprung mass (538 kg front, 517 kg rear):
    ``zeta = c / (2 sqrt(k_s m_q))`` = 0.30 front and 0.30 rear, a usual value for a
    comfort-tuned sedan. The semi-active range ``c_min``..``c_max`` (300 to 5000 N s/m)
    spans a damping ratio of about 0.04 to 0.65, typical of continuously variable
    dampers for a car of this size (domain facts, section 4).
    """

    sprung_mass: float = 2110.0  # m [kg]
    pitch_inertia: float = 3668.5  # I_alpha [kg m^2]
    roll_inertia: float = 710.1  # I_beta [kg m^2]
    unsprung_mass_front: float = 58.3  # m_tfl = m_tfr [kg]
    unsprung_mass_rear: float = 63.3  # m_trl = m_trr [kg]
    tyre_stiffness_front: float = 235000.0  # k_tfl = k_tfr [N/m]
    tyre_stiffness_rear: float = 235000.0  # k_trl = k_trr [N/m]
    spring_stiffness_front: float = 27500.0  # k_sfl = k_sfr [N/m]
    spring_stiffness_rear: float = 31300.0  # k_srl = k_srr [N/m]
    cg_to_front_axle: float = 1.455  # l_f [m]
    cg_to_rear_axle: float = 1.515  # l_r [m]
    track: float = 1.610  # w, full wheel track [m]
    damping_front: float = 2300.0  # nominal passive damping, front [N s/m]
    damping_rear: float = 2400.0  # nominal passive damping, rear [N s/m]
    c_min: float = 300.0  # semi-active damper, softest setting [N s/m]
    c_max: float = 5000.0  # semi-active damper, hardest setting [N s/m]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            name = f.name
            value = getattr(self, name)
            if name.startswith("damping") or name.startswith("c_"):
                check_nonnegative(name, value)
            else:
                check_positive(name, value)
        if self.c_min >= self.c_max:  # the action map divides by c_max - c_min
            raise ValueError(
                f"c_min must be < c_max (a semi-active range of non-zero width), got "
                f"c_min={self.c_min:g} >= c_max={self.c_max:g} N s/m"
            )

    # --- derived geometry -------------------------------------------------------------
    @property
    def wheelbase(self) -> float:
        """L = l_f + l_r [m]."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def half_track(self) -> float:
        """Roll moment arm w/2 [m] (see the class docstring)."""
        return 0.5 * self.track

    @property
    def corner_x(self) -> np.ndarray:
        """Longitudinal lever of each corner in eq. (21): -l_f front, +l_r rear [m]."""
        lf, lr = self.cg_to_front_axle, self.cg_to_rear_axle
        return np.array([-lf, -lf, lr, lr])

    @property
    def corner_y(self) -> np.ndarray:
        """Lateral lever of each corner in eq. (21): +w/2 left, -w/2 right [m]."""
        a = self.half_track
        return np.array([a, -a, a, -a])

    # --- per-corner arrays (FL, FR, RL, RR) -------------------------------------------
    @property
    def unsprung_mass(self) -> np.ndarray:
        return _axle_pair(self.unsprung_mass_front, self.unsprung_mass_rear)

    @property
    def tyre_stiffness(self) -> np.ndarray:
        return _axle_pair(self.tyre_stiffness_front, self.tyre_stiffness_rear)

    @property
    def spring_stiffness(self) -> np.ndarray:
        return _axle_pair(self.spring_stiffness_front, self.spring_stiffness_rear)

    @property
    def passive_damping(self) -> np.ndarray:
        """Nominal passive damping per corner [N s/m]."""
        return _axle_pair(self.damping_front, self.damping_rear)

    @property
    def sprung_share(self) -> np.ndarray:
        """Share of the sprung mass carried by each corner [kg] (static moment balance)."""
        frac_front = self.cg_to_rear_axle / self.wheelbase
        m = self.sprung_mass
        return _axle_pair(0.5 * m * frac_front, 0.5 * m * (1.0 - frac_front))

    @property
    def static_tyre_load(self) -> np.ndarray:
        """Static vertical tyre load per corner [N]: sprung share plus the wheel's weight.

        About 5.85 kN front and 5.69 kN rear. (Domain facts quote 5.3 / 5.1 kN, which
        is the sprung share alone; the tyre carries the wheel as well.)
        """
        return GRAVITY * (self.sprung_share + self.unsprung_mass)

    @property
    def damping_ratio(self) -> np.ndarray:
        """Passive damping ratio of each corner's quarter car (sprung share, spring)."""
        return self.passive_damping / (2.0 * np.sqrt(self.spring_stiffness * self.sprung_share))

    def with_payload(self, mass: float) -> VehicleParams:
        """Add ``mass`` [kg] to the sprung mass at the centre of gravity.

        The pitch and roll inertias grow in proportion (the payload is spread like
        the body's own mass), which keeps the radii of gyration fixed.
        """
        if not np.isfinite(mass) or mass <= -self.sprung_mass:
            raise ValueError(
                f"payload mass must be finite and > -{self.sprung_mass:g} kg, got {mass!r}"
            )
        scale = (self.sprung_mass + mass) / self.sprung_mass
        return dataclasses.replace(
            self,
            sprung_mass=self.sprung_mass * scale,
            pitch_inertia=self.pitch_inertia * scale,
            roll_inertia=self.roll_inertia * scale,
        )


@dataclass(frozen=True)
class ModelOptions:
    """Non-linear options of the ride model. The defaults reproduce the paper (all off).

    The environment's own defaults are documented in its config.
    """

    tyre: str = "linear"  # "linear" (paper) or "unilateral": the tyre cannot pull
    bump_stops: bool = False  # stiff springs beyond +-travel_limit
    travel_limit: float = 0.10  # suspension travel to the bump stop, either way [m]
    bump_stiffness: float = 250000.0  # bump-stop rate beyond the limit [N/m] (~9x spring)
    damper_lag: float = 0.0  # first-order time constant of the damper coefficient [s]; 0 = off

    def __post_init__(self) -> None:
        check_choice("tyre", self.tyre, ("linear", "unilateral"))
        check_positive("travel_limit", self.travel_limit)
        check_positive("bump_stiffness", self.bump_stiffness)
        check_nonnegative("damper_lag", self.damper_lag)


def _axle_pair(front: float, rear: float) -> np.ndarray:
    return np.array([front, front, rear, rear], dtype=np.float64)
