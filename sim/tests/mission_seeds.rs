//! Robustness: the grasp program places the block for 20 randomized scenes (block ±5 cm, mass
//! 0.05–0.2 kg, friction 0.6–1.2), each within 20 s simulated.

use std::sync::Arc;

use prodc_ir::FileId;
use prodc_sim::{MissionOptions, run_mission};

#[test]
fn twenty_seeds_succeed() {
    let path = format!("{}/../rules/grasp.rules", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(path).expect("rules file readable");
    let program = Arc::new(prodc_compiler::compile(FileId(0), &source).expect("grasp.rules compiles"));
    let mut failed = Vec::new();
    for seed in 0..20 {
        let opts = MissionOptions { seed, ..MissionOptions::default() };
        let report = run_mission(Arc::clone(&program), &opts, &mut |_| {}).expect("mission runs");
        if !report.success {
            failed.push(format!("seed {seed}:\n{}", report.render()));
        }
    }
    assert!(failed.is_empty(), "{} seed(s) failed:\n{}", failed.len(), failed.join("\n"));
}
