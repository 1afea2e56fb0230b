"""The reference rows of tests/data/reference (certified solutions of the discrete problem), solved through
Python with the tolerances of the repository's tests/it/reference.rs: area fraction within 0.5 %
relative + 2 nodes, plastic fraction within 0.002, complementarity residuals below 1e-6 of the
height range, the cap respected and the load carried to 1e-10."""

import json

import pytest

import asperity


def rows_of(reference, name):
    refs = json.loads((reference / "reference.json").read_text())
    rows = [r for r in refs["results"] if r["surface"] == name]
    assert rows, f"no rows for {name}"
    return refs, rows


@pytest.mark.parametrize("name", ["rough-256-h08-s1", "rough-512-h08-s2"])
@pytest.mark.parametrize("key", ["periodic", "free"])
def test_reference_rows_match_certified_solutions(reference, name, key):
    refs, rows = rows_of(reference, name)
    nx, ny = rows[0]["nx"], rows[0]["ny"]
    lx, ly = rows[0]["size_m"]
    # The heights as stored (float32 metres), no levelling, as the reference solved them.
    s = asperity.read(reference / f"{name}.tiff", pixel_size=lx / nx, height_unit="m")
    assert s.shape == (ny, nx)
    assert s.size == pytest.approx((lx, ly), rel=1e-12)
    contacts = {}
    failures = []
    for row in rows:
        expected = row["expected"][key]
        assert expected["certified"] is True
        pmax = row["pmax_pa"]
        if pmax not in contacts:
            contacts[pmax] = asperity.Contact(
                s, modulus=refs["estar_pa"], pmax=pmax, periodic=key == "periodic", level="none", warm_start=False
            )
        p = row["mean_pressure_pa"]
        r = contacts[pmax].solve(p)
        case = f"{name} {key} p={p:e} pmax={pmax}"
        area = expected["area_fraction"]
        plastic = expected.get("plastic_fraction") or 0.0
        if not r.converged:
            failures.append(f"{case}: {r.termination} after {r.iterations} iterations")
        if abs(r.area_fraction - area) > 0.005 * area + 2.0 / (nx * ny):
            failures.append(f"{case}: area fraction {r.area_fraction} vs {area}")
        if abs(r.plastic_fraction - plastic) > 0.002:
            failures.append(f"{case}: plastic fraction {r.plastic_fraction} vs {plastic}")
        if r.residual > 1e-6:
            failures.append(f"{case}: residuals {r.residuals}")
        if pmax is not None and r.max_pressure > pmax * (1 + 1e-9):
            failures.append(f"{case}: max pressure {r.max_pressure} above the cap {pmax}")
        if abs(r.load_error) > 1e-10:
            failures.append(f"{case}: load error {r.load_error}")
        # Where ContactMechanics does not converge, this solver does, in fewer than 3000 iterations.
        if key == "free" and row.get("cm_free", {}).get("converged") is False and r.iterations >= 3000:
            failures.append(f"{case}: {r.iterations} iterations")
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("key", ["periodic", "free"])
def test_reference_curve_through_contact_curve_gives_the_certified_fractions(reference, key):
    """The path a notebook takes: read, one Contact per material, curve() over its loads
    (warm-started, reported in the order given), the pressure a numpy array whose mean is the
    load."""
    name = "rough-256-h08-s1"
    refs, rows = rows_of(reference, name)
    nx, ny = rows[0]["nx"], rows[0]["ny"]
    lx, ly = rows[0]["size_m"]
    s = asperity.read(reference / f"{name}.tiff", pixel_size=lx / nx, height_unit="m")
    failures = []
    for pmax in sorted({r["pmax_pa"] for r in rows}, key=lambda v: (v is not None, v or 0.0)):
        group = [r for r in rows if r["pmax_pa"] == pmax]
        # Given in decreasing order: reported in that order all the same.
        group.sort(key=lambda r: -r["mean_pressure_pa"])
        c = asperity.Contact(s, modulus=refs["estar_pa"], pmax=pmax, periodic=key == "periodic", level="none")
        curve = c.curve([r["mean_pressure_pa"] for r in group])
        assert len(curve) == len(group)
        for row, r in zip(group, curve):
            expected = row["expected"][key]
            p = row["mean_pressure_pa"]
            case = f"{name} {key} p={p:e} pmax={pmax}"
            assert r.mean_pressure == p, case
            if abs(r.pressure.mean() - p) > 1e-9 * p:
                failures.append(f"{case}: mean pressure {r.pressure.mean()} is not the load")
            area, plastic = expected["area_fraction"], expected.get("plastic_fraction") or 0.0
            if not r.converged:
                failures.append(f"{case}: {r.termination}")
            if abs(r.area_fraction - area) > 0.005 * area + 2.0 / (nx * ny):
                failures.append(f"{case}: area fraction {r.area_fraction} vs {area}")
            if abs(r.plastic_fraction - plastic) > 0.002:
                failures.append(f"{case}: plastic fraction {r.plastic_fraction} vs {plastic}")
    assert not failures, "\n".join(failures)
