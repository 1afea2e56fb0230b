//! A plain 2-D complex FFT for analysis and synthesis (not the solver's).

use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;

/// In-place 2-D complex FFT of a row-major `ny x nx` array (unnormalised;
/// the inverse divides by `nx ny`).
pub(crate) fn fft2(data: &mut [Complex64], nx: usize, ny: usize, inverse: bool) {
    let mut planner = FftPlanner::<f64>::new();
    let (row, col) = if inverse {
        (planner.plan_fft_inverse(nx), planner.plan_fft_inverse(ny))
    } else {
        (planner.plan_fft_forward(nx), planner.plan_fft_forward(ny))
    };
    row.process(data);
    let mut column = vec![Complex64::default(); ny];
    for k in 0..nx {
        for l in 0..ny {
            column[l] = data[l * nx + k];
        }
        col.process(&mut column);
        for l in 0..ny {
            data[l * nx + k] = column[l];
        }
    }
    if inverse {
        let norm = 1.0 / (nx * ny) as f64;
        data.iter_mut().for_each(|c| *c *= norm);
    }
}
