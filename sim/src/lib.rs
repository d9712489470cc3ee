//! `prodc-sim`: a rapier3d pick-and-place scene (table, block, gantry arm with a wrist force
//! sensor and a two-finger gripper, a pan/tilt eye) whose sensors yield the facts of the paper's
//! Table 1.
//!
//! Knows nothing of rules or tasks' source; it implements the runtime's hardware interface.
