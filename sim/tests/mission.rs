//! The end-to-end grasp mission: rules/grasp.rules on the runtime, bound to the rapier scene.

use std::sync::Arc;

use prodc_ir::{FileId, Program};
use prodc_sim::{Disturbance, MissionOptions, MissionReport, plot, run_mission};

fn program(file: &str) -> Arc<Program> {
    let path = format!("{}/../rules/{file}", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("rules file readable");
    match prodc_compiler::compile(FileId(0), &source) {
        Ok(p) => Arc::new(p),
        Err(diags) => panic!("{file} does not compile: {diags:#?}"),
    }
}

fn run(opts: &MissionOptions) -> MissionReport {
    let mut last_progress = 0.0;
    let report = run_mission(program("grasp.rules"), opts, &mut |t| last_progress = t).expect("mission runs");
    assert!(last_progress >= 1.0, "progress was reported");
    report
}

/// The firings in order, without times: the plan TOP's production system made.
fn fired(report: &MissionReport) -> Vec<&str> {
    report.firings.iter().map(|(_, r)| r.as_str()).collect()
}

#[test]
fn seed0_succeeds_in_the_paper_sequence() {
    let report = run(&MissionOptions::default());
    assert!(report.success, "{}", report.render());
    assert!(report.render().contains("success: yes"));
    assert!(report.max_lift_m >= 0.04 && report.final_distance_m <= 0.025, "{}", report.render());
    let t = report.time_to_success_s.expect("time to success");
    assert!(t <= 20.0 && (report.sim_time_s - t).abs() < 1e-9);
    // Home -> (look) -> Reaching -> Grasp -> Pick up -> Move -> Put down -> Release -> Move up.
    assert_eq!(
        fired(&report),
        ["home", "look", "reaching", "grasp", "pick_up", "move", "put_down", "release", "move_up"]
    );
    assert_eq!(report.rules_fired, 9);
    insta::assert_snapshot!("seed0_sequence", report.sequence());
}

#[test]
fn seed0_trace_is_deterministic() {
    let a = run(&MissionOptions::default());
    let b = run(&MissionOptions::default());
    assert!(!a.trace_jsonl.is_empty());
    assert!(a.trace_jsonl == b.trace_jsonl, "two runs of seed 0 gave different traces");
    assert_eq!(a.samples, b.samples);
}

#[test]
fn drop_disturbance_is_noticed_and_recovered() {
    let report = run(&MissionOptions { disturb: Some(Disturbance::Drop), ..MissionOptions::default() });
    assert!(report.disturbed_at_s.is_some(), "the drop was injected");
    assert!(report.success, "{}\n{}", report.render(), report.sequence());
    let fired = fired(&report);
    let dropped = fired.iter().position(|r| *r == "dropped").expect("TOP's `dropped` rule fired");
    // After the drop TOP plans again from Reaching and completes the sequence.
    let tail = &fired[dropped + 1..];
    let reach = tail.iter().position(|r| *r == "reaching").expect("re-planned from Reaching");
    assert_eq!(&tail[reach..], ["reaching", "grasp", "pick_up", "move", "put_down", "release", "move_up"]);
}

#[test]
fn report_renders_failure_in_words() {
    // Too short to finish: the report must say so rather than claim success.
    let report = run_mission(
        program("grasp.rules"),
        &MissionOptions { time_limit_s: 2.0, ..MissionOptions::default() },
        &mut |_| {},
    )
    .expect("mission runs");
    assert!(!report.success);
    let text = report.render();
    assert!(text.contains("success: no") && text.contains("time to success: -"), "{text}");
    assert!(
        run_mission(
            program("grasp.rules"),
            &MissionOptions { time_limit_s: f64::NAN, ..MissionOptions::default() },
            &mut |_| {}
        )
        .is_err()
    );
}

#[test]
fn plots_are_written() {
    let report = run(&MissionOptions::default());
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mission-seed0");
    let files = plot(&report, &dir).expect("plots");
    assert_eq!(files.len(), 2);
    for f in files {
        let svg = std::fs::read_to_string(&f).expect("svg written");
        assert!(svg.starts_with("<svg") && svg.len() > 2000, "{} looks empty", f.display());
    }
}
