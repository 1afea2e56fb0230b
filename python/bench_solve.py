#!/usr/bin/env python3
"""Times one 1024 x 1024 solve through Python and through the command line, the same case,
and prints the ratio (the aim: Python at most 1.1 times the command line's solve time).

The command line reports the time of the solve alone (`asperity solve --json`,
`cases[0].seconds`, without reading and set-up); Python times `Contact.solve` from the call to
its return, on a new Contact each time (a cold solve, as the command line's). Each is run
--repeat times, alternating, and the fastest of each is compared (the machine may be shared:
the fastest run is the one least disturbed; the medians are printed too).

usage: python bench_solve.py [--cli PATH] [--surface FILE] [--pressure P] [--repeat N]

The surface defaults to /tmp/s1024.tiff, written when missing by
`asperity generate -o /tmp/s1024.tiff --grid 1024 --pixel-size 0.1um --seed 42`.
The command line defaults to $CARGO_TARGET_DIR/release/asperity, else target/release/asperity
of the repository (build it with `cargo build --release`).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
# This folder holds the package's sources, not the built package: import the installed one.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]

import asperity  # noqa: E402


def default_cli():
    target = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    return target / "release" / "asperity"


def cli_solve(cli, surface, modulus, pmax, pressure):
    """The command line's solve: (seconds of the solve, its case)."""
    command = [str(cli), "solve", str(surface), "--modulus", modulus, "--pmax", pmax, "--pressure", pressure, "--json"]
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    case = json.loads(out.stdout)["cases"][0]
    return case["seconds"], case


def python_solve(surface, modulus, pmax, pressure):
    """The same solve through Python: (seconds from the call to the return, the Solution)."""
    contact = asperity.Contact(surface, modulus=modulus, pmax=pmax)
    started = time.perf_counter()
    solution = contact.solve(pressure)
    return time.perf_counter() - started, solution


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", type=Path, default=default_cli(), help="the asperity command line")
    parser.add_argument("--surface", type=Path, default=Path("/tmp/s1024.tiff"))
    parser.add_argument("--modulus", default="100GPa")
    parser.add_argument("--pmax", default="3GPa")
    parser.add_argument("--pressure", default="100MPa")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    if not args.cli.is_file():
        sys.exit(f"no command line at {args.cli}: build it with `cargo build --release` (or give --cli)")
    if not args.surface.is_file():
        print(f"writing {args.surface} with {args.cli} generate", flush=True)
        subprocess.run(
            [str(args.cli), "generate", "-o", str(args.surface), "--grid", "1024", "--pixel-size", "0.1um",
             "--seed", "42"],
            check=True,
        )
    surface = asperity.read(args.surface)
    ny, nx = surface.shape
    print(f"{args.surface}: {nx} x {ny} points; E* {args.modulus}, pmax {args.pmax}, mean pressure {args.pressure}")

    cli_times, python_times, library_times = [], [], []
    for k in range(args.repeat):
        seconds, case = cli_solve(args.cli, args.surface, args.modulus, args.pmax, args.pressure)
        cli_times.append(seconds)
        py_seconds, solution = python_solve(surface, args.modulus, args.pmax, args.pressure)
        python_times.append(py_seconds)
        library_times.append(solution.seconds)
        print(
            f"run {k + 1}: command line {seconds:.3f} s ({case['iterations']} iterations, area fraction "
            f"{case['area_fraction']:.6f}); Python {py_seconds:.3f} s ({solution.iterations} iterations, area "
            f"fraction {solution.area_fraction:.6f}; the library's own timing {solution.seconds:.3f} s)",
            flush=True,
        )
        if case["iterations"] != solution.iterations or case["contact_nodes"] != solution.contact_nodes:
            sys.exit("the command line and Python did not solve the same case")

    cli_median, python_median = statistics.median(cli_times), statistics.median(python_times)
    overhead = statistics.median(p - s for p, s in zip(python_times, library_times))
    print(f"median: command line {cli_median:.3f} s, Python {python_median:.3f} s (ratio {python_median / cli_median:.3f})")
    print(f"the binding's own share of a Python solve (its time less the library's timing): {overhead * 1e3:.2f} ms")
    cli_best, python_best = min(cli_times), min(python_times)
    ratio = python_best / cli_best
    print(f"fastest: command line {cli_best:.3f} s, Python {python_best:.3f} s")
    print(f"ratio Python / command line (fastest of each): {ratio:.3f} (aim: at most 1.1)")


if __name__ == "__main__":
    main()
