//! What a team extracts from a triangulated pose: the person's centre and facing direction.

use glam::Vec3;

use crate::skeleton::Joint;

/// Per-axis median of the reconstructed joints (robust to a few bad joints), metres; `None`
/// when no joint is reconstructed. With an even count the median is the mean of the two
/// middle values.
pub fn human_center(joints: &[Option<Vec3>]) -> Option<Vec3> {
    // A skeleton's worth of joints stays on the stack (this runs for every person and agent
    // of every step); longer inputs go to the heap.
    const ON_STACK: usize = 32;
    let count = joints.iter().flatten().count();
    if count == 0 {
        return None;
    }
    let mut stack = [0f32; ON_STACK];
    let mut heap = Vec::new();
    let values: &mut [f32] = if count <= ON_STACK {
        &mut stack[..count]
    } else {
        heap.resize(count, 0.0);
        &mut heap
    };
    let mut median = |axis: usize| {
        for (value, p) in values.iter_mut().zip(joints.iter().flatten()) {
            *value = p[axis];
        }
        median_of(values)
    };
    Some(Vec3::new(median(0), median(1), median(2)))
}

/// The median of `values` (not empty), reordering them: the middle value in `f32::total_cmp`
/// order, or for an even count the mean of the two middle ones.
fn median_of(values: &mut [f32]) -> f32 {
    // Insertion sort: a few comparisons for a skeleton's joints, and the same order
    // statistics as any other sort by the same total order.
    for i in 1..values.len() {
        let mut j = i;
        while j > 0 && values[j - 1].total_cmp(&values[j]).is_gt() {
            values.swap(j - 1, j);
            j -= 1;
        }
    }
    let mid = values.len() / 2;
    if values.len() % 2 == 1 { values[mid] } else { 0.5 * (values[mid - 1] + values[mid]) }
}

/// Unit horizontal facing direction of a 14-joint pose: `normalize(cross(h, up))` with
/// `h = (left shoulder - right shoulder) + (left hip - right hip)`, each term only where
/// both of its joints are reconstructed. `None` when neither pair is, or `h` is vertical.
pub fn facing(joints: &[Option<Vec3>]) -> Option<Vec3> {
    let pair =
        |left: Joint, right: Joint| match (joints.get(left.index())?, joints.get(right.index())?) {
            (Some(l), Some(r)) => Some(*l - *r),
            _ => None,
        };
    let shoulders = pair(Joint::LeftShoulder, Joint::RightShoulder);
    let hips = pair(Joint::LeftHip, Joint::RightHip);
    if shoulders.is_none() && hips.is_none() {
        return None;
    }
    let h = shoulders.unwrap_or(Vec3::ZERO) + hips.unwrap_or(Vec3::ZERO);
    h.cross(Vec3::Z).try_normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::rest_pose;
    use glam::Quat;

    #[test]
    fn centre_and_facing_of_a_turned_person() {
        let yaw = 0.7f32;
        let turn = Quat::from_rotation_z(yaw);
        let offset = Vec3::new(1.0, -2.0, 0.0);
        let joints: Vec<Option<Vec3>> =
            rest_pose(1.8).iter().map(|p| Some(turn * *p + offset)).collect();
        let facing_dir = facing(&joints).unwrap();
        assert!((facing_dir - Vec3::new(yaw.cos(), yaw.sin(), 0.0)).length() < 1e-5);
        let center = human_center(&joints).unwrap();
        assert!((center.truncate() - offset.truncate()).length() < 0.1);
        assert!(center.z > 0.5 && center.z < 1.2);
        // Hips alone still give the direction; nothing gives nothing.
        let mut hips_only = vec![None; 14];
        hips_only[Joint::LeftHip.index()] = joints[Joint::LeftHip.index()];
        hips_only[Joint::RightHip.index()] = joints[Joint::RightHip.index()];
        assert!((facing(&hips_only).unwrap() - facing_dir).length() < 1e-5);
        assert_eq!(facing(&[None; 14]), None);
        assert_eq!(human_center(&[None; 14]), None);
    }

    proptest::proptest! {
        /// Selection gives exactly the medians of a full sort.
        #[test]
        fn median_is_that_of_the_sorted_values(
            values in proptest::collection::vec(proptest::array::uniform3(-5.0f32..5.0), 1..20),
        ) {
            let joints: Vec<Option<Vec3>> = values.iter().map(|v| Some(Vec3::from(*v))).collect();
            let sorted_median = |axis: usize| {
                let mut axis_values: Vec<f32> = values.iter().map(|v| v[axis]).collect();
                axis_values.sort_by(f32::total_cmp);
                let mid = axis_values.len() / 2;
                if axis_values.len() % 2 == 1 {
                    axis_values[mid]
                } else {
                    0.5 * (axis_values[mid - 1] + axis_values[mid])
                }
            };
            let expected = Vec3::new(sorted_median(0), sorted_median(1), sorted_median(2));
            proptest::prop_assert_eq!(human_center(&joints).unwrap().to_array().map(f32::to_bits), expected.to_array().map(f32::to_bits));
        }
    }

    #[test]
    fn median_ignores_an_outlier() {
        let joints = [Some(Vec3::ZERO), Some(Vec3::ONE), Some(Vec3::splat(100.0)), None];
        assert_eq!(human_center(&joints), Some(Vec3::ONE));
    }
}
