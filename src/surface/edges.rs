//! Whether a surface can be taken as one period of a periodic surface: how
//! its opposite edges meet when it is repeated.
//!
//! A periodic solve repeats the scan in both directions, so the last column
//! is followed by the first and the last row by the first. For a scan that
//! really is one period (a synthetic surface, a measurement made periodic)
//! the heights step across that boundary as they step between neighbours
//! inside; for an ordinary scan they jump, by about `sqrt(2) Sq` for edges
//! that are uncorrelated and by far more for a tilt that mean levelling
//! leaves in: the periodic solve then answers a surface with a ridge or a
//! cliff along its boundary that was never measured.

use ndarray::{Array2, ArrayView1};

use super::Surface;

/// How many times the rms step (or the rms kink) across the boundary may
/// exceed the rms of the same between neighbours inside before the edges
/// are said not to match. Across a true period both are the same quantity,
/// estimated from one line of points against all the others: a factor of 3
/// is far outside the scatter of that estimate for lines of 16 points or
/// more, and well inside the jump of an ordinary scan.
pub const MISMATCH_FACTOR: f64 = 3.0;

/// The rms of a difference across the periodic boundary of one direction
/// and the rms of the same difference between neighbours inside (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeSteps {
    /// rms of the height step from the last line to the first (m).
    pub step_across: f64,
    /// rms of the height step between neighbouring lines inside (m).
    pub step_inside: f64,
    /// rms of the change of slope (the second difference, m) across the
    /// boundary.
    pub kink_across: f64,
    /// rms of the second difference inside (m).
    pub kink_inside: f64,
}

impl EdgeSteps {
    /// The edges do not match: the step or the kink across the boundary is
    /// more than [`MISMATCH_FACTOR`] times the one inside.
    pub fn mismatched(&self) -> bool {
        let beyond = |across: f64, inside: f64| across > MISMATCH_FACTOR * inside && across > 0.0;
        beyond(self.step_across, self.step_inside) || beyond(self.kink_across, self.kink_inside)
    }
}

/// The steps across both boundaries: `x` between the last and the first
/// column, `y` between the last and the first row (`None` for a direction
/// of fewer than 4 lines, such as the rows of a profile, and where no pair
/// of defined points exists).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicEdges {
    /// Across the boundary between the last column and the first.
    pub x: Option<EdgeSteps>,
    /// Across the boundary between the last row and the first.
    pub y: Option<EdgeSteps>,
}

/// Running sums of squares over the defined points.
#[derive(Default)]
struct Rms {
    sum: f64,
    count: usize,
}

impl Rms {
    fn add(&mut self, d: f64) {
        if d.is_finite() {
            self.sum += d * d;
            self.count += 1;
        }
    }

    fn value(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum / self.count as f64).sqrt())
    }
}

/// The steps across the boundary of the lines of `lanes` (each lane one
/// line across the boundary: a row for the x boundary).
fn steps<'a>(lanes: impl Iterator<Item = ArrayView1<'a, f64>>) -> Option<EdgeSteps> {
    let (mut step_across, mut step_inside, mut kink_across, mut kink_inside) =
        (Rms::default(), Rms::default(), Rms::default(), Rms::default());
    for lane in lanes {
        let n = lane.len();
        if n < 4 {
            return None;
        }
        let at = |i: usize| lane[i % n];
        for i in 0..n {
            // The step from point i to i + 1, and the second difference
            // centred on i + 1; those that wrap round cross the boundary.
            let step = at(i + 1) - at(i);
            let kink = at(i + 2) - 2.0 * at(i + 1) + at(i);
            if i == n - 1 {
                step_across.add(step)
            } else {
                step_inside.add(step)
            }
            if i >= n - 2 { kink_across.add(kink) } else { kink_inside.add(kink) }
        }
    }
    Some(EdgeSteps {
        step_across: step_across.value()?,
        step_inside: step_inside.value()?,
        kink_across: kink_across.value()?,
        kink_inside: kink_inside.value()?,
    })
}

/// The steps across the periodic boundaries of the heights `h` (rows = y).
pub fn periodic_edges(h: &Array2<f64>) -> PeriodicEdges {
    PeriodicEdges { x: steps(h.rows().into_iter()), y: steps(h.columns().into_iter()) }
}

impl Surface {
    /// How the surface's opposite edges meet when it is repeated, as a
    /// periodic solve repeats it; see [`PeriodicEdges`].
    pub fn periodic_edges(&self) -> PeriodicEdges {
        periodic_edges(self.heights())
    }

    /// A warning when the surface's opposite edges do not match
    /// ([`EdgeSteps::mismatched`]): a periodic solve of it answers a
    /// surface with a step along its boundary that was never measured.
    /// `None` when they match (or cannot be compared).
    pub fn periodic_edge_warning(&self) -> Option<String> {
        let edges = self.periodic_edges();
        let sq = self.rms_height();
        let mut found = Vec::new();
        for (steps, between) in [(edges.x, "the last column and the first"), (edges.y, "the last row and the first")] {
            let Some(s) = steps.filter(EdgeSteps::mismatched) else { continue };
            found.push(format!(
                "between {between} the heights step by {} rms ({:.1} Sq; {:.1} times the step between neighbours \
                 inside) and the slope changes {:.1} times as much as inside",
                crate::units::format_length(s.step_across),
                s.step_across / sq,
                s.step_across / s.step_inside,
                s.kink_across / s.kink_inside
            ));
        }
        (!found.is_empty()).then(|| {
            format!(
                "the scan's opposite edges do not match, yet the periodic half-space repeats it: {}; the solve \
                 answers a surface with that step along its boundary. Solve it non-periodic, or give a surface that \
                 is one period",
                found.join("; ")
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::synthetic::{SelfAffine, self_affine};

    #[test]
    fn a_periodic_surface_matches_and_a_cut_or_tilted_one_does_not() {
        // One period of a self-affine surface (made by FFT, so periodic).
        let h = self_affine(&SelfAffine::square(128, 0.8, 4));
        let whole = Surface::new(h.clone(), 1e-6, 1e-6).unwrap();
        let edges = whole.periodic_edges();
        let x = edges.x.unwrap();
        assert!(!x.mismatched() && !edges.y.unwrap().mismatched(), "{edges:?}");
        assert!(x.step_across < 2.0 * x.step_inside, "{x:?}");
        assert_eq!(whole.periodic_edge_warning(), None);
        // The same surface cut to its first half along x: its columns no
        // longer meet across the boundary; its rows still do.
        let half = Surface::new(h.slice(ndarray::s![.., ..64]).to_owned(), 1e-6, 1e-6).unwrap();
        let edges = half.periodic_edges();
        assert!(edges.x.unwrap().mismatched() && !edges.y.unwrap().mismatched(), "{edges:?}");
        let w = half.periodic_edge_warning().unwrap();
        assert!(w.contains("the last column and the first") && !w.contains("the last row"), "{w}");
        // A tilt that mean levelling leaves in.
        let tilted = Surface::new(
            Array2::from_shape_fn((128, 128), |(i, j)| h[[i, j]] + 0.05 * (i as f64 + j as f64)),
            1e-6,
            1e-6,
        )
        .unwrap();
        let edges = tilted.periodic_edges();
        assert!(edges.x.unwrap().mismatched() && edges.y.unwrap().mismatched(), "{edges:?}");
    }

    #[test]
    fn a_kink_at_the_boundary_is_a_mismatch_even_where_the_heights_meet() {
        // A triangle wave over the whole scan: the heights meet across the
        // boundary but the slope turns there (and once in the middle).
        let n = 64;
        let tri = |j: usize| (j as f64 - n as f64 / 2.0).abs();
        let h = Array2::from_shape_fn((8, n), |(_, j)| tri(j) + 1e-3 * ((j * 7919) % 13) as f64);
        let x = periodic_edges(&h).x.unwrap();
        assert!(x.step_across < MISMATCH_FACTOR * x.step_inside, "{x:?}");
        assert!(x.kink_across > MISMATCH_FACTOR * x.kink_inside && x.mismatched(), "{x:?}");
    }

    #[test]
    fn a_profile_has_no_boundary_along_y() {
        let h = Array2::from_shape_fn((1, 32), |(_, j)| (j as f64 * 0.7).sin());
        let edges = periodic_edges(&h);
        assert!(edges.y.is_none() && edges.x.is_some());
    }
}
