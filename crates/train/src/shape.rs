//! The network's sizes, shared by the hand-written kernel ([`crate::net_kernel`], with
//! [`crate::lstm_kernel`] and [`crate::mdn_kernel`]) and the tensor formulation
//! (`crate::model`, `crate::loss`, feature `reference`): the widths a checkpoint records ([`NetShape`]), the
//! number of fused world-dynamics heads and an MDN head's layout. It sits below both, so
//! neither imports the other for them.

use serde::{Deserialize, Serialize};

/// Number of world-dynamics heads besides the target MDN (own, peers, reward, pedestrians).
pub const WDL_HEADS: usize = 4;

/// The sizes that define a network; saved in checkpoints so a policy rebuilds its network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetShape {
    /// Observation length (`activepose_env::observation::observation_len`).
    pub observation: usize,
    /// Critic state length (`activepose_env::observation::state_len`).
    pub state: usize,
    /// Action components (3 in the trained setting, 5 in the full one), each of 3 choices.
    pub components: usize,
    /// Hidden width of every layer and LSTM cells (paper: 128).
    pub hidden: usize,
}

impl NetShape {
    /// Choices per action component.
    pub const CHOICES: usize = 3;

    /// Actor outputs: `components * 3` logits.
    pub fn logits(&self) -> usize {
        self.components * Self::CHOICES
    }
}

/// Gaussian components per MDN.
pub const MDN_COMPONENTS: usize = 16;
/// Values per component: weight logit, `mu_x`, `log sigma_x`, `mu_y`, `log sigma_y`.
pub const COMPONENT_VALUES: usize = 5;
/// Outputs of an MDN head (`16 x 5` = 80).
pub const MDN_OUTPUTS: usize = MDN_COMPONENTS * COMPONENT_VALUES;
/// Bounds of `log sigma`.
pub const LOG_SIGMA_RANGE: (f32, f32) = (-5.0, 2.0);
