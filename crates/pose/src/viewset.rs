//! Sets of views (cameras), as bit sets.

use serde::{Deserialize, Serialize};

/// A set of view (camera) indices, bit `i` standing for view `i`. Holds up to
/// [`ViewSet::MAX_VIEWS`] views. Also the coalition type of the Shapley computations, where
/// the players are the cameras.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct ViewSet(pub u64);

impl ViewSet {
    /// Largest number of views a set can hold.
    pub const MAX_VIEWS: usize = 64;
    /// The empty set.
    pub const EMPTY: Self = Self(0);

    /// The set `{0, 1, ..., n - 1}`.
    ///
    /// # Panics
    /// When `n > 64`.
    #[inline]
    pub fn all(n: usize) -> Self {
        assert!(n <= Self::MAX_VIEWS, "a ViewSet holds at most 64 views, got {n}");
        Self(if n == 64 { u64::MAX } else { (1u64 << n) - 1 })
    }

    /// The set `{i}`.
    #[inline]
    pub const fn single(i: usize) -> Self {
        Self(1u64 << i)
    }

    /// Number of views in the set.
    #[inline]
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set is empty.
    #[inline]
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether view `i` is in the set.
    #[inline]
    pub const fn contains(self, i: usize) -> bool {
        self.0 >> i & 1 == 1
    }

    /// The set with view `i` added.
    #[inline]
    pub const fn with(self, i: usize) -> Self {
        Self(self.0 | 1 << i)
    }

    /// The set with view `i` removed.
    #[inline]
    pub const fn without(self, i: usize) -> Self {
        Self(self.0 & !(1 << i))
    }

    /// Views in both sets.
    #[inline]
    pub const fn intersection(self, other: Self) -> Self {
        Self(self.0 & other.0)
    }

    /// The views in increasing order.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        let mut bits = self.0;
        std::iter::from_fn(move || {
            (bits != 0).then(|| {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                i
            })
        })
    }
}

impl FromIterator<usize> for ViewSet {
    fn from_iter<T: IntoIterator<Item = usize>>(iter: T) -> Self {
        iter.into_iter().fold(Self::EMPTY, Self::with)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_operations() {
        let set: ViewSet = [0, 3, 5].into_iter().collect();
        assert_eq!(set.len(), 3);
        assert!(set.contains(3) && !set.contains(4));
        assert_eq!(set.iter().collect::<Vec<_>>(), vec![0, 3, 5]);
        assert_eq!(set.without(3).with(1).iter().collect::<Vec<_>>(), vec![0, 1, 5]);
        assert_eq!(ViewSet::all(64).len(), 64);
        assert_eq!(ViewSet::all(3), ViewSet(0b111));
        assert!(ViewSet::EMPTY.is_empty());
    }
}
