//! Runs the `decision` benchmark's cycle N times (default 100,000) with no measuring harness
//! around it, for profiling: `valgrind --tool=callgrind target/release/examples/decision_loop 10000`.
//! Prints the firings so the work cannot be optimised away.

#[path = "../tests/support/mod.rs"]
mod support;

fn main() {
    let n: u64 = support::size_arg("decision_loop", 100_000);
    let mut dl = support::decision::DecisionLoop::new();
    let fired: u64 = (0..n).map(|_| dl.cycle().fired).sum();
    println!("{n} cycles, {fired} firings");
}
