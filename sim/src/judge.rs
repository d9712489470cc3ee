//! The success criterion of a pick-and-place run, on ground truth (not on the robot's own sensors).

use serde::{Deserialize, Serialize};

use crate::Scene;
use crate::config::BLOCK_HALF;
use crate::controllers::FINGER_OPEN_GAP;

/// The block must have been lifted at least this high at some point (m).
pub const REQUIRED_LIFT: f64 = 0.04;
/// It must end this close to the destination centre, horizontally (m).
pub const PLACE_TOLERANCE: f64 = 0.025;
/// It must end slower than this (m/s, rad/s)...
pub const REST_SPEED: f64 = 0.005;
/// ...and within this much simulated time (s).
pub const TIME_LIMIT: f64 = 20.0;

/// How a run went, criterion by criterion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// All criteria hold.
    pub success: bool,
    /// Highest lift of the block's centre above its resting height (m).
    pub max_lift: f64,
    /// Final horizontal distance of the block from the destination centre (m).
    pub final_distance: f64,
    /// The block is at rest.
    pub at_rest: bool,
    /// The gripper is open.
    pub gripper_open: bool,
    /// The hand is clear of the block (fingertips above it, or well to the side) and touches it nowhere.
    pub hand_clear: bool,
    /// Simulated time of the verdict (s).
    pub elapsed: f64,
    /// One line per failed criterion, empty on success.
    pub failures: Vec<String>,
}

/// Judges the scene as it is now: block lifted ≥ 4 cm at some point, now within 2.5 cm of the
/// destination centre, at rest, gripper open, hand clear of the block, all within 20 s simulated.
pub fn judge(scene: &Scene) -> Verdict {
    let block = scene.block_state();
    let destination = scene.destination();
    let final_distance =
        ((block.position[0] - destination[0]).powi(2) + (block.position[1] - destination[1]).powi(2)).sqrt();
    let speed = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let at_rest = speed(block.velocity) < REST_SPEED && speed(block.angular_velocity) < REST_SPEED * 10.0;
    let readings = scene.readings();
    let gripper_open = readings.finger_gap >= FINGER_OPEN_GAP - 0.005;
    let hand = scene.hand_position();
    // Fingertips are 1.5 cm below the grasp point.
    let tips_above = hand[2] - 0.015 - (block.position[2] + BLOCK_HALF) >= 0.01;
    let apart =
        ((hand[0] - block.position[0]).powi(2) + (hand[1] - block.position[1]).powi(2)).sqrt() >= 0.07;
    let untouched = scene.finger_contact_forces().iter().all(|f| *f < 0.1);
    let hand_clear = (tips_above || apart) && untouched;
    let elapsed = scene.time();
    let max_lift = scene.max_lift();

    let mut failures = Vec::new();
    if max_lift < REQUIRED_LIFT {
        failures.push(format!(
            "block lifted only {:.1} mm (need {:.0} mm)",
            max_lift * 1e3,
            REQUIRED_LIFT * 1e3
        ));
    }
    if final_distance > PLACE_TOLERANCE {
        failures.push(format!("block {:.1} mm from the destination centre", final_distance * 1e3));
    }
    if !at_rest {
        failures.push(format!("block still moving at {:.1} mm/s", speed(block.velocity) * 1e3));
    }
    if !gripper_open {
        failures.push(format!("gripper not open (gap {:.1} mm)", readings.finger_gap * 1e3));
    }
    if !hand_clear {
        failures.push("hand not clear of the block".to_string());
    }
    if elapsed > TIME_LIMIT {
        failures.push(format!("took {elapsed:.2} s (limit {TIME_LIMIT:.0} s)"));
    }
    Verdict {
        success: failures.is_empty(),
        max_lift,
        final_distance,
        at_rest,
        gripper_open,
        hand_clear,
        elapsed,
        failures,
    }
}
