//! What every pass over the nodes shares: the state of a node, the chunks
//! of the passes that are not fused into a transform, and the ordered
//! reduction that keeps a solve independent of the number of threads.
//!
//! A leaf of the solver: it imports none of the solver's other files.

/// Nodes per chunk of a pass that is not fused into a row transform (the
/// residual's fallback pass, the load shift's passes, the pressure made
/// whole): 16384 nodes, 128 KiB of `f64`.
pub(super) const CHUNK: usize = 1 << 14;

/// Where a node stands against the bounds `0 <= p <= p_max`: the sets of
/// eqs. (4)-(6). One byte per node; it stands for `p` in the passes that
/// only need the sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(super) enum NodeState {
    /// Out of contact, `p = 0` (the set `D - A`).
    OutOfContact,
    /// In free contact, `0 < p < p_max` (the set `A - P`).
    Free,
    /// On the cap, `p = p_max` (the plastic set `P`).
    Capped,
    /// Never in contact (an undefined point of the scan): `p = 0` always,
    /// whatever the gap.
    Excluded,
}

impl NodeState {
    /// The state of a node that may touch, from its pressure `p` (Pa)
    /// against the cap `p_max` (Pa, infinite for elastic contact).
    pub fn of_pressure(p: f64, cap: f64) -> NodeState {
        if p <= 0.0 {
            NodeState::OutOfContact
        } else if p >= cap {
            NodeState::Capped
        } else {
            NodeState::Free
        }
    }
}

/// The sums a pass takes over a chunk or a grid row, combined by `merge`;
/// `Default` is the tally of no node.
pub(super) trait Tally: Copy + Default {
    /// The tally of the nodes of `self` and those of `other`.
    fn merge(self, other: Self) -> Self;
}

impl Tally for f64 {
    fn merge(self, other: f64) -> f64 {
        self + other
    }
}

/// Merges tallies in the order given, chunk or row order: the same
/// additions for any number of threads, so the same result to the bit.
pub(super) fn ordered_sum<T: Tally>(parts: impl IntoIterator<Item = T>) -> T {
    parts.into_iter().fold(T::default(), T::merge)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pressure_on_a_bound_belongs_to_the_bound() {
        let cap = 3.0;
        assert_eq!(NodeState::of_pressure(0.0, cap), NodeState::OutOfContact);
        assert_eq!(NodeState::of_pressure(-0.0, cap), NodeState::OutOfContact);
        assert_eq!(NodeState::of_pressure(-1.0, cap), NodeState::OutOfContact);
        assert_eq!(NodeState::of_pressure(f64::MIN_POSITIVE, cap), NodeState::Free);
        assert_eq!(NodeState::of_pressure(cap, cap), NodeState::Capped);
        assert_eq!(NodeState::of_pressure(4.0, cap), NodeState::Capped);
        // Elastic contact: no pressure reaches an infinite cap.
        assert_eq!(NodeState::of_pressure(f64::MAX, f64::INFINITY), NodeState::Free);
    }

    #[test]
    fn ordered_sum_adds_in_the_order_given() {
        // Floating-point addition is not associative: the order is the result.
        let parts = [1e16, 1.0, -1e16, 1.0];
        assert_eq!(ordered_sum(parts), ((1e16 + 1.0) + -1e16) + 1.0);
        assert_ne!(ordered_sum(parts), ordered_sum([1.0, 1.0, 1e16, -1e16]));
        assert_eq!(ordered_sum(Vec::<f64>::new()), 0.0);
    }
}
