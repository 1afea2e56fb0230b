//! Filling undefined points by Laplace's equation.
//!
//! Each undefined point takes the mean of its four neighbours (fewer at the
//! edge of the grid, where the normal derivative is zero), the defined points
//! being fixed: the discrete harmonic interpolation, solved by conjugate
//! gradients on the undefined points. A plane is harmonic, so a hole inside a
//! plane is filled with the plane.

use ndarray::Array2;

use super::SurfaceError;

/// Returns `heights` with every NaN replaced by the harmonic interpolation of
/// the defined points around it.
pub(super) fn laplace_fill(heights: &Array2<f64>) -> Result<Array2<f64>, SurfaceError> {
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
    if holes.is_empty() {
        return Ok(out);
    }
    if holes.len() == nx * ny {
        return Err(SurfaceError::Fill("no point is defined".into()));
    }
    // For every hole: its degree, the sum of its defined neighbours, and its
    // neighbouring holes.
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
    // Start from the mean of the defined points.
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
        if iterations > 20 * n + 100 {
            return Err(SurfaceError::Fill(format!("no convergence after {} iterations", iterations - 1)));
        }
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
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_filled_hole_in_a_plane_is_the_plane() {
        let plane = |i: usize, j: usize| 2e-6 + 3e-7 * j as f64 - 1e-7 * i as f64;
        let mut h = Array2::from_shape_fn((20, 30), |(i, j)| plane(i, j));
        for i in 5..12 {
            for j in 8..20 {
                h[[i, j]] = f64::NAN;
            }
        }
        h[[15, 3]] = f64::NAN;
        let f = laplace_fill(&h).unwrap();
        for ((i, j), v) in f.indexed_iter() {
            assert!((v - plane(i, j)).abs() < 1e-15, "({i},{j}): {v} vs {}", plane(i, j));
        }
    }

    #[test]
    fn holes_at_the_edge_and_corner_are_filled_with_finite_values() {
        let mut h = Array2::from_shape_fn((8, 8), |(i, j)| (i * j) as f64);
        h[[0, 0]] = f64::NAN;
        h[[0, 1]] = f64::NAN;
        h[[7, 4]] = f64::NAN;
        let f = laplace_fill(&h).unwrap();
        assert!(f.iter().all(|v| v.is_finite()));
        // Bounded by the defined values around (maximum principle).
        assert!(f[[0, 0]] >= 0.0 && f[[0, 0]] <= 7.0);
    }

    #[test]
    fn all_missing_cannot_be_filled() {
        assert!(laplace_fill(&Array2::from_elem((3, 3), f64::NAN)).is_err());
    }
}
