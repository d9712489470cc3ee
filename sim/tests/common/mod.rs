//! Helpers shared by the sim's integration tests.
#![allow(dead_code)]

use prodc_sim::script::{Phase, wait_for};
use prodc_sim::{Command, Outcome, Scene, SceneConfig, Vec3};

/// Runs one command to completion and returns its outcome.
pub fn run(scene: &mut Scene, command: Command) -> Outcome {
    let id = scene.command(command).expect("valid command");
    wait_for(scene, id, Phase::Home).expect("command completes")
}

/// Moves the grasp point to `target`, asserting that it gets there.
pub fn move_to(scene: &mut Scene, target: Vec3) {
    let outcome = run(scene, Command::ArmMoveTo { target });
    assert!(matches!(outcome, Outcome::Reached { .. }), "move to {target:?}: {outcome:?}");
}

/// A scene with the eye locked on the block, the block gripped on the table (grasp point at its centre).
pub fn gripped_scene(config: SceneConfig) -> Scene {
    let mut scene = Scene::new(config).expect("valid config");
    assert!(matches!(run(&mut scene, Command::EyeTrack), Outcome::Locked { .. }));
    let block = scene.block_params().start;
    move_to(&mut scene, [block[0], block[1], block[2] + 0.08]);
    move_to(&mut scene, block);
    let outcome = run(&mut scene, Command::FingerClose);
    assert!(matches!(outcome, Outcome::Gripped { .. }), "close: {outcome:?}");
    scene
}

/// Mean of `f` over `seconds` of stepping.
pub fn mean_over(scene: &mut Scene, seconds: f64, f: impl Fn(&Scene) -> f64) -> f64 {
    let steps = (seconds * 240.0) as usize;
    let mut sum = 0.0;
    for _ in 0..steps {
        scene.step();
        sum += f(scene);
    }
    sum / steps as f64
}

/// Steps until the already issued command `id` completes.
pub fn run_id(scene: &mut Scene, id: prodc_sim::CommandId) -> Outcome {
    wait_for(scene, id, Phase::Home).expect("command completes")
}
