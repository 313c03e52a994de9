"""Bearing benchmark: k_r of the 30218 at one operating point, vectorised slices against a naive
per-slice Python loop of the same algorithm (scalar Newton per slice), measured in this process.

Run: ``python bench/bench_bearing.py``. Times are best-of-N wall times on this machine; the ratio
against the naive loop is the figure to compare across machines. The naive loop must agree with the
vectorised result (printed), otherwise the comparison is meaningless.
"""

from __future__ import annotations

import math

from _timing import best

from model.bearings import catalogue_geometry, tapered_roller_coefficients
from model.bearings.bending import DEFAULT_SLICE_COUNT, PAPER_TOLERANCE, STRIBECK_LINE_CONTACT, solve_slices
from model.bearings.hertz import line_contact_coefficients

RADIAL_LOAD_N = 4300.0  # DE bearing, weight share of the reconstructed air blower
SPEED_RPM = 6000.0


def _invert_scalar(delta, a, b):
    """Eq. 5 inverted for one slice (same start and Newton in ln q as model.bearings.hertz)."""
    if delta <= 0.0:
        return 0.0
    q = delta / (-b)
    for _ in range(2):
        q = delta / (a + b * math.log(q))
    u = math.log(q)
    for _ in range(60):
        eu = math.exp(u)
        g = a + b * u
        step = (eu * g - delta) / (eu * (g + b))
        u -= step
        if abs(step) < 1e-13:
            break
    return math.exp(u)


def naive_bending_stiffness(geometry, radial_load_n, slice_count=DEFAULT_SLICE_COUNT, tolerance=PAPER_TOLERANCE):
    """The baseline: the slice model at zero tilt with explicit loops over rollers and slices."""
    a, b = line_contact_coefficients(geometry)
    z, length = geometry.roller_count, geometry.roller_length_m
    cos_alpha = math.cos(geometry.contact_angle_rad)
    dx = length / slice_count
    xs = [((i + 0.5) / slice_count - 0.5) * length for i in range(slice_count)]
    cs = [math.cos(2.0 * math.pi * j / z) for j in range(z)]
    q0 = STRIBECK_LINE_CONTACT * radial_load_n / (z * cos_alpha * length)
    deflection = q0 * (a + b * math.log(q0)) / cos_alpha
    for _ in range(100):
        force = force_stiffness = moment_tilt = 0.0
        for c in cs:
            for x in xs:
                q = _invert_scalar(deflection * cos_alpha * c, a, b)
                if q > 0.0:
                    s = 1.0 / (a + b * (math.log(q) + 1.0))
                    force += q * dx * c * cos_alpha
                    force_stiffness += s * c * c * dx * cos_alpha**2
                    moment_tilt += s * c * c * dx * x * x
        step = (force - radial_load_n) / force_stiffness
        if abs(step) <= tolerance * deflection and abs(force - radial_load_n) <= tolerance * radial_load_n:
            return moment_tilt
        deflection -= step
    raise RuntimeError("naive loop did not converge")


def main() -> None:
    geometry = catalogue_geometry("30218")
    fast = solve_slices(geometry, RADIAL_LOAD_N, 0.0).bending_stiffness_n_m_rad
    slow = naive_bending_stiffness(geometry, RADIAL_LOAD_N)
    t_slices = best(lambda: solve_slices(geometry, RADIAL_LOAD_N, 0.0), 200)
    t_tilted = best(lambda: solve_slices(geometry, RADIAL_LOAD_N, 3e-4), 200)
    t_all = best(lambda: tapered_roller_coefficients(geometry, RADIAL_LOAD_N, SPEED_RPM), 200)
    t_naive = best(lambda: naive_bending_stiffness(geometry, RADIAL_LOAD_N), 5)
    print(f"30218, F_r = {RADIAL_LOAD_N:.0f} N, n = {DEFAULT_SLICE_COUNT} slices x Z = {geometry.roller_count} rollers")
    print(f"k_r vectorised {fast:.6g} N m/rad, naive loop {slow:.6g} N m/rad (rel. diff {abs(fast - slow) / fast:.1e})")
    print(f"k_r, zero tilt (vectorised):          {t_slices * 1e3:8.3f} ms")
    print(f"k_r, tilt 3e-4 rad (vectorised):      {t_tilted * 1e3:8.3f} ms")
    print(f"k_t, k_r, C (tapered_roller_coefficients): {t_all * 1e3:8.3f} ms")
    print(f"k_r, naive per-slice Python loop:     {t_naive * 1e3:8.3f} ms")
    print(f"speed-up of the vectorised slices over the naive loop: {t_naive / t_slices:.1f}x")


if __name__ == "__main__":
    main()
