use super::*;
use proptest::prelude::*;

/// Brute-force reference: march along the ray in small steps and report the first sample
/// inside the shape. Exact casts must agree with it to about the step size.
fn marched_toi(shape: &impl RayCast, ray: &Ray, max_toi: f32, step: f32) -> Option<f32> {
    let steps = (max_toi / step).ceil() as usize;
    (0..=steps).map(|i| i as f32 * step).find(|&t| shape.contains_point(ray.point_at(t)))
}

fn ray_strategy() -> impl Strategy<Value = Ray> {
    (prop::array::uniform3(-3.0f32..3.0), prop::array::uniform3(-1.0f32..1.0))
        .prop_filter_map("non-zero direction", |(o, d)| Ray::new(Vec3::from(o), Vec3::from(d)))
}

/// A capsule with its end points in a 3 m cube and a radius of 5 to 60 cm.
fn capsule_strategy() -> impl Strategy<Value = Capsule> {
    (prop::array::uniform3(-1.5f32..1.5), prop::array::uniform3(-1.5f32..1.5), 0.05f32..0.6)
        .prop_map(|(a, b, radius)| Capsule { a: Vec3::from(a), b: Vec3::from(b), radius })
}

/// A segment's two end points in a 6 m cube.
fn segment_strategy() -> impl Strategy<Value = (Vec3, Vec3)> {
    (prop::array::uniform3(-3.0f32..3.0), prop::array::uniform3(-3.0f32..3.0))
        .prop_map(|(p, q)| (Vec3::from(p), Vec3::from(q)))
}

fn check_against_marching(shape: &impl RayCast, ray: &Ray) -> Result<(), TestCaseError> {
    const STEP: f32 = 2e-3;
    const MAX: f32 = 8.0;
    let exact = shape.cast_ray(ray, MAX, true);
    let marched = marched_toi(shape, ray, MAX, STEP);
    match (exact, marched) {
        (Some(a), Some(b)) => prop_assert!((a - b).abs() <= 2.0 * STEP, "exact {a} marched {b}"),
        // A grazing ray can touch the shape between two samples.
        (Some(a), None) => {
            let p = ray.point_at(a);
            prop_assert!(
                shape.contains_point(p) || grazing(shape, p),
                "exact hit at {a} not inside"
            )
        }
        (None, Some(b)) => prop_assert!(false, "missed a hit the march found at {b}"),
        (None, None) => {}
    }
    Ok(())
}

/// Whether `p` is within a hair of the shape (for grazing hits the march skips).
fn grazing(shape: &impl RayCast, p: Vec3) -> bool {
    let offsets = [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z];
    offsets.iter().any(|o| shape.contains_point(p + 1e-3 * *o))
}

proptest! {
    #[test]
    fn capsule_cast_matches_brute_force(
        ray in ray_strategy(),
        capsule in capsule_strategy(),
    ) {
        check_against_marching(&capsule, &ray)?;
    }

    #[test]
    fn sphere_cast_matches_brute_force(
        ray in ray_strategy(),
        c in prop::array::uniform3(-1.5f32..1.5),
        radius in 0.05f32..1.0,
    ) {
        check_against_marching(&Sphere { center: Vec3::from(c), radius }, &ray)?;
    }

    #[test]
    fn box_cast_matches_brute_force(
        ray in ray_strategy(),
        c in prop::array::uniform3(-1.5f32..1.5),
        h in prop::array::uniform3(0.05f32..1.0),
    ) {
        let (c, h) = (Vec3::from(c), Vec3::from(h));
        check_against_marching(&Aabb { min: c - h, max: c + h }, &ray)?;
    }

    #[test]
    fn cylinder_cast_matches_brute_force(
        ray in ray_strategy(),
        base in prop::array::uniform3(-1.5f32..1.5),
        height in 0.1f32..2.0,
        radius in 0.05f32..0.8,
    ) {
        check_against_marching(&VerticalCylinder { base: Vec3::from(base), height, radius }, &ray)?;
    }

    #[test]
    fn segment_test_agrees_with_the_ray_cast(
        capsule in capsule_strategy(),
        (p, q) in segment_strategy(),
    ) {
        if let Some((ray, length)) = Ray::between(p, q) {
            let cast = capsule.intersects_ray(&ray, length);
            let fast = capsule.intersects_segment(p, q);
            if cast != fast {
                // Only grazing contacts may disagree: the segment passes within a hair of the surface.
                let near = (0..=2000).map(|i| p.lerp(q, i as f32 / 2000.0)).map(|x| capsule.distance_to_axis(x)).fold(f32::INFINITY, f32::min);
                prop_assert!((near - capsule.radius).abs() < 2e-3, "cast {cast} fast {fast}, closest {near} vs radius {}", capsule.radius);
            }
        }
    }

    #[test]
    fn box_segment_test_agrees_with_the_ray_cast(
        c in prop::array::uniform3(-1.5f32..1.5),
        h in prop::array::uniform3(0.0f32..1.0),
        (p, q) in segment_strategy(),
    ) {
        let (c, h) = (Vec3::from(c), Vec3::from(h));
        let aabb = Aabb { min: c - h, max: c + h };
        if let Some((ray, length)) = Ray::between(p, q) {
            let cast = aabb.intersects_ray(&ray, length);
            let fast = aabb.intersects_segment(p, q);
            if cast != fast {
                // Only grazing contacts may disagree.
                prop_assert!(
                    aabb.grown(1e-4).intersects_ray(&ray, length) && !aabb.grown(-1e-4).intersects_ray(&ray, length),
                    "cast {cast} fast {fast}"
                );
            }
        }
    }

    #[test]
    fn the_box_around_points_is_the_smallest_holding_them(
        points in prop::collection::vec(prop::array::uniform3(-3.0f32..3.0), 1..20),
    ) {
        let points: Vec<Vec3> = points.into_iter().map(Vec3::from).collect();
        let b = Aabb::around(points.iter().copied());
        for p in &points {
            prop_assert!(b.contains_point(*p));
        }
        let empty = Aabb::around(std::iter::empty());
        prop_assert!(empty.min.cmpgt(empty.max).all(), "no points: an inverted box");
        // Every face touches a point.
        for axis in 0..3 {
            prop_assert!(points.iter().any(|p| p[axis] == b.min[axis]));
            prop_assert!(points.iter().any(|p| p[axis] == b.max[axis]));
        }
    }

    #[test]
    fn bounding_box_contains_the_capsule(
        capsule in capsule_strategy(),
        (p, q) in segment_strategy(),
    ) {
        if capsule.intersects_segment(p, q) {
            prop_assert!(capsule.bounding_box().grown(1e-4).intersects_segment(p, q));
        }
    }

    #[test]
    fn bounding_sphere_contains_the_capsule(
        capsule in capsule_strategy(),
        ray in ray_strategy(),
    ) {
        if capsule.intersects_ray(&ray, 10.0) {
            prop_assert!(capsule.bounding_sphere().intersects_ray(&ray, 10.0 + 1e-3));
        }
    }
}

#[test]
fn capsule_hits_from_the_side_along_the_axis_and_from_inside() {
    let capsule = Capsule { a: Vec3::new(0.0, 0.0, 0.0), b: Vec3::new(0.0, 0.0, 1.0), radius: 0.2 };
    let side = Ray::new(Vec3::new(-2.0, 0.0, 0.5), Vec3::X).unwrap();
    assert!((capsule.cast_ray(&side, 10.0, true).unwrap() - 1.8).abs() < 1e-5);
    assert!(capsule.cast_ray(&side, 1.7, true).is_none(), "beyond max_toi");
    let along_axis = Ray::new(Vec3::new(0.0, 0.0, 3.0), Vec3::NEG_Z).unwrap();
    assert!((capsule.cast_ray(&along_axis, 10.0, true).unwrap() - 1.8).abs() < 1e-5);
    let inside = Ray::new(Vec3::new(0.0, 0.0, 0.5), Vec3::X).unwrap();
    assert_eq!(capsule.cast_ray(&inside, 10.0, true), Some(0.0));
    assert!((capsule.cast_ray(&inside, 10.0, false).unwrap() - 0.2).abs() < 1e-5);
    let away = Ray::new(Vec3::new(1.0, 0.0, 0.5), Vec3::X).unwrap();
    assert!(capsule.cast_ray(&away, 10.0, true).is_none(), "shape behind the ray");
    let (segment, length) =
        Ray::between(Vec3::new(-1.0, 0.0, 1.3), Vec3::new(1.0, 0.0, 1.3)).unwrap();
    assert!(!capsule.intersects_ray(&segment, length), "passes over the top cap");
}

#[test]
fn segments_through_beside_and_along_a_box() {
    let aabb = Aabb { min: Vec3::ZERO, max: Vec3::ONE };
    let through = (Vec3::new(-1.0, 0.5, 0.5), Vec3::new(2.0, 0.5, 0.5));
    assert!(aabb.intersects_segment(through.0, through.1));
    assert!(
        !aabb.intersects_segment(Vec3::new(-2.0, 0.5, 0.5), Vec3::new(-0.1, 0.5, 0.5)),
        "stops short"
    );
    assert!(
        !aabb.intersects_segment(Vec3::new(-1.0, -0.5, 0.5), Vec3::new(0.5, -1.5, 0.5)),
        "passes by a corner (only a cross axis separates)"
    );
    assert!(aabb.intersects_segment(Vec3::splat(0.2), Vec3::splat(0.3)), "inside");
    assert!(
        aabb.intersects_segment(Vec3::new(1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 2.0)),
        "along an edge"
    );
    let both = aabb.union(&Aabb { min: Vec3::splat(2.0), max: Vec3::splat(3.0) });
    assert_eq!((both.min, both.max), (Vec3::ZERO, Vec3::splat(3.0)));
}

#[test]
fn degenerate_capsule_is_a_sphere() {
    let point = Vec3::new(1.0, 1.0, 1.0);
    let capsule = Capsule { a: point, b: point, radius: 0.5 };
    let ray = Ray::new(Vec3::new(1.0, 1.0, -2.0), Vec3::Z).unwrap();
    assert!((capsule.cast_ray(&ray, 10.0, true).unwrap() - 2.5).abs() < 1e-5);
}
