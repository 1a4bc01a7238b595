"""Earth models for a moving vehicle: radii of curvature, gravity, earth and transport rates.

Two models share one interface (:class:`EarthModel`):

* ``sphere`` -- radius R, surface gravity g and earth rate Ω (the scenario's
  ``constants``); R_N = R_E = R and g(h) = g (R/(R+h))².
* ``wgs84`` -- the WGS 84 ellipsoid (a = 6378137 m, f = 1/298.257223563,
  Ω = 7.292115e-5 rad/s). R_N is the meridian and R_E the prime-vertical
  radius of curvature; gravity is the WGS 84 normal gravity: Somigliana's
  closed formula on the ellipsoid, times the second-order free-air height
  correction of NIMA TR8350.2 (2000), Eq. 4-3:
  ``γ(φ, h) = γ(φ) [1 − 2 (1 + f + m − 2 f sin²φ) h / a + 3 h² / a²]``,
  ``m = Ω² a² b / GM``.

All functions take the geodetic latitude [rad] and the height above the
surface [m] and broadcast over arrays. Vectors are in the NED frame L
(x north, y east, z down) with the last axis of length 3.

Gravity here is the magnitude of the plumb-bob gravity (gravitation plus
centrifugal); the vector is ``g^L = [0, 0, g]`` on both models, i.e. the
deflection of the vertical is neglected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "EarthModel",
    "sphere",
    "wgs84",
    "earth_model",
    "EARTH_MODELS",
    "WGS84_SEMI_MAJOR_AXIS",
    "WGS84_FLATTENING",
    "WGS84_EARTH_RATE",
    "WGS84_GM",
    "WGS84_GRAVITY_EQUATOR",
    "WGS84_GRAVITY_POLE",
]

WGS84_SEMI_MAJOR_AXIS = 6378137.0  # [m] a
WGS84_FLATTENING = 1.0 / 298.257223563  # [-] f
WGS84_EARTH_RATE = 7.292115e-5  # [rad/s] Ω
WGS84_GM = 3.986004418e14  # [m^3/s^2] geocentric gravitational constant
WGS84_GRAVITY_EQUATOR = 9.7803253359  # [m/s^2] normal gravity at the equator, γ_e
WGS84_GRAVITY_POLE = 9.8321849378  # [m/s^2] normal gravity at the poles, γ_p

#: Earth-model names a scenario may give.
EARTH_MODELS = ("sphere", "wgs84")


@dataclass(frozen=True)
class EarthModel:
    """An earth: its shape, its gravity and its rotation.

    Build one with :func:`sphere`, :func:`wgs84` or :func:`earth_model`.

    Parameters
    ----------
    name : str
        ``sphere`` or ``wgs84``.
    semi_major_axis : float [m]
        Equatorial radius a (the radius R of the sphere).
    flattening : float [-]
        f = (a − b)/a; zero for the sphere.
    rate : float [rad/s]
        Earth rotation rate Ω.
    surface_gravity : float [m/s²]
        Sphere: g at the surface. Ellipsoid: γ_e, normal gravity at the equator.
    polar_gravity : float [m/s²]
        Ellipsoid: γ_p, normal gravity at the poles (ignored by the sphere).
    gm : float [m³/s²]
        Geocentric gravitational constant (only the ellipsoid's height correction uses it).
    """

    name: str
    semi_major_axis: float
    flattening: float
    rate: float
    surface_gravity: float
    polar_gravity: float = 0.0
    gm: float = WGS84_GM

    @property
    def eccentricity_squared(self):
        """First eccentricity squared e² = f (2 − f) [-]."""
        return self.flattening * (2.0 - self.flattening)

    @property
    def semi_minor_axis(self):
        """b = a (1 − f) [m]."""
        return self.semi_major_axis * (1.0 - self.flattening)

    def radii(self, latitude):
        """Meridian and prime-vertical radii of curvature.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.

        Returns
        -------
        R_N, R_E : ndarray [m]
            ``R_N = a (1 − e²) / (1 − e² sin²φ)^{3/2}`` (north-south motion) and
            ``R_E = a / (1 − e² sin²φ)^{1/2}`` (east-west motion); both R on the sphere.
        """
        lat = np.asarray(latitude, dtype=float)
        if self.flattening == 0.0:
            r = np.full_like(lat, self.semi_major_axis)
            return r, r.copy()
        e2 = self.eccentricity_squared
        w2 = 1.0 - e2 * np.sin(lat) ** 2
        r_e = self.semi_major_axis / np.sqrt(w2)
        return r_e * (1.0 - e2) / w2, r_e

    def gravity(self, latitude, height):
        """Magnitude of the plumb-bob gravity at a latitude and height.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.
        height : array_like [m]
            Height above the surface (the ellipsoid for ``wgs84``).

        Returns
        -------
        ndarray [m/s²]
            Sphere: ``g (R/(R+h))²``. Ellipsoid: Somigliana's normal gravity times
            the second-order free-air correction (module docstring).
        """
        lat, h = np.broadcast_arrays(np.asarray(latitude, float), np.asarray(height, float))
        a = self.semi_major_axis
        if self.flattening == 0.0:
            return self.surface_gravity * (a / (a + h)) ** 2
        f, e2, b = self.flattening, self.eccentricity_squared, self.semi_minor_axis
        s2 = np.sin(lat) ** 2
        k = b * self.polar_gravity / (a * self.surface_gravity) - 1.0
        on_surface = self.surface_gravity * (1.0 + k * s2) / np.sqrt(1.0 - e2 * s2)
        m = self.rate**2 * a**2 * b / self.gm
        return on_surface * (1.0 - 2.0 * (1.0 + f + m - 2.0 * f * s2) * h / a + 3.0 * (h / a) ** 2)

    def gravity_vector(self, latitude, height):
        """Plumb-bob gravity in L.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.
        height : array_like [m]
            Height above the surface.

        Returns
        -------
        ndarray, shape (..., 3) [m/s²]
            ``g^L = [0, 0, g(φ, h)]`` (NED; deflection of the vertical neglected).
        """
        g = self.gravity(latitude, height)
        out = np.zeros(g.shape + (3,))
        out[..., 2] = g
        return out

    def earth_rate(self, latitude):
        """Earth rate ω in L.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.

        Returns
        -------
        ndarray, shape (..., 3) [rad/s]
            ``Ω [cos φ, 0, −sin φ]``.
        """
        lat = np.asarray(latitude, dtype=float)
        return self.rate * np.stack([np.cos(lat), np.zeros_like(lat), -np.sin(lat)], axis=-1)

    def transport_rate(self, latitude, height, velocity):
        """Transport rate ρ = ω_EL of the north-slaved NED frame, in L.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.
        height : array_like [m]
            Height above the surface.
        velocity : array_like, shape (..., 3) [m/s]
            Ground velocity v_L = [v_N, v_E, v_D].

        Returns
        -------
        ndarray, shape (..., 3) [rad/s]
            ``[v_E/(R_E+h), −v_N/(R_N+h), −v_E tan φ/(R_E+h)]``.
        """
        lat = np.asarray(latitude, dtype=float)
        h = np.asarray(height, dtype=float)
        v = np.asarray(velocity, dtype=float)
        r_n, r_e = self.radii(lat)
        east = v[..., 1] / (r_e + h)
        return np.stack([east, -v[..., 0] / (r_n + h), -east * np.tan(lat)], axis=-1)

    def omega_il(self, latitude, height, velocity):
        """Rate of L relative to inertial space, ω_IL = ω + ρ, in L.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.
        height : array_like [m]
            Height above the surface.
        velocity : array_like, shape (..., 3) [m/s]
            Ground velocity v_L.

        Returns
        -------
        ndarray, shape (..., 3) [rad/s]
            Earth rate plus transport rate.
        """
        return self.earth_rate(latitude) + self.transport_rate(latitude, height, velocity)

    def position_rate(self, latitude, height, velocity):
        """Rates of latitude, longitude and height.

        Parameters
        ----------
        latitude : array_like [rad]
            Geodetic latitude.
        height : array_like [m]
            Height above the surface.
        velocity : array_like, shape (..., 3) [m/s]
            Ground velocity v_L.

        Returns
        -------
        ndarray, shape (..., 3) [rad/s, rad/s, m/s]
            ``[v_N/(R_N+h), v_E/((R_E+h) cos φ), −v_D]``.
        """
        lat = np.asarray(latitude, dtype=float)
        h = np.asarray(height, dtype=float)
        v = np.asarray(velocity, dtype=float)
        r_n, r_e = self.radii(lat)
        return np.stack([v[..., 0] / (r_n + h), v[..., 1] / ((r_e + h) * np.cos(lat)), -v[..., 2]], axis=-1)


def sphere(radius=6378137.0, gravity=9.80665, rate=7.292115e-5):
    """A spherical earth (the laboratory constants of docs/model.md §1 by default).

    Parameters
    ----------
    radius : float [m]
        R.
    gravity : float [m/s²]
        g at the surface.
    rate : float [rad/s]
        Ω.

    Returns
    -------
    EarthModel
        The sphere, with g(h) = g (R/(R+h))².
    """
    return EarthModel("sphere", float(radius), 0.0, float(rate), float(gravity))


def wgs84():
    """The WGS 84 ellipsoid and its normal gravity.

    Returns
    -------
    EarthModel
        a = 6378137 m, f = 1/298.257223563, Ω = 7.292115e-5 rad/s,
        γ_e = 9.7803253359 m/s², γ_p = 9.8321849378 m/s², GM = 3.986004418e14 m³/s².
    """
    return EarthModel(
        "wgs84",
        WGS84_SEMI_MAJOR_AXIS,
        WGS84_FLATTENING,
        WGS84_EARTH_RATE,
        WGS84_GRAVITY_EQUATOR,
        WGS84_GRAVITY_POLE,
        WGS84_GM,
    )


def earth_model(name, constants=None):
    """The earth model a scenario names.

    Parameters
    ----------
    name : str
        ``sphere`` or ``wgs84``.
    constants : object, optional
        For ``sphere``: anything with ``earth_radius`` [m], ``gravity`` [m/s²] and
        ``earth_rate`` [rad/s] attributes (the scenario's constants); default the
        constants of docs/model.md §1. Ignored by ``wgs84``, whose constants are fixed.

    Returns
    -------
    EarthModel
        The model.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`EARTH_MODELS`.
    """
    if name == "wgs84":
        return wgs84()
    if name == "sphere":
        if constants is None:
            return sphere()
        return sphere(constants.earth_radius, constants.gravity, constants.earth_rate)
    raise ValueError(f"unknown earth model {name!r}: expected one of {', '.join(EARTH_MODELS)}")


def ned_to_ecef(latitude, longitude):
    """C_L^E, the NED frame at a position to the earth-fixed frame E.

    Parameters
    ----------
    latitude, longitude : array_like [rad]
        Geodetic position.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Columns: north, east, down in E (E: z along the earth's axis, x through latitude 0,
        longitude 0).
    """
    lat, lon = np.broadcast_arrays(np.asarray(latitude, float), np.asarray(longitude, float))
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    c = np.empty(lat.shape + (3, 3))
    c[..., :, 0] = np.stack([-sl * co, -sl * so, cl], -1)
    c[..., :, 1] = np.stack([-so, co, np.zeros_like(lat)], -1)
    c[..., :, 2] = np.stack([-cl * co, -cl * so, -sl], -1)
    return c


def ecef_position(earth, latitude, longitude, height):
    """Earth-fixed position of a geodetic position.

    Parameters
    ----------
    earth : EarthModel
        Sphere or ellipsoid.
    latitude, longitude : array_like [rad]
        Geodetic position.
    height : array_like [m]
        Height above the surface.

    Returns
    -------
    ndarray, shape (..., 3) [m]
        ``[(R_E+h) cos φ cos λ, (R_E+h) cos φ sin λ, (R_E(1−e²)+h) sin φ]``.
    """
    lat, lon, h = np.broadcast_arrays(*(np.asarray(x, float) for x in (latitude, longitude, height)))
    _, r_e = earth.radii(lat)
    e2 = earth.eccentricity_squared
    return np.stack(
        [
            (r_e + h) * np.cos(lat) * np.cos(lon),
            (r_e + h) * np.cos(lat) * np.sin(lon),
            (r_e * (1.0 - e2) + h) * np.sin(lat),
        ],
        -1,
    )


def ecef_to_geodetic(earth, position, iterations=8):
    """Geodetic latitude, longitude and height of earth-fixed positions.

    Parameters
    ----------
    earth : EarthModel
        Sphere or ellipsoid.
    position : array_like, shape (..., 3) [m]
        Positions in E, away from the axis.
    iterations : int
        Fixed-point iterations on the latitude (exact at once on the sphere; near the
        surface each gains ~e² ≈ 7e-3 in accuracy, 8 reach round-off).

    Returns
    -------
    ndarray, shape (..., 3) [rad, rad, m]
        (lat, lon, h).
    """
    r = np.asarray(position, float)
    p = np.hypot(r[..., 0], r[..., 1])
    lon = np.arctan2(r[..., 1], r[..., 0])
    e2 = earth.eccentricity_squared
    lat = np.arctan2(r[..., 2], p * (1.0 - e2))
    for _ in range(iterations if e2 > 0 else 1):
        h = _height(earth, lat, p, r[..., 2])
        _, r_e = earth.radii(lat)
        lat = np.arctan2(r[..., 2], p * (1.0 - e2 * r_e / (r_e + h)))
    return np.stack([lat, lon, _height(earth, lat, p, r[..., 2])], -1)


def _height(earth, lat, p, z):
    """Height from the latitude and the axial distance p or z, whichever is better conditioned."""
    _, r_e = earth.radii(lat)
    c, s = np.cos(lat), np.sin(lat)
    equatorial = np.abs(c) > 0.5
    return np.where(
        equatorial,
        p / np.where(equatorial, c, 1.0) - r_e,
        z / np.where(equatorial, 1.0, s) - r_e * (1.0 - earth.eccentricity_squared),
    )
