//! Runs the scripted pick-and-place on many randomized seeds and counts the judge's successes:
//! `cargo run --release -p prodc-sim --example sweep -- FIRST LAST`.

use prodc_sim::script::pick_and_place;
use prodc_sim::{Scene, SceneConfig, judge};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let first: u64 = args.next().map_or(Ok(0), |a| a.parse())?;
    let last: u64 = args.next().map_or(Ok(first + 99), |a| a.parse())?;
    let mut successes = 0;
    for seed in first..=last {
        let mut scene = Scene::new(SceneConfig::randomized(seed))?;
        match pick_and_place(&mut scene) {
            Ok(_) => {
                let verdict = judge(&scene);
                if verdict.success {
                    successes += 1;
                } else {
                    println!("seed {seed}: {:?}", verdict.failures);
                }
            }
            Err(e) => println!("seed {seed}: {e}"),
        }
    }
    println!("{successes}/{} seeds succeeded", last - first + 1);
    Ok(())
}
