//! `prodc-sim`: a rapier3d pick-and-place scene (table, block, gantry arm with a wrist force
//! sensor and a two-finger gripper, a pan/tilt eye) whose sensors yield the facts of the paper's
//! Table 1.
//!
//! Knows nothing of rules or tasks' source; it implements the runtime's hardware interface.
//!
//! The hardware interface is the three control-level tasks of the paper's Fig. 5 — ARMCNT, FINGCNT,
//! EYECNT ([`controllers`]) — driven by [`Scene::command`] and [`Scene::step`]: commands in,
//! [`Completion`]s out, time advanced only by the caller. [`Scene::readings`] gives raw sensor values,
//! [`Scene::facts`] the Table 1 facts ([`perception`] documents every threshold). [`judge()`] scores a
//! run on ground truth; [`script`] holds rule-free reference runs.
//!
//! Invariants: this crate must not know the runtime, the compiler or the rule language (it does not
//! depend on them); a run is a pure function of its [`SceneConfig`] and the command sequence — no
//! wall clock, no OS entropy, bit-identical reruns in one process; rapier's `f32` glam types never
//! appear in the public API, which uses `[f64; 3]`.

pub mod config;
pub mod controllers;
mod error;
pub mod judge;
mod noise;
pub mod perception;
pub mod scene;
pub mod script;

pub use config::{BlockParams, SceneConfig, Vec3};
pub use controllers::{Command, CommandId, Completion, ControllerKind, Outcome};
pub use error::SimError;
pub use judge::{Verdict, judge};
pub use perception::{Facts, HandObject, ObjectMotion, Perception, Reaction, Readings};
pub use scene::{BlockState, Scene};
