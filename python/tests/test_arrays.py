"""Arrays in and out: surfaces from numpy arrays, shapes [y, x], dtypes, NaN holes, copies."""

import numpy as np
import pytest

import asperity
from conftest import self_affine


def test_a_surface_from_an_array_keeps_its_heights_shape_and_pixel_sizes():
    h = self_affine(64, ny=48, dx=0.5e-6)
    s = asperity.Surface(h, pixel_size=(0.5e-6, "0.25um"))
    assert s.shape == (48, 64) == h.shape
    assert s.pixel_size == (0.5e-6, 0.25e-6)
    assert s.size == pytest.approx((64 * 0.5e-6, 48 * 0.25e-6))
    assert s.heights.dtype == np.float64
    assert np.array_equal(s.heights, h)
    assert s.path is None and s.format is None and s.channel is None
    # The heights are a copy, both ways.
    out = s.heights
    out[0, 0] = 1.0
    h[1, 1] = 1.0
    assert s.heights[0, 0] != 1.0 and s.heights[1, 1] != 1.0


def test_any_array_like_is_taken_as_float64():
    ints = np.arange(12, dtype=np.int32).reshape(3, 4)
    s = asperity.Surface(ints, pixel_size="1um")
    assert s.heights.dtype == np.float64 and np.array_equal(s.heights, ints)
    assert s.pixel_size == (1e-6, 1e-6)
    lists = asperity.Surface([[0.0, 1e-9], [2e-9, 3e-9]], size=(2e-6, 4e-6))
    assert lists.pixel_size == (1e-6, 2e-6)
    # Views with strides (a transposed, sliced array) are read as they look.
    h = self_affine(40)
    view = h.T[::2, 1:]
    assert np.array_equal(asperity.Surface(view, pixel_size=1e-6).heights, view)
    f32 = asperity.Surface(h.astype(np.float32), pixel_size=1e-6)
    assert np.array_equal(f32.heights, h.astype(np.float32).astype(np.float64))


def test_a_solution_gives_maps_of_the_grid_shape_and_dtypes():
    s = asperity.Surface(self_affine(64, ny=48), pixel_size=1e-6)
    c = asperity.Contact(s, modulus=100e9, pmax=3e9)
    r = c.solve(1e8)
    assert r.shape == c.shape == (48, 64)
    for name in ("pressure", "gap", "deflection"):
        a = getattr(r, name)
        assert a.shape == (48, 64) and a.dtype == np.float64, name
    for name in ("contact", "plastic"):
        a = getattr(r, name)
        assert a.shape == (48, 64) and a.dtype == np.bool_, name
    assert np.array_equal(r.contact, r.pressure > 0)
    assert r.contact.sum() == r.contact_nodes and r.plastic.sum() == r.plastic_nodes
    assert r.area_fraction == r.contact_nodes / (48 * 64)
    assert r.pressure.mean() == pytest.approx(1e8, rel=1e-9)
    assert r.load == pytest.approx(1e8 * 64e-6 * 48e-6, rel=1e-12)
    assert r.max_pressure <= 3e9 * (1 + 1e-9)
    assert r.error_history.shape == (r.iterations,) and r.error_history[-1] == r.error
    d = r.to_dict()
    assert set(d) >= {"mean_pressure_pa", "load_n", "area_fraction", "plastic_fraction", "iterations", "residuals"}
    assert (d["area_fraction"], d["termination"], d["load_n"]) == (r.area_fraction, r.termination, r.load)
    assert d["residuals"]["gap_on_contact"] == r.residuals["gap_on_contact"]


def test_holes_are_filled_kept_out_or_refused():
    h = self_affine(48)
    h[10:13, 20:24] = np.nan
    s = asperity.Surface(h, pixel_size=1e-6)
    assert s.undefined_points == 12
    assert np.isnan(s.heights).sum() == 12
    assert s.stats()["undefined_points"] == 12
    filled = asperity.Contact(s, modulus=1e11, holes="fill").solve(1e8)
    assert not np.isnan(filled.gap).any()
    low = asperity.Contact(s, modulus=1e11, holes="low").solve(1e8)
    assert np.isnan(low.gap).sum() == 12 and np.all(np.isnan(low.gap[10:13, 20:24]))
    assert np.all(low.pressure[10:13, 20:24] == 0)
    with pytest.raises(ValueError, match="12 undefined points"):
        asperity.Contact(s, modulus=1e11, holes="error")


def test_a_curve_is_returned_in_the_order_given_and_matches_single_solves():
    s = asperity.Surface(self_affine(64), pixel_size=1e-6)
    c = asperity.Contact(s, modulus="100GPa", pmax="3GPa")
    rs = c.curve([1e9, "10MPa", 1e8])
    assert [r.mean_pressure for r in rs] == [1e9, 1e7, 1e8]
    assert rs[0].area_fraction > rs[2].area_fraction > rs[1].area_fraction
    cold = asperity.Contact(s, modulus=1e11, pmax=3e9, warm_start=False)
    for r in rs:
        again = cold.solve(r.mean_pressure)
        assert np.abs(again.pressure - r.pressure).sum() / r.pressure.sum() < 1e-5
    by_load = c.curve(loads=[r.load for r in rs])
    assert [r.mean_pressure for r in by_load] == pytest.approx([1e9, 1e7, 1e8], rel=1e-12)


def test_levelling_is_applied_before_the_contact():
    h = self_affine(64)
    x = np.arange(64) * 1e-6
    tilted = h + 0.2 * x[None, :]
    s = asperity.Surface(tilted, pixel_size=1e-6)
    plain = asperity.Contact(asperity.Surface(h, pixel_size=1e-6), modulus=1e11, level="plane").solve(1e8)
    levelled = asperity.Contact(s, modulus=1e11, level="plane")
    assert levelled.level == "plane"
    r = levelled.solve(1e8)
    assert r.area_fraction == pytest.approx(plain.area_fraction, abs=2 / 64**2)
    # Unlevelled, the tilt puts the contact on one edge.
    edge = asperity.Contact(s, modulus=1e11).solve(1e8)
    assert edge.edge_contact_nodes > 0
    assert s.level("plane").stats(level="none")["sq_m"] == pytest.approx(s.stats()["sq_m"], rel=1e-9)


def test_a_profile_from_an_array():
    p = asperity.Profile(np.sin(np.linspace(0, 20, 500)) * 1e-6, "0.1um")
    assert p.shape == (500,) and p.pixel_size == pytest.approx(1e-7)
    st = p.stats(level="none")
    assert st["nx"] == 500 and st["rq_m"] == pytest.approx(np.sqrt(np.mean((p.heights - p.heights.mean()) ** 2)))
    with pytest.raises(ValueError, match="1-D"):
        asperity.Profile(np.zeros((3, 3)), 1e-6)
