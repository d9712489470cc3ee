//! Criterion bench: the whole seed-0 mission (rules/grasp.rules on the runtime, bound to the
//! scene, 7.8 s simulated to success) per iteration, compiled once outside the loop.

use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use prodc_ir::FileId;
use prodc_sim::{MissionOptions, run_mission};

fn mission_seed0(c: &mut Criterion) {
    let path = format!("{}/../rules/grasp.rules", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(path).expect("rules/grasp.rules readable");
    let program = Arc::new(prodc_compiler::compile(FileId(0), &source).expect("grasp.rules compiles"));
    let mut group = c.benchmark_group("mission");
    group.sample_size(10);
    group.bench_function("grasp_seed0", |b| {
        b.iter(|| {
            let report = run_mission(Arc::clone(&program), &MissionOptions::default(), &mut |_| {})
                .expect("mission runs");
            assert!(report.success, "{}", report.render());
            report.sim_time_s
        })
    });
    group.finish();
}

criterion_group!(benches, mission_seed0);
criterion_main!(benches);
