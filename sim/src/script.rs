//! Scripted pick-and-place runs through the controllers, with no rules: the reference behaviour the
//! rule-driven runs are compared with, and the workload of the speed measurement.
//!
//! Each phase is one action of Table 1; the facts are recorded when the phase ends.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::config::{BLOCK_HALF, DT, HOME, Vec3};
use crate::controllers::{Command, CommandId, Outcome};
use crate::perception::{Facts, ObjectMotion};
use crate::{Scene, SimError};

/// The actions of Table 1, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Phase {
    /// Eye tracking, gripper open, hand at home.
    Home,
    /// Above the block, then down around it.
    Reaching,
    /// Close the fingers on it.
    Grasp,
    /// Lift it.
    PickUp,
    /// Carry it over the destination.
    Move,
    /// Lower it to just above the table.
    PutDown,
    /// Open the fingers and let it settle.
    Release,
    /// Lift the hand away (the goal).
    MoveUp,
}

/// The facts at the end of one phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhaseRecord {
    /// The phase that ended.
    pub phase: Phase,
    /// When it ended (s).
    pub time: f64,
    /// The facts then.
    pub facts: Facts,
}

/// Why a scripted run stopped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScriptError {
    /// A command ended otherwise than the script needs.
    #[error("phase {phase:?}: command ended with {outcome:?}")]
    Unexpected {
        /// The phase.
        phase: Phase,
        /// The outcome.
        outcome: Outcome,
    },
    /// The eye lost the block when the script needed to know where it is.
    #[error("phase {0:?}: the eye does not see the block")]
    NotSeen(Phase),
    /// A command never completed.
    #[error("phase {0:?}: no completion within {1} s")]
    Stuck(Phase, f64),
    /// The scene refused a command.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// Height of the grasp point above the block centre when approaching and lifting (m).
pub const APPROACH_HEIGHT: f64 = 0.08;
/// How high the block is lifted (m).
pub const LIFT_HEIGHT: f64 = 0.07;
/// Gap between the block's bottom and the table at the end of Put down (m).
pub const PUT_DOWN_GAP: f64 = 0.008;
const WAIT_LIMIT: f64 = 10.0;

/// Steps until the command `id` completes and returns its outcome.
pub fn wait_for(scene: &mut Scene, id: CommandId, phase: Phase) -> Result<Outcome, ScriptError> {
    let steps = (WAIT_LIMIT / DT) as u64;
    for _ in 0..steps {
        if let Some(done) = scene.step().into_iter().find(|c| c.id == id) {
            return Ok(done.outcome);
        }
    }
    Err(ScriptError::Stuck(phase, WAIT_LIMIT))
}

fn expect(
    scene: &mut Scene,
    command: Command,
    phase: Phase,
    ok: fn(&Outcome) -> bool,
) -> Result<Outcome, ScriptError> {
    let id = scene.command(command)?;
    let outcome = wait_for(scene, id, phase)?;
    if ok(&outcome) { Ok(outcome) } else { Err(ScriptError::Unexpected { phase, outcome }) }
}

fn move_to(scene: &mut Scene, target: Vec3, phase: Phase) -> Result<(), ScriptError> {
    expect(scene, Command::ArmMoveTo { target }, phase, |o| matches!(o, Outcome::Reached { .. }))?;
    Ok(())
}

fn seen_block(scene: &mut Scene, phase: Phase) -> Result<Vec3, ScriptError> {
    match expect(scene, Command::EyeObserve, phase, |o| matches!(o, Outcome::Observed { .. }))? {
        Outcome::Observed { position: Some(p) } => Ok(p),
        _ => Err(ScriptError::NotSeen(phase)),
    }
}

fn record(scene: &Scene, phase: Phase, log: &mut Vec<PhaseRecord>) {
    log.push(PhaseRecord { phase, time: scene.time(), facts: scene.facts() });
}

/// Home: lock the eye on the block, open the gripper, bring the hand home.
pub fn home(scene: &mut Scene, log: &mut Vec<PhaseRecord>) -> Result<(), ScriptError> {
    let phase = Phase::Home;
    expect(scene, Command::EyeTrack, phase, |o| matches!(o, Outcome::Locked { .. }))?;
    expect(scene, Command::FingerOpen, phase, |o| matches!(o, Outcome::Opened))?;
    move_to(scene, HOME, phase)?;
    record(scene, phase, log);
    Ok(())
}

/// The rest of the task once the block is gripped, from Pick up on: lift it, carry it over the
/// destination, set it down, release it and lift the hand away.
fn place(scene: &mut Scene, log: &mut Vec<PhaseRecord>) -> Result<(), ScriptError> {
    let held_at = scene.readings().hand_position;
    move_to(scene, [held_at[0], held_at[1], held_at[2] + LIFT_HEIGHT], Phase::PickUp)?;
    record(scene, Phase::PickUp, log);

    // Where the block sits in the hand, as the eye sees it, so it is the block that lands on target.
    let block = seen_block(scene, Phase::Move)?;
    let hand = scene.readings().hand_position;
    let offset = [block[0] - hand[0], block[1] - hand[1], block[2] - hand[2]];
    let destination = scene.destination();
    let over = [destination[0] - offset[0], destination[1] - offset[1], hand[2]];
    move_to(scene, over, Phase::Move)?;
    record(scene, Phase::Move, log);

    let down = BLOCK_HALF + PUT_DOWN_GAP - offset[2];
    move_to(scene, [over[0], over[1], down], Phase::PutDown)?;
    record(scene, Phase::PutDown, log);

    expect(scene, Command::FingerOpen, Phase::Release, |o| matches!(o, Outcome::Opened))?;
    // The block drops the last few millimetres: wait until the eye sees it at rest.
    let settle_steps = (1.5 / DT) as u32;
    for _ in 0..settle_steps {
        if scene.facts().object == ObjectMotion::Stop {
            break;
        }
        scene.step();
    }
    record(scene, Phase::Release, log);

    let hand = scene.readings().hand_position;
    move_to(scene, [hand[0], hand[1], hand[2] + APPROACH_HEIGHT], Phase::MoveUp)?;
    record(scene, Phase::MoveUp, log);
    Ok(())
}

/// The scripted pick-and-place of a still block: open, move above the block, descend, close, lift,
/// move to the destination, lower, open, move up. Returns the facts at the end of each phase.
pub fn pick_and_place(scene: &mut Scene) -> Result<Vec<PhaseRecord>, ScriptError> {
    let mut log = Vec::new();
    home(scene, &mut log)?;

    let block = seen_block(scene, Phase::Reaching)?;
    move_to(scene, [block[0], block[1], block[2] + APPROACH_HEIGHT], Phase::Reaching)?;
    let block = seen_block(scene, Phase::Reaching)?;
    move_to(scene, block, Phase::Reaching)?;
    record(scene, Phase::Reaching, &mut log);

    expect(scene, Command::FingerClose, Phase::Grasp, |o| matches!(o, Outcome::Gripped { .. }))?;
    record(scene, Phase::Grasp, &mut log);
    place(scene, &mut log)?;
    Ok(log)
}

/// Descent speed of the grasp point while following a moving block (m/s).
const FOLLOW_DESCENT_SPEED: f64 = 0.08;

/// The scripted grasp of a block sliding on the conveyor: estimate its velocity from two sightings,
/// move above the point where it will be when the hand gets there (the intercept), then follow it
/// while descending, close while following, and place it as usual.
pub fn track_and_grasp_moving(scene: &mut Scene) -> Result<Vec<PhaseRecord>, ScriptError> {
    let mut log = Vec::new();
    home(scene, &mut log)?;

    let phase = Phase::Reaching;
    let p0 = seen_block(scene, phase)?;
    let t0 = scene.time();
    scene.run_for(0.25);
    let p1 = seen_block(scene, phase)?;
    let elapsed = scene.time() - t0;
    let velocity = [(p1[0] - p0[0]) / elapsed, (p1[1] - p0[1]) / elapsed, 0.0];
    let predict = |p: Vec3, dt: f64| [p[0] + velocity[0] * dt, p[1] + velocity[1] * dt, p[2]];

    // Intercept: the first time t at which the hand, at a conservative 60 % of its top speed plus
    // half a second to settle, can be above where the block will be.
    let hand = scene.readings().hand_position;
    let mut lead = 0.0;
    while lead < 10.0 {
        let p = predict(p1, lead);
        let d = ((p[0] - hand[0]).powi(2)
            + (p[1] - hand[1]).powi(2)
            + (p[2] + APPROACH_HEIGHT - hand[2]).powi(2))
        .sqrt();
        if d / (0.6 * crate::controllers::ARM_MAX_SPEED) + 0.5 <= lead {
            break;
        }
        lead += 0.05;
    }
    let intercept = predict(p1, lead);
    scene.command(Command::ArmMoveTo {
        target: [intercept[0], intercept[1], intercept[2] + APPROACH_HEIGHT],
    })?;

    // Follow: every step aim at the block as now seen (or predicted, if unseen), descending at a steady
    // rate once the hand is over it; close when down, and keep following until the grip holds.
    let mut height = APPROACH_HEIGHT;
    let mut last_seen = (p1, scene.time());
    let mut close: Option<CommandId> = None;
    let limit = (WAIT_LIMIT / DT) as u64;
    for _ in 0..limit {
        let now = scene.time();
        let block = match scene.readings().object_position {
            Some(p) => {
                last_seen = (p, now);
                p
            }
            None => predict(last_seen.0, now - last_seen.1),
        };
        let hand = scene.readings().hand_position;
        let over = ((hand[0] - block[0]).powi(2) + (hand[1] - block[1]).powi(2)).sqrt() < 0.01;
        if over || height < APPROACH_HEIGHT {
            height = (height - FOLLOW_DESCENT_SPEED * DT).max(0.0);
        }
        let aim = [block[0], block[1], (block[2] + height).max(crate::config::WORKSPACE_MIN[2])];
        if height > 0.0 || ((hand[2] - block[2]).abs() > 0.003 && close.is_none()) {
            scene.command(Command::ArmMoveTo { target: aim })?;
        } else if close.is_none() {
            scene.command(Command::ArmMoveTo { target: aim })?;
            close = Some(scene.command(Command::FingerClose)?);
        } else if scene.conveyor_running() {
            scene.command(Command::ArmMoveTo { target: aim })?;
        }
        for done in scene.step() {
            if Some(done.id) == close {
                if !matches!(done.outcome, Outcome::Gripped { .. }) {
                    return Err(ScriptError::Unexpected { phase: Phase::Grasp, outcome: done.outcome });
                }
                // Hold where the hand is now; the block is in the fingers. Reaching and Grasp end together
                // here: the hand closed while following the block down.
                let hold = scene.readings().hand_position;
                move_to(scene, hold, Phase::Grasp)?;
                record(scene, Phase::Reaching, &mut log);
                record(scene, Phase::Grasp, &mut log);
                place(scene, &mut log)?;
                return Ok(log);
            }
        }
    }
    Err(ScriptError::Stuck(Phase::Grasp, WAIT_LIMIT))
}
