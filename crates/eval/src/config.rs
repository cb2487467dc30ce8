//! What a sweep runs: methods, scenes, teams, crowd sizes and seeds, as written in a TOML
//! file under `configs/eval/`.

use std::path::PathBuf;

use activepose_env::EnvVersion;
use activepose_sim::drone::Topology;
use activepose_sim::motion::MotionConfig;
use activepose_sim::world::{AimSource, MAX_CAMERAS};
use serde::{Deserialize, Serialize};

use crate::EvalError;

/// A method of the paper's comparisons, or a learned policy loaded from a checkpoint.
///
/// In TOML a built-in method is a string (`"fixed"`, `"rule_based"`, ...), fixed cameras with
/// a trained PlaneSweepPose a table (`{ fixed_planesweep = { model =
/// "results/planesweep/model.json" } }`), the formation at
/// another distance and height a table (`{ rule_based_at = { name = "Rule-based (tuned)",
/// radius_m = 1.5, height_m = 1.5 } }`) and a learned one a table:
/// `{ learned = { name = "MAPPO+CTCR", checkpoint = "runs/ctcr/last.ckpt" } }` (add
/// `ransac = true` for a policy trained with RANSAC triangulation); one policy per
/// team size: `{ learned_per_team = { name = "Ours", checkpoints = [{ cameras = 2, checkpoint =
/// "..." }, { cameras = 3, checkpoint = "..." }] } }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Fixed cameras, plain DLT.
    Fixed,
    /// Fixed cameras, RANSAC triangulation.
    FixedRansac,
    /// Fixed cameras, RANSAC, then temporal smoothing (One Euro filter, lost joints filled).
    FixedRansacTs,
    /// Fixed cameras, the target triangulated by PlaneSweepPose with the trained depth
    /// regressor stored at `model` (`activepose train-planesweep`; read by
    /// `activepose_formats::sweep_net`) instead of the DLT.
    FixedPlanesweep {
        /// The trained model (`activepose-planesweep/1` JSON).
        model: PathBuf,
    },
    /// The rule-based formation following the team's estimate, at the sweep's
    /// `rule_based_radius_m` and `rule_based_height_m` (the paper's: 2.5 m and 2.5 m).
    RuleBased,
    /// The rule-based formation at its own distance and height (a tuned formation beside the
    /// paper's in one sweep).
    RuleBasedAt {
        /// Name in tables and plots.
        name: String,
        /// Distance from the target, metres (0.5..=10).
        radius_m: f32,
        /// Flying height, metres (0.5..=6).
        height_m: f32,
    },
    /// Random moves, aiming at the team's estimate.
    Random,
    /// The one-step-lookahead oracle (ground-truth access; an upper reference).
    Oracle,
    /// A learned policy, built by the [`crate::PolicyLoader`] the sweep is given.
    Learned {
        /// Name in tables and plots.
        name: String,
        /// The checkpoint the loader reads.
        checkpoint: PathBuf,
        /// The team triangulates with RANSAC (for a policy trained with it). Default: the DLT.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        ransac: bool,
    },
    /// One learned method made of one policy per team size (the paper trains one model per
    /// size). It runs only on the team sizes it has a policy for.
    LearnedPerTeam {
        /// Name in tables and plots.
        name: String,
        /// Each team size's policy.
        checkpoints: Vec<TeamCheckpoint>,
    },
}

/// The policy a [`Method::LearnedPerTeam`] flies a team of `cameras` cameras with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamCheckpoint {
    /// Team size (cameras).
    pub cameras: usize,
    /// The checkpoint the loader reads for that size.
    pub checkpoint: PathBuf,
}

impl Method {
    /// Name in tables and plots.
    pub fn name(&self) -> &str {
        match self {
            Method::Fixed => "Fixed",
            Method::FixedRansac => "Fixed+RANSAC",
            Method::FixedRansacTs => "Fixed+RANSAC+TS",
            Method::FixedPlanesweep { .. } => "Fixed+PlaneSweep",
            Method::RuleBased => "Rule-based",
            Method::Random => "Random",
            Method::Oracle => "Oracle",
            Method::RuleBasedAt { name, .. }
            | Method::Learned { name, .. }
            | Method::LearnedPerTeam { name, .. } => name,
        }
    }

    /// Whether the method runs on `team`: every method does, but a per-team learned one only
    /// on the sizes it has a policy for.
    pub fn runs_on(&self, team: Team) -> bool {
        match self {
            Method::LearnedPerTeam { checkpoints, .. } => {
                checkpoints.iter().any(|c| c.cameras == team.cameras())
            }
            _ => true,
        }
    }

    /// Whether the team triangulates with RANSAC: the fixed RANSAC baselines and learned
    /// policies that ask for it.
    pub fn uses_ransac(&self) -> bool {
        matches!(
            self,
            Method::FixedRansac | Method::FixedRansacTs | Method::Learned { ransac: true, .. }
        )
    }

    /// Whether the method is a learned policy (loaded from a checkpoint).
    pub fn is_learned(&self) -> bool {
        matches!(self, Method::Learned { .. } | Method::LearnedPerTeam { .. })
    }

    /// Whether the cameras stay where they start (passive cameras do not aim either).
    pub fn is_fixed(&self) -> bool {
        matches!(
            self,
            Method::Fixed
                | Method::FixedRansac
                | Method::FixedRansacTs
                | Method::FixedPlanesweep { .. }
        )
    }
}

/// A camera team: how many cameras and where they start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Team {
    /// `n` cameras in the paper's fixed formation for `n` (2..5); other sizes start evenly on
    /// a ring around the area's centre.
    Formation(usize),
    /// One of the paper's larger fixed topologies.
    Topology(Topology),
}

impl Team {
    /// Number of cameras.
    pub fn cameras(self) -> usize {
        match self {
            Team::Formation(n) => n,
            Team::Topology(t) => t.cameras(),
        }
    }

    /// Title of a plot panel: `3 cameras`, `octagon8 (8 cameras)`.
    pub fn title(self) -> String {
        match self {
            Team::Formation(n) => format!("{n} cameras"),
            Team::Topology(_) => format!("{} ({} cameras)", self.label(), self.cameras()),
        }
    }

    /// Label in tables and plots: the camera count for a formation, the topology's config
    /// name (`octagon8`, ...) otherwise.
    pub fn label(self) -> String {
        match self {
            Team::Formation(n) => n.to_string(),
            Team::Topology(t) => toml::Value::try_from(t)
                .ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_else(|| format!("{t:?}")),
        }
    }
}

/// A sweep, as written in a TOML file (`configs/eval/`). Every method runs on every scene x
/// team x crowd size x seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// The env version every episode runs in (`crowd_pose_v6`, the default, `crowd_pose_v5` or
    /// `crowd_pose_v4` to replay results made on it). A learned policy runs only in the
    /// version it was trained in.
    pub env_version: EnvVersion,
    /// What the moving methods' cameras aim at (passive cameras never aim): `estimate` (the
    /// default: what a deployed team can do, crowd_pose_v4's latest-estimate rule in that
    /// version) or `ground_truth`, the authors' protocol (their evaluation aims every camera
    /// at the target's true centre, as their training does), which a deployed team cannot
    /// follow; tables made under it say so.
    pub aim: AimSource,
    /// Methods compared.
    pub methods: Vec<Method>,
    /// Scenes (built-in names or TOML paths).
    pub scenes: Vec<String>,
    /// Team sizes in the paper's formations (1..=32 cameras).
    pub cameras: Vec<usize>,
    /// Larger fixed topologies (`two_rings6`, `octagon8`, `double_octagon16`,
    /// `two_octagons16`, `high_outer_ring16`, `three_rings24`), run after `cameras`.
    pub topologies: Vec<Topology>,
    /// Numbers of people (target included, 1..=7).
    pub humans: Vec<usize>,
    /// Episodes per setting; episode `k` uses seed `seed + k`.
    pub episodes: usize,
    /// Steps per episode (the paper: 500). Episodes are not cut when the target is lost.
    pub steps: usize,
    /// First seed.
    pub seed: u64,
    /// Joint actions the oracle tries per step.
    pub oracle_samples: usize,
    /// The rule-based formation's distance from the target, metres (0.5..=10).
    pub rule_based_radius_m: f32,
    /// The rule-based formation's flying height, metres (0.5..=6).
    pub rule_based_height_m: f32,
    /// `fixed_ransac_ts`: at most this many lost frames in a row are filled with a joint's
    /// last value (0 never fills). Absent: every gap, as the authors' code does (it copies
    /// the previous, already filled, estimate).
    pub ts_fill_frames: Option<usize>,
    /// How every method's moves are executed: EMA smoothing, action noise, delay and
    /// obstacle-collision avoidance (`[motion.oca]`), the same for all methods, to compare
    /// them at equal safety or under the same disturbances. Default: moves as chosen.
    pub motion: MotionConfig,
    /// Action masking (AM, the paper's safety module) for every method: the env turns each
    /// choice that would bring a camera within the safe distance of a person or another
    /// camera, or out of the box, into rest before executing it; learned policies also mask
    /// their own logits. Absent: the env version's default (on in crowd_pose_v5 and v6, so every
    /// method is compared at the same safety; off in crowd_pose_v4).
    pub action_masking: Option<bool>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            env_version: EnvVersion::default(),
            aim: AimSource::Estimate,
            methods: vec![
                Method::Fixed,
                Method::FixedRansac,
                Method::FixedRansacTs,
                Method::RuleBased,
            ],
            scenes: vec!["blank".into()],
            cameras: vec![3, 4, 5],
            topologies: Vec::new(),
            humans: vec![6],
            episodes: 20,
            steps: 500,
            seed: 0,
            oracle_samples: 16,
            rule_based_radius_m: 2.5,
            rule_based_height_m: 2.5,
            ts_fill_frames: None,
            motion: MotionConfig::default(),
            action_masking: None,
        }
    }
}

impl EvalConfig {
    /// A config from TOML text; `source_name` is used in messages.
    ///
    /// # Errors
    /// Parse errors and out-of-range fields.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Self, EvalError> {
        let config: Self = toml::from_str(text).map_err(|e| EvalError::Parse {
            source_name: source_name.into(),
            message: e.to_string(),
        })?;
        config.validate(source_name)?;
        Ok(config)
    }

    /// Whether every method's moves are masked: `action_masking`, or the env version's
    /// default (on in crowd_pose_v5 and v6).
    pub fn masking(&self) -> bool {
        self.action_masking.unwrap_or(self.env_version.masks_by_default())
    }

    /// A line naming the protocol the sweep's tables were made under: env version, aiming
    /// and masking.
    pub fn protocol_line(&self) -> String {
        let aim = match self.aim {
            AimSource::GroundTruth => {
                "cameras aim at the target's true centre (the authors' protocol, which a deployed team cannot follow)"
            }
            AimSource::Off => "no camera aims",
            AimSource::Estimate | AimSource::EstimateOrOwnBox | AimSource::LatestEstimate => {
                "cameras aim at the team's own estimate (what a deployed team can do)"
            }
        };
        let masking = if self.masking() { "on" } else { "off" };
        format!("Env {}; {aim}; action masking {masking}.", self.env_version.id())
    }

    /// The teams of the sweep: the formations of `cameras`, then `topologies`.
    pub fn teams(&self) -> Vec<Team> {
        self.cameras
            .iter()
            .map(|&n| Team::Formation(n))
            .chain(self.topologies.iter().map(|&t| Team::Topology(t)))
            .collect()
    }

    /// Episodes the sweep runs.
    pub fn episode_count(&self) -> usize {
        let teams = self.teams();
        let method_teams: usize =
            self.methods.iter().map(|m| teams.iter().filter(|&&t| m.runs_on(t)).count()).sum();
        method_teams * self.scenes.len() * self.humans.len() * self.episodes
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`EvalError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self, source_name: &str) -> Result<(), EvalError> {
        let fail = |field: &str, value: String, allowed: &str| EvalError::InvalidConfig {
            source_name: source_name.into(),
            field: field.into(),
            value,
            allowed: allowed.into(),
        };
        if self.methods.is_empty()
            || self.scenes.is_empty()
            || self.teams().is_empty()
            || self.humans.is_empty()
        {
            return Err(fail(
                "methods/scenes/cameras+topologies/humans",
                "an empty list".into(),
                "at least one entry each",
            ));
        }
        if self.aim == AimSource::LatestEstimate && self.env_version != EnvVersion::CrowdPoseV4 {
            return Err(fail(
                "aim",
                "latest_estimate".into(),
                "estimate or ground_truth (crowd_pose_v4's rule comes with env_version = \"crowd_pose_v4\")",
            ));
        }
        if self.aim == AimSource::EstimateOrOwnBox && self.env_version != EnvVersion::CrowdPoseV5 {
            return Err(fail(
                "aim",
                "estimate_or_own_box".into(),
                "estimate or ground_truth (crowd_pose_v5's rule comes with env_version = \"crowd_pose_v5\")",
            ));
        }
        if let Some(c) = self.cameras.iter().find(|c| !(1..=MAX_CAMERAS).contains(*c)) {
            return Err(fail("cameras", c.to_string(), "1..=32"));
        }
        if let Some(h) = self.humans.iter().find(|h| !(1..=7).contains(*h)) {
            return Err(fail("humans", h.to_string(), "1..=7"));
        }
        if self.episodes == 0 || self.steps == 0 {
            return Err(fail(
                "episodes/steps",
                format!("{}/{}", self.episodes, self.steps),
                ">= 1",
            ));
        }
        for method in &self.methods {
            if let Method::LearnedPerTeam { name, checkpoints } = method {
                let sizes: Vec<usize> = checkpoints.iter().map(|c| c.cameras).collect();
                if sizes.is_empty() || sizes.iter().any(|&c| !(1..=MAX_CAMERAS).contains(&c)) {
                    return Err(fail(
                        "methods.learned_per_team.checkpoints",
                        format!("`{name}`: team sizes {sizes:?}"),
                        "at least one, each 1..=32 cameras",
                    ));
                }
                if let Some(size) = has_repeats(&sizes) {
                    return Err(fail(
                        "methods.learned_per_team.checkpoints",
                        format!("`{name}`: {size} cameras twice"),
                        "one policy per team size",
                    ));
                }
            }
        }
        if self.methods.contains(&Method::Oracle) && self.oracle_samples == 0 {
            return Err(fail("oracle_samples", "0".into(), ">= 1"));
        }
        let formations = std::iter::once((
            "rule_based_radius_m",
            "rule_based_height_m",
            self.rule_based_radius_m,
            self.rule_based_height_m,
        ))
        .chain(self.methods.iter().filter_map(|m| match m {
            Method::RuleBasedAt { radius_m, height_m, .. } => Some((
                "methods.rule_based_at.radius_m",
                "methods.rule_based_at.height_m",
                *radius_m,
                *height_m,
            )),
            _ => None,
        }));
        for (radius_field, height_field, radius, height) in formations {
            if !(0.5..=10.0).contains(&radius) {
                return Err(fail(radius_field, radius.to_string(), "0.5..=10"));
            }
            if !(0.5..=6.0).contains(&height) {
                return Err(fail(height_field, height.to_string(), "0.5..=6"));
            }
        }
        self.motion
            .validate()
            .map_err(|e| fail("motion", e.to_string(), "a valid motion config"))?;
        if let Some(name) = self
            .methods
            .iter()
            .map(Method::name)
            .find(|n| n.is_empty() || n.contains([',', '"', '|', '\n', '\r']))
        {
            return Err(fail(
                "methods",
                format!("name `{name}`"),
                "a non-empty name without , \" | or line breaks",
            ));
        }
        for (field, repeated) in [
            ("scenes", has_repeats(&self.scenes)),
            ("cameras", has_repeats(&self.cameras)),
            ("topologies", has_repeats(&self.topologies)),
            ("humans", has_repeats(&self.humans)),
        ] {
            if let Some(value) = repeated {
                return Err(fail(
                    field,
                    format!("{value} twice"),
                    "each entry once (a repeat would run the same seeds again)",
                ));
            }
        }
        if self.seed.checked_add(self.episodes as u64).is_none() {
            return Err(fail(
                "seed",
                self.seed.to_string(),
                "small enough that seed + episodes fits in 64 bits",
            ));
        }
        let mut names: Vec<&str> = self.methods.iter().map(Method::name).collect();
        names.sort_unstable();
        if let Some(pair) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(fail(
                "methods",
                format!("`{}` twice", pair[0]),
                "methods with distinct names",
            ));
        }
        Ok(())
    }
}

/// The first entry that appears twice, written out.
fn has_repeats<T: PartialEq + std::fmt::Debug>(items: &[T]) -> Option<String> {
    items
        .iter()
        .enumerate()
        .find(|(i, item)| items[..*i].contains(item))
        .map(|(_, item)| format!("{item:?}"))
}
