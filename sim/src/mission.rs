//! The end-to-end mission: a compiled program (rules/grasp.rules or a variant) runs on the task
//! runtime with its control tasks bound to the rapier scene ([`crate::bind`]), until the judge
//! says the block was placed or the time limit passes.
//!
//! Start-up follows the paper's Sec. III: [`Runtime::new`] starts the Supervisor and writes the
//! TMDB, [`Runtime::start`] starts the nodes, executes TOP, and TOP starts its children. The run
//! is a pure function of the program and the options: the same inputs give a byte-identical
//! trace.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use prodc_ir::{Level, Program, TaskId};
use prodc_runtime::{Config, EngineProduction, NetworkImage, Runtime, RuntimeError, TraceKind};

mod plot;

use crate::bind::{Rig, SharedRig, SimHardware};
use crate::config::{SceneConfig, Vec3};
use crate::error::SimError;
use crate::judge::{judge, succeeded};
use crate::scene::Scene;

/// A disturbance injected during the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Disturbance {
    /// The grip slips once while the block is carried ([`Scene::disturb_drop`]), after the
    /// `Carry` event was sent and the hand travelled [`DROP_AFTER_TRAVEL_M`].
    Drop,
}

/// How far the hand travels horizontally after `Carry` before the drop disturbance (m).
pub const DROP_AFTER_TRAVEL_M: f64 = 0.04;
/// How often the report samples the hand and the block (µs of simulated time).
pub const SAMPLE_PERIOD_US: u64 = 20_000;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionOptions {
    /// 0 = the default scene; any other seed randomizes the block ([`SceneConfig::randomized`]).
    pub seed: u64,
    pub disturb: Option<Disturbance>,
    /// A conveyor under the block (m/s), see [`SceneConfig::block_velocity`].
    pub block_velocity: Option<[f64; 3]>,
    /// Simulated seconds before the run is given up.
    pub time_limit_s: f64,
    /// By task: the network image of each conscious task's session (a compiled program's), so
    /// that its rules are not compiled again; `None` (or no entry) builds the session from the
    /// rules.
    pub task_networks: Arc<Vec<Option<NetworkImage>>>,
}

impl Default for MissionOptions {
    fn default() -> MissionOptions {
        MissionOptions {
            seed: 0,
            disturb: None,
            block_velocity: None,
            time_limit_s: 20.0,
            task_networks: Arc::default(),
        }
    }
}

impl MissionOptions {
    /// The scene these options describe.
    pub fn scene_config(&self) -> SceneConfig {
        let base = if self.seed == 0 { SceneConfig::default() } else { SceneConfig::randomized(self.seed) };
        SceneConfig { block_velocity: self.block_velocity, ..base }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("bad mission options: {0}")]
    Options(String),
    #[error("scene: {0}")]
    Sim(#[from] SimError),
    #[error("runtime: {0}")]
    Runtime(#[from] RuntimeError),
    #[error("the program has no task `{0}`")]
    MissingTask(String),
    #[error("production system of TOP: {0}")]
    Production(String),
    /// A control task failed: its hardware binding refused the program (a vocabulary mismatch,
    /// say) or the scene rejected a command.
    #[error("task {task} failed at {t_s:.3} s: {reason}")]
    TaskFailed { task: String, reason: String, t_s: f64 },
    #[error("plot: {0}")]
    Plot(String),
}

/// The hand's grasp point and the block's centre at one instant (ground truth).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub hand: [f64; 3],
    pub block: [f64; 3],
}

/// The outcome of a mission.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionReport {
    pub success: bool,
    pub max_lift_m: f64,
    pub final_distance_m: f64,
    pub time_to_success_s: Option<f64>,
    pub sim_time_s: f64,
    pub rules_fired: u64,
    pub events_sent: u64,
    /// Why the judge said no, when it did.
    pub failures: Vec<String>,
    /// When the drop disturbance was injected (s).
    pub disturbed_at_s: Option<f64>,
    pub destination: [f64; 3],
    pub trace_jsonl: String,
    pub samples: Vec<Sample>,
    /// Every state change: (time s, task, new state).
    pub states: Vec<(f64, String, String)>,
    /// Every rule firing, in firing order: (time s, rule name).
    pub firings: Vec<(f64, String)>,
    /// What TOP did: the events it sent and the lines it printed, (time s, text).
    pub actions: Vec<(f64, String)>,
}

impl MissionReport {
    /// The text report.
    pub fn render(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "success: {}", if self.success { "yes" } else { "no" });
        let _ = writeln!(out, "max lift: {:.1} mm", self.max_lift_m * 1e3);
        let _ = writeln!(out, "final distance to destination: {:.1} mm", self.final_distance_m * 1e3);
        match self.time_to_success_s {
            Some(t) => {
                let _ = writeln!(out, "time to success: {t:.3} s (simulated)");
            }
            None => {
                let _ = writeln!(out, "time to success: - (not reached in {:.3} s)", self.sim_time_s);
            }
        }
        if let Some(t) = self.disturbed_at_s {
            let _ = writeln!(out, "drop disturbance at: {t:.3} s");
        }
        let _ = writeln!(out, "rules fired: {}", self.rules_fired);
        let _ = writeln!(out, "events sent: {}", self.events_sent);
        for failure in &self.failures {
            let _ = writeln!(out, "judge: {failure}");
        }
        out
    }

    /// The sequence of what TOP did and every task state, one line each, in time order: the
    /// readable form of a run that snapshot tests assert on.
    pub fn sequence(&self) -> String {
        let mut lines: Vec<(f64, u8, String)> = Vec::new();
        // At one instant a firing comes before the events it sends, and both before the states.
        lines.extend(self.firings.iter().map(|(t, f)| (*t, 0, format!("TOP     fired {f}"))));
        lines.extend(self.actions.iter().map(|(t, a)| (*t, 1, format!("TOP     {a}"))));
        lines.extend(self.states.iter().map(|(t, task, s)| (*t, 2, format!("{task:<7} -> {s}"))));
        // A stable sort keeps the trace order within one instant and kind.
        lines.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        lines.iter().map(|(t, _, s)| format!("{t:7.3} {s}\n")).collect()
    }
}

/// Runs `program` against the scene the options describe. `progress` is called with the
/// simulated time about once per simulated second.
/// The system on the simulated robot, started: the scene of `opts` behind the control tasks the
/// simulator implements (bindings `finger`, `arm`, `eye`), a Rete engine in every conscious
/// task, and the paper's start-up done (Supervisor, TMDB, nodes, TOP, children). What
/// [`run_mission`] runs, and what `prodc supervise` drives by hand.
pub fn start_system(
    program: Arc<Program>,
    opts: &MissionOptions,
) -> Result<(Runtime, SharedRig), MissionError> {
    let rig: SharedRig = Rig::shared(Scene::new(opts.scene_config())?);
    let mut rt = Runtime::new(Arc::clone(&program), Config::default())?;
    for (name, hardware) in SimHardware::all(&rig) {
        rt.bind_hardware(name, Box::new(hardware));
    }
    for (i, task) in program.tasks.iter().enumerate() {
        if task.level == Level::Conscious {
            let engine = match opts.task_networks.get(i).cloned().flatten() {
                Some(image) => EngineProduction::from_image(Arc::clone(&program), image),
                None => EngineProduction::new(Arc::clone(&program), TaskId(i as u32)),
            }
            .map_err(MissionError::Production)?;
            rt.set_production_system(&task.name, Box::new(engine))?;
        }
    }
    rt.start()?;
    Ok((rt, rig))
}

pub fn run_mission(
    program: Arc<Program>,
    opts: &MissionOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<MissionReport, MissionError> {
    if !opts.time_limit_s.is_finite() || opts.time_limit_s <= 0.0 || opts.time_limit_s > 3600.0 {
        return Err(MissionError::Options(format!(
            "time_limit_s must be in (0, 3600], got {}",
            opts.time_limit_s
        )));
    }
    program.task_by_name("TOP").ok_or_else(|| MissionError::MissingTask("TOP".into()))?;
    let (mut rt, rig) = start_system(program, opts)?;
    let destination = rig.borrow().scene().destination();

    let limit_us = (opts.time_limit_s * 1e6).round() as u64;
    let mut samples = Vec::new();
    let mut next_sample_us = 0;
    let mut next_progress_us = 1_000_000;
    let mut seen_entries = 0;
    let mut carry_from: Option<Vec3> = None;
    let mut disturbed_at_s = None;
    let mut time_to_success = None;
    loop {
        let now = rt.step()?;
        // Look at what the step traced: control-task failures end the mission, TOP's Carry
        // arms the drop disturbance.
        for entry in &rt.trace()[seen_entries..] {
            match &entry.what {
                TraceKind::Failed { reason } => {
                    return Err(MissionError::TaskFailed {
                        task: entry.task.clone(),
                        reason: reason.clone(),
                        t_s: entry.t_us as f64 / 1e6,
                    });
                }
                TraceKind::Event { signal, .. }
                    if entry.task == "TOP" && signal == "Carry" && carry_from.is_none() =>
                {
                    carry_from = Some(rig.borrow().scene().hand_position());
                }
                _ => {}
            }
        }
        seen_entries = rt.trace().len();
        if opts.disturb == Some(Disturbance::Drop)
            && disturbed_at_s.is_none()
            && let Some(from) = carry_from
        {
            let mut rig = rig.borrow_mut();
            let hand = rig.scene().hand_position();
            if ((hand[0] - from[0]).powi(2) + (hand[1] - from[1]).powi(2)).sqrt() >= DROP_AFTER_TRAVEL_M {
                rig.scene_mut().disturb_drop();
                disturbed_at_s = Some(now as f64 / 1e6);
            }
        }
        if now >= next_sample_us {
            let rig = rig.borrow();
            let scene = rig.scene();
            samples.push(Sample {
                t: now as f64 / 1e6,
                hand: scene.hand_position(),
                block: scene.block_state().position,
            });
            next_sample_us += SAMPLE_PERIOD_US;
        }
        if now >= next_progress_us {
            progress(now as f64 / 1e6);
            next_progress_us += 1_000_000;
        }
        if succeeded(rig.borrow().scene()) {
            time_to_success = Some(now as f64 / 1e6);
            break;
        }
        if now >= limit_us {
            break;
        }
    }
    let verdict = judge(rig.borrow().scene());
    let sim_time_s = rt.now_us() as f64 / 1e6;
    rt.shutdown();

    let mut report = MissionReport {
        success: time_to_success.is_some(),
        max_lift_m: verdict.max_lift,
        final_distance_m: verdict.final_distance,
        time_to_success_s: time_to_success,
        sim_time_s,
        rules_fired: 0,
        events_sent: 0,
        failures: if time_to_success.is_some() { Vec::new() } else { verdict.failures },
        disturbed_at_s,
        destination,
        trace_jsonl: rt.trace_jsonl(),
        samples,
        states: Vec::new(),
        firings: Vec::new(),
        actions: Vec::new(),
    };
    for entry in rt.trace() {
        let t = entry.t_us as f64 / 1e6;
        match &entry.what {
            TraceKind::Fired { rule } => {
                report.rules_fired += 1;
                report.firings.push((t, rule.clone()));
            }
            TraceKind::Event { signal, args, to, .. } => {
                report.events_sent += 1;
                if entry.task == "TOP" {
                    report.actions.push((t, format!("send {signal}{args} to {to}")));
                }
            }
            TraceKind::Print { text } if entry.task == "TOP" => {
                report.actions.push((t, format!("print {text:?}")));
            }
            TraceKind::State { to, .. } => report.states.push((t, entry.task.clone(), to.clone())),
            _ => {}
        }
    }
    Ok(report)
}

/// Writes the report's figures into `dir` as SVG; returns their paths.
pub fn plot(report: &MissionReport, dir: &Path) -> Result<Vec<PathBuf>, MissionError> {
    plot::plot(report, dir).map_err(MissionError::Plot)
}
