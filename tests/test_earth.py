"""Earth models: WGS 84 radii and normal gravity against published values, the sphere by hand."""

from __future__ import annotations

import numpy as np
import pytest

from micron_cov.earth import earth_model, sphere, wgs84

A = 6378137.0
B = 6356752.314245  # WGS 84 semi-minor axis (NIMA TR8350.2 Table 3.3)


def test_wgs84_normal_gravity_at_equator_and_pole():
    """Somigliana reproduces γ_e = 9.7803253359 and γ_p = 9.8321849378 m/s² (NIMA TR8350.2 Table 3.4)."""
    g = wgs84().gravity(np.radians([0.0, 90.0, -90.0]), 0.0)
    assert g == pytest.approx([9.7803253359, 9.8321849378, 9.8321849378], abs=1e-10)


def test_wgs84_radii_of_curvature():
    """R_N = a²b²/(a²cos² + b²sin²)^{3/2}, R_E = a²/(a²cos² + b²sin²)^{1/2}: equator b²/a, pole a²/b, 45° by hand."""
    e = wgs84()
    r_n, r_e = e.radii(np.radians([0.0, 45.0, 90.0]))
    assert r_n[0] == pytest.approx(B**2 / A, abs=1e-4)
    assert r_e[0] == pytest.approx(A, abs=1e-6)
    assert r_n[2] == pytest.approx(A**2 / B, abs=1e-4)
    assert r_e[2] == pytest.approx(A**2 / B, abs=1e-4)
    d = np.sqrt((A**2 + B**2) / 2.0)  # a²cos²45 + b²sin²45 = (a² + b²)/2
    assert r_n[1] == pytest.approx(A**2 * B**2 / d**3, abs=1e-4)
    assert r_e[1] == pytest.approx(A**2 / d, abs=1e-4)
    assert r_n[1] == pytest.approx(6367381.816, abs=1e-3)  # published 45° values
    assert r_e[1] == pytest.approx(6388838.290, abs=1e-3)


def test_wgs84_free_air_gradient():
    """Normal gravity falls by about 0.3086 mGal/m near the surface (the free-air gradient)."""
    e = wgs84()
    lat = np.radians(45.0)
    gradient = (e.gravity(lat, 0.0) - e.gravity(lat, 10.0)) / 10.0
    assert gradient == pytest.approx(3.086e-6, rel=2e-3)
    # the second-order term: 3 γ h²/a² at 10 km
    g0 = e.gravity(lat, 0.0)
    linear = 2 * (1 + e.flattening + e.rate**2 * A**2 * B / e.gm - e.flattening) * 1e4 / A
    assert e.gravity(lat, 1e4) == pytest.approx(g0 * (1 - linear + 3 * (1e4 / A) ** 2), rel=1e-14)


def test_sphere_gravity_and_radii():
    s = sphere(6.4e6, 9.8, 7e-5)
    lat = np.radians([10.0, 60.0])
    r_n, r_e = s.radii(lat)
    assert np.all(r_n == 6.4e6) and np.all(r_e == 6.4e6)
    assert s.gravity(lat, [0.0, 6.4e6]) == pytest.approx([9.8, 9.8 / 4], rel=1e-15)


def test_earth_rate_and_transport_rate_vectorised():
    s = sphere()
    lat = np.radians([0.0, 30.0, -45.0])
    v = np.array([[100.0, 0.0, 0.0], [0.0, 200.0, 0.0], [3.0, 4.0, 5.0]])
    h = np.array([0.0, 1000.0, -10.0])
    omega = s.earth_rate(lat)
    assert omega.shape == (3, 3)
    assert omega[1] == pytest.approx(7.292115e-5 * np.array([np.cos(lat[1]), 0, -np.sin(lat[1])]), abs=1e-20)
    rho = s.transport_rate(lat, h, v)
    r = 6378137.0 + h
    expected = np.stack([v[:, 1] / r, -v[:, 0] / r, -v[:, 1] * np.tan(lat) / r], -1)
    assert rho == pytest.approx(expected, abs=1e-20)
    assert s.omega_il(lat, h, v) == pytest.approx(omega + rho, abs=1e-20)
    rate = s.position_rate(lat, h, v)
    assert rate[:, 1] == pytest.approx(v[:, 1] / (r * np.cos(lat)), abs=1e-20)
    assert rate[:, 2] == pytest.approx(-v[:, 2])


def test_gravity_vector_points_down():
    g = wgs84().gravity_vector(np.radians([0.0, 45.0]), [0.0, 0.0])
    assert g[:, :2].tolist() == [[0, 0], [0, 0]]
    assert g[:, 2] == pytest.approx(wgs84().gravity(np.radians([0.0, 45.0]), 0.0))


def test_earth_model_by_name():
    class C:
        earth_radius, gravity, earth_rate = 6.0e6, 9.0, 1e-5

    s = earth_model("sphere", C())
    assert (s.semi_major_axis, s.surface_gravity, s.rate) == (6.0e6, 9.0, 1e-5)
    assert earth_model("sphere") == sphere()
    assert earth_model("wgs84").flattening == pytest.approx(1 / 298.257223563, rel=1e-15)
    with pytest.raises(ValueError, match="sphere, wgs84"):
        earth_model("geoid")
