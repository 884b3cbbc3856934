"""ISO 8608 road-roughness spectra (seed paper, section 2, eqs. 1-2).

The displacement PSD of one wheel track is the straight line (on log-log axes)

    Gd(n) = Gd(n0) * (n / n0) ** -w,        n0 = 0.1 cycles/m,            # eq. (1)

with n the spatial frequency in cycles/m, Gd in m^2 / (cycles/m) = m^3 and w the
waviness (2 in ISO 8608's classification). At a speed V [m/s] the same road seen in
time has temporal frequency f = V n [Hz] and PSD Gq(f) = Gd(f / V) / V [m^2/Hz]
(eq. 2).

Units pitfall. ISO 8608 also writes the spectrum in angular spatial frequency
Omega = 2 pi n [rad/m], with Omega0 = 1 rad/m, and Gd(n) = 2 pi Gd(Omega).
The class values of :data:`ISO_CLASS_GD_N0` are the *n-form geometric means*
(class C: 256e-6 m^3). Evaluating the same line at Omega0 = 1 rad/m, i.e. at
n = 1 / (2 pi) cycles/m, and dividing by 2 pi gives the Omega-form value
Gd(Omega0) = Gd(n0) (2 pi n0)^w / (2 pi) = Gd(n0) / 15.92 for w = 2, which ISO 8608
rounds to the tabulated Omega-form means Gd(n0) / 16 (class C: 16e-6 m^3, see
:data:`ISO_CLASS_GD_OMEGA0`). The class bounds are a factor 2 either side of the
geometric mean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from roadenv._validation import check_in_range, check_positive

#: Reference spatial frequency of ISO 8608 [cycles/m].
N0: float = 0.1
#: Reference angular spatial frequency of ISO 8608 [rad/m].
OMEGA0: float = 1.0
#: Default lower end of the simulated band [cycles/m] (wavelength 91 m; paper section 2).
N_MIN_DEFAULT: float = 0.011
#: Default upper end of the simulated band [cycles/m] (wavelength 0.35 m; paper section 2).
N_MAX_DEFAULT: float = 2.83

#: ISO 8608 road classes.
ISO_CLASSES: tuple[str, ...] = ("A", "B", "C", "D", "E", "F", "G", "H")


def iso_class(value: Any, name: str = "road_class") -> str:
    """``value`` as an ISO 8608 class letter in upper case (``"c"`` gives ``"C"``).

    The one check of a class name: the env's config, the road generators and the
    spectra all accept either case through it.

    Raises:
        ValueError: ``value`` is not a letter A..H (either case), naming ``name``.
    """
    if isinstance(value, str) and value.upper() in ISO_CLASSES:
        return value.upper()
    raise ValueError(f"{name} must be one of {', '.join(ISO_CLASSES)} (either case); got {value!r}")


#: Geometric-mean Gd(n0) of each class, n-form, n0 = 0.1 cycles/m [m^3].
ISO_CLASS_GD_N0: dict[str, float] = {c: 16e-6 * 4.0**i for i, c in enumerate(ISO_CLASSES)}

#: Geometric-mean Gd(Omega0) of each class, Omega-form, Omega0 = 1 rad/m [m^3] (w = 2).
ISO_CLASS_GD_OMEGA0: dict[str, float] = {c: 1e-6 * 4.0**i for i, c in enumerate(ISO_CLASSES)}

#: Lower / upper class bounds of Gd(n0) [m^3] (None where ISO 8608 leaves it open).
ISO_CLASS_BOUNDS: dict[str, tuple[float | None, float | None]] = {
    c: (
        None if c == "A" else ISO_CLASS_GD_N0[c] / 2.0,
        None if c == "H" else ISO_CLASS_GD_N0[c] * 2.0,
    )
    for c in ISO_CLASSES
}


def gd_omega_from_gd_n(gd_n: float, waviness: float = 2.0) -> float:
    """Convert the n-form reference value Gd(n0) [m^3] to the Omega-form Gd(Omega0) [m^3].

    Gd(Omega) = Gd(n = Omega / 2 pi) / (2 pi); evaluated at Omega0 = 1 rad/m on the
    line of eq. (1): Gd(Omega0) = Gd(n0) * (OMEGA0 / (2 pi n0)) ** -w / (2 pi).
    For w = 2 this is Gd(n0) / 15.92 (ISO 8608's table rounds it to Gd(n0) / 16).
    """
    gd_n = check_positive("gd_n", gd_n)
    w = check_in_range("waviness", waviness, 0.0, 5.0, lo_open=True)
    return gd_n * (OMEGA0 / (2.0 * math.pi * N0)) ** (-w) / (2.0 * math.pi)


def iso_class_of(gd_n0: float) -> str:
    """Return the ISO 8608 class whose range (mean / 2 .. mean * 2) contains ``gd_n0`` [m^3].

    Values below class A's mean map to A, above H's to H. A value on a bound goes to
    the rougher class.
    """
    gd = check_positive("gd_n0", gd_n0)
    idx = math.floor(math.log(gd / 16e-6, 4.0) + 0.5 + 1e-12)
    return ISO_CLASSES[min(max(idx, 0), len(ISO_CLASSES) - 1)]


@dataclass(frozen=True)
class RoadSpectrum:
    """One-sided ISO 8608 displacement spectrum of one wheel track, eq. (1).

    Attributes:
        gd_n0: Gd(n0) at n0 = 0.1 cycles/m [m^3] (n-form; class C mean = 256e-6).
        waviness: exponent w of eq. (1) [-] (ISO 8608: 2; paper: 1.8 to 3.3).
        n_min: lower end of the simulated band [cycles/m].
        n_max: upper end of the simulated band [cycles/m].

    The spectrum is zero outside ``[n_min, n_max]`` (eq. 3).
    """

    gd_n0: float
    waviness: float = 2.0
    n_min: float = N_MIN_DEFAULT
    n_max: float = N_MAX_DEFAULT

    def __post_init__(self) -> None:
        object.__setattr__(self, "gd_n0", check_positive("gd_n0", self.gd_n0))
        object.__setattr__(
            self, "waviness", check_in_range("waviness", self.waviness, 0.0, 5.0, lo_open=True)
        )
        object.__setattr__(self, "n_min", check_positive("n_min", self.n_min))
        object.__setattr__(self, "n_max", check_positive("n_max", self.n_max))
        if not self.n_min < self.n_max:
            raise ValueError(
                f"n_min must be < n_max, got n_min = {self.n_min:g} and n_max = {self.n_max:g} "
                "cycles/m"
            )

    @classmethod
    def from_class(
        cls,
        road_class: str,
        *,
        waviness: float = 2.0,
        n_min: float = N_MIN_DEFAULT,
        n_max: float = N_MAX_DEFAULT,
    ) -> RoadSpectrum:
        """Spectrum of ISO class ``road_class`` (A..H) at its geometric-mean Gd(n0)."""
        c = iso_class(road_class)
        return cls(ISO_CLASS_GD_N0[c], waviness=waviness, n_min=n_min, n_max=n_max)

    @property
    def road_class(self) -> str:
        """ISO class whose range contains ``gd_n0`` (see :func:`iso_class_of`)."""
        return iso_class_of(self.gd_n0)

    @property
    def gd_omega0(self) -> float:
        """Omega-form reference value Gd(Omega0 = 1 rad/m) [m^3]."""
        return gd_omega_from_gd_n(self.gd_n0, self.waviness)

    def in_band(self, n: ArrayLike) -> NDArray[np.bool_]:
        """Boolean mask of the spatial frequencies ``n`` [cycles/m] inside [n_min, n_max]."""
        n = np.asarray(n, dtype=np.float64)
        return (n >= self.n_min) & (n <= self.n_max)

    def spatial_psd(self, n: ArrayLike) -> NDArray[np.float64]:
        """Gd(n) of eq. (1) [m^3] at spatial frequencies ``n`` [cycles/m]; 0 outside the band."""
        n = np.asarray(n, dtype=np.float64)
        mask = self.in_band(n)
        out = np.zeros(n.shape, dtype=np.float64)
        out[mask] = self.gd_n0 * (n[mask] / N0) ** (-self.waviness)
        return out

    def spatial_psd_omega(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Gd(Omega) [m^3] at angular spatial frequencies ``omega`` [rad/m] (= Gd(n) / 2 pi)."""
        omega = np.asarray(omega, dtype=np.float64)
        return self.spatial_psd(omega / (2.0 * math.pi)) / (2.0 * math.pi)

    def temporal_psd(self, f: ArrayLike, speed: float) -> NDArray[np.float64]:
        """Gq(f) = Gd(f / V) / V of eq. (2) [m^2/Hz] at temporal frequencies ``f`` [Hz].

        Args:
            f: temporal frequency [Hz].
            speed: vehicle speed V [m/s].
        """
        v = check_positive("speed", speed)
        f = np.asarray(f, dtype=np.float64)
        return self.spatial_psd(f / v) / v

    def variance(self) -> float:
        """Height variance over the band, the integral of Gd(n) dn from n_min to n_max [m^2]."""
        w, a = self.waviness, self.gd_n0 * N0**self.waviness
        if abs(w - 1.0) < 1e-12:
            return a * math.log(self.n_max / self.n_min)
        return a * (self.n_min ** (1.0 - w) - self.n_max ** (1.0 - w)) / (w - 1.0)

    def rms_height(self) -> float:
        """RMS height over the band [m] (closed form; class C over 0.011-2.83: 15.2 mm)."""
        return math.sqrt(self.variance())
