"""asperity's rigid approach against ContactMechanics' offset, on one surface.

For the same heights, the same contact has, non-periodic, offset = approach - max(h); periodic,
offset = approach - max(h) + mean(u), u ContactMechanics' displacement, whose periodic mean is
not zero where asperity's is. The script solves `asperity solve --approach` and
ContactMechanics' `constrained_conjugate_gradients(..., offset=...)` on a generated 64^2
surface and prints both loads: at the first offset non-periodic, and along the fixed-point
iteration of the offset periodic.

    bench/.venv/bin/python bench/approach_offset.py target/release/asperity
"""

import json
import subprocess
import sys
import tempfile

import numpy as np
import tifffile
import ContactMechanics as CM
from ContactMechanics.Optimization.ConstrainedConjugateGradients import constrained_conjugate_gradients

E_STAR, N, WIDTH, APPROACH = 100e9, 64, 1e-4, 0.2e-6


def asperity_load(exe, path, periodic):
    args = [exe, "solve", path, "--modulus", "100GPa", "--approach", f"{APPROACH!r}m", "--level", "none",
            "--height-unit", "m", "--tol", "1e-10", "--json"] + (["--periodic"] if periodic else [])
    return json.loads(subprocess.run(args, capture_output=True, text=True, check=True).stdout)["cases"][0]["load_n"]


def main():
    exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/asperity"
    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/s.tiff"
        subprocess.run([exe, "generate", "-o", path, "--grid", str(N), "--pixel-size", f"{WIDTH / N!r}m",
                        "--seed", "3"], check=True, capture_output=True)
        z = tifffile.imread(path).astype(float)
        for periodic in (False, True):
            load = asperity_load(exe, path, periodic)
            half_space = CM.PeriodicFFTElasticHalfSpace if periodic else CM.FreeFFTElasticHalfSpace
            substrate = half_space((N, N), E_STAR, (WIDTH, WIDTH))
            offset = APPROACH - z.max()
            for step in range(6 if periodic else 1):
                r = constrained_conjugate_gradients(substrate, z.T.copy(), offset=offset, maxiter=5000)
                cm_load = float(np.asarray(r.jac).sum())
                print(f"{'periodic' if periodic else 'non-periodic'} offset {offset:.10e} m: "
                      f"ContactMechanics {cm_load:.7e} N, asperity {load:.7e} N, ratio {cm_load / load:.8f}")
                offset = APPROACH - z.max() + float(np.asarray(r.x).mean())


if __name__ == "__main__":
    main()
