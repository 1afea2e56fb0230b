"""asperity.batch runs a manifest as `asperity batch` does and returns its summary."""

import pytest

import asperity
from conftest import REPO


def manifest(tmp_path, surfaces):
    text = "[material]\nmodulus = '100GPa'\npmax = '3GPa'\n[loads]\npressures = ['10MPa', '100MPa']\n"
    for path in surfaces:
        text += f"[[surface]]\npath = '{path}'\n"
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


def test_a_batch_writes_the_results_folder_and_resumes(tmp_path):
    rough = REPO / "data" / "rough-64.txt"
    m = manifest(tmp_path, [rough, tmp_path / "missing.tiff"])
    out = tmp_path / "results"
    with pytest.warns(UserWarning, match="missing.tiff.*going on with the other surfaces"):
        summary = asperity.batch(m, out=out)
    keys = {"cases", "solved", "skipped", "not_converged", "failed", "failed_surfaces", "maps_failed"}
    assert keys | {"failures", "out", "rows"} == set(summary)
    assert summary["cases"] == 4 and summary["solved"] == 2 and summary["skipped"] == 0
    assert summary["failed_surfaces"] == 1 and summary["failed"] == 2 and summary["not_converged"] == 0
    (surface, reason), = summary["failures"]
    assert "missing.tiff" in surface and "missing.tiff" in reason
    assert summary["out"] == str(out)
    for name in ("results.csv", "results.jsonl", "failed.csv"):
        assert (out / name).is_file(), name
    rows = summary["rows"]
    assert [r["mean_pressure_pa"] for r in rows] == [1e7, 1e8]
    # The same answers as a Contact on the same file (levelled by plane, warm-started).
    c = asperity.Contact(asperity.read(rough), modulus="100GPa", pmax="3GPa")
    for row, r in zip(rows, c.curve([1e7, 1e8])):
        assert row["contact_nodes"] == r.contact_nodes
        assert row["area_fraction"] == r.area_fraction
    # Run again: everything is found done.
    with pytest.warns(UserWarning, match="going on"):
        again = asperity.batch(m, out=out)
    assert again["skipped"] == 2 and again["solved"] == 0


def test_the_default_results_folder_is_beside_the_manifest(tmp_path):
    m = manifest(tmp_path, [REPO / "data" / "rough-64.txt"])
    summary = asperity.batch(m, jobs=1)
    assert summary["out"] == str(tmp_path / "m-results")
    assert (tmp_path / "m-results" / "results.csv").is_file()
