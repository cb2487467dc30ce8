use super::*;

fn min_gap(crowd: &Crowd) -> f32 {
    let people = crowd.people();
    let mut gap = f32::INFINITY;
    for (i, a) in people.iter().enumerate() {
        for b in &people[i + 1..] {
            gap = gap.min(a.position.distance(b.position));
        }
    }
    gap
}

/// A crowd of `people` who all walk to goals (no clip actors), spawned from `seed`.
fn walkers(scene: &Scene, people: usize, seed: u64) -> Crowd {
    let config = CrowdConfig { clip_share: 0.0, ..CrowdConfig::default() };
    Crowd::new(scene, people, &config, seed).unwrap()
}

#[test]
fn spawn_respects_the_area_the_gap_and_the_obstacles() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let config = CrowdConfig::default();
        let crowd = Crowd::new(&scene, 7, &config, 11).unwrap();
        let region = scene.config.area.scaled(0.9);
        for person in crowd.people() {
            assert!(region.contains(person.position), "{name}: spawned outside");
            assert!(scene.obstacles().iter().all(|o| o.ground_distance(person.position) > 0.3));
            assert!((0.5..=1.5).contains(&person.preferred_speed));
            assert!((1.55..=1.95).contains(&person.shape.height));
        }
        assert!(min_gap(&crowd) >= 0.6, "{name}: gap {}", min_gap(&crowd));
    }
}

#[test]
fn two_people_head_on_keep_their_distance() {
    let scene = Scene::builtin("blank").unwrap();
    let mut crowd = walkers(&scene, 2, 0);
    let people = &mut crowd.people;
    people[0].position = Vec2::new(-3.0, 0.0);
    people[0].goal = Vec2::new(3.0, 0.0);
    people[1].position = Vec2::new(3.0, 0.01);
    people[1].goal = Vec2::new(-3.0, 0.01);
    for person in people.iter_mut() {
        person.preferred_speed = 1.2;
    }
    let mut closest = f32::INFINITY;
    for _ in 0..60 {
        crowd.step(&scene, 0.2);
        closest = closest.min(min_gap(&crowd));
    }
    assert!(closest >= 0.55, "closest approach {closest} m");
    // They passed each other.
    assert!(crowd.people()[0].position.x > 0.0 && crowd.people()[1].position.x < 0.0);
}

#[test]
fn a_crowd_walks_without_collisions_or_leaving_the_area() {
    let scene = Scene::builtin("school_gym").unwrap();
    let mut crowd = walkers(&scene, 7, 3);
    let start: Vec<Vec2> = crowd.people().iter().map(|p| p.position).collect();
    let mut closest = f32::INFINITY;
    for _ in 0..300 {
        crowd.step(&scene, 0.2);
        closest = closest.min(min_gap(&crowd));
        for person in crowd.people() {
            assert!(scene.config.area.contains(person.position));
            assert!(person.velocity.length() <= 1.5 + 1e-3);
            let inside = scene.obstacles().iter().any(|o| o.ground_distance(person.position) < 0.1);
            assert!(!inside, "walked into an obstacle at {}", person.position);
        }
    }
    assert!(closest >= 0.45, "people overlapped: {closest} m");
    let moved = crowd.people().iter().zip(&start).all(|(p, s)| p.position.distance(*s) > 0.5);
    assert!(moved, "everyone walks somewhere");
}

#[test]
fn the_same_seed_gives_the_same_crowd_bit_for_bit() {
    let scene = Scene::builtin("wilderness").unwrap();
    let run = |seed: u64| {
        let mut crowd = Crowd::new(&scene, 6, &CrowdConfig::default(), seed).unwrap();
        for _ in 0..100 {
            crowd.step(&scene, 0.2);
        }
        crowd
            .people()
            .iter()
            .flat_map(|p| p.pose.joints.iter().flat_map(|j| j.to_array()).map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn bad_configs_are_refused() {
    let scene = Scene::builtin("blank").unwrap();
    // The message names the bound that is wrong.
    for (config, wrong) in [
        (CrowdConfig { speed_min: 2.0, speed_max: 1.0, ..CrowdConfig::default() }, "speed_max"),
        (CrowdConfig { speed_min: 0.0, ..CrowdConfig::default() }, "speed_min"),
        (CrowdConfig { height_max: 3.0, ..CrowdConfig::default() }, "height_max"),
    ] {
        match Crowd::new(&scene, 3, &config, 0) {
            Err(SimError::InvalidField { field, .. }) => assert_eq!(field, wrong),
            other => panic!("{wrong}: {other:?}"),
        }
    }
    assert!(Crowd::new(&scene, 0, &CrowdConfig::default(), 0).is_err());
    let tight = CrowdConfig { spawn_min_gap_m: 5.0, ..CrowdConfig::default() };
    assert!(Crowd::new(&scene, 7, &tight, 0).is_err(), "no room");
    assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
}

#[test]
fn performers_act_in_place_and_the_target_walks() {
    let scene = Scene::builtin("blank").unwrap();
    let config = CrowdConfig { clip_share: 1.0, ..CrowdConfig::default() };
    let mut crowd = Crowd::new(&scene, 5, &config, 2).unwrap();
    assert_eq!(crowd.target().activity, Activity::Walking);
    assert!(crowd.people()[1..].iter().all(|p| matches!(p.activity, Activity::Performing { .. })));
    let start: Vec<_> = crowd.people().iter().map(|p| (p.position, p.pose)).collect();
    for _ in 0..10 {
        crowd.step(&scene, 0.2);
    }
    for (person, (position, pose)) in crowd.people()[1..].iter().zip(&start[1..]) {
        assert_eq!(person.position, *position, "performers stay put");
        assert_ne!(person.pose.joints, pose.joints, "and move their bodies");
    }
    assert!(crowd.target().position != start[0].0, "the target walks");
    assert!(CrowdConfig { clip_share: 1.5, ..CrowdConfig::default() }.validate().is_err());
}
