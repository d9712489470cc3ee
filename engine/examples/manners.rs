//! Miss Manners N (16, 32, 64 or 128 guests) to `halt`, timed: the engine alone, for the CPU
//! and callgrind comparisons with CLIPS in docs/benchmarks.md. Prints the firings and the run's time (the facts are
//! asserted before the clock starts, as CLIPS's `(load-facts)` is outside its `(run)` too;
//! the script times both whole processes as well).

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

use prodc_engine::NullHost;

fn main() {
    let n: usize = support::size_arg("manners", 128);
    let (_, mut session) = support::manners::session(n);
    let start = Instant::now();
    let outcome = session.run(None, &mut NullHost).expect("runs");
    let secs = start.elapsed().as_secs_f64();
    println!("manners {n}: {} rules fired, run {secs:.3} s", outcome.fired);
}
