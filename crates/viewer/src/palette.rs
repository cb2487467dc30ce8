//! The viewer's colours, `[r, g, b]` (0-255). Saturated and distinct: the target amber, the
//! team's estimate magenta and the prediction cyan stand out from everyone else, and the
//! screenshot test finds them by colour.

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// The target: its truth in 3D, its detections (identity 0) in every image.
pub const TARGET: Rgb = [255, 190, 0];
/// The team's reconstruction of the target, and the target-MPJPE plot.
pub const ESTIMATE: Rgb = [230, 40, 230];
/// The policy's predicted next position of the target.
pub const PREDICTED: Rgb = [0, 220, 220];
/// Joints reported although the camera did not really see them.
pub const OCCLUDED: Rgb = [255, 255, 255];
/// Joints with nothing reported, and boxes whose identity is wrong.
pub const DROPPED: Rgb = [255, 40, 40];
/// The ground grid.
pub const GRID: Rgb = [75, 75, 80];
/// The walking area's outline.
pub const AREA: Rgb = [150, 150, 150];
/// Static obstacles.
pub const OBSTACLE: Rgb = [150, 120, 90];
/// The team-reward plot.
pub const TEAM_REWARD: Rgb = [60, 200, 90];
/// The closest-camera plot.
pub const MIN_DISTANCE: Rgb = [240, 70, 70];

/// Everyone but the target, by identity (1, 2, ... cycle through it): light tones, none of
/// them amber, magenta or cyan.
const PEOPLE: [Rgb; 6] = [
    [120, 170, 255],
    [140, 220, 140],
    [250, 140, 120],
    [200, 160, 255],
    [190, 200, 110],
    [240, 160, 200],
];

/// Cameras (frustums, labels, CTCR lines): tab10 without its orange, pink and cyan.
const CAMERAS: [Rgb; 7] = [
    [31, 119, 180],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [127, 127, 127],
    [188, 189, 34],
];

/// The colour of person or detected identity `id` (0: the target).
pub fn person(id: usize) -> Rgb {
    if id == 0 { TARGET } else { PEOPLE[(id - 1) % PEOPLE.len()] }
}

/// The colour of camera `i`.
pub fn camera(i: usize) -> Rgb {
    CAMERAS[i % CAMERAS.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Largest per-channel difference.
    fn distance(a: Rgb, b: Rgb) -> u8 {
        (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0)
    }

    #[test]
    fn the_key_colours_differ_from_every_other_colour() {
        let others: Vec<Rgb> = (1..=PEOPLE.len())
            .map(person)
            .chain((0..CAMERAS.len()).map(camera))
            .chain([GRID, AREA, OBSTACLE, OCCLUDED, DROPPED, TEAM_REWARD, MIN_DISTANCE])
            .collect();
        for key in [TARGET, ESTIMATE, PREDICTED] {
            for other in &others {
                // Beyond the screenshot test's tolerance of 40 per channel.
                assert!(distance(key, *other) > 60, "{key:?} vs {other:?}");
            }
        }
        assert_eq!(person(0), TARGET);
        assert_eq!(person(1), person(1 + PEOPLE.len()));
    }
}
