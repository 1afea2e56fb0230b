"""Solves release the GIL, and Ctrl-C (a KeyboardInterrupt) stops a solve within one iteration,
leaving the Contact usable; with threads= too."""

import _thread
import threading
import time

import pytest

import asperity
from conftest import self_affine


@pytest.fixture(scope="module")
def large():
    return asperity.Surface(self_affine(1024, seed=3), pixel_size=1e-6)


def interrupted_solve(contact, delay):
    """Solves at 100 MPa, sends Ctrl-C after `delay` s from another thread; returns the seconds
    from the Ctrl-C to the KeyboardInterrupt."""
    sent = []

    def ctrl_c():
        sent.append(time.monotonic())
        _thread.interrupt_main()

    timer = threading.Timer(delay, ctrl_c)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            contact.solve(1e8)
    finally:
        timer.cancel()
    assert sent, "the solve ended before the Ctrl-C"
    return time.monotonic() - sent[0]


@pytest.mark.parametrize("threads", [None, 2])
def test_ctrl_c_stops_a_large_solve_quickly_and_leaves_the_contact_usable(large, threads):
    # A tolerance no solve reaches: only the iteration limit or a Ctrl-C ends it.
    c = asperity.Contact(large, modulus=1e11, pmax=3e9, tol=1e-30, max_iter=60, threads=threads)
    started = time.monotonic()
    full = c.solve(1e8)
    seconds = time.monotonic() - started
    assert full.termination == "iteration_limit" and full.iterations == 60
    per_iteration = seconds / 60
    latency = interrupted_solve(c, delay=seconds / 4)
    # Within one iteration, with room for a loaded machine.
    assert latency < 2 * per_iteration + 0.2, (latency, per_iteration)
    # The contact is usable: the next solve runs to its end.
    again = c.solve(1e8)
    assert again.termination == "iteration_limit" and again.iterations == 60
    assert abs(again.area_fraction - full.area_fraction) < 0.01


def test_ctrl_c_stops_a_curve(large):
    c = asperity.Contact(large, modulus=1e11, tol=1e-30, max_iter=10_000)
    sent = []
    timer = threading.Timer(0.3, lambda: (sent.append(time.monotonic()), _thread.interrupt_main()))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        c.curve([1e7, 1e8])
    assert sent and time.monotonic() - sent[0] < 2.0


def test_a_solve_releases_the_gil():
    s = asperity.Surface(self_affine(512, seed=4), pixel_size=1e-6)
    c = asperity.Contact(s, modulus=1e11, tol=1e-30, max_iter=100)
    done = threading.Event()
    worker = threading.Thread(target=lambda: (c.solve(1e8), done.set()))
    worker.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
    worker.join()
    # Python kept running in this thread while the solve ran in the other.
    assert ticks > 10_000, ticks


def test_threads_gives_the_same_answer_as_the_shared_pool():
    s = asperity.Surface(self_affine(256, seed=5), pixel_size=1e-6)
    shared = asperity.Contact(s, modulus=1e11, pmax=3e9).solve(1e8)
    c = asperity.Contact(s, modulus=1e11, pmax=3e9, threads=1)
    assert c.threads == 1
    one = c.solve(1e8)
    assert one.contact_nodes == shared.contact_nodes
    assert abs(one.area_fraction - shared.area_fraction) == 0
    with pytest.raises(ValueError, match="threads"):
        asperity.Contact(s, modulus=1e11, threads=0)
