//! The `decision` benchmark's loop fires the rules CLIPS 6.30 fires for the same loop
//! (`rules/bench/decision.clp`), cycle for cycle: the side-by-side timing compares equal work.

mod support;

use prodc_engine::{TraceEvent, Watch};
use support::decision::DecisionLoop;

/// CLIPS 6.30, `(watch rules) (cycles 22)` on `rules/bench/decision.clp`: the rule of each FIRE.
const CLIPS_22: [&str; 22] = [
    "grasp", "lift", "grasp", "lift", "grasp", "lift", "approach", "approach", "approach", "approach",
    "approach", "approach", "approach", "approach", "approach", "approach", "approach", "approach",
    "approach", "grasp", "lift", "grasp",
];

#[test]
fn decision_loop_fires_as_clips() {
    let mut dl = DecisionLoop::new();
    dl.session.set_watch(Watch { rules: true, ..Watch::default() });
    let mut fired = Vec::new();
    for _ in 0..CLIPS_22.len() {
        assert_eq!(dl.cycle().fired, 1, "every cycle fires one rule");
        fired.extend(dl.session.take_trace().into_iter().filter_map(|e| match e {
            TraceEvent::Fire { rule, .. } => Some(rule),
            _ => None,
        }));
    }
    assert_eq!(fired, CLIPS_22);
}
