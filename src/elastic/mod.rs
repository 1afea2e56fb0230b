//! Elastic half-space: influence coefficients and the FFT convolution.
//!
//! This module knows the grid, the contact modulus and the boundary
//! condition; it knows nothing of contact, caps or loads.

mod kernel;
mod operator;

pub use kernel::{love_rectangle, periodic_fourier, strip, wrapped};
pub use operator::{Boundary, ElasticOperator, Grid};
pub(crate) use operator::{RowBlocks, Stage};

/// Errors in setting up an elastic operator.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ElasticError {
    /// The grid has no nodes.
    #[error("the grid has no nodes")]
    EmptyGrid,
    /// A length or modulus is zero, negative or not finite.
    #[error("{name} must be positive and finite, got {value}")]
    NonPositive {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    /// Deterministic pseudo-random numbers in [0, 1) (a 64-bit LCG).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_field(ny: usize, nx: usize, seed: u64) -> Array2<f64> {
        let mut s = seed;
        Array2::from_shape_fn((ny, nx), |_| lcg(&mut s))
    }

    fn max_rel_diff(a: &Array2<f64>, b: &Array2<f64>) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.iter().zip(b.iter()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
    }

    #[test]
    fn dcfft_equals_direct_linear_convolution_with_love_coefficients_or_the_strip_s_for_a_profile() {
        for &(nx, ny) in &[(5usize, 4usize), (12, 7), (1, 6), (9, 1)] {
            let grid = Grid { nx, ny, dx: 1.3e-6, dy: 0.7e-6 };
            let e = 1.7e11;
            let p = random_field(ny, nx, 7 + nx as u64);
            let mut op = ElasticOperator::new(grid, e, Boundary::NonPeriodic).unwrap();
            let mut u = Array2::zeros((ny, nx));
            op.apply(p.view(), u.view_mut());
            let direct = Array2::from_shape_fn((ny, nx), |(i, j)| {
                let mut s = 0.0;
                for k in 0..ny {
                    for l in 0..nx {
                        let x = (j as f64 - l as f64) * grid.dx;
                        let y = (i as f64 - k as f64) * grid.dy;
                        // A grid of one row is a profile: the plane-strain strip.
                        let k_xy = if ny == 1 {
                            strip(x, grid.dx, e, nx as f64 * grid.dx)
                        } else {
                            love_rectangle(x, y, grid.dx, grid.dy, e)
                        };
                        s += k_xy * p[[k, l]];
                    }
                }
                s
            });
            let err = max_rel_diff(&u, &direct);
            assert!(err < 1e-13, "{nx}x{ny}: relative error {err}");
        }
    }

    #[test]
    fn dcfft_large_grid_parallel_path_equals_direct_convolution_at_sample_nodes() {
        // 160 x 130 takes the chunked (parallel) path.
        let grid = Grid { nx: 160, ny: 130, dx: 1e-6, dy: 1e-6 };
        let p = random_field(grid.ny, grid.nx, 3);
        let mut op = ElasticOperator::new(grid, 1e11, Boundary::NonPeriodic).unwrap();
        let mut u = Array2::zeros((grid.ny, grid.nx));
        op.apply(p.view(), u.view_mut());
        for &(i, j) in &[(0usize, 0usize), (129, 159), (64, 3), (7, 100)] {
            let mut s = 0.0;
            for k in 0..grid.ny {
                for l in 0..grid.nx {
                    let x = (j as f64 - l as f64) * grid.dx;
                    let y = (i as f64 - k as f64) * grid.dy;
                    s += love_rectangle(x, y, grid.dx, grid.dy, 1e11) * p[[k, l]];
                }
            }
            assert!((u[[i, j]] / s - 1.0).abs() < 1e-12, "node ({i},{j})");
        }
    }

    #[test]
    fn a_long_profile_is_convolved_in_parallel_chunks_as_the_direct_sums_and_the_sinusoid_say() {
        // 40 000 nodes take the chunked path, whose column stage of a
        // profile is the kernel product alone: non-periodic against the
        // strip sums at sample nodes, periodic against u = 2 p / (E* q), and
        // the energy of both against sum p u.
        let nx = 40_000;
        let grid = Grid { nx, ny: 1, dx: 1e-6, dy: 1e-6 };
        let e = 1e11;
        let p = random_field(1, nx, 11) - 0.3;
        let mut op = ElasticOperator::new(grid, e, Boundary::NonPeriodic).unwrap();
        let mut u = Array2::zeros((1, nx));
        let energy = op.apply(p.view(), u.view_mut());
        for j in [0, 1, 12_345, 20_000, nx - 1] {
            let direct: f64 = (0..nx)
                .map(|l| strip((j as f64 - l as f64) * grid.dx, grid.dx, e, nx as f64 * grid.dx) * p[[0, l]])
                .sum();
            assert!((u[[0, j]] / direct - 1.0).abs() < 1e-11, "node {j}: {} against {direct}", u[[0, j]]);
        }
        let scale = (&p.mapv(f64::abs) * &u.mapv(f64::abs)).sum();
        assert!((energy - (&p * &u).sum()).abs() <= 1e-12 * scale, "non-periodic energy");

        let (lx, _) = grid.size();
        for m in [1.0, 37.0, 19_999.0] {
            let q = 2.0 * std::f64::consts::PI * m / lx;
            // The phase reduced modulo the period, so that the input's own
            // rounding stays below the tolerance at the highest mode.
            let phase = |j: usize| 2.0 * std::f64::consts::PI * ((m as usize * j) % nx) as f64 / nx as f64;
            let p = Array2::from_shape_fn((1, nx), |(_, j)| phase(j).cos() + 0.25);
            let mut op = ElasticOperator::new(grid, e, Boundary::Periodic).unwrap();
            let energy = op.apply(p.view(), u.view_mut());
            let expect = p.mapv(|v| 2.0 * (v - 0.25) / (e * q));
            assert!(max_rel_diff(&u, &expect) < 1e-11, "mode {m}: {}", max_rel_diff(&u, &expect));
            let scale = (&p.mapv(f64::abs) * &u.mapv(f64::abs)).sum();
            assert!((energy - (&p * &u).sum()).abs() <= 1e-12 * scale, "periodic energy, mode {m}");
        }
    }

    #[test]
    fn periodic_operator_reproduces_sinusoid_deflection() {
        // p = p0 cos(2 pi m x / Lx + 2 pi n y / Ly) gives u = 2 p / (E* q).
        for &(nx, ny, m, n) in &[(32usize, 16usize, 3i32, 2i32), (15, 9, 1, -4), (150, 140, 5, 7)] {
            let grid = Grid { nx, ny, dx: 2e-6, dy: 3e-6 };
            let (lx, ly) = grid.size();
            let e = 2e11;
            let qx = 2.0 * std::f64::consts::PI * m as f64 / lx;
            let qy = 2.0 * std::f64::consts::PI * n as f64 / ly;
            let q = qx.hypot(qy);
            let p = Array2::from_shape_fn((ny, nx), |(i, j)| {
                (qx * j as f64 * grid.dx + qy * i as f64 * grid.dy).cos() + 0.25
            });
            let mut op = ElasticOperator::new(grid, e, Boundary::Periodic).unwrap();
            let mut u = Array2::zeros((ny, nx));
            op.apply(p.view(), u.view_mut());
            let expect = p.mapv(|v| 2.0 * (v - 0.25) / (e * q));
            let err = max_rel_diff(&u, &expect);
            assert!(err < 1e-12, "{nx}x{ny} mode ({m},{n}): {err}");
        }
    }

    #[test]
    fn operator_is_symmetric_positive() {
        // <a, K b> = <K a, b> and <a, K a> > 0 for both boundaries.
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            let grid = Grid { nx: 20, ny: 14, dx: 1e-6, dy: 2e-6 };
            let a = random_field(14, 20, 1) - 0.5;
            let b = random_field(14, 20, 2) - 0.5;
            let mut op = ElasticOperator::new(grid, 1e11, boundary).unwrap();
            let mut ka = Array2::zeros((14, 20));
            let mut kb = Array2::zeros((14, 20));
            op.apply(a.view(), ka.view_mut());
            op.apply(b.view(), kb.view_mut());
            let ab = (&a * &kb).sum();
            let ba = (&ka * &b).sum();
            assert!((ab - ba).abs() <= 1e-12 * ab.abs().max(ba.abs()), "{boundary:?}");
            assert!((&a * &ka).sum() > 0.0);
        }
    }

    #[test]
    fn energy_from_the_spectrum_equals_the_sum_of_p_times_u() {
        // Parseval: sum_q K |P|^2 = sum_i p_i u_i, for odd and even grids,
        // both boundaries, and the chunked (parallel) path at 160 x 130.
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            for &(nx, ny) in &[(20usize, 14usize), (15, 9), (1, 6), (9, 1), (160, 130), (161, 129)] {
                let grid = Grid { nx, ny, dx: 1e-6, dy: 2e-6 };
                let p = random_field(ny, nx, 5 + nx as u64) - 0.3;
                let mut op = ElasticOperator::new(grid, 1e11, boundary).unwrap();
                let mut u = Array2::zeros((ny, nx));
                let energy = op.apply(p.view(), u.view_mut());
                let direct = (&p * &u).sum();
                let scale = (&p.mapv(f64::abs) * &u.mapv(f64::abs)).sum();
                assert!((energy - direct).abs() <= 1e-13 * scale, "{boundary:?} {nx}x{ny}: {energy} against {direct}");
            }
        }
    }

    /// Stage 1 of a convolution of `p`, as the solver calls it.
    fn forward(op: &mut ElasticOperator, p: &Array2<f64>) {
        let (blocks, nx) = (op.row_blocks(), op.grid().nx);
        op.forward_rows(blocks.split_nodes(p.as_slice().unwrap()), |p, r, row| {
            row.copy_from_slice(&p[r * nx..(r + 1) * nx])
        });
    }

    #[test]
    fn a_convolution_started_and_not_finished_is_dropped_by_the_next() {
        // A solve may end on forward rows that no column stage follows; the
        // next convolution must not see them.
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            let grid = Grid { nx: 160, ny: 130, dx: 1e-6, dy: 1e-6 };
            let (a, b) = (random_field(130, 160, 8), random_field(130, 160, 9));
            let mut op = ElasticOperator::new(grid, 1e11, boundary).unwrap();
            let mut fresh = ElasticOperator::new(grid, 1e11, boundary).unwrap();
            forward(&mut op, &a);
            assert_eq!(op.stage(), Stage::RowsTransformed);
            let (mut u, mut want) = (Array2::zeros((130, 160)), Array2::zeros((130, 160)));
            op.apply(b.view(), u.view_mut());
            fresh.apply(b.view(), want.view_mut());
            assert_eq!(u, want, "{boundary:?}");
            assert_eq!(op.stage(), Stage::Idle);
        }
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "the column stage needs the forward rows first")]
    fn the_column_stage_without_forward_rows_is_refused() {
        let grid = Grid { nx: 8, ny: 6, dx: 1e-6, dy: 1e-6 };
        let mut op = ElasticOperator::new(grid, 1e11, Boundary::NonPeriodic).unwrap();
        op.convolve_columns();
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "the inverse rows need the column stage first")]
    fn inverse_rows_without_the_column_stage_are_refused() {
        let grid = Grid { nx: 8, ny: 6, dx: 1e-6, dy: 1e-6 };
        let mut op = ElasticOperator::new(grid, 1e11, Boundary::Periodic).unwrap();
        let p = random_field(6, 8, 1);
        forward(&mut op, &p);
        let mut u = vec![0.0; 6 * 8];
        let blocks = op.row_blocks();
        op.inverse_rows(blocks.split_nodes_mut(&mut u), |_, _, _| {});
    }

    #[test]
    fn invalid_parameters_are_refused() {
        let grid = Grid { nx: 4, ny: 4, dx: 0.0, dy: 1.0 };
        assert!(matches!(
            ElasticOperator::new(grid, 1.0, Boundary::Periodic),
            Err(ElasticError::NonPositive { name: "dx", .. })
        ));
        let grid = Grid { nx: 4, ny: 4, dx: 1.0, dy: 1.0 };
        assert!(ElasticOperator::new(grid, f64::NAN, Boundary::Periodic).is_err());
        let grid = Grid { nx: 0, ny: 4, dx: 1.0, dy: 1.0 };
        assert_eq!(ElasticOperator::new(grid, 1.0, Boundary::Periodic).err(), Some(ElasticError::EmptyGrid));
    }
}
