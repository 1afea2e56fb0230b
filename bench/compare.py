"""asperity against ContactMechanics and Tamaas on the same surfaces and loads, in one run.

For each size a seeded self-affine surface (Hurst 0.8, roll-off at 2 waves per width, cut-off
at N/8 waves, rms slope 0.1, 100 um wide) is written as a float32 TIFF by `asperity generate`.
Every solver reads the same heights (no levelling) and solves at the same mean pressure with
E* = 100 GPa, elastic and capped at p_max = 3 GPa, periodic and non-periodic:

  ContactMechanics  constrained_conjugate_gradients (Periodic/FreeFFTElasticHalfSpace),
                    hardness = p_max x pixel area, default tolerances;
  Tamaas            PolonskyKeerRey (elastic; the 'dcfft' operator when non-periodic) and
                    KatoSaturated (capped), tolerance --tamaas-tol; elastic in SI units (m, Pa),
                    capped in scaled units by default (--tamaas-capped-units): lengths (heights
                    and the scan size) divided by the scan size L and pressures by E*, so that
                    E* = 1, p_max = 0.03 and the mean pressure 1e-3; its pressures are multiplied
                    back by E*. KatoSaturated stalls in SI magnitudes (`--tamaas-capped-units si`);
                    PolonskyKeerRey takes the same iterations to the same contact in either;
  asperity          `asperity solve --json`, default tolerance 1e-8, on all cores and on one.

Each peer solve runs in a child process with a wall-clock budget (--budget, --kato-budget); a
peer whose time at the previous size predicts more than its budget is skipped. Times are the
solve only for the peers and the whole command (start, read, plan, solve) for asperity. A peer
has converged when its own error measure at the end is within its tolerance (Tamaas: the
solver's computeError(); KatoSaturated's solve() returns 0 whether it converged or not).

Agreement is checked node for node against asperity's pressure map (one more, untimed
`asperity solve --maps` of each case): the nodes in contact (p > 0) in one solution and not in
the other, and the same for the plastic nodes (p >= p_max (1 - 1e-6)), besides the area and
plastic fractions. Prints a table of times, iterations, fractions, agreement and speed-ups,
all from this run.
"""
import argparse
import importlib.metadata
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

E_STAR = 100e9
WIDTH = 100e-6
PMAX = 3e9


def generate(exe, path, n, seed):
    """The benchmark surface, written by `asperity generate` (the library's self-affine
    generator, so bench/profile, iteration_cost and cargo bench solve the same kind of surface):
    Hurst 0.8, roll-off at 2 waves per width, cut-off at n/8 waves, rms slope 0.1, heights in m."""
    dx = WIDTH / n
    subprocess.run([exe, "generate", "-o", path, "--grid", str(n), "--pixel-size", f"{dx!r}m", "--hurst", "0.8",
                    "--rms-slope", "0.1", "--cutoff", f"{8 * dx!r}m", "--seed", str(seed)],
                   check=True, capture_output=True)


def fractions(pressure, pmax):
    contact = pressure > 0
    area = float(contact.mean())
    plastic = 0.0
    if pmax is not None and contact.sum() > 0:
        plastic = float((pressure >= pmax * (1 - 1e-6)).sum() / contact.sum())
    return area, plastic


def plastic_mask(pressure, pmax):
    return pressure >= pmax * (1 - 1e-6)


def solve_cm(z, periodic, mean_pressure, pmax, maxiter, out_map):
    import ContactMechanics as CM
    from ContactMechanics.Optimization.ConstrainedConjugateGradients import constrained_conjugate_gradients
    n = z.shape[0]
    half_space = CM.PeriodicFFTElasticHalfSpace if periodic else CM.FreeFFTElasticHalfSpace
    substrate = half_space((n, n), E_STAR, (WIDTH, WIDTH))
    cell = (WIDTH / n) ** 2
    hardness = None if pmax is None else pmax * cell
    t = time.perf_counter()
    r = constrained_conjugate_gradients(substrate, z.T.copy(), hardness=hardness,
                                        external_force=mean_pressure * WIDTH * WIDTH, maxiter=maxiter)
    seconds = time.perf_counter() - t
    pressure = np.asarray(r.jac).reshape(n, n).T / cell  # r.jac: compressive pixel forces (N), [x, y]
    np.save(out_map, pressure)
    area, plastic = fractions(pressure, pmax)
    return dict(seconds=seconds, iterations=int(r.nit), area=area, plastic=plastic, converged=bool(r.success))


def solve_tamaas(z, periodic, mean_pressure, pmax, tol, maxiter, units, out_map):
    """Tamaas on heights z (m). units "si": m and Pa; "scaled": lengths / WIDTH and pressures /
    E_STAR (E* = 1). The pressure map is returned in Pa either way."""
    import tamaas as tm
    n = z.shape[0]
    length, stress = (WIDTH, E_STAR) if units == "scaled" else (1.0, 1.0)
    model = tm.ModelFactory.createModel(tm.model_type.basic_2d, [WIDTH / length, WIDTH / length], [n, n])
    model.E, model.nu = E_STAR / stress, 0.0  # Tamaas' E* = E / (1 - nu^2)
    heights = z.astype(np.float64) / length
    if pmax is None:
        solver = tm.PolonskyKeerRey(model, heights, tol, tm.PolonskyKeerRey.pressure, tm.PolonskyKeerRey.pressure)
    else:
        solver = tm.KatoSaturated(model, heights, tol, pmax / stress)
    if not periodic:
        tm.ModelFactory.registerNonPeriodic(model, "dcfft")
        solver.setIntegralOperator("dcfft")
    solver.max_iter = maxiter
    t = time.perf_counter()
    solver.solve(mean_pressure / stress)  # the mean pressure, in the model's units
    seconds = time.perf_counter() - t
    error = float(solver.computeError())
    pressure = np.asarray(model.traction).reshape(n, n) * stress
    np.save(out_map, pressure)
    area, plastic = fractions(pressure, pmax)
    # Tamaas prints its iterations, not returns them (run_peer counts them).
    return dict(seconds=seconds, iterations=None, area=area, plastic=plastic,
                converged=bool(math.isfinite(error) and error <= tol), error=error)


def worker(spec):
    """Child process: one peer solve, the result as JSON on stdout."""
    z = np.asarray(__import__("tifffile").imread(spec["path"]), dtype=np.float64)
    pmax = spec["pmax"]
    if spec["peer"] == "cm":
        out = solve_cm(z, spec["periodic"], spec["pressure"], pmax, spec["maxiter"], spec["map"])
    else:
        out = solve_tamaas(z, spec["periodic"], spec["pressure"], pmax, spec["tol"], spec["maxiter"],
                           spec["units"], spec["map"])
    sys.stdout.flush()
    print("RESULT " + json.dumps(out), flush=True)


def tamaas_progress(text):
    """Iterations and last error from Tamaas' progress lines: an "Iter Cost_f Error" header and
    a line every dump_freq iterations, one block per pass of its iteration loop (KatoSaturated
    may run it more than once). Iterations are the sum of each block's last iteration number."""
    blocks, error = [], None
    for line in text.splitlines():
        w = line.split()
        if w[:1] == ["Iter"]:
            blocks.append(None)
        elif len(w) == 3 and w[0].isdigit():
            if not blocks:
                blocks.append(None)
            blocks[-1] = int(w[0])
            try:
                error = float(w[2])
            except ValueError:
                pass
    done = [b for b in blocks if b is not None]
    return (sum(done) if done else None), error


def run_peer(spec, budget):
    args = [sys.executable, __file__, "--worker", json.dumps(spec)]
    t = time.perf_counter()
    try:
        out = subprocess.run(args, capture_output=True, text=True, timeout=budget)
    except subprocess.TimeoutExpired as e:
        result = dict(seconds=budget, timed_out=True)
        text = "".join(x.decode() if isinstance(x, bytes) else (x or "") for x in (e.stdout, e.stderr))
        if spec["peer"] == "tamaas":
            result["iterations"], result["error"] = tamaas_progress(text)
        return result
    lines = [line for line in out.stdout.splitlines() if line.startswith("RESULT ")]
    if out.returncode != 0 or not lines:
        return dict(seconds=time.perf_counter() - t, failed=(out.stderr or out.stdout).strip().splitlines()[-1:])
    result = json.loads(lines[-1][len("RESULT "):])
    if spec["peer"] == "tamaas":
        result["iterations"], _ = tamaas_progress(out.stdout + out.stderr)
    return result


def run_asperity(exe, path, n, periodic, mean_pressure, pmax, threads, maps=None):
    args = [exe, "solve", path, "--pixel-size", repr(WIDTH / n), "--height-unit", "m", "--level", "none",
            "--modulus", repr(E_STAR), "--pressure", repr(mean_pressure), "--json"]
    if pmax is not None:
        args += ["--pmax", repr(pmax)]
    if periodic:
        args += ["--periodic"]
    if maps:
        args += ["--maps", maps]
    env = dict(os.environ)
    if threads:
        env["RAYON_NUM_THREADS"] = str(threads)
    t = time.perf_counter()
    out = subprocess.run(args, capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - t
    if out.returncode not in (0, 3):
        sys.exit(f"asperity failed: {out.stderr}")
    case = json.loads(out.stdout)["cases"][0]
    return dict(seconds=seconds, iterations=case["iterations"], area=case["area_fraction"],
                plastic=case["plastic_fraction"], converged=case["converged"], contact_nodes=case["contact_nodes"])


def asperity_map(maps):
    """The pressure map (Pa) that `asperity solve --maps DIR` wrote for its one case."""
    import tifffile
    (sub,) = [d for d in os.listdir(maps) if os.path.isdir(os.path.join(maps, d))]
    return np.asarray(tifffile.imread(os.path.join(maps, sub, "pressure.tiff")), dtype=np.float64)


def compare_maps(peer_map, asp_map, pmax):
    """Nodes in contact (p > 0) in one solution and not in the other; the same for the plastic
    nodes (p at the cap), None when elastic."""
    contact = int(((peer_map > 0) != (asp_map > 0)).sum())
    plastic = None if pmax is None else int((plastic_mask(peer_map, pmax) != plastic_mask(asp_map, pmax)).sum())
    return contact, plastic


def agreement(peer, asp, n):
    """Difference in contact nodes and in plastic fraction; 'ok' within 0.2 % of the contact
    nodes (at least 2) and 1e-3 of plastic fraction."""
    d_nodes = round((peer["area"] - asp["area"]) * n * n)
    d_plastic = peer["plastic"] - asp["plastic"]
    contact = asp["area"] * n * n
    ok = abs(d_nodes) <= max(2, 2e-3 * contact) and abs(d_plastic) <= 1e-3
    return d_nodes, d_plastic, ok


def sets(peer):
    """The node-for-node comparison, as text."""
    if peer.get("set_contact") is None:
        return ""
    text = f"contact set {peer['set_contact']} nodes apart"
    if peer.get("set_plastic") is not None:
        text += f", plastic set {peer['set_plastic']}"
    return text


def unfinished(peer):
    """How far a peer that ran out of its budget got, where it printed that."""
    if peer.get("iterations") is None:
        return ""
    text = f", >= {peer['iterations']} it"
    if peer.get("error") is not None:
        text += f", error {peer['error']:.3g}"
    return text


def cell(peer, asp, n):
    if peer is None:
        return "skipped"
    if peer.get("timed_out"):
        return f"> {peer['seconds']:.0f} s (budget{unfinished(peer)})"
    if "failed" in peer:
        return f"failed: {' '.join(peer['failed'])[:60]}"
    d_nodes, d_plastic, ok = agreement(peer, asp, n)
    its = "?" if peer["iterations"] is None else peer["iterations"]
    conv = "" if peer["converged"] else f", not converged (error {peer.get('error', float('nan')):.3g})"
    return (f"{peer['seconds']:.2f} s, {its} it, area {peer['area']:.5f}, plastic {peer['plastic']:.4f} "
            f"(d {d_nodes:+d} nodes, {d_plastic:+.1e}{', agree' if ok else ', DIFFER'}; {sets(peer)}{conv}); "
            f"{peer['seconds'] / asp['seconds']:.1f}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--asperity")
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024, 2048])
    ap.add_argument("--peers", nargs="+", default=["cm", "tamaas"], choices=["cm", "tamaas"])
    ap.add_argument("--boundaries", nargs="+", default=["periodic", "free"], choices=["periodic", "free"])
    ap.add_argument("--cases", nargs="+", default=["elastic", "capped"], choices=["elastic", "capped"])
    ap.add_argument("--budget", type=float, default=300.0, help="wall-clock seconds per peer solve")
    ap.add_argument("--kato-budget", type=float, default=600.0,
                    help="wall-clock seconds for Tamaas' capped solver (KatoSaturated), a slow projected gradient")
    ap.add_argument("--tamaas-capped-units", choices=["scaled", "si"], default="scaled",
                    help="units of Tamaas' capped solves: scaled (lengths / L, pressures / E*), where KatoSaturated "
                         "converges, or si (m, Pa), where it stalls")
    ap.add_argument("--pressure", type=float, default=E_STAR / 1000)
    ap.add_argument("--maxiter", type=int, default=3000)
    ap.add_argument("--tamaas-tol", type=float, default=1e-10)
    ap.add_argument("--tamaas-maxiter", type=int, default=100000, help="Tamaas' iteration limit (its max_iter)")
    ap.add_argument("--markdown", help="also write the table as Markdown to this file")
    a = ap.parse_args()
    if a.worker:
        worker(json.loads(a.worker))
        return
    if not a.asperity:
        ap.error("--asperity is required")

    versions = ", ".join(f"{p} {importlib.metadata.version(p)}" for p in ("contactmechanics", "tamaas", "numpy"))
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    head = [f"{time.strftime('%Y-%m-%d %H:%M')}, {cpu}, {os.cpu_count()} cores; {versions}",
            f"E* = 100 GPa, mean pressure {a.pressure:.3g} Pa, p_max {PMAX:.3g} Pa when capped; "
            f"asperity --tol 1e-8 (default), time = whole command; peers: solve time, budget {a.budget:.0f} s "
            f"(Tamaas capped {a.kato_budget:.0f} s); "
            f"Tamaas tol {a.tamaas_tol:g}, elastic in SI units, capped in "
            + ("scaled units (lengths / L, pressures / E*)" if a.tamaas_capped_units == "scaled" else "SI units")]
    for line in head:
        print("# " + line)
    rows = []
    last = {}  # (peer, periodic, case) -> (n, seconds): predicts the next size
    with tempfile.TemporaryDirectory() as tmp:
        for n in a.sizes:
            path = os.path.join(tmp, f"rough-{n}.tiff")
            generate(a.asperity, path, n, seed=n)
            for periodic in [b == "periodic" for b in a.boundaries]:
                for label, pmax in [(c, None if c == "elastic" else PMAX) for c in a.cases]:
                    asp = run_asperity(a.asperity, path, n, periodic, a.pressure, pmax, None)
                    asp1 = run_asperity(a.asperity, path, n, periodic, a.pressure, pmax, 1)
                    peers = {}
                    for peer in a.peers:
                        key = (peer, periodic, label)
                        prev = last.get(key)
                        capped_tamaas = peer == "tamaas" and pmax is not None
                        budget = a.kato_budget if capped_tamaas else a.budget
                        if prev is not None:
                            predicted = prev[1] * (n / prev[0]) ** 2 * math.log2(n) / math.log2(prev[0])
                            if prev[2] or predicted > budget:
                                peers[peer] = None
                                continue
                        peer_map = os.path.join(tmp, f"{peer}-map.npy")
                        spec = dict(peer=peer, path=path, periodic=periodic, pressure=a.pressure, pmax=pmax,
                                    maxiter=a.maxiter if peer == "cm" else a.tamaas_maxiter, tol=a.tamaas_tol,
                                    units=a.tamaas_capped_units if capped_tamaas else "si", map=peer_map)
                        if os.path.exists(peer_map):
                            os.remove(peer_map)
                        r = run_peer(spec, budget)
                        last[key] = (n, r["seconds"], bool(r.get("timed_out") or r.get("failed")))
                        if os.path.exists(peer_map) and not r.get("timed_out") and "failed" not in r:
                            r["map"] = peer_map
                        peers[peer] = r
                    solved = [r for r in peers.values() if r is not None and "map" in r]
                    if solved:  # asperity's own map, untimed, for the node-for-node comparison
                        maps = tempfile.mkdtemp(dir=tmp)
                        run_asperity(a.asperity, path, n, periodic, a.pressure, pmax, None, maps=maps)
                        asp_map = asperity_map(maps)
                        if int((asp_map > 0).sum()) != asp["contact_nodes"]:
                            print(f"# warning: asperity's pressure map has {int((asp_map > 0).sum())} nodes in contact, "
                                  f"its report {asp['contact_nodes']}", flush=True)
                        for r in solved:
                            r["set_contact"], r["set_plastic"] = compare_maps(np.load(r.pop("map")), asp_map, pmax)
                    bnd = "periodic" if periodic else "free"
                    line = (f"{n:>5} {bnd:>8} {label:>7} | asperity {asp['seconds']:.2f} s "
                            f"(1 thread {asp1['seconds']:.2f} s), {asp['iterations']} it, area {asp['area']:.5f}, "
                            f"plastic {asp['plastic']:.4f}")
                    for peer in a.peers:
                        line += f" | {peer}: {cell(peers[peer], asp, n)}"
                    print(line, flush=True)
                    rows.append((n, bnd, label, asp, asp1, peers))
    if a.markdown:
        write_markdown(a.markdown, head, rows, a.peers)


def write_markdown(path, head, rows, peers):
    names = {"cm": "ContactMechanics", "tamaas": "Tamaas"}
    out = [f"<!-- {line} -->" for line in head]
    cols = ["n", "boundary", "case", "asperity s (2 thr / 1 thr)", "it", "area", "plastic"]
    for p in peers:
        cols += [f"{names[p]} s", "it", "agrees", "speed-up (2 thr / 1 thr)"]
    out.append("| " + " | ".join(cols) + " |")
    out.append("|" + "---|" * len(cols))
    for n, bnd, label, asp, asp1, pr in rows:
        cells = [str(n), bnd, label, f"{asp['seconds']:.2f} / {asp1['seconds']:.2f}", str(asp["iterations"]),
                 f"{asp['area']:.5f}", f"{asp['plastic']:.4f}" if label == "capped" else "-"]
        for p in peers:
            r = pr[p]
            if r is None:
                cells += ["skipped", "", "", ""]
            elif r.get("timed_out"):
                its = "" if r.get("iterations") is None else f"> {r['iterations']}"
                error = "" if r.get("error") is None else f"not finished (error {r['error']:.3g})"
                cells += [f"> {r['seconds']:.0f} (budget)", its, error,
                          f"> {r['seconds'] / asp['seconds']:.0f}x / > {r['seconds'] / asp1['seconds']:.0f}x"]
            elif "failed" in r:
                cells += ["failed", "", "", ""]
            else:
                d_nodes, d_plastic, ok = agreement(r, asp, n)
                its = "?" if r["iterations"] is None else str(r["iterations"])
                agree = ("yes" if ok else "NO") + f" ({d_nodes:+d} nodes"
                agree += f", {d_plastic:+.1e}" if label == "capped" else ""
                if r.get("set_contact") is not None:
                    agree += f"; {r['set_contact']}"
                    agree += f" / {r['set_plastic']}" if r.get("set_plastic") is not None else ""
                    agree += " apart"
                agree += ")"
                if not r["converged"]:
                    agree += f", not converged (error {r.get('error', float('nan')):.3g})"
                cells += [f"{r['seconds']:.2f}", its, agree,
                          f"{r['seconds'] / asp['seconds']:.1f}x / {r['seconds'] / asp1['seconds']:.1f}x"]
        out.append("| " + " | ".join(cells) + " |")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
