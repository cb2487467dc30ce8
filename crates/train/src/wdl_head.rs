//! The five world-dynamics-learning heads by name, and a container holding one value per head.
//!
//! Four heads (own, peers, reward, pedestrians) share one fused MLP over the embedding and the
//! action ([`WdlHead::FUSED`], their order inside it); the target's head is the target MDN
//! that also feeds the policy. Every per-head quantity (config coefficients, loss
//! coefficients, targets, NLLs, the metrics' `losses/wdl_*` columns) is a [`PerHead`], read
//! by head, never by a bare index.

use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};

use crate::shape::WDL_HEADS;

/// A WDL head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WdlHead {
    /// The own camera's next position given its action.
    Own,
    /// The teammates' next positions.
    Peers,
    /// The team reward.
    Reward,
    /// The target's next position (the target MDN).
    Target,
    /// The pedestrians' next positions.
    Pedestrians,
}

impl WdlHead {
    /// Every head, in the order of [`PerHead`] and of the metrics' columns.
    pub const ALL: [WdlHead; 5] =
        [WdlHead::Own, WdlHead::Peers, WdlHead::Reward, WdlHead::Target, WdlHead::Pedestrians];

    /// The heads of the fused MLP, in their order inside it (the target's is not one).
    pub const FUSED: [WdlHead; WDL_HEADS] =
        [WdlHead::Own, WdlHead::Peers, WdlHead::Reward, WdlHead::Pedestrians];

    /// Its name in configs and metrics (`losses/wdl_<name>`).
    pub const fn name(self) -> &'static str {
        match self {
            WdlHead::Own => "own",
            WdlHead::Peers => "peers",
            WdlHead::Reward => "reward",
            WdlHead::Target => "target",
            WdlHead::Pedestrians => "pedestrians",
        }
    }

    /// Whether its MDN predicts 2D positions (every head but the reward's, whose targets are
    /// `(r, 0)`).
    pub const fn predicts_position(self) -> bool {
        !matches!(self, WdlHead::Reward)
    }

    const fn slot(self) -> usize {
        self as usize
    }
}

/// One `T` per WDL head, indexed by [`WdlHead`]; serialized as the array of its values in
/// [`WdlHead::ALL`] order.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct PerHead<T>(pub [T; 5]);

impl<T> PerHead<T> {
    /// `f(head)` for every head.
    pub fn from_fn(mut f: impl FnMut(WdlHead) -> T) -> Self {
        Self(WdlHead::ALL.map(&mut f))
    }

    /// Every head with its value, in [`WdlHead::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (WdlHead, &T)> {
        WdlHead::ALL.into_iter().zip(&self.0)
    }

    /// Every value, mutably, in [`WdlHead::ALL`] order.
    pub fn values_mut(&mut self) -> impl Iterator<Item = &mut T> {
        self.0.iter_mut()
    }
}

impl<T> Index<WdlHead> for PerHead<T> {
    type Output = T;
    fn index(&self, head: WdlHead) -> &T {
        &self.0[head.slot()]
    }
}

impl<T> IndexMut<WdlHead> for PerHead<T> {
    fn index_mut(&mut self, head: WdlHead) -> &mut T {
        &mut self.0[head.slot()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heads_index_their_own_slot_and_the_fused_ones_leave_out_the_target() {
        let names = PerHead::from_fn(WdlHead::name);
        for (head, name) in names.iter() {
            assert_eq!(names[head], *name);
        }
        assert_eq!(names.0, ["own", "peers", "reward", "target", "pedestrians"]);
        assert!(!WdlHead::FUSED.contains(&WdlHead::Target));
        assert_eq!(
            WdlHead::ALL.iter().filter(|h| !h.predicts_position()).collect::<Vec<_>>(),
            [&WdlHead::Reward]
        );
    }
}
