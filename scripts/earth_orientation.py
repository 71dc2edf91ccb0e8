#!/usr/bin/env python3
"""The Earth's rotation for the `earth-site` filter over one span, from the
IERS conventions as astropy applies them (PINT's observatory positions).

The filter knows the rotation as theta(t) = theta0 + omega t about a fixed
pole (`filter.earth.*`, t = coordinate time since the time origin, TDB
seconds). Over hours, the real rotation (precession-nutation of the CIP,
UT1, polar motion) is that to well below a metre once the pole is the CIP of
the span's middle and theta the Earth rotation angle: this script computes
those parameters and the site in that frame, and checks them against
astropy's GCRS positions of the site at every minute of the span.

Usage (pinned, as PINT made data/pint):
  python3 -m venv .venv-astro
  .venv-astro/bin/pip install astropy==8.0.3 astropy-iers-data==0.2026.11.23.0.35.53
  .venv-astro/bin/python scripts/earth_orientation.py \
      --itrf-m 882589.289 -4924872.368 3943729.418 \
      --utc-mjd 60800 --hours 6 --time-origin-tdb-mjd 60795
It prints the YAML lines of the parameters and the fit's residual.
"""

import argparse

import erfa
import numpy as np
from astropy import units as u
from astropy.coordinates import EarthLocation
from astropy.time import Time
from astropy.utils import iers

# The bundled IERS-B table (astropy-iers-data), never a download.
iers.conf.auto_download = False


def rot_z(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def tilt(pole):
    """The smallest rotation carrying z onto `pole` (as the filter's)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, pole)
    s = np.linalg.norm(axis)
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + kx * s + kx @ kx * (1.0 - pole[2])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--itrf-m", nargs=3, type=float, required=True)
    ap.add_argument("--utc-mjd", type=float, required=True, help="span start, UTC MJD")
    ap.add_argument("--hours", type=float, required=True)
    ap.add_argument("--time-origin-tdb-mjd", type=float, required=True)
    a = ap.parse_args()

    loc = EarthLocation.from_geocentric(*a.itrf_m, unit=u.m)
    minutes = np.arange(0.0, a.hours * 60.0 + 1e-9, 1.0)
    times = Time(a.utc_mjd, minutes / 1440.0, format="mjd", scale="utc", location=loc)
    gcrs, _ = loc.get_gcrs_posvel(times)
    r = gcrs.xyz.to_value(u.m).T

    mid = times[len(times) // 2]
    x, y, _s = erfa.xys06a(mid.tt.jd1, mid.tt.jd2)
    pole = np.array([x, y, np.sqrt(1.0 - x * x - y * y)])

    # t: TDB seconds since the time origin; theta = ERA(UT1).
    origin = Time(a.time_origin_tdb_mjd, format="mjd", scale="tdb")
    t = (times.tdb - origin).to_value(u.s)
    era = erfa.era00(times.ut1.jd1, times.ut1.jd2)
    era = np.unwrap(era)
    omega, theta0 = np.polyfit(t - t[0], era, 1)
    theta0 -= omega * t[0]

    q = tilt(pole)
    frames = [q @ rot_z(theta0 + omega * ti) for ti in t]
    site = np.mean([f.T @ ri for f, ri in zip(frames, r)], axis=0)
    res = np.array([np.linalg.norm(f @ site - ri) for f, ri in zip(frames, r)])

    print(f"# {a.hours} h from UTC MJD {a.utc_mjd}: the model against astropy's GCRS site")
    print(f"# positions every minute: RMS {np.sqrt(np.mean(res ** 2)):.3f} m, worst {res.max():.3f} m")
    print(f"# (ERA fit residual {np.abs(era - theta0 - omega * t).max():.2e} rad)")
    print(f"filter.earth.rotation_angle_rad: {np.mod(theta0, 2 * np.pi):.15f}")
    print(f"filter.earth.rotation_rate_rad_s: {omega:.15e}")
    print(f"filter.earth.pole: [{pole[0]:.15e}, {pole[1]:.15e}, {pole[2]:.17f}]")
    print(f"filter.initial.site_m: [{site[0]:.3f}, {site[1]:.3f}, {site[2]:.3f}]")


if __name__ == "__main__":
    main()
