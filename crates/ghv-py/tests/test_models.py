"""ghv.models: US76 and GHAME, scalars and arrays."""

import math

import numpy as np
import pytest

import ghv
from ghv.models import ghame, us76


def test_us76_sea_level():
    # US Standard Atmosphere 1976, Table I (sea level), in English units.
    a = us76(0.0)
    assert set(a) == {"density_slug_ft3", "pressure_psf", "temperature_R", "speed_of_sound_ft_s"}
    assert all(isinstance(v, float) for v in a.values())
    assert a["density_slug_ft3"] == pytest.approx(2.376892e-3, rel=1e-5)
    assert a["pressure_psf"] == pytest.approx(2116.217, rel=1e-5)
    assert a["temperature_R"] == pytest.approx(518.67, rel=1e-6)
    assert a["speed_of_sound_ft_s"] == pytest.approx(1116.45, rel=1e-5)


def test_us76_vectorized():
    h = np.linspace(0.0, 250_000.0, 12).reshape(3, 4)
    a = us76(h)
    for v in a.values():
        assert isinstance(v, np.ndarray) and v.shape == (3, 4) and v.dtype == np.float64
    assert np.all(np.diff(a["density_slug_ft3"].ravel()) < 0)
    for i, x in enumerate(h.ravel()):
        assert a["pressure_psf"].ravel()[i] == us76(float(x))["pressure_psf"]
    assert us76([85_000.0])["density_slug_ft3"].shape == (1,)
    with pytest.raises(ghv.ModelError):
        us76(-1e6)
    with pytest.raises(ValueError, match="element 1"):
        us76([0.0, float("nan")])


def test_ghame_scalar_and_identities():
    c = ghame(8.0, 4.0)
    assert set(c) == {"CL", "CD", "CA", "CN", "CT", "Isp"}
    a = math.radians(4.0)
    assert c["CA"] == pytest.approx(-c["CL"] * math.sin(a) + c["CD"] * math.cos(a), rel=1e-12)
    assert c["CN"] == pytest.approx(c["CL"] * math.cos(a) + c["CD"] * math.sin(a), rel=1e-12)
    assert c["CT"] > 0 and c["Isp"] > 0


def test_ghame_vectorized_broadcast_and_sources():
    mach = np.array([4.0, 8.0, 12.0, 16.0])
    alpha = np.array([[0.0], [6.0]])
    out = ghame(mach, alpha, throttle=1.0)
    for v in out.values():
        assert v.shape == (2, 4)
    assert out["CL"][1, 2] == ghame(12.0, 6.0, 1.0)["CL"]
    fit = ghame(mach, 5.0, source="fit")
    table = ghame(mach, 5.0, source="table")
    # The fits are fits of the tables: close, not equal.
    assert np.allclose(fit["CD"], table["CD"], rtol=0.25)
    with pytest.raises(ValueError):
        ghame(8.0, 4.0, source="cfd")
    with pytest.raises(ghv.ModelError, match="mach"):
        ghame(30.0, 4.0)
    with pytest.raises(ghv.ModelError):
        ghame(8.0, 40.0)
    with pytest.raises(ghv.ModelError):
        ghame(8.0, 4.0, throttle=3.0)
