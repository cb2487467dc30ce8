//! Generalised advantage estimation over one agent's rollout fragment, with the vector env's
//! next-step auto-reset: the step after an episode's last step is *invalid* (its action was
//! ignored while the env reset), and its value estimate, made on the final observation, is
//! what a truncated episode bootstraps from.

/// One step of an agent's fragment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaeStep {
    /// Reward received for this step's action.
    pub reward: f32,
    /// The critic's value of this step's observation.
    pub value: f32,
    /// The episode ended inside the task after this step (no bootstrap).
    pub terminated: bool,
    /// The episode was cut at the time limit after this step (bootstrap from the next
    /// step's value, made on the final observation).
    pub truncated: bool,
    /// The step's action was applied (false: the env was resetting).
    pub valid: bool,
}

/// Advantages and value targets (`advantage + value`) of a fragment; `next_value` is the
/// critic's value of the observation after the fragment's last step. Invalid steps get 0.
pub fn advantages(
    steps: &[GaeStep],
    next_value: f32,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = steps.len();
    let mut adv = vec![0.0; n];
    let mut next_adv = 0.0;
    let mut next_v = next_value;
    for i in (0..n).rev() {
        let s = steps[i];
        if !s.valid {
            // The next valid step (earlier in time) sees this value as its bootstrap.
            next_adv = 0.0;
            next_v = s.value;
            continue;
        }
        let (bootstrap, carry) = if s.terminated {
            (0.0, 0.0)
        } else if s.truncated {
            (next_v, 0.0)
        } else {
            (next_v, next_adv)
        };
        let delta = s.reward + gamma * bootstrap - s.value;
        adv[i] = delta + gamma * lambda * carry;
        next_adv = adv[i];
        next_v = s.value;
    }
    let returns =
        adv.iter().zip(steps).map(|(a, s)| if s.valid { a + s.value } else { 0.0 }).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook loop over one episode at a time: sum of discounted TD errors.
    fn plain(rewards: &[f32], values: &[f32], last: f32, gamma: f32, lambda: f32) -> Vec<f32> {
        let n = rewards.len();
        (0..n)
            .map(|t| {
                let mut total = 0.0;
                let mut factor = 1.0;
                for k in t..n {
                    let next = if k + 1 < n { values[k + 1] } else { last };
                    total += factor * (rewards[k] + gamma * next - values[k]);
                    factor *= gamma * lambda;
                }
                total
            })
            .collect()
    }

    /// Equal lengths and every value within 1e-5.
    fn assert_close(got: &[f32], want: &[f32]) {
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!((g - w).abs() < 1e-5, "{i}: {g} vs {w}");
        }
    }

    fn step(reward: f32, value: f32) -> GaeStep {
        GaeStep { reward, value, terminated: false, truncated: false, valid: true }
    }

    #[test]
    fn matches_a_plain_loop_without_episode_ends() {
        let r = [0.5, -0.2, 1.0, 0.3, 0.0];
        let v = [0.1, 0.4, -0.3, 0.2, 0.6];
        for (gamma, lambda) in [(0.99, 1.0), (0.9, 0.95)] {
            let steps: Vec<_> = r.iter().zip(&v).map(|(&r, &v)| step(r, v)).collect();
            let (adv, ret) = advantages(&steps, 0.7, gamma, lambda);
            let want = plain(&r, &v, 0.7, gamma, lambda);
            assert_close(&adv, &want);
            let want_returns: Vec<f32> = want.iter().zip(&v).map(|(a, v)| a + v).collect();
            assert_close(&ret, &want_returns);
        }
    }

    #[test]
    fn episode_ends_cut_the_sum_and_truncation_bootstraps() {
        let (gamma, lambda) = (0.99, 1.0);
        // Episode A: steps 0-1, terminated at 1; step 2 invalid (reset); episode B: 3-4.
        let mut steps =
            vec![step(1.0, 0.5), step(0.5, 0.2), step(0.0, 9.0), step(0.3, 0.1), step(0.2, 0.4)];
        steps[1].terminated = true;
        steps[2].valid = false;
        let (adv, _) = advantages(&steps, 0.8, gamma, lambda);
        let a = plain(&[1.0, 0.5], &[0.5, 0.2], 0.0, gamma, lambda);
        let b = plain(&[0.3, 0.2], &[0.1, 0.4], 0.8, gamma, lambda);
        let want = [a[0], a[1], 0.0, b[0], b[1]];
        assert_close(&adv, &want);
        // Truncated instead: bootstrap from the invalid step's value (the final observation).
        steps[1].terminated = false;
        steps[1].truncated = true;
        let (adv, _) = advantages(&steps, 0.8, gamma, lambda);
        let a = plain(&[1.0, 0.5], &[0.5, 0.2], 9.0, gamma, lambda);
        assert!((adv[0] - a[0]).abs() < 1e-5 && (adv[1] - a[1]).abs() < 1e-5);
        assert_eq!(adv[2], 0.0);
    }
}
