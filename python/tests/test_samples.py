"""Third-party scans of the shared samples, read through Python, against what the samples'
MANIFEST.json records (SurfaceTopography's reading), with the tolerances of the shared
tools/check_samples.py and the repository's tests/it/samples.rs: grid, physical size, plane-levelled Sq and Sdq (Rq and Rdq for
profiles)."""

import json
import warnings

import numpy as np
import pytest

import asperity
from conftest import shared_dir

#: SurfaceTopography's rms gradient on the grid (every difference whose points are defined, the
#: library's definition) for the scans with holes whose manifest lists only its interpolating
#: value, as the repository's tests/it/samples.rs pins them.
ON_THE_GRID = {"ST__sur-2.sur": 0.0031058461517814643, "ST__frt-1.frt": 0.012458149780914434}

UNIT = {"m": 1.0, "mm": 1e-3, "µm": 1e-6, "um": 1e-6, "nm": 1e-9, "Å": 1e-10, None: 1.0}


def manifest_entries():
    path = shared_dir() / "samples" / "MANIFEST.json"
    if not path.is_file():
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"shared samples not found at {path}"))]
    return [pytest.param(e, id=e["file"]) for e in json.loads(path.read_text())["files"] if e.get("st")]


@pytest.mark.parametrize("entry", manifest_entries())
def test_sample_reads_as_the_manifest_says(samples, entry):
    st = entry["st"]
    k = UNIT[st["unit"]]
    extra = {} if st["unit"] else {"height_unit": "m", "pixel_size": st["pixel_size"][0]}
    tq, td = (0.01, 0.02) if st["n_undefined"] > 0 else (0.001, 0.005)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = asperity.read(samples / entry["file"], **extra)
    d = s.stats(level="plane")
    if st["dim"] == 2:
        assert isinstance(s, asperity.Surface)
        assert [d["nx"], d["ny"]] == st["nb_grid_pts"]
        assert s.shape == (st["nb_grid_pts"][1], st["nb_grid_pts"][0])
        assert s.heights.shape == s.shape and s.heights.dtype == np.float64
        assert d["undefined_points"] == st["n_undefined"] == np.isnan(s.heights).sum()
        for got, want in zip(d["size_m"], st["physical_sizes"]):
            assert got == pytest.approx(want * k, rel=1e-3)
        sq = st["rms_height_Sq_plane_detrended"] * k
        assert abs(d["sq_m"] - sq) <= max(tq * sq, 1e-9 * st["rms_height_Sq_raw"] * k)
        sdqs = [st["rms_gradient_Sdq_plane_detrended"]] + [
            st[x] for x in ("rms_gradient_Sdq_on_grid_plane_detrended",) if x in st
        ]
        floor = 1e-9 * max(st["rms_gradient_Sdq_raw"], 1e-300)
        pinned = ON_THE_GRID.get(entry["file"])
        matches_pinned = pinned is not None and abs(d["sdq"] - pinned) <= 1e-9 * pinned
        assert matches_pinned or any(abs(d["sdq"] - v) <= max(td * v, floor) for v in sdqs), (d["sdq"], sdqs)
    else:
        assert isinstance(s, asperity.Profile)
        assert d["nx"] == st["nb_grid_pts"][0] and d["ny"] == 1
        assert s.shape == (st["nb_grid_pts"][0],)
        assert d["size_m"][0] == pytest.approx(st["physical_sizes"][0] * k, rel=1e-3)
        assert d["rq_m"] == pytest.approx(st["rms_height_Rq_line_detrended"] * k, rel=tq)
        assert d["rdq"] == pytest.approx(st["rms_slope_Rdq_line_detrended"], rel=td)


def test_stats_has_the_keys_of_stats_json(samples):
    s = asperity.read(samples / "ST__matrix-3.txt")
    keys = ["nx", "ny", "pixel_size_m", "size_m", "undefined_points", "sa_m", "sq_m", "sp_m", "sv_m", "sz_m"]
    keys += ["ssk", "sku", "sdq", "sdr"]
    assert list(s.stats()) == keys
    # plane is the default levelling, as for the command line.
    assert s.stats() == s.stats(level="plane") == s.level("plane").stats(level="none")
    assert s.stats(level="none")["sq_m"] != s.stats()["sq_m"]
    assert s.format == "ascii-matrix" and s.channel == "ZSensor"
    assert s.pixel_size_source == "file" and s.height_scale_source == "file"


def test_profile_stats_have_the_iso_4287_keys(samples):
    p = asperity.read(samples / "ST__xy-4.txt", pixel_size=1e-6, height_unit="um")
    keys = ["nx", "ny", "pixel_size_m", "size_m", "undefined_points", "ra_m", "rq_m", "rp_m", "rv_m", "rz_m"]
    keys += ["rsk", "rku", "rdq"]
    assert list(p.stats()) == keys
    assert p.pixel_size == 1e-6 and p.length == pytest.approx(p.shape[0] * 1e-6)
    assert p.heights.ndim == 1
    with pytest.raises(ValueError, match="profile"):
        asperity.Contact(p, modulus=1e11)


def test_channels_by_name_and_index(samples):
    path = samples / "ST__spot_1-1000nm.ibw"
    first = asperity.read(path)
    assert first.channel == "HeightTrace"
    by_name = asperity.read(path, channel="HeightRetrace")
    by_index = asperity.read(path, channel=1)
    assert by_name.channel == by_index.channel == "HeightRetrace"
    assert np.array_equal(by_name.heights, by_index.heights)
    with pytest.raises(ValueError, match="Nope"):
        asperity.read(path, channel="Nope")
    # A channel that does not hold heights is refused with the library's hint.
    with pytest.raises(asperity.Error, match="not heights"):
        asperity.read(path, channel="PhaseTrace")


def test_a_read_surface_is_levelled_by_plane_for_the_contact(samples):
    s = asperity.read(samples / "ST__matrix-3.txt")
    assert asperity.Contact(s, modulus=1e11).level == "plane"
    # A measured scan is not one period: solved periodic, it is warned of.
    with pytest.warns(UserWarning, match="opposite edges do not match"):
        assert asperity.Contact(s, modulus=1e11, periodic=True).level == "mean"
    assert asperity.Contact(asperity.Surface(s.heights, pixel_size=s.pixel_size), modulus=1e11).level == "none"
