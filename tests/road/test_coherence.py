"""Left/right coherence models (eq. 8) and the resolver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadenv.road.coherence import (
    AMMON_PARAMETERS,
    ammon_coherence,
    isotropic_coherence,
    resolve_coherence,
)


def test_ammon_class_c_reference_values() -> None:
    """Domain facts: class C, B = 1.61 m: ~0.87 at 0.1 cycles/m, ~0.04 at 1 cycle/m."""
    coh = ammon_coherence([0.1, 1.0], "C", 1.61)
    assert coh[0] == pytest.approx(0.87, abs=0.005)
    assert coh[1] == pytest.approx(0.04, abs=0.005)
    # the closed form itself, Omega = 2 pi n
    omega = 2 * math.pi * 0.3
    assert ammon_coherence(0.3, "C", 1.61) == pytest.approx(
        (1 + (omega * 1.61 / 3.0) ** 2) ** -1.3, rel=1e-12
    )


def test_ammon_table() -> None:
    assert AMMON_PARAMETERS["A"] == (8.5, 3.5, 1.0)
    assert AMMON_PARAMETERS["B"] == (5.3, 2.2, 1.0)
    assert AMMON_PARAMETERS["C"] == (3.0, 1.3, 1.0)
    assert AMMON_PARAMETERS["D"] == (1.6, 0.8, 1.0)
    assert AMMON_PARAMETERS["E"] == (0.8, 0.5, 1.0)
    for c in "FGH":
        assert AMMON_PARAMETERS[c] == AMMON_PARAMETERS["E"]


def test_ammon_shape() -> None:
    n = np.geomspace(0.011, 2.83, 50)
    for c in "ABCDE":
        coh = ammon_coherence(n, c)
        assert np.all(np.diff(coh) < 0) and np.all((coh > 0) & (coh <= 1))
    assert ammon_coherence(0.0, "C") == 1.0
    # rougher classes decorrelate sooner
    assert ammon_coherence(0.3, "A") > ammon_coherence(0.3, "C") > ammon_coherence(0.3, "E")
    # wider track, lower coherence
    assert ammon_coherence(0.3, "C", 2.0) < ammon_coherence(0.3, "C", 1.0)


def test_isotropic_limits() -> None:
    assert isotropic_coherence(0.0) == 1.0
    assert isotropic_coherence(1e-6) == pytest.approx(1.0, abs=1e-4)
    assert isotropic_coherence(2.0) < 1e-5


def test_resolver_models() -> None:
    n = np.array([0.05, 0.5, 2.0])
    np.testing.assert_array_equal(resolve_coherence("none")(n), 0.0)
    np.testing.assert_array_equal(resolve_coherence("full")(n), 1.0)
    np.testing.assert_allclose(
        resolve_coherence("ammon", "D", 1.5)(n), ammon_coherence(n, "D", 1.5)
    )
    np.testing.assert_array_equal(resolve_coherence(0.3)(n), 0.3)
    np.testing.assert_allclose(resolve_coherence(lambda k: np.exp(-k))(n), np.exp(-n))


@pytest.mark.parametrize(
    "model",
    [
        lambda n: np.full_like(n, np.nan),
        lambda n: 1.2 + 0 * n,
        lambda n: -0.1 + 0 * n,
        lambda n: np.where(n > 2.0, np.inf, 0.5),
        1.5,
        -0.2,
    ],
)
def test_resolver_rejects_out_of_range(model) -> None:
    with pytest.raises(ValueError, match=r"coherence must be in \[0, 1\]"):
        resolve_coherence(model)


def test_resolver_rejects_bad_names() -> None:
    with pytest.raises(ValueError, match="coherence must be one of ammon"):
        resolve_coherence("bogus")
    with pytest.raises(ValueError, match="coherence"):
        resolve_coherence(None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="road_class"):
        resolve_coherence("ammon", "Q")
    with pytest.raises(ValueError, match="track"):
        resolve_coherence("ammon", "C", -1.0)
    with pytest.raises(ValueError, match="shape"):
        resolve_coherence(lambda n: np.ones(3))
