"""Errors are Python exceptions carrying the library's one-line messages."""

import numpy as np
import pytest

import asperity
from conftest import REPO, self_affine


@pytest.fixture
def surface():
    return asperity.Surface(self_affine(32), pixel_size=1e-6)


def test_a_missing_file_is_an_oserror_naming_the_file(tmp_path):
    path = tmp_path / "nothing.sur"
    with pytest.raises(asperity.Error, match="nothing.sur") as e:
        asperity.read(path)
    assert isinstance(e.value, OSError)
    assert "No such file" in str(e.value)


def test_a_file_of_no_known_format_is_refused(tmp_path):
    path = tmp_path / "empty.txt"
    path.write_bytes(b"")
    with pytest.raises(asperity.Error, match="the file is empty"):
        asperity.read(path)


def test_a_scan_without_pixel_size_asks_for_one(tmp_path):
    path = tmp_path / "matrix.txt"
    np.savetxt(path, self_affine(8))
    with pytest.raises(asperity.Error, match="pixel size"):
        asperity.read(path)
    with pytest.warns(UserWarning, match="metres"):
        s = asperity.read(path, pixel_size="1um")
    assert s.pixel_size == (1e-6, 1e-6) and s.pixel_size_source == "user"
    nm = asperity.read(path, pixel_size="1um", height_unit="nm")
    assert np.allclose(nm.heights, s.heights * 1e-9, rtol=1e-12, atol=0)


def test_bad_units_are_value_errors_with_the_library_message(surface):
    with pytest.raises(ValueError, match="unknown pressure unit 'psi'"):
        asperity.Contact(surface, modulus="10 psi")
    with pytest.raises(ValueError, match="modulus: '3um': unknown pressure unit 'um'"):
        asperity.Contact(surface, modulus="3um")
    with pytest.raises(ValueError, match="does not start with a number"):
        asperity.Surface(np.zeros((2, 2)), pixel_size="abc")
    with pytest.raises(ValueError, match="unknown length unit 'GPa'"):
        asperity.Surface(np.zeros((2, 2)), pixel_size="3GPa")
    with pytest.raises(ValueError, match="not a length unit"):
        asperity.read(REPO / "data" / "rough-64.txt", height_unit="furlong")
    with pytest.raises(TypeError, match="number"):
        asperity.Contact(surface, modulus=[1e9])


def test_bad_materials_and_loads_are_value_errors(surface):
    with pytest.raises(ValueError, match="modulus must be positive, got -1000000000 Pa"):
        asperity.Contact(surface, modulus=-1e9)
    with pytest.raises(ValueError, match="give modulus, or all of e1, nu1, e2 and nu2"):
        asperity.Contact(surface)
    with pytest.raises(ValueError, match="pmax must be positive, got 0 Pa"):
        asperity.Contact(surface, modulus=1e11, pmax=0.0)
    with pytest.raises(ValueError, match="nu1 must lie in"):
        asperity.Contact(surface, e1=1e11, nu1=0.7, e2=1e11, nu2=0.3)
    with pytest.raises(ValueError, match="all of e1, nu1, e2 and nu2"):
        asperity.Contact(surface, e1=1e11, nu1=0.3)
    with pytest.raises(ValueError, match="not both"):
        asperity.Contact(surface, modulus=1e11, pmax=1e9, yield_strength=1e9)
    with pytest.raises(ValueError, match="tol must be positive, got 0"):
        asperity.Contact(surface, modulus=1e11, tol=0.0)
    # The command line's rule: a tolerance of 10 % stops before the contact is found.
    with pytest.raises(ValueError, match="tol 0.5: a relative change of 10 %"):
        asperity.Contact(surface, modulus=1e11, tol=0.5)
    with pytest.raises(ValueError, match="unknown levelling 'tilt'"):
        asperity.Contact(surface, modulus=1e11, level="tilt")
    with pytest.raises(ValueError, match="unknown hole policy"):
        asperity.Contact(surface, modulus=1e11, holes="zero")
    with pytest.raises(ValueError, match="unknown restart"):
        asperity.Contact(surface, modulus=1e11, restart="always")
    c = asperity.Contact(surface, modulus=1e11, pmax=1e9)
    with pytest.raises(ValueError, match="exceeds p_max"):
        c.solve(2e9)
    with pytest.raises(ValueError, match="mean pressure must be positive"):
        c.solve(-1.0)
    with pytest.raises(ValueError, match="one of them"):
        c.solve()
    # The contact is still usable.
    assert c.solve(1e8).converged


def test_bad_arrays_are_refused(surface):
    with pytest.raises(ValueError, match="2-D"):
        asperity.Surface(np.zeros(5), pixel_size=1e-6)
    with pytest.raises(ValueError, match="at least 2 points along x"):
        asperity.Surface(np.zeros((5, 1)), pixel_size=1e-6)
    with pytest.raises(ValueError, match="infinite"):
        asperity.Surface(np.array([[0.0, np.inf], [0.0, 0.0]]), pixel_size=1e-6)
    with pytest.raises(ValueError, match="no point of the surface is defined"):
        asperity.Surface(np.full((3, 3), np.nan), pixel_size=1e-6)
    with pytest.raises(ValueError, match="pixel size must be positive"):
        asperity.Surface(np.zeros((3, 3)), pixel_size=-1e-6)
    with pytest.raises(ValueError, match="pixel_size= .m. or size="):
        asperity.Surface(np.zeros((3, 3)))
    with pytest.raises(TypeError, match="asperity.Surface"):
        asperity.Contact(np.zeros((8, 8)), modulus=1e11)


def test_a_bad_manifest_is_an_error_naming_it(tmp_path):
    manifest = tmp_path / "m.toml"
    manifest.write_text("[material]\nmodulus = '100GPa'\nbogus = 1\n")
    with pytest.raises(asperity.Error, match="m.toml"):
        asperity.batch(manifest)
    with pytest.raises(asperity.Error, match="missing.toml"):
        asperity.batch(tmp_path / "missing.toml")
