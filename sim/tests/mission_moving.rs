//! The reuse claim (the paper's conclusion): grasping a moving block is made from the grasp
//! program by replacing one task. rules/grasp_moving.rules differs from rules/grasp.rules only
//! inside `task MOVE { ... }`, and both programs place their block.

use std::sync::Arc;

use prodc_ir::FileId;
use prodc_sim::{MissionOptions, run_mission};

fn source(file: &str) -> String {
    std::fs::read_to_string(format!("{}/../rules/{file}", env!("CARGO_MANIFEST_DIR"))).expect("readable")
}

/// The text of `src` with the `task NAME { ... }` block cut out, and the block itself. Braces
/// inside the block are balanced (strings and comments in these files hold none).
fn split_task(src: &str, name: &str) -> (String, String) {
    let header = format!("task {name} {{");
    let start = src.find(&header).unwrap_or_else(|| panic!("no `{header}`"));
    let mut depth = 0usize;
    for (i, c) in src[start..].char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    let end = start + i + 1;
                    return (format!("{}{}", &src[..start], &src[end..]), src[start..end].to_string());
                }
            }
            _ => {}
        }
    }
    panic!("unbalanced `{header}`");
}

#[test]
fn moving_program_differs_from_grasp_only_in_move() {
    let (still_rest, still_move) = split_task(&source("grasp.rules"), "MOVE");
    let (moving_rest, moving_move) = split_task(&source("grasp_moving.rules"), "MOVE");
    assert_eq!(still_rest, moving_rest, "the two programs differ outside `task MOVE`");
    assert_ne!(still_move, moving_move, "the moving program must replace MOVE");
    // And the replacement really is the one task: every other task has the same states.
    let still = prodc_compiler::compile(FileId(0), &source("grasp.rules")).expect("compiles");
    let moving = prodc_compiler::compile(FileId(0), &source("grasp_moving.rules")).expect("compiles");
    assert_eq!(still.tasks.len(), moving.tasks.len());
    for (a, b) in still.tasks.iter().zip(&moving.tasks) {
        let states = |t: &prodc_ir::Task| t.states.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
        if a.name != "MOVE" {
            assert_eq!(states(a), states(b), "task {} changed", a.name);
        }
    }
}

/// The belt speed the moving-block runs use (m/s): a steady 2 cm/s along +Y.
const BELT: [f64; 3] = [0.0, 0.02, 0.0];

#[test]
fn moving_block_is_grasped_by_the_tracking_program() {
    let program =
        Arc::new(prodc_compiler::compile(FileId(0), &source("grasp_moving.rules")).expect("compiles"));
    for seed in [0, 1, 2, 3] {
        let opts = MissionOptions { seed, block_velocity: Some(BELT), ..MissionOptions::default() };
        let report = run_mission(Arc::clone(&program), &opts, &mut |_| {}).expect("mission runs");
        assert!(report.success, "seed {seed}:\n{}\n{}", report.render(), report.sequence());
        let start = &report.samples[0].block;
        let lifted_at = report.samples.iter().find(|s| s.block[2] > 0.03).expect("the block was lifted");
        assert!(
            lifted_at.block[1] - start[1] > 0.03,
            "seed {seed}: the block had not slid before the grasp: {lifted_at:?}"
        );
    }
}

#[test]
fn still_program_misses_the_moving_block() {
    // The replaced task is what catches it: the still program's MOVE reaches for where the block
    // was seen, and the block has slid on by the time the hand is down.
    let program = Arc::new(prodc_compiler::compile(FileId(0), &source("grasp.rules")).expect("compiles"));
    let opts = MissionOptions { block_velocity: Some(BELT), time_limit_s: 12.0, ..MissionOptions::default() };
    let report = run_mission(program, &opts, &mut |_| {}).expect("mission runs");
    assert!(!report.success, "{}", report.render());
}

#[test]
fn still_program_also_succeeds_with_the_still_block() {
    // The tracking MOVE is not a regression for the still block either: it is the same plan.
    let program =
        Arc::new(prodc_compiler::compile(FileId(0), &source("grasp_moving.rules")).expect("compiles"));
    let report = run_mission(program, &MissionOptions::default(), &mut |_| {}).expect("mission runs");
    assert!(report.success, "{}\n{}", report.render(), report.sequence());
}
