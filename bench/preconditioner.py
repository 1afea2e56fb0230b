"""Would a Fourier preconditioner cut the iterations of a long profile?

A NumPy experiment beside the Rust solver, not part of asperity. The
profile is the one of `examples/profile_cost.rs` (Hurst 0.8, the same
phases, rms slope 0.1), in units E* = 1 and dx = 1: 100 MPa against
E* = 100 GPa is a mean pressure of 1e-3, the cap 3 GPa is 0.03.

Two questions, two tables:

1. On a fixed contact set (the lowest fraction of the separation), how many
   iterations does the conjugate gradient take to solve K p = -h with the
   load held, with and without the preconditioner M = E* |q| / 2, the
   inverse of the periodic kernel 2 / (E* |q|)? This is the part of the
   work the preconditioner can remove.
2. On the contact problem itself (the capped Polonsky-Keer iteration of
   docs/algorithm.md: load shift, re-entry and release at the last step),
   elastic and capped, the same count to the same tolerance (1e-8 on the
   relative change of the pressure). With the preconditioner the direction
   is M g on the free nodes, shifted to sum zero; nodes re-enter and are
   released with the step times 1 / K_00 (the self-influence), and a
   direction that is not a descent restarts from M g.

A third table asks the second question of a map: an N^2 self-affine surface
(Hurst 0.8, random phases of a fixed seed, rms slope 0.1), the same loads.

`python3 bench/preconditioner.py [N ...] [--map N ...]` (default 10000 100000
--map 256 512; needs NumPy)
"""

import sys

import numpy as np

MASK = (1 << 64) - 1


def profile(n):
    """The profile of examples/profile_cost.rs, scaled to rms slope 0.1."""
    state = 42
    spectrum = np.zeros(n, complex)
    for k in range(1, n // 2):
        state = (state * 6364136223846793005 + 1442695040888963407) & MASK
        phase = (state >> 11) / (1 << 53)
        spectrum[k] = k ** -1.3 * np.exp(2j * np.pi * phase)
        spectrum[n - k] = np.conj(spectrum[k])
    z = np.fft.ifft(spectrum).real
    return z * 0.1 / np.sqrt((np.diff(z) ** 2).mean())


def surface(n, seed=1):
    """An n x n self-affine surface, Hurst 0.8, scaled to rms slope 0.1."""
    qx = np.fft.fftfreq(n)[:, None]
    qy = np.fft.rfftfreq(n)[None, :]
    q = np.hypot(qx, qy)
    q[0, 0] = 1
    amplitude = q ** -1.8
    amplitude[0, 0] = 0
    phases = np.exp(2j * np.pi * np.random.default_rng(seed).random(amplitude.shape))
    z = np.fft.irfft2(amplitude * phases, (n, n))
    slope = np.sqrt((np.diff(z, axis=0) ** 2).mean() + (np.diff(z, axis=1) ** 2).mean())
    return z * 0.1 / slope


class Kernels:
    """The periodic kernel 2 / (E* |q|) of a profile or a map (E* = 1,
    unit pixels) and its inverse."""

    def __init__(self, shape):
        self.shape = shape
        axes = [2 * np.pi * np.fft.fftfreq(n) for n in shape[:-1]] + [2 * np.pi * np.fft.rfftfreq(shape[-1])]
        q = np.sqrt(sum(a ** 2 for a in np.meshgrid(*axes, indexing="ij")))
        self.flexibility = np.zeros_like(q)
        self.flexibility[q > 0] = 2 / q[q > 0]
        self.stiffness = q / 2
        # K_00: the deflection of a unit pressure on one node, under it.
        impulse = np.zeros(shape)
        impulse.flat[0] = 1
        self.self_influence = self.apply(impulse, self.flexibility).flat[0]

    def apply(self, x, which):
        axes = list(range(len(self.shape)))
        return np.fft.irfftn(np.fft.rfftn(x, axes=axes) * which, self.shape, axes=axes)


def fixed_set(h, kernels, share, precondition, tol=1e-10, max_iter=5000):
    """Iterations of (P)CG on K p = -h over a fixed set, the load held."""
    separation = h.max() - h
    free = separation < np.quantile(separation, share)
    p = np.where(free, 1e-3 * h.size / free.sum(), 0.0)
    d = np.zeros_like(p)
    previous = 1.0
    for it in range(max_iter):
        g = separation + kernels.apply(p, kernels.flexibility)
        g = np.where(free, g - g[free].mean(), 0.0)
        if np.sqrt((g ** 2).sum() / free.sum()) < tol * separation.std():
            return it
        z = kernels.apply(g, kernels.stiffness) if precondition else g.copy()
        z = np.where(free, z - z[free].mean(), 0.0)
        r = (z * g).sum()
        d = z + (r / previous if it else 0.0) * d
        previous = r
        t = kernels.apply(d, kernels.flexibility)
        p = p - (g * d).sum() / (t * d)[free].sum() * d
    return max_iter


def contact(h, kernels, mean_pressure, cap, precondition, tol=1e-8, max_iter=5000):
    """Iterations of the capped iteration; returns (iterations, contact, plastic)."""
    separation = h.max() - h
    total = mean_pressure * h.size
    scale = 1 / kernels.self_influence if precondition else 1.0
    p = np.minimum(np.full(h.shape, mean_pressure), cap)
    d = np.zeros(h.shape)
    previous = 1.0
    for it in range(1, max_iter + 1):
        g = separation + kernels.apply(p, kernels.flexibility)
        free = (p > 0) & (p < cap)
        g = g - g[free].mean()
        if precondition:
            z = np.where(free, kernels.apply(np.where(free, g, 0.0), kernels.stiffness), 0.0)
            z[free] -= z[free].mean()
        else:
            z = np.where(free, g, 0.0)
        r = (z[free] * g[free]).sum()
        direction = np.where(free, z + (r / previous if it > 1 else 0.0) * d, 0.0)
        if (direction * g).sum() <= 0:
            direction = z
        d, previous = direction, r
        t = kernels.apply(d, kernels.flexibility)
        step = (g[free] * d[free]).sum() / (t[free] * d[free]).sum()
        old = p.copy()
        trial = p.copy()
        trial[free] -= step * d[free]
        zero, capped = p <= 0, p >= cap
        trial[zero] = -step * scale * g[zero]
        trial[capped] = cap - step * scale * g[capped]
        # The load shift by bisection: sum clip(trial + x, 0, cap) = total.
        lo, hi = -(np.abs(trial).max() + 1), np.abs(trial).max() + 1
        for _ in range(200):
            x = 0.5 * (lo + hi)
            if np.clip(trial + x, 0, cap).sum() > total:
                hi = x
            else:
                lo = x
            if hi - lo < 1e-15 * max(1.0, abs(x)):
                break
        p = np.clip(trial + x, 0, cap)
        if np.abs(p - old).sum() / p.sum() < tol:
            break
    return it, (p > 0).mean(), (p >= cap).mean()


def contact_rows(label, sizes, make):
    print(f"contact of {label}: iterations to 1e-8 (5000 = not converged), contact and plastic fractions")
    print(f"{'N':>8} {'case':>8} {'plain':>22} {'preconditioned':>22}")
    for n in sizes:
        h = make(n)
        kernels = Kernels(h.shape)
        for name, cap in (("capped", 0.03), ("elastic", np.inf)):
            row = [contact(h, kernels, 1e-3, cap, pc) for pc in (False, True)]
            cells = [f"{it} ({a:.4f}, {pl:.4f})" for it, a, pl in row]
            print(f"{n:>8} {name:>8} {cells[0]:>22} {cells[1]:>22}", flush=True)


def main():
    args = sys.argv[1:]
    cut = args.index("--map") if "--map" in args else len(args)
    sizes = [int(a) for a in args[:cut]] or ([] if cut < len(args) else [10000, 100000])
    maps = [int(a) for a in args[cut + 1 :]] if cut < len(args) else [256, 512]
    if sizes:
        print("fixed contact set of a profile: CG iterations to a residual of 1e-10 of the heights")
        print(f"{'N':>8} {'set share':>10} {'plain':>7} {'preconditioned':>15}")
        for n in sizes:
            h = profile(n)
            kernels = Kernels(h.shape)
            for share in (0.02, 0.2):
                plain = fixed_set(h, kernels, share, False)
                pre = fixed_set(h, kernels, share, True)
                print(f"{n:>8} {share:>10} {plain:>7} {pre:>15}", flush=True)
        contact_rows("a profile", sizes, profile)
    contact_rows("a map (N^2 nodes)", maps, surface)


if __name__ == "__main__":
    main()
