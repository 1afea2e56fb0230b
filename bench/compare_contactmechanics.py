"""asperity against ContactMechanics (constrained conjugate gradients) on the same surfaces.

For each size, a seeded self-affine surface (Hurst 0.8, roll-off at 2 waves per width, cut-off
at N/8 waves, rms slope 0.1, 100 um wide) is written as a float32 TIFF; both solvers read the
same heights and solve at the same mean pressure with E* = 100 GPa, elastic and capped at
p_max = 3 GPa, periodic and non-periodic. Prints wall times, iterations, area and plastic
fractions and the time ratio, all measured in this one run.
"""
import argparse
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
import tifffile
import ContactMechanics as CM
from ContactMechanics.Optimization.ConstrainedConjugateGradients import constrained_conjugate_gradients

E_STAR = 100e9
WIDTH = 100e-6


def self_affine(n, seed, hurst=0.8):
    rng = np.random.default_rng(seed)
    noise = np.fft.fft2(rng.standard_normal((n, n)))
    f = np.fft.fftfreq(n) * n
    q = np.hypot(*np.meshgrid(f, f, indexing="ij"))
    amp = np.where(q < 2.0, 1.0, (np.maximum(q, 1e-30) / 2.0) ** (-(1.0 + hurst)))
    amp[q == 0] = 0.0
    amp[q > n / 8] = 0.0
    h = np.fft.ifft2(noise * amp).real
    dx = WIDTH / n
    gx = (np.roll(h, -1, axis=1) - h) / dx
    gy = (np.roll(h, -1, axis=0) - h) / dx
    return (h * 0.1 / np.sqrt(np.mean(gx**2 + gy**2))).astype(np.float32)


def run_cm(z, periodic, mean_pressure, pmax, maxiter):
    n = z.shape[0]
    sizes = (WIDTH, WIDTH)
    if periodic:
        substrate = CM.PeriodicFFTElasticHalfSpace((n, n), E_STAR, sizes)
    else:
        substrate = CM.FreeFFTElasticHalfSpace((n, n), E_STAR, sizes)
    area_per_pt = (WIDTH / n) ** 2
    hardness = None if pmax is None else pmax * area_per_pt
    heights = z.astype(np.float64).T  # ContactMechanics indexes [x, y]
    t = time.perf_counter()
    r = constrained_conjugate_gradients(substrate, heights, hardness=hardness,
                                        external_force=mean_pressure * WIDTH * WIDTH, maxiter=maxiter)
    seconds = time.perf_counter() - t
    forces = r.jac  # compressive pixel forces, positive
    contact = forces > 0
    a = contact.mean()
    plastic = 0.0
    if pmax is not None and contact.sum() > 0:
        plastic = (forces >= hardness * (1 - 1e-6)).sum() / contact.sum()
    return dict(seconds=seconds, iterations=int(r.nit), area=float(a), plastic=float(plastic),
                converged=bool(r.success))


def run_asperity(exe, path, n, periodic, mean_pressure, pmax, tol):
    args = [exe, "solve", path, "--pixel-size", repr(WIDTH / n), "--modulus", repr(E_STAR),
            "--pressure", repr(mean_pressure), "--tol", repr(tol), "--json"]
    if pmax is not None:
        args += ["--pmax", repr(pmax)]
    if periodic:
        args += ["--periodic"]
    t = time.perf_counter()
    out = subprocess.run(args, capture_output=True, text=True)
    seconds = time.perf_counter() - t
    if out.returncode not in (0, 3):
        sys.exit(f"asperity failed: {out.stderr}")
    case = json.loads(out.stdout)["cases"][0]
    return dict(seconds=seconds, solve_seconds=case["seconds"], iterations=case["iterations"],
                area=case["area_fraction"], plastic=case["plastic_fraction"], converged=case["converged"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--asperity", required=True)
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    ap.add_argument("--free-sizes", type=int, nargs="*", default=[256, 512],
                    help="sizes also solved non-periodic (ContactMechanics is slow there)")
    ap.add_argument("--pressure", type=float, default=E_STAR / 1000)
    ap.add_argument("--maxiter", type=int, default=3000)
    ap.add_argument("--asperity-tol", type=float, default=1e-8,
                    help="asperity's --tol (its default 1e-8 is far stricter than ContactMechanics' defaults)")
    a = ap.parse_args()
    print(f"# {time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, ContactMechanics {importlib.metadata.version('contactmechanics')}, numpy {np.__version__}")
    print(f"# E* = 100 GPa, mean pressure {a.pressure:.3g} Pa, p_max 3 GPa when capped; "
          f"asperity --tol {a.asperity_tol:g}; asperity time = whole command (read, plan, solve)")
    head = (f"{'n':>5} {'boundary':>9} {'case':>8} | {'CM s':>8} {'CM it':>6} {'CM area':>9} {'CM plast':>8} "
            f"| {'asp s':>7} {'asp it':>6} {'asp area':>9} {'asp plast':>9} | {'speed-up':>8}")
    print(head)
    with tempfile.TemporaryDirectory() as tmp:
        for n in a.sizes:
            z = self_affine(n, seed=n)
            path = os.path.join(tmp, f"rough-{n}.tiff")
            tifffile.imwrite(path, z)
            for periodic in (True, False):
                if not periodic and n not in a.free_sizes:
                    continue
                for label, pmax in (("elastic", None), ("capped", 3e9)):
                    cm = run_cm(z, periodic, a.pressure, pmax, a.maxiter)
                    asp = run_asperity(a.asperity, path, n, periodic, a.pressure, pmax, a.asperity_tol)
                    flag = "" if cm["converged"] else " (CM not converged)"
                    print(f"{n:>5} {'periodic' if periodic else 'free':>9} {label:>8} | "
                          f"{cm['seconds']:>8.2f} {cm['iterations']:>6} {cm['area']:>9.5f} {cm['plastic']:>8.4f} | "
                          f"{asp['seconds']:>7.2f} {asp['iterations']:>6} {asp['area']:>9.5f} {asp['plastic']:>9.4f} | "
                          f"{cm['seconds'] / asp['seconds']:>7.1f}x{flag}", flush=True)


if __name__ == "__main__":
    main()
