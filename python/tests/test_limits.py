"""What the Python package refuses rather than abort on, and what it does when used from
several threads: huge arrays, the memory of the stresses, thread counts, escaped messages."""

import threading

import numpy as np
import pytest

import asperity
from conftest import self_affine


def test_a_huge_array_is_a_memory_error_never_an_abort():
    huge = np.broadcast_to(0.0, (100000, 100000))
    with pytest.raises(MemoryError, match="100000 x 100000"):
        asperity.Surface(huge, pixel_size=1e-6)
    with pytest.raises(MemoryError):
        asperity.Profile(np.broadcast_to(0.0, (10**12,)), pixel_size=1e-6)
    # The interpreter goes on: a small surface still works.
    s = asperity.Surface(np.broadcast_to(0.0, (4, 4)) + self_affine(4), pixel_size=1e-6)
    assert s.shape == (4, 4)


def test_huge_sequences_are_refused_before_they_are_taken():
    c = asperity.Contact(asperity.Surface(self_affine(16), pixel_size=1e-6), modulus=1e11)
    with pytest.raises(ValueError, match="at most 100000"):
        c.curve(np.broadcast_to(1e6, (10**10,)))
    with pytest.raises(ValueError, match="at most 100000"):
        c.approach_curve(np.broadcast_to(1e-9, (10**10,)))
    with pytest.raises(ValueError, match="two"):
        asperity.Surface(self_affine(4), pixel_size=np.broadcast_to(1e-6, (10**10,)))


def test_stresses_go_through_the_memory_guard(monkeypatch):
    s = asperity.Contact(asperity.Surface(self_affine(32), pixel_size=1e-6), modulus=1e11).solve(1e7)
    monkeypatch.setenv("ASPERITY_MEMORY_LIMIT", "64KiB")
    with pytest.raises(MemoryError, match="the stresses of 32 x 32 nodes on 3 planes.*force=True"):
        s.stresses(["0.5um", "1um", "2um"], nu=0.3)
    forced = s.stresses(["0.5um", "1um", "2um"], nu=0.3, force=True)
    assert len(forced["von_mises"]) == 3
    monkeypatch.delenv("ASPERITY_MEMORY_LIMIT")
    with pytest.raises(ValueError, match="1000 times the larger side"):
        s.stresses(["1m"], nu=0.3)


def test_thread_counts_above_the_command_lines_bound_are_refused_at_once(tmp_path):
    surface = asperity.Surface(self_affine(16), pixel_size=1e-6)
    with pytest.raises(ValueError, match="threads=1000: at most .* on this machine"):
        asperity.Contact(surface, modulus=1e11, threads=1000)
    with pytest.raises(ValueError, match="jobs=1000: at most"):
        asperity.batch(tmp_path / "none.toml", jobs=1000)
    assert asperity.Contact(surface, modulus=1e11, threads=2).threads == 2


def test_a_contact_used_from_two_threads_solves_one_call_after_the_other():
    surface = asperity.Surface(self_affine(96), pixel_size=1e-6)
    c = asperity.Contact(surface, modulus=1e11, pmax=3e9, warm_start=False)
    alone = {p: asperity.Contact(surface, modulus=1e11, pmax=3e9).solve(p).area_fraction for p in (1e7, 3e7)}
    results, errors = {}, []

    def solve(p):
        try:
            for _ in range(3):
                results[p] = c.solve(p).area_fraction
                assert c.modulus == 1e11
        except Exception as e:  # noqa: BLE001 - the test reports any error
            errors.append(e)

    workers = [threading.Thread(target=solve, args=(p,)) for p in (1e7, 3e7)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert not errors, errors
    assert results == alone


def test_messages_quote_a_files_text_with_its_control_characters_escaped(tmp_path):
    path = tmp_path / "odd.gsf"
    header = b"Gwyddion Simple Field 1.0\nXRes = 2\nYRes = 2\nXReal = 2e-6\nYReal = 2e-6\nXYUnits = m\n"
    header += b"Title = t\nZUnits = \x1b[2J\x1b]0;pwned\x07\n\0"
    header += b"\0" * (-len(header) % 4)
    path.write_bytes(header + np.zeros(4, dtype="<f4").tobytes())
    with pytest.raises(asperity.Error) as e:
        asperity.read(path)
    message = str(e.value)
    assert "\\x1b[2J\\x1b]0;pwned\\x07" in message and "\x1b" not in message and "\x07" not in message
