//! `prodc-sim`: a rapier3d pick-and-place scene (table, block, gantry arm with a wrist force
//! sensor and a two-finger gripper, a pan/tilt eye) whose sensors yield the facts of the paper's
//! Table 1.
//!
//! Knows nothing of rules or tasks' source; it implements the runtime's hardware interface.
//! [`bind`] binds the three control tasks to one shared scene as `prodc_runtime::Hardware`, and
//! [`mission`] runs a compiled program end to end (the paper's grasp experiment, Sec. III) and
//! plots it.
//!
//! The hardware interface is the three control-level tasks of the paper's Fig. 5 — ARMCNT, FINGCNT,
//! EYECNT ([`controllers`]) — driven by [`Scene::command`] and [`Scene::step`]: commands in,
//! [`Completion`]s out, time advanced only by the caller. [`Scene::readings`] gives raw sensor values,
//! [`Scene::facts`] the Table 1 facts ([`perception`] documents every threshold). [`judge()`] scores a
//! run on ground truth; [`script`] holds rule-free reference runs.
//!
//! Invariants: the scene and controllers must not know the runtime, the compiler or the rule language;
//! only [`bind`] and [`mission`] know the runtime and the IR (never the compiler, which only the tests
//! use), and they read a program's vocabulary by name, never by its source; a run is a pure function of its [`SceneConfig`] and the command sequence — no
//! wall clock, no OS entropy, bit-identical reruns in one process; rapier's `f32` glam types never
//! appear in the public API, which uses `[f64; 3]`.

pub mod bind;
pub mod config;
pub mod controllers;
mod error;
pub mod judge;
pub mod mission;
mod noise;
pub mod perception;
pub mod scene;
pub mod script;

pub use config::{BlockParams, SceneConfig, Vec3};
pub use controllers::{Command, CommandId, Completion, ControllerKind, Outcome};
pub use error::SimError;
pub use judge::{Verdict, judge};
pub use mission::{Disturbance, MissionError, MissionOptions, MissionReport, Sample, plot, run_mission};
pub use perception::{Facts, HandObject, ObjectMotion, Perception, Reaction, Readings};
pub use scene::{BlockState, Scene};
