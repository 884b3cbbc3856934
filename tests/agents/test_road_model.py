"""The road's shaping filter: ISO 8608 per track, the first-order coherence, exact discretisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.road_model import fixed_speed, road_model, road_model_for
from roadenv.envs.config import make_config
from roadenv.road.coherence import ammon_coherence
from roadenv.road.iso8608 import RoadSpectrum


def _psd(model, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided spectra of m and d [m^3] from the continuous model (n in cycles/m)."""
    a_mat, b_mat = model.continuous()
    out_m, out_d = [], []
    for nk in n:
        h = np.linalg.solve(2j * math.pi * nk * np.eye(3) - a_mat, b_mat)  # (3, 2)
        out_m.append(2.0 * np.sum(np.abs(h[0]) ** 2))  # unit white noise: one-sided 2 |H|^2
        out_d.append(2.0 * np.sum(np.abs(h[2]) ** 2))
    return np.array(out_m), np.array(out_d)


@pytest.mark.parametrize("road_class", ["A", "C", "E"])
@pytest.mark.parametrize("coherence", ["ammon", "none", "full"])
def test_each_track_has_the_iso_spectrum_and_the_pair_the_model_coherence(
    road_class: str, coherence: str
) -> None:
    model = road_model(road_class, coherence)
    n = np.geomspace(0.011, 2.83, 25)
    g_m, g_d = _psd(model, n)
    iso = RoadSpectrum.from_class(road_class).spatial_psd(n)
    # z_L = m + d, z_R = m - d with m, d independent: G_L = G_R = G_m + G_d, G_LR = G_m - G_d.
    np.testing.assert_allclose(g_m + g_d, iso, rtol=1e-10)
    np.testing.assert_allclose((g_m - g_d) / (g_m + g_d), model.model_coherence(n), atol=1e-12)


@pytest.mark.parametrize("road_class", ["A", "B", "C", "D", "E"])
def test_ammon_coherence_matched_at_low_frequency(road_class: str) -> None:
    # 1 - coh1 and 1 - Ammon agree to first order in n^2 as n -> 0 (same curvature).
    model = road_model(road_class)
    for n in (1e-3, 1e-4):
        ratio = (1.0 - model.model_coherence(np.array([n]))) / (
            1.0 - ammon_coherence(np.array([n]), road_class)
        )
        assert abs(ratio[0] - 1.0) < 50.0 * n  # the next term is O(n^2) relative
    assert model.n_c == pytest.approx(
        {"A": 8.5, "B": 5.3, "C": 3.0, "D": 1.6, "E": 0.8}[road_class]
        / (1.61 * math.sqrt({"A": 3.5, "B": 2.2, "C": 1.3, "D": 0.8, "E": 0.5}[road_class]))
        / (2.0 * math.pi)
    )


@pytest.mark.integration
@pytest.mark.parametrize("coherence", ["ammon", "none", "full"])
def test_discrete_model_is_exact(coherence: str) -> None:
    model = road_model("C", coherence)
    dx = 0.2
    disc = model.discrete(dx)
    a_mat, b_mat = model.continuous()
    # Transition: the exponential of the generator; noise: the integral, by quadrature.
    from scipy.linalg import expm

    np.testing.assert_allclose(disc.Phi, expm(a_mat * dx), rtol=1e-12, atol=1e-15)
    s = np.linspace(0.0, dx, 4001)
    vals = np.array([expm(a_mat * t) @ b_mat @ b_mat.T @ expm(a_mat * t).T for t in s])
    q = np.trapezoid(vals, s, axis=0)
    np.testing.assert_allclose(disc.Q, q, rtol=1e-6, atol=1e-16)
    # The increment of one track over dx has the variance of ISO's white slope,
    # 2 pi^2 a dx (m, d stationary except m's random walk): Var(dm) + Var(dd).
    if coherence != "full":
        lam = model.lam
        var_y = 1.0 / (2.0 * lam)  # dy/dx = -lam y + w
        var_d = math.pi**2 * model.a / (2.0 * lam)
        var_dm = disc.Phi[0, 1] ** 2 * var_y + disc.Q[0, 0]
        var_dd = (disc.Phi[2, 2] - 1.0) ** 2 * var_d + disc.Q[2, 2]
        assert var_dm + var_dd == pytest.approx(2.0 * math.pi**2 * model.a * dx, rel=1e-10)
    else:
        assert disc.Q[0, 0] == pytest.approx(2.0 * math.pi**2 * model.a * dx, rel=1e-12)


def test_configurations_the_model_does_not_cover_are_refused() -> None:
    with pytest.raises(ValueError, match="one ISO class"):
        road_model_for(make_config(road_class=("B", "C")))
    with pytest.raises(ValueError, match="compensate=True"):
        road_model_for(make_config(compensate=False))
    with pytest.raises(ValueError, match=r"speed_kmh from \(50, 90\).*fixed speed_kmh"):
        fixed_speed(make_config(speed_kmh=(50.0, 90.0)), "preview_lqr")
    assert fixed_speed(make_config(speed_kmh=72.0), "x") == pytest.approx(20.0)
    with pytest.raises(ValueError, match="road_class"):
        road_model("Z")
    with pytest.raises(ValueError, match="coherence"):
        road_model("C", "isotropic")
