//! `prodc run FILE` for a program with tasks: the whole system — Supervisor, task hierarchy,
//! production system — against the simulated robot, with a progress bar and a report.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressStyle};
use prodc_ir::Program;
use prodc_sim::mission::{Disturbance, MissionOptions, MissionReport, plot, run_mission};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DisturbName {
    /// Knock the block out of the gripper once while it is carried.
    Drop,
}

pub struct MissionRun<'a> {
    pub seeds: std::ops::Range<u64>,
    pub disturb: Option<DisturbName>,
    pub block_velocity: Option<[f64; 3]>,
    pub time_limit_s: f64,
    pub trace: Option<&'a Path>,
    pub plot_dir: Option<&'a Path>,
}

/// Parses `A..B` (B excluded) or a single seed `N`.
pub fn parse_seeds(text: &str) -> Result<std::ops::Range<u64>, String> {
    let bad = || format!("`{text}` is not a seed range: write `N` or `A..B`, like `0..50`");
    match text.split_once("..") {
        Some((a, b)) => {
            let (a, b): (u64, u64) =
                (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
            if a < b { Ok(a..b) } else { Err(format!("the seed range `{text}` is empty")) }
        }
        None => text.trim().parse::<u64>().map(|n| n..n + 1).map_err(|_| bad()),
    }
}

/// Parses `X,Y,Z` in m/s.
pub fn parse_velocity(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<f64> =
        text.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| {
            format!("`{text}` is not a velocity: write three numbers in m/s, like `0,0.03,0`")
        })?;
    <[f64; 3]>::try_from(parts).map_err(|_| format!("`{text}` is not a velocity: it needs three numbers"))
}

/// Runs every seed; returns the text to print and whether every run succeeded.
/// Runs the mission; `task_networks` are a compiled program's task sessions' images (empty for
/// a source: the sessions are built from the rules).
pub fn run(
    program: Program,
    task_networks: Vec<Option<prodc_engine::NetworkImage>>,
    job: &MissionRun<'_>,
) -> Result<(String, bool), String> {
    let task_networks = Arc::new(task_networks);
    let program = Arc::new(program);
    let batch = job.seeds.end - job.seeds.start > 1;
    let bar = ProgressBar::new(if batch { job.seeds.end - job.seeds.start } else { job.time_limit_s as u64 });
    bar.set_style(
        ProgressStyle::with_template(if batch {
            "{spinner} seeds {pos}/{len} [{bar:30}] {msg}"
        } else {
            "{spinner} simulated {pos}/{len} s [{bar:30}] {msg}"
        })
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut out = String::new();
    let mut successes = 0;
    for seed in job.seeds.clone() {
        let opts = MissionOptions {
            seed,
            disturb: job.disturb.map(|DisturbName::Drop| Disturbance::Drop),
            block_velocity: job.block_velocity,
            time_limit_s: job.time_limit_s,
            task_networks: task_networks.clone(),
        };
        let report = run_mission(program.clone(), &opts, &mut |t| {
            if !batch {
                bar.set_position(t as u64);
            }
        })
        .map_err(|e| format!("seed {seed}: {e}"))?;
        successes += report.success as usize;
        if batch {
            bar.inc(1);
            bar.set_message(format!("{successes} succeeded"));
            out.push_str(&format!(
                "seed {seed:>4}: success: {}  lift {:.1} mm  distance {:.1} mm  time {}\n",
                if report.success { "yes" } else { "no " },
                report.max_lift_m * 1e3,
                report.final_distance_m * 1e3,
                report.time_to_success_s.map_or("-".to_string(), |t| format!("{t:.2} s")),
            ));
        } else {
            out.push_str(&report.render());
        }
        write_outputs(&report, seed, batch, job)?;
    }
    bar.finish_and_clear();
    let runs = job.seeds.end - job.seeds.start;
    if batch {
        out.push_str(&format!(
            "success rate: {successes}/{runs} ({:.0}%)\n",
            100.0 * successes as f64 / runs as f64
        ));
    }
    Ok((out, successes as u64 == runs))
}

/// The trace and plots of one run; in a batch, one file or folder per seed.
fn write_outputs(report: &MissionReport, seed: u64, batch: bool, job: &MissionRun<'_>) -> Result<(), String> {
    let per_seed = |p: &Path| -> PathBuf {
        if !batch {
            return p.to_path_buf();
        }
        let stem = p.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
        let name = match p.extension() {
            Some(ext) => format!("{stem}-seed{seed}.{}", ext.to_string_lossy()),
            None => format!("{stem}-seed{seed}"),
        };
        p.with_file_name(name)
    };
    if let Some(path) = job.trace {
        let path = per_seed(path);
        std::fs::write(&path, &report.trace_jsonl)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    if let Some(dir) = job.plot_dir {
        let dir = per_seed(dir);
        std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        plot(report, &dir).map_err(|e| e.to_string())?;
    }
    Ok(())
}
