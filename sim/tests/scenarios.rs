//! The moving-block and disturbance scenarios, determinism, and bad input.

mod common;

use common::{gripped_scene, move_to, run};
use prodc_sim::script::{pick_and_place, track_and_grasp_moving};
use prodc_sim::{Command, HandObject, ObjectMotion, Outcome, Reaction, Scene, SceneConfig, SimError, judge};

#[test]
fn a_sliding_block_slides_steadily_until_grasped() {
    let v = [0.0, 0.03, 0.0];
    let mut scene = Scene::new(SceneConfig { block_velocity: Some(v), ..SceneConfig::default() }).unwrap();
    scene.run_for(0.5);
    let before = scene.block_state().position;
    scene.run_for(1.0);
    let after = scene.block_state();
    assert!((after.position[1] - before[1] - 0.03).abs() < 1e-3, "moved {}", after.position[1] - before[1]);
    assert!((after.position[2] - before[2]).abs() < 1e-3);
    assert_eq!(scene.facts().object, ObjectMotion::Move);
}

#[test]
fn a_tracking_grasp_catches_a_moving_block() {
    let still = pick_and_place(&mut Scene::new(SceneConfig::default()).unwrap()).unwrap();
    for v in [[0.0, 0.03, 0.0], [0.02, 0.02, 0.0], [-0.03, 0.0, 0.0]] {
        let mut scene =
            Scene::new(SceneConfig { block_velocity: Some(v), ..SceneConfig::default() }).unwrap();
        let log = track_and_grasp_moving(&mut scene).unwrap_or_else(|e| panic!("velocity {v:?}: {e}"));
        assert!(!scene.conveyor_running());
        let verdict = judge(&scene);
        assert!(verdict.success, "velocity {v:?}: {verdict:#?}");
        assert_eq!(log.len(), 8);
        // From Grasp on, the facts follow Table 1 exactly as for a still block (the belt has stopped).
        let moving: Vec<_> = log[2..].iter().map(|r| (r.phase, r.facts)).collect();
        let expected: Vec<_> = still[2..].iter().map(|r| (r.phase, r.facts)).collect();
        assert_eq!(moving, expected, "velocity {v:?}");
    }
}

#[test]
fn disturb_drop_during_the_move_frees_the_fingers_and_separates_the_block() {
    let mut scene = gripped_scene(SceneConfig::default());
    let hand = scene.readings().hand_position;
    move_to(&mut scene, [hand[0], hand[1], hand[2] + 0.07]);
    assert_eq!(scene.facts().finger, Reaction::Reaction);
    assert_eq!(scene.facts().hand_object, HandObject::Overlap);
    scene.command(Command::ArmMoveTo { target: [0.2, 0.0, 0.09] }).unwrap();
    scene.run_for(0.3);
    scene.disturb_drop();
    scene.run_for(1.0);
    let facts = scene.facts();
    assert_eq!(facts.finger, Reaction::Free, "{facts:?}");
    assert_eq!(facts.wrist, Reaction::Free, "{facts:?}");
    assert_eq!(facts.hand_object, HandObject::Separate, "{facts:?}");
    assert!(scene.block_state().position[2] < 0.025, "the block fell to the table");
    // The close command is still in force: the fingers shut on nothing once the slip is over.
    assert!(scene.readings().finger_gap < 0.012);
}

#[test]
fn two_runs_of_one_seed_are_bitwise_identical() {
    let trajectory = |seed| {
        let mut scene =
            Scene::new(SceneConfig { seed, randomize: true, noise: 0.5, block_velocity: None }).unwrap();
        let mut trace = Vec::new();
        scene.command(Command::EyeTrack).unwrap();
        scene.command(Command::ArmMoveTo { target: [0.0, 0.0, 0.1] }).unwrap();
        for _ in 0..600 {
            scene.step();
            let b = scene.block_state().position;
            let r = scene.readings();
            trace.extend(b.iter().chain(&r.hand_position).chain(&[r.wrist_load]).map(|x| x.to_bits()));
        }
        let log = pick_and_place(&mut scene).expect("scripted run");
        trace.extend(log.iter().map(|r| r.time.to_bits()));
        trace.extend(scene.block_state().position.map(f64::to_bits));
        trace
    };
    assert_eq!(trajectory(11), trajectory(11));
    assert_ne!(trajectory(11), trajectory(12));
}

#[test]
fn bad_config_and_bad_commands_are_errors_not_panics() {
    for config in [
        SceneConfig { noise: -1.0, ..SceneConfig::default() },
        SceneConfig { noise: f64::NAN, ..SceneConfig::default() },
        SceneConfig { block_velocity: Some([f64::INFINITY, 0.0, 0.0]), ..SceneConfig::default() },
        SceneConfig { block_velocity: Some([1.0, 0.0, 0.0]), ..SceneConfig::default() },
    ] {
        assert!(matches!(Scene::new(config), Err(SimError::InvalidConfig(_))));
    }
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    assert!(matches!(
        scene.command(Command::ArmMoveTo { target: [f64::NAN, 0.0, 0.1] }),
        Err(SimError::InvalidCommand(_))
    ));
    let mount = prodc_sim::config::EYE_MOUNT;
    assert!(matches!(scene.command(Command::EyeLookAt { point: mount }), Err(SimError::InvalidCommand(_))));
    assert_eq!(run(&mut scene, Command::ArmMoveTo { target: [2.0, 0.0, 0.1] }), Outcome::Unreachable);
    assert_eq!(run(&mut scene, Command::ArmMoveTo { target: [0.0, 0.0, -0.1] }), Outcome::Unreachable);
}

#[test]
fn a_new_command_preempts_the_running_one() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    let first = scene.command(Command::ArmMoveTo { target: [0.3, 0.0, 0.1] }).unwrap();
    scene.run_for(0.1);
    let second = scene.command(Command::ArmMoveTo { target: [0.0, 0.0, 0.1] }).unwrap();
    let done = scene.step();
    assert!(done.iter().any(|c| c.id == first && c.outcome == Outcome::Preempted), "{done:?}");
    assert!(matches!(common::run_id(&mut scene, second), Outcome::Reached { .. }));
}
