//! Every camera's action of one step, checked once against the action space.
//!
//! [`ActionSpace::check`] (flat choices) and [`ActionSpace::check_per_camera`] (one slice per
//! camera) are the only checks of an action anywhere: the world steps only [`Actions`], which
//! they alone build, so the env, the vector env and the Python package reach the world through
//! the same check and the same error, [`ActionError`].
//!
//! ```
//! use activepose_sim::drone::ActionSpace;
//!
//! let space = ActionSpace::Translation;
//! let actions = space.check(&[0, 1, 2, 1, 1, 1], 2).unwrap();
//! assert_eq!(actions.of(0), &[0, 1, 2]);
//! assert!(space.check(&[0, 1, 3, 1, 1, 1], 2).is_err(), "choice 3 of [0, 3)");
//! ```

use thiserror::Error;

use crate::drone::ActionSpace;

/// The choice of a component that leaves the camera where it is: the middle of `-, 0, +`.
pub const REST: usize = 1;

/// An action that does not fit the action space.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ActionError {
    /// A component's choice outside its range.
    #[error("agent {agent}: action component {component} = {got} is outside 0..{allowed}")]
    OutOfRange {
        /// The camera (agent).
        agent: usize,
        /// Which component.
        component: usize,
        /// The choice given.
        got: usize,
        /// The number of choices.
        allowed: usize,
    },
    /// The wrong number of cameras' actions or of an action's components.
    #[error("{what}: got {got}, expected {expected}")]
    WrongShape {
        /// What was counted (`actions`, `actions[2]`).
        what: String,
        /// How many were given.
        got: usize,
        /// How many are needed.
        expected: usize,
    },
}

/// Every camera's action of one step, each component's choice in range: `cameras x
/// components` choices, camera-major. Built only by [`ActionSpace::check`] and
/// [`ActionSpace::check_per_camera`] (and changed only by [`Actions::rest`]), so holding one
/// means the check has passed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Actions {
    choices: Vec<usize>,
    components: usize,
}

impl Actions {
    /// Every camera at rest.
    pub fn resting(space: ActionSpace, cameras: usize) -> Self {
        let components = space.nvec().len();
        Self { choices: vec![REST; cameras * components], components }
    }

    /// Number of cameras.
    pub fn cameras(&self) -> usize {
        self.choices.len() / self.components
    }

    /// Components of each camera's action.
    pub fn components(&self) -> usize {
        self.components
    }

    /// Camera `camera`'s action, one choice per component.
    ///
    /// # Panics
    /// For a camera that has no action.
    pub fn of(&self, camera: usize) -> &[usize] {
        &self.choices[camera * self.components..(camera + 1) * self.components]
    }

    /// Every camera's action in camera order.
    pub fn iter(&self) -> std::slice::Chunks<'_, usize> {
        self.choices.chunks(self.components)
    }

    /// All choices, camera-major (`cameras x components`).
    pub fn as_flat(&self) -> &[usize] {
        &self.choices
    }

    /// Sets `camera`'s `component` to rest ([`REST`], in range for every component).
    ///
    /// # Panics
    /// For a camera or component that does not exist.
    pub fn rest(&mut self, camera: usize, component: usize) {
        assert!(component < self.components, "component {component} of {}", self.components);
        self.choices[camera * self.components + component] = REST;
    }
}

impl ActionSpace {
    /// Checks `cameras` cameras' actions given flat (`cameras x components`, camera-major).
    ///
    /// # Errors
    /// [`ActionError::WrongShape`] for another number of choices, [`ActionError::OutOfRange`]
    /// naming the first camera and component out of range.
    pub fn check(self, choices: &[usize], cameras: usize) -> Result<Actions, ActionError> {
        let nvec = self.nvec();
        let expected = cameras * nvec.len();
        if choices.len() != expected {
            return Err(ActionError::WrongShape {
                what: "actions".into(),
                got: choices.len(),
                expected,
            });
        }
        for (agent, action) in choices.chunks(nvec.len()).enumerate() {
            self.check_camera(agent, action)?;
        }
        Ok(Actions { choices: choices.to_vec(), components: nvec.len() })
    }

    /// Checks one action per camera (`actions[k]` camera `k`'s, one choice per component).
    ///
    /// # Errors
    /// [`ActionError::WrongShape`] for another number of cameras (`actions`) or of components
    /// (`actions[k]`), [`ActionError::OutOfRange`] naming the first camera and component out
    /// of range.
    pub fn check_per_camera(
        self,
        actions: &[impl AsRef<[usize]>],
        cameras: usize,
    ) -> Result<Actions, ActionError> {
        let nvec = self.nvec();
        if actions.len() != cameras {
            return Err(ActionError::WrongShape {
                what: "actions".into(),
                got: actions.len(),
                expected: cameras,
            });
        }
        let mut choices = Vec::with_capacity(cameras * nvec.len());
        for (agent, action) in actions.iter().enumerate() {
            let action = action.as_ref();
            self.check_camera(agent, action)?;
            choices.extend_from_slice(action);
        }
        Ok(Actions { choices, components: nvec.len() })
    }

    /// Checks camera `agent`'s action: one choice per component, each in its range. The one
    /// check every other goes through.
    ///
    /// # Errors
    /// [`ActionError::WrongShape`] for another number of components (`actions[agent]`),
    /// [`ActionError::OutOfRange`] naming the first component out of range.
    pub fn check_camera(self, agent: usize, action: &[usize]) -> Result<(), ActionError> {
        let nvec = self.nvec();
        if action.len() != nvec.len() {
            return Err(ActionError::WrongShape {
                what: format!("actions[{agent}]"),
                got: action.len(),
                expected: nvec.len(),
            });
        }
        match action.iter().zip(nvec).position(|(&choice, &choices)| choice >= choices) {
            Some(component) => Err(ActionError::OutOfRange {
                agent,
                component,
                got: action[component],
                allowed: nvec[component],
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_and_per_camera_checks_agree_and_name_what_is_wrong() {
        let space = ActionSpace::Translation;
        let flat = space.check(&[0, 1, 2, 2, 1, 0], 2).unwrap();
        let nested = space.check_per_camera(&[vec![0, 1, 2], vec![2, 1, 0]], 2).unwrap();
        assert_eq!(flat, nested);
        assert_eq!(flat.cameras(), 2);
        assert_eq!(flat.iter().collect::<Vec<_>>(), vec![&[0, 1, 2][..], &[2, 1, 0][..]]);
        assert_eq!(
            space.check(&[0, 1, 2, 2, 1], 2).unwrap_err().to_string(),
            "actions: got 5, expected 6"
        );
        assert_eq!(
            space.check(&[0, 1, 2, 2, 3, 0], 2).unwrap_err(),
            ActionError::OutOfRange { agent: 1, component: 1, got: 3, allowed: 3 }
        );
        assert_eq!(
            space.check_per_camera(&[vec![0, 1, 2], vec![2, 1]], 2).unwrap_err().to_string(),
            "actions[1]: got 2, expected 3"
        );
        assert_eq!(
            space.check_per_camera(&[vec![0, 1, 2]], 2).unwrap_err().to_string(),
            "actions: got 1, expected 2"
        );
        let full = ActionSpace::Full.check(&[2; 5], 1).unwrap();
        assert_eq!(full.of(0).len(), 5);
    }

    #[test]
    fn resting_leaves_every_choice_in_range() {
        let mut actions = ActionSpace::Translation.check(&[0, 2, 0], 1).unwrap();
        actions.rest(0, 1);
        assert_eq!(actions.of(0), &[0, REST, 0]);
        assert_eq!(Actions::resting(ActionSpace::Full, 2).as_flat(), &[REST; 10]);
    }
}
