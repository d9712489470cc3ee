//! Measures how much faster than real time the scripted pick-and-place runs:
//! `cargo run --release -p prodc-sim --example speed`. (The wall clock is read here only, never by
//! the library.)

use std::time::Instant;

use prodc_sim::script::pick_and_place;
use prodc_sim::{Scene, SceneConfig, judge};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs = 5;
    let mut simulated = 0.0;
    let start = Instant::now();
    for seed in 0..runs {
        let mut scene = Scene::new(SceneConfig::randomized(seed))?;
        pick_and_place(&mut scene)?;
        let verdict = judge(&scene);
        if !verdict.success {
            return Err(format!("seed {seed} failed: {:?}", verdict.failures).into());
        }
        simulated += scene.time();
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "{runs} scripted runs: {simulated:.1} s simulated in {wall:.3} s wall = {:.0}x real time",
        simulated / wall
    );
    Ok(())
}
