//! Sensor readings and the facts of the paper's Table 1 derived from them.
//!
//! [`Readings`] are raw (possibly noisy) sensor values. [`Perception`] turns them into [`Facts`] with
//! Schmitt-trigger hysteresis: a fact flips only when its reading crosses the far threshold, so noise
//! near a threshold does not make it chatter. The vision facts (hand/object, object motion,
//! destination, supported) come from the eye: while the eye does not see the block they keep their
//! last value (at the start: separate, stop, no destination, supported).
//!
//! | fact | true when | enter | leave |
//! |---|---|---|---|
//! | `hand_object = overlap` | seen block centre inside a box around the grasp point, every axis | ≤ 2 cm | > 3 cm |
//! | `object = move` | seen speed, **or** the block lifted off the table (bottom gap) | > 1 cm/s or gap > 4 mm | < 0.5 cm/s and gap < 2 mm |
//! | `destination = yes` | seen block centre's horizontal distance to the destination centre | ≤ 2.5 cm | > 3 cm |
//! | `wrist = reaction` | vertical wrist load beyond the hand's own weight and inertia | > 0.25 N | < 0.15 N |
//! | `finger = reaction` | contact force of *both* fingers on the block | ≥ 1 N each | < 0.5 N either |
//! | `supported` | seen block bottom near the table top (it rests, or will when released) | gap ≤ 1.5 cm | gap > 2 cm |
//!
//! Why `move` includes "lifted": Table 1 gives `move` for Pick up, Move and Put down, whose end states
//! hold the block in the air and, the arm having settled, momentarily still. A speed threshold alone
//! would read `stop` there; "not resting on the table" is what the eye reports as motion of the object.
//! Why `supported`: Table 1 gives Move and Put down the same state, so a rule base cannot tell "carry
//! it over" from "set it down" without one more fact. Put down lowers the block to a few millimetres
//! above the table (still held: wrist and fingers `reaction`), so its end state is Move's plus
//! `supported`; Release then opens the fingers and the block settles.

use serde::{Deserialize, Serialize};

use crate::config::{BLOCK_HALF, DESTINATION, Vec3};

/// Raw sensor values at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Readings {
    /// Simulated time (s).
    pub time: f64,
    /// The hand's grasp point (between the fingertips), from the gantry's joint encoders.
    pub hand_position: Vec3,
    /// Velocity of the grasp point (m/s).
    pub hand_velocity: Vec3,
    /// Vertical load on the wrist force sensor beyond the hand's own weight and inertia (N, + = the
    /// hand is pulled down, as by a carried block).
    pub wrist_load: f64,
    /// Contact force of the left and right finger on the block (N).
    pub finger_forces: [f64; 2],
    /// Gap between the finger pads (m).
    pub finger_gap: f64,
    /// Rate of change of the gap (m/s, + = opening).
    pub finger_gap_rate: f64,
    /// Pan and tilt of the eye (rad).
    pub gaze: [f64; 2],
    /// The block's centre as the eye sees it; `None` when it is outside the field of view or hidden.
    pub object_position: Option<Vec3>,
    /// The block's velocity as the eye sees it.
    pub object_velocity: Option<Vec3>,
}

/// Vision: is the hand around the object?
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HandObject {
    /// The block is between the fingers, at the grasp point.
    Overlap,
    /// The hand is away from the block.
    Separate,
}

/// Vision: is the object moving?
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectMotion {
    /// Moving, or off the table (carried or falling).
    Move,
    /// At rest on the table.
    Stop,
}

/// Wrist or finger force sensor state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reaction {
    /// The sensor feels the block.
    Reaction,
    /// Nothing beyond the hand itself.
    Free,
}

/// The facts of Table 1, plus `supported`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Facts {
    /// Hand and object: overlap / separate.
    pub hand_object: HandObject,
    /// Object: move / stop.
    pub object: ObjectMotion,
    /// Is the object at the destination?
    pub destination: bool,
    /// Wrist: reaction / free.
    pub wrist: Reaction,
    /// Finger: reaction / free.
    pub finger: Reaction,
    /// The object rests on the table or is within a short drop of it (tells Put down from Move).
    pub supported: bool,
}

impl Facts {
    /// The facts at the start of a run (Table 1's Home column, block on the table).
    pub const HOME: Facts = Facts {
        hand_object: HandObject::Separate,
        object: ObjectMotion::Stop,
        destination: false,
        wrist: Reaction::Free,
        finger: Reaction::Free,
        supported: true,
    };

    /// One line in Table 1's words, e.g. `separate stop no-dest free free supported`.
    pub fn summary(&self) -> String {
        let word = |r: Reaction| match r {
            Reaction::Reaction => "reaction",
            Reaction::Free => "free",
        };
        format!(
            "{} {} {} {} {} {}",
            match self.hand_object {
                HandObject::Overlap => "overlap",
                HandObject::Separate => "separate",
            },
            match self.object {
                ObjectMotion::Move => "move",
                ObjectMotion::Stop => "stop",
            },
            if self.destination { "dest" } else { "no-dest" },
            word(self.wrist),
            word(self.finger),
            if self.supported { "supported" } else { "unsupported" },
        )
    }
}

/// Overlap box half-size around the grasp point to enter `overlap` (m).
pub const OVERLAP_ENTER: f64 = 0.02;
/// ... and to leave it.
pub const OVERLAP_LEAVE: f64 = 0.03;
/// Seen speed above which the object starts `move` (m/s).
pub const MOVING_SPEED_ENTER: f64 = 0.01;
/// Seen speed below which it may `stop` again (m/s).
pub const MOVING_SPEED_LEAVE: f64 = 0.005;
/// Gap between block bottom and table top above which the block is lifted (m).
pub const LIFTED_GAP_ENTER: f64 = 0.004;
/// ... and below which it rests again.
pub const LIFTED_GAP_LEAVE: f64 = 0.002;
/// Horizontal distance to the destination centre to enter `destination` (m).
pub const DESTINATION_ENTER: f64 = 0.025;
/// ... and to leave it.
pub const DESTINATION_LEAVE: f64 = 0.03;
/// Wrist load to enter `reaction` (N): half the lightest block's weight.
pub const WRIST_ENTER: f64 = 0.25;
/// ... and to leave it.
pub const WRIST_LEAVE: f64 = 0.15;
/// Contact force each finger needs to enter `reaction` (N).
pub const FINGER_ENTER: f64 = 1.0;
/// Below this on either finger the fingers are `free` again (N).
pub const FINGER_LEAVE: f64 = 0.5;
/// Block-bottom gap to become `supported` (m).
pub const SUPPORTED_GAP_ENTER: f64 = 0.015;
/// ... and to stop being supported.
pub const SUPPORTED_GAP_LEAVE: f64 = 0.02;

/// A Schmitt trigger: `on` when `value` rises past `enter`, off when it falls below `leave`.
fn schmitt(state: bool, value: f64, enter: f64, leave: f64) -> bool {
    if state { value >= leave } else { value > enter }
}

/// Turns readings into facts, remembering the state each fact's hysteresis needs.
#[derive(Debug, Clone)]
pub struct Perception {
    facts: Facts,
    fast: bool,
    lifted: bool,
    destination: [f64; 2],
}

impl Default for Perception {
    fn default() -> Self {
        Perception::new(DESTINATION)
    }
}

impl Perception {
    /// A perception for a destination zone centred at `destination` (only X and Y matter).
    pub fn new(destination: Vec3) -> Self {
        Perception {
            facts: Facts::HOME,
            fast: false,
            lifted: false,
            destination: [destination[0], destination[1]],
        }
    }

    /// The current facts.
    pub fn facts(&self) -> Facts {
        self.facts
    }

    /// Updates the facts from new readings and returns them.
    pub fn update(&mut self, r: &Readings) -> Facts {
        let f = &mut self.facts;
        let wrist_on = f.wrist == Reaction::Reaction;
        f.wrist = if schmitt(wrist_on, r.wrist_load, WRIST_ENTER, WRIST_LEAVE) {
            Reaction::Reaction
        } else {
            Reaction::Free
        };
        let weakest = r.finger_forces[0].min(r.finger_forces[1]);
        let finger_on = f.finger == Reaction::Reaction;
        let finger = if finger_on { weakest >= FINGER_LEAVE } else { weakest >= FINGER_ENTER };
        f.finger = if finger { Reaction::Reaction } else { Reaction::Free };
        if let Some(p) = r.object_position {
            let offset = [p[0] - r.hand_position[0], p[1] - r.hand_position[1], p[2] - r.hand_position[2]];
            let worst = offset.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
            // Inverted trigger: overlap when the offset is small.
            let overlap_on = f.hand_object == HandObject::Overlap;
            let overlap = if overlap_on { worst <= OVERLAP_LEAVE } else { worst <= OVERLAP_ENTER };
            f.hand_object = if overlap { HandObject::Overlap } else { HandObject::Separate };

            let speed = r.object_velocity.map_or(0.0, |v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
            self.fast = schmitt(self.fast, speed, MOVING_SPEED_ENTER, MOVING_SPEED_LEAVE);
            let gap = p[2] - BLOCK_HALF;
            self.lifted = schmitt(self.lifted, gap, LIFTED_GAP_ENTER, LIFTED_GAP_LEAVE);
            f.object = if self.fast || self.lifted { ObjectMotion::Move } else { ObjectMotion::Stop };

            let distance =
                ((p[0] - self.destination[0]).powi(2) + (p[1] - self.destination[1]).powi(2)).sqrt();
            f.destination =
                if f.destination { distance <= DESTINATION_LEAVE } else { distance <= DESTINATION_ENTER };
            f.supported = if f.supported { gap <= SUPPORTED_GAP_LEAVE } else { gap <= SUPPORTED_GAP_ENTER };
        }
        self.facts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn readings(object_z: f64, wrist_load: f64, finger: f64) -> Readings {
        Readings {
            time: 0.0,
            hand_position: [0.0, 0.0, BLOCK_HALF],
            hand_velocity: [0.0; 3],
            wrist_load,
            finger_forces: [finger, finger],
            finger_gap: 0.04,
            finger_gap_rate: 0.0,
            gaze: [0.0; 2],
            object_position: Some([0.0, 0.0, object_z]),
            object_velocity: Some([0.0; 3]),
        }
    }

    #[test]
    fn facts_flip_only_past_the_far_threshold() {
        // (wrist load, finger force, expected wrist, expected finger), fed in order to one perception.
        let steps = [
            (0.2, 0.8, Reaction::Free, Reaction::Free),
            (0.3, 1.0, Reaction::Reaction, Reaction::Reaction),
            (0.2, 0.6, Reaction::Reaction, Reaction::Reaction),
            (0.14, 0.4, Reaction::Free, Reaction::Free),
            (0.2, 0.9, Reaction::Free, Reaction::Free),
        ];
        let mut perception = Perception::default();
        for (i, (wrist, finger, want_wrist, want_finger)) in steps.into_iter().enumerate() {
            let facts = perception.update(&readings(BLOCK_HALF, wrist, finger));
            assert_eq!((facts.wrist, facts.finger), (want_wrist, want_finger), "step {i}");
        }
    }

    #[test]
    fn a_lifted_block_moves_and_a_low_one_is_supported() {
        // (block centre height, expected motion, expected supported)
        let steps = [
            (BLOCK_HALF, ObjectMotion::Stop, true),
            (BLOCK_HALF + 0.003, ObjectMotion::Stop, true),
            (BLOCK_HALF + 0.005, ObjectMotion::Move, true),
            (BLOCK_HALF + 0.018, ObjectMotion::Move, true),
            (BLOCK_HALF + 0.06, ObjectMotion::Move, false),
            (BLOCK_HALF + 0.018, ObjectMotion::Move, false),
            (BLOCK_HALF + 0.008, ObjectMotion::Move, true),
            (BLOCK_HALF + 0.003, ObjectMotion::Move, true),
            (BLOCK_HALF + 0.001, ObjectMotion::Stop, true),
        ];
        let mut perception = Perception::default();
        for (i, (z, motion, supported)) in steps.into_iter().enumerate() {
            let facts = perception.update(&readings(z, 0.0, 0.0));
            assert_eq!((facts.object, facts.supported), (motion, supported), "step {i}");
        }
    }

    #[test]
    fn unseen_object_keeps_the_vision_facts() {
        let mut perception = Perception::default();
        let mut r = readings(BLOCK_HALF + 0.06, 0.0, 0.0);
        assert_eq!(perception.update(&r).object, ObjectMotion::Move);
        r.object_position = None;
        r.object_velocity = None;
        let facts = perception.update(&r);
        assert_eq!(
            (facts.object, facts.hand_object, facts.supported),
            (ObjectMotion::Move, HandObject::Separate, false)
        );
    }
}
