//! Miss Manners with the depth strategy fires exactly the rules CLIPS 6.30 fires.

mod support;

use prodc_engine::{Recorder, StopReason};

/// Runs Manners `n` to `halt`: the number of firings, and the lines printed.
fn run(n: usize) -> (u64, Vec<String>) {
    let (_, mut session) = support::manners::session(n);
    let mut host = Recorder::default();
    let outcome = session.run(None, &mut host).expect("runs");
    assert_eq!(outcome.reason, StopReason::Halt, "all_done halts");
    let printed = host
        .0
        .into_iter()
        .filter_map(|e| match e {
            prodc_ir::eval::Effect::Print(line) if !line.starts_with("Yes") => Some(line),
            _ => None,
        })
        .collect();
    (outcome.fired, printed)
}

/// The firing count is CLIPS 6.30's (design.md §6) and the seating printed is CLIPS's, line for
/// line: the same guests are chosen in the same order, so the depth strategy breaks every tie
/// the way CLIPS does on this program. `tests/data/mannersN_clips.txt` is CLIPS 6.30's output
/// for `manners.clp` with these printouts.
fn fires_and_seats_as_clips(n: usize, fired: u64) {
    let path = format!("{}/tests/data/manners{n}_clips.txt", env!("CARGO_MANIFEST_DIR"));
    let clips = std::fs::read_to_string(path).expect("CLIPS output");
    let clips: Vec<&str> = clips.lines().collect();
    let (count, printed) = run(n);
    assert_eq!(count, fired, "manners {n} firings");
    assert_eq!(printed, clips, "manners {n} seating");
}

#[test]
fn manners_16_32_fire_and_seat_as_clips() {
    fires_and_seats_as_clips(16, 183);
    fires_and_seats_as_clips(32, 623);
}

/// Slow in a debug build: run with `cargo test --release` (the benchmark checks the counts too).
#[test]
#[cfg_attr(debug_assertions, ignore = "release only")]
fn manners_64_128_fire_and_seat_as_clips() {
    fires_and_seats_as_clips(64, 2_271);
    fires_and_seats_as_clips(128, 8_639);
}
