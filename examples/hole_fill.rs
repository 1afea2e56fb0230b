//! Time of the Laplace hole fill (multigrid-preconditioned CG) on a rough
//! surface with a large hole, against the plain CG it replaced.
//!
//! A self-affine surface (`SelfAffine::square(n, 0.8, 1)`) loses a fraction
//! of its points to a central disc, then (second run) to many random discs;
//! each is filled by `laplace_fill_report`, and the wall time and the
//! iterations are printed, with the relative residual of the answer
//! (`|b - A x| / |h_D - m|`, recomputed). The plain CG on the undefined points (the code
//! before the multigrid, kept here only for the comparison) is timed on the
//! half-size grid (`n/2`), where the new fill is timed too, both residuals
//! are recomputed alike, and the largest difference between the two answers
//! is shown.
//!
//! `cargo run --release --example hole_fill -- [n=2048] [fraction=0.56] [rounds=3] [no-old]`

use std::time::Instant;

use asperity::surface::holes::{TOLERANCE, laplace_fill_report};
use asperity::surface::synthetic::{SelfAffine, SplitMix64, self_affine};
use ndarray::Array2;

/// Makes the surface of side `n` with `fraction` of it undefined.
type Cut = fn(usize, f64) -> Array2<f64>;

/// The rough surface of side `n` with a central disc of `fraction` of the
/// points made undefined.
fn disc_hole(n: usize, fraction: f64) -> Array2<f64> {
    let mut h = self_affine(&SelfAffine::square(n, 0.8, 1));
    let c = (n as f64 - 1.0) / 2.0;
    let r2 = fraction * (n * n) as f64 / std::f64::consts::PI;
    for ((i, j), v) in h.indexed_iter_mut() {
        let (y, x) = (i as f64 - c, j as f64 - c);
        if x * x + y * y <= r2 {
            *v = f64::NAN;
        }
    }
    h
}

/// The rough surface of side `n` with random discs (radii `n/64` to `n/16`)
/// cut until `fraction` of the points are undefined.
fn scattered_holes(n: usize, fraction: f64) -> Array2<f64> {
    let mut h = self_affine(&SelfAffine::square(n, 0.8, 1));
    let mut rng = SplitMix64::new(7);
    let goal = (fraction * (n * n) as f64).round() as usize;
    let mut holes = 0;
    while holes < goal {
        let (ci, cj) = (rng.uniform() * n as f64, rng.uniform() * n as f64);
        let r = n as f64 * (1.0 / 64.0 + rng.uniform() * (1.0 / 16.0 - 1.0 / 64.0));
        let (i0, i1) = ((ci - r).floor().max(0.0) as usize, ((ci + r).ceil() as usize).min(n - 1));
        let (j0, j1) = ((cj - r).floor().max(0.0) as usize, ((cj + r).ceil() as usize).min(n - 1));
        'disc: for i in i0..=i1 {
            for j in j0..=j1 {
                let (y, x) = (i as f64 - ci, j as f64 - cj);
                if x * x + y * y <= r * r && !h[[i, j]].is_nan() {
                    h[[i, j]] = f64::NAN;
                    holes += 1;
                    if holes == goal {
                        break 'disc;
                    }
                }
            }
        }
    }
    h
}

/// The plain conjugate gradients of the code before the multigrid: the same
/// equations on the undefined points, unpreconditioned, started from the
/// mean of the defined points, stopped at `|r|^2 <= 1e-26 max(|b|^2,
/// |h_D|^2)`. Returns the filled heights and the iterations.
fn old_cg_fill(heights: &Array2<f64>) -> (Array2<f64>, usize) {
    let (ny, nx) = heights.dim();
    let mut index = vec![usize::MAX; nx * ny];
    let mut holes = Vec::new();
    for ((i, j), v) in heights.indexed_iter() {
        if v.is_nan() {
            index[i * nx + j] = holes.len();
            holes.push((i, j));
        }
    }
    let mut out = heights.clone();
    let n = holes.len();
    let mut degree = vec![0.0f64; n];
    let mut rhs = vec![0.0f64; n];
    let mut links: Vec<[usize; 4]> = vec![[usize::MAX; 4]; n];
    for (k, &(i, j)) in holes.iter().enumerate() {
        let mut m = 0;
        let neighbours = [
            (i > 0).then(|| (i - 1, j)),
            (i + 1 < ny).then(|| (i + 1, j)),
            (j > 0).then(|| (i, j - 1)),
            (j + 1 < nx).then(|| (i, j + 1)),
        ];
        for (a, b) in neighbours.into_iter().flatten() {
            degree[k] += 1.0;
            let v = heights[[a, b]];
            if v.is_nan() {
                links[k][m] = index[a * nx + b];
                m += 1;
            } else {
                rhs[k] += v;
            }
        }
    }
    let apply = |x: &[f64], y: &mut [f64]| {
        for k in 0..n {
            let mut s = degree[k] * x[k];
            for &l in links[k].iter().take_while(|&&l| l != usize::MAX) {
                s -= x[l];
            }
            y[k] = s;
        }
    };
    let defined: Vec<f64> = heights.iter().copied().filter(|v| !v.is_nan()).collect();
    let mean = defined.iter().sum::<f64>() / defined.len() as f64;
    let mut x = vec![mean; n];
    let mut r = vec![0.0; n];
    apply(&x, &mut r);
    for k in 0..n {
        r[k] = rhs[k] - r[k];
    }
    let mut p = r.clone();
    let mut q = vec![0.0; n];
    let mut rr: f64 = r.iter().map(|v| v * v).sum();
    let scale: f64 = rhs.iter().map(|v| v * v).sum::<f64>().max(defined.iter().map(|v| v * v).sum::<f64>());
    let goal = 1e-26 * scale.max(f64::MIN_POSITIVE);
    let mut iterations = 0;
    while rr > goal {
        iterations += 1;
        assert!(iterations <= 20 * n + 100, "old CG: no convergence");
        apply(&p, &mut q);
        let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
        let alpha = rr / pq;
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * q[k];
        }
        let rr_new: f64 = r.iter().map(|v| v * v).sum();
        let beta = rr_new / rr;
        rr = rr_new;
        for k in 0..n {
            p[k] = r[k] + beta * p[k];
        }
    }
    for (k, &(i, j)) in holes.iter().enumerate() {
        out[[i, j]] = x[k];
    }
    (out, iterations)
}

/// CPU time of the process so far (s; user and system, all threads), from
/// /proc/self/stat (0 where it cannot be read): on a shared machine it shows
/// how much of the wall time was spent computing.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The fields after the command name, which is in parentheses.
    let fields: Vec<&str> = stat.rsplit_once(')').map_or("", |(_, rest)| rest).split_whitespace().collect();
    let ticks = |k: usize| fields.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line, 12 and 13 here; 100 ticks per second.
    (ticks(11) + ticks(12)) / 100.0
}

/// `|b - A x| / |h_D - m|` of a filled map (`holes` marks the undefined
/// points): the residual of the equations, recomputed directly.
fn relative_residual(filled: &Array2<f64>, holes: &Array2<f64>) -> f64 {
    let (ny, nx) = filled.dim();
    let defined: Vec<f64> = holes.iter().copied().filter(|v| !v.is_nan()).collect();
    let mean = defined.iter().sum::<f64>() / defined.len() as f64;
    let data: f64 = defined.iter().map(|v| (v - mean) * (v - mean)).sum();
    let mut r2 = 0.0;
    for ((i, j), h) in holes.indexed_iter() {
        if h.is_nan() {
            let c = filled[[i, j]];
            let mut r = 0.0;
            for (a, b) in [(i.wrapping_sub(1), j), (i + 1, j), (i, j.wrapping_sub(1)), (i, j + 1)] {
                if a < ny && b < nx {
                    r += filled[[a, b]] - c;
                }
            }
            r2 += r * r;
        }
    }
    (r2 / data).sqrt()
}

/// Largest difference at the filled points over the rms height of the
/// defined ones.
fn difference(a: &Array2<f64>, b: &Array2<f64>, holes: &Array2<f64>) -> f64 {
    let defined: Vec<f64> = holes.iter().copied().filter(|v| !v.is_nan()).collect();
    let rms = (defined.iter().map(|v| v * v).sum::<f64>() / defined.len() as f64).sqrt();
    let mut worst: f64 = 0.0;
    for ((x, y), h) in a.iter().zip(b).zip(holes) {
        if h.is_nan() {
            worst = worst.max((x - y).abs());
        }
    }
    worst / rms
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let old = !args.iter().any(|a| a == "no-old");
    let numbers: Vec<&String> = args.iter().filter(|a| *a != "no-old").collect();
    let n: usize = numbers.first().map_or(2048, |a| a.parse().expect("n"));
    let fraction: f64 = numbers.get(1).map_or(0.56, |a| a.parse().expect("fraction"));
    let rounds: usize = numbers.get(2).map_or(3, |a| a.parse().expect("rounds"));
    println!(
        "Laplace hole fill, {} rayon threads, tolerance {TOLERANCE:e} (relative residual); best of {rounds} rounds",
        rayon::current_num_threads()
    );
    println!(
        "{:>6} {:>10} {:>8} {:>9} {:>7} {:>10} {:>9} {:>9}",
        "grid", "hole", "undef %", "solver", "iters", "wall (s)", "cpu (s)", "residual"
    );
    let shapes: [(&str, Cut); 2] = [("disc", disc_hole), ("scattered", scattered_holes)];
    for (name, make) in shapes {
        let h = make(n, fraction);
        let undefined = h.iter().filter(|v| v.is_nan()).count() as f64 / h.len() as f64;
        let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        let mut report = None;
        for _ in 0..rounds {
            let (clock, cpu) = (Instant::now(), cpu_seconds());
            let (_, r) = laplace_fill_report(&h).expect("fill");
            best = best.min(clock.elapsed().as_secs_f64());
            best_cpu = best_cpu.min(cpu_seconds() - cpu);
            report = Some(r);
        }
        let r = report.expect("a round");
        println!(
            "{n:>6} {name:>10} {:>8.1} {:>9} {:>7} {best:>10.3} {best_cpu:>9.2} {:>9.1e}",
            100.0 * undefined,
            "mg-pcg",
            r.iterations,
            r.relative_residual
        );
        if old {
            let m = n / 2;
            let h = make(m, fraction);
            let undefined = h.iter().filter(|v| v.is_nan()).count() as f64 / h.len() as f64;
            let (clock, cpu) = (Instant::now(), cpu_seconds());
            let (new, r) = laplace_fill_report(&h).expect("fill");
            let (t_new, c_new) = (clock.elapsed().as_secs_f64(), cpu_seconds() - cpu);
            let (clock, cpu) = (Instant::now(), cpu_seconds());
            let (reference, iterations) = old_cg_fill(&h);
            let (t_old, c_old) = (clock.elapsed().as_secs_f64(), cpu_seconds() - cpu);
            println!(
                "{m:>6} {name:>10} {:>8.1} {:>9} {:>7} {t_new:>10.3} {c_new:>9.2} {:>9.1e}",
                100.0 * undefined,
                "mg-pcg",
                r.iterations,
                relative_residual(&new, &h)
            );
            println!(
                "{m:>6} {name:>10} {:>8.1} {:>9} {iterations:>7} {t_old:>10.3} {c_old:>9.2} {:>9.1e}",
                100.0 * undefined,
                "old cg",
                relative_residual(&reference, &h)
            );
            println!("{m:>6} {name:>10}   largest difference / rms height: {:.1e}", difference(&new, &reference, &h));
        }
    }
}
