"""Fixtures of the asperity tests: the reference data, the shared samples and synthetic surfaces."""

import os
from pathlib import Path

import numpy as np
import pytest

#: The repository (python/ is one of its folders).
REPO = Path(__file__).resolve().parents[2]


def shared_dir():
    """`$ASPERITY_SHARED`, else `../shared` beside the repository, as the Rust tests find it."""
    return Path(os.environ.get("ASPERITY_SHARED") or REPO.parent / "shared")


@pytest.fixture(scope="session")
def reference():
    """The certified reference solutions the repository keeps (`tests/data/reference`, copied
    from `../shared/reference`)."""
    return REPO / "tests" / "data" / "reference"


@pytest.fixture(scope="session")
def samples():
    """The third-party scans (`../shared/samples`); the test is skipped, with where they were
    looked for, when they are missing (and fails under CI=true)."""
    folder = shared_dir() / "samples"
    if (folder / "MANIFEST.json").is_file():
        return folder
    if os.environ.get("CI") == "true":
        pytest.fail(f"shared samples missing at {folder} (required under CI=true)")
    pytest.skip(f"needs the shared samples, not found at {folder} (set ASPERITY_SHARED)")


def self_affine(n, hurst=0.8, seed=1, rms_slope=0.1, dx=1e-6, ny=None):
    """A random self-affine surface (m) of n x ny points (ny defaults to n), pixel dx (m), with
    the given rms slope (forward differences along x and y)."""
    ny = ny or n
    rng = np.random.default_rng(seed)
    qx = np.fft.fftfreq(n)[None, :]
    qy = np.fft.fftfreq(ny)[:, None]
    q = np.hypot(qx, qy)
    q[0, 0] = 1.0
    amplitude = q ** (-1.0 - hurst)
    amplitude[0, 0] = 0.0
    amplitude[q > 0.25] = 0.0
    phase = np.exp(2j * np.pi * rng.random((ny, n)))
    h = np.fft.ifft2(amplitude * phase).real
    gx = np.diff(h, axis=1)[:-1, :] / dx
    gy = np.diff(h, axis=0)[:, :-1] / dx
    return h * rms_slope / np.sqrt(np.mean(gx**2 + gy**2))
