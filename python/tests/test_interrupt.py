"""Solves release the GIL, and Ctrl-C (a KeyboardInterrupt) stops a solve within one iteration,
leaving the Contact usable; with threads= too."""

import _thread
import signal
import threading
import time

import pytest

import asperity
from conftest import self_affine


@pytest.fixture(scope="module")
def large():
    return asperity.Surface(self_affine(512, seed=3), pixel_size=1e-6)


def interrupted(run, delay=0.2, patience=30.0):
    """Runs `run()`, which only a Ctrl-C can end (a tolerance no solve reaches), sending Ctrl-C
    from another thread after `delay` s, and again every `patience` s should one be missed;
    returns how many were sent before the KeyboardInterrupt. Timing-free: a missed Ctrl-C
    fails the test (more than one sent) instead of hanging it."""
    sent = []
    stop = threading.Event()

    def ctrl_c():
        wait = delay
        while not stop.wait(wait):
            sent.append(time.monotonic())
            _thread.interrupt_main()
            wait = patience

    # A process started in the background by a non-interactive shell ignores SIGINT, and Python
    # then installs no handler for it (interrupt_main does nothing): give it Python's own.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    watcher = threading.Thread(target=ctrl_c, daemon=True)
    watcher.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run()
    finally:
        stop.set()
        watcher.join()
        signal.signal(signal.SIGINT, previous)
    return len(sent)


@pytest.mark.parametrize("threads", [None, 2])
def test_ctrl_c_stops_a_solve_and_leaves_the_contact_usable(large, threads):
    # A tolerance no solve reaches: only a Ctrl-C ends it.
    endless = asperity.Contact(large, modulus=1e11, pmax=3e9, tol=1e-30, max_iter=10**7, threads=threads)
    assert interrupted(lambda: endless.solve(1e8)) == 1
    # The contact is usable: it solves again (from the interrupted pressure), and stops again.
    assert interrupted(lambda: endless.solve(1e8)) == 1
    endless.forget()
    assert interrupted(lambda: endless.curve([1e7, 1e8])) == 1


def test_ctrl_c_stops_a_curve(large):
    c = asperity.Contact(large, modulus=1e11, tol=1e-30, max_iter=10**7)
    assert interrupted(lambda: c.curve([1e7, 1e8])) == 1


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
