//! Sensor tests: the wrist reads the carried weight, the fingers read contact, the eye sees only what
//! it looks at.

mod common;

use common::{gripped_scene, mean_over, move_to, run};
use prodc_sim::config::{EYE_MOUNT, GRAVITY};
use prodc_sim::{Command, Outcome, Reaction, Scene, SceneConfig};

#[test]
fn wrist_reads_the_weight_of_a_lifted_block() {
    for (seed, randomize) in [(0, false), (3, true), (7, true)] {
        let mut scene = gripped_scene(SceneConfig { seed, randomize, ..SceneConfig::default() });
        let hand = scene.readings().hand_position;
        move_to(&mut scene, [hand[0], hand[1], hand[2] + 0.07]);
        scene.run_for(0.3);
        let load = mean_over(&mut scene, 0.5, |s| s.readings().wrist_load);
        let weight = scene.block_params().mass * GRAVITY;
        println!(
            "seed {seed}: wrist {load:.4} N, m·g {weight:.4} N, error {:+.2} %",
            100.0 * (load / weight - 1.0)
        );
        assert!(
            (load - weight).abs() <= 0.01 * weight,
            "seed {seed}: wrist {load:.4} N vs m·g {weight:.4} N"
        );
        assert_eq!(scene.facts().wrist, Reaction::Reaction);
    }
}

#[test]
fn wrist_is_free_with_an_empty_hand_even_while_moving() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    let id = scene.command(Command::ArmMoveTo { target: [0.3, 0.2, 0.3] }).unwrap();
    let mut worst: f64 = 0.0;
    loop {
        let done = scene.step();
        worst = worst.max(scene.readings().wrist_load.abs());
        assert_eq!(scene.facts().wrist, Reaction::Free, "at t = {}", scene.time());
        if done.iter().any(|c| c.id == id) {
            break;
        }
    }
    assert!(worst < 0.15, "empty wrist read up to {worst} N");
}

#[test]
fn finger_forces_appear_on_contact_and_vanish_when_open() {
    let mut scene = gripped_scene(SceneConfig::default());
    let forces = scene.readings().finger_forces;
    assert!(forces.iter().all(|f| *f > 5.0 && *f < 20.0), "gripping forces {forces:?}");
    assert_eq!(scene.facts().finger, Reaction::Reaction);
    assert_eq!(run(&mut scene, Command::FingerOpen), Outcome::Opened);
    let forces = scene.readings().finger_forces;
    assert!(forces.iter().all(|f| *f < 0.01), "open forces {forces:?}");
    assert_eq!(scene.facts().finger, Reaction::Free);
}

#[test]
fn closing_on_nothing_reports_empty() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    assert_eq!(run(&mut scene, Command::FingerClose), Outcome::ClosedEmpty);
    assert_eq!(scene.facts().finger, Reaction::Free);
}

#[test]
fn eye_sees_the_block_only_when_looking_at_it() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    let block = scene.block_params().start;
    assert_eq!(run(&mut scene, Command::EyeLookAt { point: block }), Outcome::Gazing);
    let seen = scene.readings().object_position.expect("looking at the block");
    assert!((0..3).all(|i| (seen[i] - block[i]).abs() < 1e-3), "seen at {seen:?}");

    let sky = [EYE_MOUNT[0], EYE_MOUNT[1] + 0.3, EYE_MOUNT[2] + 1.0];
    assert_eq!(run(&mut scene, Command::EyeLookAt { point: sky }), Outcome::Gazing);
    assert_eq!(scene.readings().object_position, None);
    assert_eq!(run(&mut scene, Command::EyeObserve), Outcome::Observed { position: None });

    // 40° to the side of the block: outside the 30° half-angle.
    let side = [block[0] + 0.75, block[1] - 0.3, block[2]];
    assert_eq!(run(&mut scene, Command::EyeLookAt { point: side }), Outcome::Gazing);
    assert_eq!(scene.readings().object_position, None);

    // Tracking cannot lock on a block it does not see: it reports NotFound after its 2 s limit.
    let t0 = scene.time();
    assert!(matches!(run(&mut scene, Command::EyeTrack), Outcome::NotFound));
    assert!(scene.time() - t0 > 1.0);
    assert_eq!(run(&mut scene, Command::EyeLookAt { point: block }), Outcome::Gazing);
    assert!(matches!(run(&mut scene, Command::EyeObserve), Outcome::Observed { position: Some(_) }));
}

#[test]
fn the_hand_hides_the_block_when_in_the_line_of_sight() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    let block = scene.block_params().start;
    assert!(matches!(run(&mut scene, Command::EyeTrack), Outcome::Locked { .. }));
    // Put the palm on the line from the eye to the block, a third of the way.
    let on_line: Vec<f64> = (0..3).map(|i| block[i] + (EYE_MOUNT[i] - block[i]) / 3.0).collect();
    move_to(&mut scene, [on_line[0], on_line[1], on_line[2] - 0.045]);
    assert_eq!(scene.readings().object_position, None);
}
