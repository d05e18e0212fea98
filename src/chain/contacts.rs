//! Contact indexing, the one place that knows which beads a contact joins (the model
//! document, `docs/model.md`, "Contacts and the wall").
//!
//! Beads are numbered 0..=N, bead 0 being the striker. Contact c (1..=N) joins beads c − 1 and
//! c; contact N + 1 joins bead N and the wall (whose position is 0), and exists only if the
//! scene has a wall. Bead n's left contact is n and its right contact n + 1. A contact's
//! compression is the left bead's position minus the right one's, `δ_c = y_{c−1} − y_c`
//! (`y_N` at the wall); the same difference of velocities is its rate, and of position
//! sensitivities its sensitivity.

/// The contact layout of a chain of N beads (plus the striker), with or without a wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Contacts {
    /// N, the chain beads (the striker not counted).
    pub n: usize,
    /// Whether contact N + 1, bead N against the wall, exists.
    pub wall: bool,
}

impl Contacts {
    /// The wall contact's index, N + 1 (whether or not the scene has a wall).
    #[inline(always)]
    pub fn wall_index(&self) -> usize {
        self.n + 1
    }
    /// Whether contact c is the wall's.
    #[inline(always)]
    pub fn is_wall(&self, c: usize) -> bool {
        c == self.n + 1
    }
    /// The last contact that exists: N + 1 with a wall, N without.
    #[inline(always)]
    pub fn last(&self) -> usize {
        self.n + usize::from(self.wall)
    }
    /// The contact left of bead n (n ≥ 1).
    #[inline(always)]
    pub fn left_of(bead: usize) -> usize {
        bead
    }
    /// The contact right of bead n (the wall's for n = N).
    #[inline(always)]
    pub fn right_of(bead: usize) -> usize {
        bead + 1
    }
    /// The beads on either side of contact c: `(c − 1, Some(c))`, or `(N, None)` at the wall.
    #[inline(always)]
    pub fn beads(&self, c: usize) -> (usize, Option<usize>) {
        if c <= self.n {
            (c - 1, Some(c))
        } else {
            (self.n, None)
        }
    }
    /// `x(left bead) − x(right bead)` across contact c, the wall counting as 0: with `x` the
    /// positions, the (signed) compression; the velocities, its rate; the position
    /// sensitivities, its sensitivity.
    #[inline(always)]
    pub fn across(&self, c: usize, x: impl Fn(usize) -> f64) -> f64 {
        match self.beads(c) {
            (l, Some(r)) => x(l) - x(r),
            (l, None) => x(l),
        }
    }
    /// The last contact acting on a window of beads ending at bead `hi`: the wall's if `hi = N`
    /// and there is one; otherwise `hi`'s left contact (its right one is treated as open).
    #[inline(always)]
    pub fn last_in_window(&self, hi: usize) -> usize {
        if hi == self.n && self.wall {
            self.wall_index()
        } else {
            hi
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contacts_join_neighbours_and_the_wall() {
        let c = Contacts { n: 3, wall: true };
        assert_eq!(c.beads(1), (0, Some(1)));
        assert_eq!(c.beads(3), (2, Some(3)));
        assert_eq!(c.beads(4), (3, None));
        assert!(c.is_wall(4) && !c.is_wall(3));
        assert_eq!((c.last(), Contacts { n: 3, wall: false }.last()), (4, 3));
        assert_eq!((Contacts::left_of(2), Contacts::right_of(2)), (2, 3));
        let y = [5.0, 3.0, 2.0, 1.5];
        assert_eq!(c.across(2, |b| y[b]), 1.0);
        assert_eq!(c.across(4, |b| y[b]), 1.5);
        assert_eq!((c.last_in_window(3), c.last_in_window(2)), (4, 2));
    }
}
