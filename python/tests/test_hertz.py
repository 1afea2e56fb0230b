"""Hertz: a sphere (a paraboloid of radius R) on a flat, non-periodic, elastic and capped,
against the closed form a = (3 W R / (4 E*))^(1/3), p0 = 3 W / (2 pi a^2), approach a^2 / R,
with the settings of the repository's tests/it/hertz.rs."""

import math

import numpy as np
import pytest

import asperity

MODULUS = 100e9
RADIUS = 10e-3
DX = 1e-6
N = 129


def sphere():
    c = (N - 1) / 2
    x = (np.arange(N) - c) * DX
    z = -(x[None, :] ** 2 + x[:, None] ** 2) / (2 * RADIUS)
    return asperity.Surface(z, pixel_size=DX)


def hertz(load):
    a = (3 * load * RADIUS / (4 * MODULUS)) ** (1 / 3)
    return a, 3 * load / (2 * math.pi * a * a)


def solve(load, pmax=None):
    c = asperity.Contact(sphere(), modulus=MODULUS, pmax=pmax, tol=1e-12, max_iter=2000)
    return c.solve(load=load)


# The load of a contact radius of 30 cells.
LOAD = 4 * MODULUS * (30 * DX) ** 3 / (3 * RADIUS)


def test_hertz_contact_radius_peak_pressure_and_approach_within_two_percent():
    a, p0 = hertz(LOAD)
    r = solve(LOAD)
    assert r.converged and r.termination == "converged"
    radius = math.sqrt(r.contact_nodes * DX * DX / math.pi)
    assert radius == pytest.approx(a, rel=0.02)
    assert r.max_pressure == pytest.approx(p0, rel=0.02)
    assert r.approach == pytest.approx(a * a / RADIUS, rel=0.02)
    assert r.edge_contact_nodes == 0
    assert r.load == pytest.approx(LOAD, rel=1e-14)
    # The load is carried by the pressures, to 1e-10.
    assert r.pressure.sum() * DX * DX == pytest.approx(LOAD, rel=1e-10)
    # The contact map is the disc p > 0.
    assert r.contact.sum() == r.contact_nodes


def test_capped_hertz_respects_pmax_and_complementarity():
    _, p0 = hertz(LOAD)
    elastic = solve(LOAD)
    pmax = 0.7 * elastic.max_pressure
    r = solve(LOAD, pmax=pmax)
    assert r.converged
    assert r.pmax == pmax
    assert r.max_pressure <= pmax * (1 + 1e-9)
    assert r.plastic_nodes > 0 and 0 < r.plastic_fraction < 1
    assert r.plastic.sum() == r.plastic_nodes
    # Capped: the contact grows to carry the same load.
    assert r.contact_nodes > elastic.contact_nodes
    assert r.residual < 1e-6
    # Negative gap (the plastic penetration) on capped nodes only.
    assert np.all(r.gap[r.plastic] <= 1e-12)


def test_pmax_above_the_peak_leaves_the_elastic_solution():
    elastic = solve(LOAD)
    capped = solve(LOAD, pmax=1.5 * elastic.max_pressure)
    assert capped.plastic_nodes == 0
    assert capped.contact_nodes == elastic.contact_nodes
    assert np.max(np.abs(capped.pressure - elastic.pressure)) < 1e-8 * elastic.max_pressure


def test_yield_strength_and_bodies_give_the_same_material():
    e = 210e9
    c = asperity.Contact(sphere(), e1=e, nu1=0.3, e2="rigid", nu2=0.3, yield_strength="1GPa")
    assert c.modulus == pytest.approx(e / (1 - 0.09), rel=1e-15)
    assert c.pmax == 3e9
    d = asperity.Contact(sphere(), e1="210GPa", nu1=0.3, e2=210e9, nu2=0.3)
    assert d.modulus == pytest.approx(e / (2 * 0.91), rel=1e-15)
    assert d.pmax is None


def test_force_at_a_given_approach_is_hertz_within_one_percent():
    # delta = a^2 / R for a contact 60 cells across; F = (4/3) E* R^(1/2) delta^(3/2).
    delta = (30 * DX) ** 2 / RADIUS
    c = asperity.Contact(sphere(), modulus=MODULUS, level="none", tol=1e-12, max_iter=2000)
    s = c.solve_approach(delta)
    assert s.converged and s.control == "approach" and s.approach == delta
    force = 4 / 3 * MODULUS * math.sqrt(RADIUS) * delta**1.5
    assert abs(s.load / force - 1) < 0.01, (s.load, force)


def test_an_approach_curve_and_the_loads_it_finds_agree_capped():
    c = asperity.Contact(sphere(), modulus=MODULUS, pmax=1.3e8, level="none", tol=1e-12, max_iter=3000)
    curve = c.approach_curve(["90nm", "40nm"])
    assert [s.approach for s in curve] == [90e-9, 40e-9]
    assert curve[0].load > curve[1].load > 0 and curve[0].plastic_fraction > 0
    back = c.solve(curve[0].mean_pressure)
    assert back.control == "load"
    assert abs(back.approach / 90e-9 - 1) < 1e-8
    assert np.array_equal(back.pressure > 0, curve[0].pressure > 0)


def test_check_resolution_reports_the_fractions_at_half_the_resolution():
    c = asperity.Contact(sphere(), modulus=MODULUS, level="none", tol=1e-10, check_resolution=True)
    s = c.solve(load=LOAD)
    assert s.area_fraction_half is not None and abs(s.area_fraction_half / s.area_fraction - 1) < 0.05
    assert s.to_dict()["area_fraction_half"] == s.area_fraction_half
    plain = asperity.Contact(sphere(), modulus=MODULUS, level="none").solve(load=LOAD)
    assert plain.area_fraction_half is None and plain.plastic_fraction_half is None


def test_hertz_stresses_below_the_surface_peak_at_half_the_contact_radius():
    # Hertz, nu = 0.3: von Mises peaks at 0.62 p0 near 0.48 a on the axis;
    # "auto" samples 0.5 a, a being the radius of the contact patch.
    s = solve(LOAD)
    st = s.stresses("auto", nu=0.3)
    p0 = s.max_pressure
    assert abs(st["max_von_mises_pa"] / p0 - 0.62) < 0.02 * 0.62
    a = math.sqrt(s.contact_nodes * DX * DX / math.pi)
    assert st["max_von_mises_depth_m"] == pytest.approx(0.5 * a, rel=1e-9)
    assert len(st["von_mises"]) == len(st["depths_m"]) == 5
    assert st["von_mises"][0].shape == (N, N)
    assert st["yielded_volume_fraction"] is None
    given = s.stresses(["1um", 20e-6], nu=0.3, yield_strength=0.3 * p0)
    assert given["depths_m"] == [1e-6, 20e-6]
    # The share of the planes' points above the yield strength, and the
    # planes' largest value.
    planes = np.stack(given["von_mises"])
    assert (planes > 0.3 * p0).any()
    assert given["yielded_volume_fraction"] == np.mean(planes > 0.3 * p0)
    assert given["max_von_mises_pa"] == planes.max()
    with pytest.raises(ValueError, match=r"\(-1, 0.5\]"):
        s.stresses(["1um"], nu=0.7)
    with pytest.raises(ValueError, match="not a positive length"):
        s.stresses([0.0], nu=0.3)


def test_a_profile_is_solved_as_hertz_s_cylinder():
    # One row of heights: the plane-strain line contact. W' per unit length
    # for a half-width of 95 nodes: a = sqrt(4 W' R / (pi E*)), p0 = 2 W' / (pi a).
    radius, dx, n = 5e-3, 0.1e-6, 241
    x = (np.arange(n) - n // 2) * dx
    profile = asperity.Surface((-(x**2) / (2 * radius))[None, :], pixel_size=dx)
    a = 95 * dx
    w = math.pi * MODULUS * a * a / (4 * radius)
    r = asperity.Contact(profile, modulus=MODULUS).solve(w / (n * dx))
    assert r.converged
    assert r.to_dict()["load_n_per_m"] == pytest.approx(w, rel=1e-12)
    assert abs(r.contact_nodes - 190) <= 2
    assert r.max_pressure == pytest.approx(2 * w / (math.pi * a), rel=0.01)
    with pytest.raises(ValueError, match="profile"):
        r.stresses(["1um"], nu=0.3)
