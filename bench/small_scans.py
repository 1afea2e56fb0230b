"""Many small scans: a batch of SCANS surfaces of 256^2 x 5 loads, in cases per second on one
and on two threads, and a Python loop over ContactMechanics on the first CM_SCANS of the same
cases, all in one run.

The surfaces are `asperity generate --grid 256 --seed k` (Hurst 0.8, rms slope 0.1, 100 um
wide, heights in m); the cases are non-periodic, E* = 100 GPa, p_max = 3 GPa, mean pressures
10 MPa to 1 GPa (5, log-spaced), solved in increasing order per surface, warm-started, default
tolerance 1e-8. asperity runs `asperity batch` into a fresh folder, with `--jobs 1` and then
`--jobs 2`, alternating, ROUNDS times each; its time is the whole command (reading the scans,
planning, solving, writing the results). ContactMechanics runs
`constrained_conjugate_gradients` on `FreeFFTElasticHalfSpace` with hardness = p_max x pixel
area, default tolerances and cold starts (started from the previous load's displacements, 12 of
100 solves did not converge), the same scans read with tifffile; its time is the loop alone.

    bench/.venv/bin/python bench/small_scans.py [--asperity target/release/asperity]
        [--scans 1000] [--cm-scans 10] [--rounds 2]
"""
import argparse
import os
import shutil
import subprocess
import tempfile
import time

import numpy as np

E_STAR, PMAX, WIDTH, N = 100e9, 3e9, 100e-6, 256
LOADS = [1e7 * 10 ** (k / 2) for k in range(5)]


def generate(exe, folder, scans):
    dx = WIDTH / N
    for k in range(scans):
        subprocess.run([exe, "generate", "-o", os.path.join(folder, f"s{k:04d}.tiff"), "--grid", str(N),
                        "--pixel-size", f"{dx!r}m", "--seed", str(k + 1)], check=True, capture_output=True)


def manifest(folder):
    path = os.path.join(folder, "batch.toml")
    loads = ", ".join(f'"{p!r}Pa"' for p in LOADS)
    with open(path, "w") as f:
        f.write(f'[material]\nmodulus = "{E_STAR!r}Pa"\npmax = "{PMAX!r}Pa"\n[loads]\npressures = [{loads}]\n'
                '[[surface]]\npath = "s*.tiff"\nheight_unit = "m"\nlevel = "none"\n')
    return path


def run_batch(exe, path, jobs, out):
    shutil.rmtree(out, ignore_errors=True)
    t = time.perf_counter()
    subprocess.run([exe, "batch", path, "-o", out, "--jobs", str(jobs), "--quiet"], check=True,
                   capture_output=True)
    return time.perf_counter() - t


def run_cm(folder, scans):
    import tifffile
    import ContactMechanics as CM
    from ContactMechanics.Optimization.ConstrainedConjugateGradients import constrained_conjugate_gradients
    cell = (WIDTH / N) ** 2
    substrate = CM.FreeFFTElasticHalfSpace((N, N), E_STAR, (WIDTH, WIDTH))
    surfaces = [tifffile.imread(os.path.join(folder, f"s{k:04d}.tiff")).astype(np.float64).T.copy()
                for k in range(scans)]
    failed = 0
    t = time.perf_counter()
    for z in surfaces:
        for p in LOADS:
            r = constrained_conjugate_gradients(substrate, z, hardness=PMAX * cell, external_force=p * WIDTH ** 2,
                                                maxiter=3000)
            failed += not r.success
    return time.perf_counter() - t, failed


def main():
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--asperity", default="target/release/asperity")
    a.add_argument("--scans", type=int, default=1000)
    a.add_argument("--cm-scans", type=int, default=10)
    a.add_argument("--rounds", type=int, default=2)
    args = a.parse_args()
    exe = os.path.abspath(args.asperity)
    with tempfile.TemporaryDirectory() as folder:
        t = time.perf_counter()
        generate(exe, folder, args.scans)
        print(f"{args.scans} scans of {N}^2 generated in {time.perf_counter() - t:.1f} s")
        path = manifest(folder)
        cases = args.scans * len(LOADS)
        times = {1: [], 2: []}
        for _ in range(args.rounds):
            for jobs in (1, 2):
                times[jobs].append(run_batch(exe, path, jobs, os.path.join(folder, "out")))
                print(f"asperity batch --jobs {jobs}: {times[jobs][-1]:.2f} s, "
                      f"{cases / times[jobs][-1]:.1f} cases/s")
        one, two = min(times[1]), min(times[2])
        print(f"best of {args.rounds}: 1 thread {cases / one:.1f} cases/s, 2 threads {cases / two:.1f} cases/s, "
              f"speed-up {one / two:.2f}")
        if args.cm_scans > 0:
            seconds, failed = run_cm(folder, args.cm_scans)
            cm_cases = args.cm_scans * len(LOADS)
            print(f"ContactMechanics loop: {cm_cases} cases in {seconds:.1f} s, {cm_cases / seconds:.2f} cases/s "
                  f"({failed} not converged); asperity on 2 threads {cases / two / (cm_cases / seconds):.0f}x, "
                  f"on 1 thread {cases / one / (cm_cases / seconds):.0f}x")


if __name__ == "__main__":
    main()
