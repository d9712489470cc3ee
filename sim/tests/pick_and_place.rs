//! The scripted pick-and-place through the controllers, judged on ground truth, and the Table 1 facts
//! along it.

use prodc_sim::script::{Phase, PhaseRecord, pick_and_place};
use prodc_sim::{Scene, SceneConfig, judge};

fn table(log: &[PhaseRecord]) -> String {
    log.iter().map(|r| format!("{:<9} {}\n", format!("{:?}", r.phase), r.facts.summary())).collect()
}

#[test]
fn seed_zero_succeeds_and_its_facts_follow_table_1() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    let log = pick_and_place(&mut scene).expect("scripted run");
    let verdict = judge(&scene);
    assert!(verdict.success, "{verdict:#?}");
    assert!(verdict.max_lift >= 0.06, "lifted {}", verdict.max_lift);
    let phases: Vec<Phase> = log.iter().map(|r| r.phase).collect();
    assert_eq!(
        phases,
        [
            Phase::Home,
            Phase::Reaching,
            Phase::Grasp,
            Phase::PickUp,
            Phase::Move,
            Phase::PutDown,
            Phase::Release,
            Phase::MoveUp
        ]
    );
    // Table 1 (design.md §2), plus `supported`, which tells Put down (supported) from Move (not).
    insta::assert_snapshot!("table_1_facts", table(&log));
}

#[test]
fn twenty_randomized_seeds_all_succeed() {
    let reference = pick_and_place(&mut Scene::new(SceneConfig::default()).unwrap()).unwrap();
    let expected: Vec<_> = reference.iter().map(|r| r.facts).collect();
    let mut failures = Vec::new();
    for seed in 1..=20 {
        let mut scene = Scene::new(SceneConfig::randomized(seed)).unwrap();
        match pick_and_place(&mut scene) {
            Ok(log) => {
                let verdict = judge(&scene);
                if !verdict.success {
                    failures.push(format!("seed {seed}: {:?}", verdict.failures));
                }
                // The phase-end facts are the same for every block.
                let facts: Vec<_> = log.iter().map(|r| r.facts).collect();
                if facts != expected {
                    failures.push(format!("seed {seed}: facts\n{}", table(&log)));
                }
            }
            Err(e) => failures.push(format!("seed {seed}: {e}")),
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_run_with_sensor_noise_still_succeeds() {
    let mut scene = Scene::new(SceneConfig { seed: 5, noise: 1.0, ..SceneConfig::default() }).unwrap();
    pick_and_place(&mut scene).expect("scripted run");
    let verdict = judge(&scene);
    assert!(verdict.success, "{verdict:#?}");
}

#[test]
fn judge_fails_a_run_that_never_moved_the_block() {
    let mut scene = Scene::new(SceneConfig::default()).unwrap();
    scene.run_for(1.0);
    let verdict = judge(&scene);
    assert!(!verdict.success);
    assert_eq!(verdict.failures.len(), 2, "{:?}", verdict.failures); // not lifted, not at the destination
}
