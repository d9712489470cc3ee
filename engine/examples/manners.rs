//! Miss Manners N (16, 32, 64 or 128 guests) to `halt`, timed: the engine's side of
//! `rules/bench/vs-clips-engine.sh`. Prints the firings and the run's time (the facts are
//! asserted before the clock starts, as CLIPS's `(load-facts)` is outside its `(run)` too;
//! the script times both whole processes as well).

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

use prodc_engine::NullHost;

fn main() {
    let n: usize = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 128,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("manners [N]: {e}");
            std::process::exit(2);
        }
    };
    let (_, mut session) = support::manners::session(n);
    let start = Instant::now();
    let outcome = session.run(None, &mut NullHost).expect("runs");
    let secs = start.elapsed().as_secs_f64();
    println!("manners {n}: {} rules fired, run {secs:.3} s", outcome.fired);
}
