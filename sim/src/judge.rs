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

/// The criteria measured on the scene, before they are put in words.
struct Measures {
    max_lift: f64,
    final_distance: f64,
    speed: f64,
    at_rest: bool,
    gap: f64,
    gripper_open: bool,
    hand_clear: bool,
    elapsed: f64,
}

impl Measures {
    fn of(scene: &Scene) -> Measures {
        let block = scene.block_state();
        let destination = scene.destination();
        let final_distance = ((block.position[0] - destination[0]).powi(2)
            + (block.position[1] - destination[1]).powi(2))
        .sqrt();
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let speed = norm(block.velocity);
        let at_rest = speed < REST_SPEED && norm(block.angular_velocity) < REST_SPEED * 10.0;
        let gap = scene.readings().finger_gap;
        let hand = scene.hand_position();
        // Fingertips are 1.5 cm below the grasp point.
        let tips_above = hand[2] - 0.015 - (block.position[2] + BLOCK_HALF) >= 0.01;
        let apart =
            ((hand[0] - block.position[0]).powi(2) + (hand[1] - block.position[1]).powi(2)).sqrt() >= 0.07;
        let untouched = scene.finger_contact_forces().iter().all(|f| *f < 0.1);
        Measures {
            max_lift: scene.max_lift(),
            final_distance,
            speed,
            at_rest,
            gap,
            gripper_open: gap >= FINGER_OPEN_GAP - 0.005,
            hand_clear: (tips_above || apart) && untouched,
            elapsed: scene.time(),
        }
    }

    /// The criteria that do not hold, in the order the verdict lists them.
    fn failed(&self) -> impl Iterator<Item = Criterion> + '_ {
        [
            (Criterion::Lift, self.max_lift >= REQUIRED_LIFT),
            (Criterion::Place, self.final_distance <= PLACE_TOLERANCE),
            (Criterion::Rest, self.at_rest),
            (Criterion::GripperOpen, self.gripper_open),
            (Criterion::HandClear, self.hand_clear),
            (Criterion::Time, self.elapsed <= TIME_LIMIT),
        ]
        .into_iter()
        .filter(|(_, holds)| !holds)
        .map(|(criterion, _)| criterion)
    }

    /// A failed criterion in words.
    fn describe(&self, criterion: Criterion) -> String {
        match criterion {
            Criterion::Lift => format!(
                "block lifted only {:.1} mm (need {:.0} mm)",
                self.max_lift * 1e3,
                REQUIRED_LIFT * 1e3
            ),
            Criterion::Place => {
                format!("block {:.1} mm from the destination centre", self.final_distance * 1e3)
            }
            Criterion::Rest => format!("block still moving at {:.1} mm/s", self.speed * 1e3),
            Criterion::GripperOpen => format!("gripper not open (gap {:.1} mm)", self.gap * 1e3),
            Criterion::HandClear => "hand not clear of the block".to_string(),
            Criterion::Time => format!("took {:.2} s (limit {TIME_LIMIT:.0} s)", self.elapsed),
        }
    }
}

#[derive(Clone, Copy)]
enum Criterion {
    Lift,
    Place,
    Rest,
    GripperOpen,
    HandClear,
    Time,
}

/// Whether the run has succeeded now: [`judge`]'s verdict without its words (cheap enough to ask
/// every step).
pub fn succeeded(scene: &Scene) -> bool {
    Measures::of(scene).failed().next().is_none()
}

/// Judges the scene as it is now: block lifted ≥ 4 cm at some point, now within 2.5 cm of the
/// destination centre, at rest, gripper open, hand clear of the block, all within 20 s simulated.
pub fn judge(scene: &Scene) -> Verdict {
    let m = Measures::of(scene);
    let failures: Vec<String> = m.failed().map(|c| m.describe(c)).collect();
    Verdict {
        success: failures.is_empty(),
        max_lift: m.max_lift,
        final_distance: m.final_distance,
        at_rest: m.at_rest,
        gripper_open: m.gripper_open,
        hand_clear: m.hand_clear,
        elapsed: m.elapsed,
        failures,
    }
}
