//! The control-level tasks of the paper (Fig. 5): ARMCNT, FINGCNT and EYECNT.
//!
//! Each controller is a small state machine with a command/completion API: a task runtime hands it a
//! [`Command`] through [`crate::Scene::command`], the scene steps, and [`crate::Scene::step`] returns a
//! [`Completion`] when the command is done (or failed, or was superseded). The controllers only see the
//! sensor [`Readings`]; the scene turns their outputs (a Cartesian setpoint, finger targets, a gaze) into
//! joint motor targets. A new command to a busy controller supersedes the old one, which completes as
//! [`Outcome::Preempted`].

use serde::{Deserialize, Serialize};

use crate::config::{DT, EYE_MOUNT, Vec3, WORKSPACE_MAX, WORKSPACE_MIN};
use crate::perception::{FINGER_ENTER, Readings};

/// Identifies one command; its completion carries the same id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct CommandId(pub u64);

/// Which controller a command or completion belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum ControllerKind {
    /// ARMCNT: the gantry arm.
    Arm,
    /// FINGCNT: the two-finger gripper.
    Finger,
    /// EYECNT: the pan/tilt eye.
    Eye,
}

/// A command to one of the three controllers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// Move the hand's grasp point (between the fingertips) to `target`, then settle there.
    ArmMoveTo {
        /// Target of the grasp point, world coordinates.
        target: Vec3,
    },
    /// Stop the arm where it is (completes at once as `Stopped`).
    ArmStop,
    /// Open the gripper fully.
    FingerOpen,
    /// Close the gripper: on the block (`Gripped`) or on nothing (`ClosedEmpty`).
    FingerClose,
    /// Turn the eye to look at a point; stops tracking.
    EyeLookAt {
        /// The point to look at.
        point: Vec3,
    },
    /// "Observation start": follow the block with the gaze; completes once locked on (or not found).
    EyeTrack,
    /// "Observation end": stop following the block; the gaze holds where it is.
    EyeStopTracking,
    /// "Analyze": report the block's position as the eye sees it now (`None` if not seen).
    EyeObserve,
}

impl Command {
    /// The controller this command goes to.
    pub fn controller(&self) -> ControllerKind {
        match self {
            Command::ArmMoveTo { .. } | Command::ArmStop => ControllerKind::Arm,
            Command::FingerOpen | Command::FingerClose => ControllerKind::Finger,
            Command::EyeLookAt { .. }
            | Command::EyeTrack
            | Command::EyeStopTracking
            | Command::EyeObserve => ControllerKind::Eye,
        }
    }
}

/// How a command ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Outcome {
    /// The arm's grasp point is within tolerance of the target and settled.
    Reached {
        /// Measured grasp point position.
        position: Vec3,
    },
    /// The target lies outside the reachable box ([`WORKSPACE_MIN`]..[`WORKSPACE_MAX`]).
    Unreachable,
    /// The arm was stopped by `ArmStop`.
    Stopped {
        /// Measured grasp point position.
        position: Vec3,
    },
    /// The controller did not get there in time (a jam, an obstacle, a saturated motor).
    TimedOut,
    /// The fingers are fully open.
    Opened,
    /// The fingers stopped on the block, both pressing with at least the grip threshold.
    Gripped {
        /// Contact force of the left and right finger on the block (N).
        forces: [f64; 2],
    },
    /// The fingers closed all the way without meeting anything.
    ClosedEmpty,
    /// The fingers stopped part-way without gripping (something in the way, or a one-sided touch).
    Stalled {
        /// Gap between the finger pads (m).
        opening: f64,
    },
    /// The gaze points at the requested point.
    Gazing,
    /// Tracking is locked on the block.
    Locked {
        /// The block's position as seen.
        position: Vec3,
    },
    /// Tracking found no block in view within its time limit (tracking stays on).
    NotFound,
    /// Tracking is off.
    TrackingStopped,
    /// The eye's observation: the block's position, or `None` when it is not in view.
    Observed {
        /// The seen position, if seen.
        position: Option<Vec3>,
    },
    /// A newer command to the same controller replaced this one.
    Preempted,
}

impl Outcome {
    /// Is this outcome the command succeeding (as opposed to failing or being preempted)?
    pub fn is_success(&self) -> bool {
        matches!(
            self,
            Outcome::Reached { .. }
                | Outcome::Stopped { .. }
                | Outcome::Opened
                | Outcome::Gripped { .. }
                | Outcome::ClosedEmpty
                | Outcome::Gazing
                | Outcome::Locked { .. }
                | Outcome::TrackingStopped
                | Outcome::Observed { .. }
        )
    }
}

/// A finished command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Completion {
    /// The command's id, as returned by [`crate::Scene::command`].
    pub id: CommandId,
    /// The controller that ran it.
    pub controller: ControllerKind,
    /// How it ended.
    pub outcome: Outcome,
    /// Simulated time of the completion (s).
    pub time: f64,
}

/// Top speed of the arm's setpoint (m/s).
pub const ARM_MAX_SPEED: f64 = 0.3;
/// Top vertical speed of the setpoint (m/s): the Z axis is slow so that the wrist sensor, whose
/// solver-impulse reading picks up a drag-like error of about 1.2 N per m/s of vertical speed, stays
/// below its `reaction` threshold while an empty hand moves.
pub const ARM_MAX_VERTICAL_SPEED: f64 = 0.1;
/// Acceleration of the setpoint (m/s²).
pub const ARM_MAX_ACCELERATION: f64 = 1.0;
/// A move has arrived when the grasp point is this close to the target (m)...
pub const ARM_TOLERANCE: f64 = 0.003;
/// ...and slower than this (m/s)...
pub const ARM_SETTLE_SPEED: f64 = 0.01;
/// ...for this many consecutive steps.
const ARM_SETTLE_STEPS: u32 = 12;
/// Integral gain (1/s) that removes the steady sag of the position motors under gravity and load.
const ARM_INTEGRAL_GAIN: f64 = 4.0;
/// Bound of the integral correction per axis (m), so a blocked arm cannot wind up.
const ARM_INTEGRAL_LIMIT: f64 = 0.01;

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: Vec3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

pub(crate) fn check_finite(what: &str, v: Vec3) -> Result<(), crate::SimError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(crate::SimError::InvalidCommand(format!("{what} must be finite, got {v:?}")))
    }
}

struct ArmTask {
    id: CommandId,
    elapsed: f64,
    timeout: f64,
    settled_steps: u32,
}

/// ARMCNT: drives the gantry's grasp point along a straight, speed-limited setpoint path to the target.
pub struct ArmController {
    setpoint: Vec3,
    setpoint_velocity: Vec3,
    speed: f64,
    target: Vec3,
    integral: Vec3,
    task: Option<ArmTask>,
}

impl ArmController {
    pub(crate) fn new(start: Vec3) -> Self {
        ArmController {
            setpoint: start,
            setpoint_velocity: [0.0; 3],
            speed: 0.0,
            target: start,
            integral: [0.0; 3],
            task: None,
        }
    }

    /// The arm's current target.
    pub fn target(&self) -> Vec3 {
        self.target
    }

    /// Is a command running?
    pub fn busy(&self) -> bool {
        self.task.is_some()
    }

    /// Starts a command; returns the completions it causes at once (the superseded command, or an
    /// immediate answer such as `Unreachable`).
    pub(crate) fn command(
        &mut self,
        id: CommandId,
        cmd: Command,
        readings: &Readings,
    ) -> Vec<(CommandId, Outcome)> {
        let mut done = Vec::new();
        if let Some(old) = self.task.take() {
            done.push((old.id, Outcome::Preempted));
        }
        match cmd {
            Command::ArmMoveTo { target } => {
                let reachable =
                    (0..3).all(|i| target[i] >= WORKSPACE_MIN[i] && target[i] <= WORKSPACE_MAX[i]);
                if !reachable {
                    done.push((id, Outcome::Unreachable));
                    return done;
                }
                self.target = target;
                let distance = norm(sub(target, self.setpoint));
                self.task = Some(ArmTask {
                    id,
                    elapsed: 0.0,
                    timeout: 3.0 + 2.0 * distance / ARM_MAX_VERTICAL_SPEED,
                    settled_steps: 0,
                });
            }
            Command::ArmStop => {
                self.target = readings.hand_position;
                self.setpoint = readings.hand_position;
                self.speed = 0.0;
                done.push((id, Outcome::Stopped { position: readings.hand_position }));
            }
            _ => {}
        }
        done
    }

    /// Advances the setpoint one step and returns (motor position target, motor velocity target).
    pub(crate) fn actuate(&mut self, readings: &Readings) -> (Vec3, Vec3) {
        let to_target = sub(self.target, self.setpoint);
        let distance = norm(to_target);
        let vertical_share = to_target[2].abs() / distance.max(1e-12);
        let speed = ARM_MAX_SPEED.min(ARM_MAX_VERTICAL_SPEED / vertical_share.max(1e-12));
        // Trapezoidal speed profile: accelerate at ARM_MAX_ACCELERATION, and brake in time to stop
        // at the target.
        self.speed = (self.speed + ARM_MAX_ACCELERATION * DT)
            .min(speed)
            .min((2.0 * ARM_MAX_ACCELERATION * distance).sqrt());
        let max_step = self.speed * DT;
        let previous = self.setpoint;
        if distance <= max_step {
            self.setpoint = self.target;
            self.speed = 0.0;
        } else {
            for (s, d) in self.setpoint.iter_mut().zip(to_target) {
                *s += d / distance * max_step;
            }
        }
        let mut motor_target = [0.0; 3];
        for axis in 0..3 {
            self.setpoint_velocity[axis] = (self.setpoint[axis] - previous[axis]) / DT;
            let error = self.setpoint[axis] - readings.hand_position[axis];
            self.integral[axis] = (self.integral[axis] + ARM_INTEGRAL_GAIN * error * DT)
                .clamp(-ARM_INTEGRAL_LIMIT, ARM_INTEGRAL_LIMIT);
            motor_target[axis] = self.setpoint[axis] + self.integral[axis];
        }
        (motor_target, self.setpoint_velocity)
    }

    pub(crate) fn check(&mut self, readings: &Readings) -> Option<(CommandId, Outcome)> {
        let task = self.task.as_mut()?;
        task.elapsed += DT;
        let arrived = self.setpoint == self.target
            && norm(sub(readings.hand_position, self.target)) <= ARM_TOLERANCE
            && norm(readings.hand_velocity) <= ARM_SETTLE_SPEED;
        task.settled_steps = if arrived { task.settled_steps + 1 } else { 0 };
        let outcome = if task.settled_steps >= ARM_SETTLE_STEPS {
            Outcome::Reached { position: readings.hand_position }
        } else if task.elapsed > task.timeout {
            Outcome::TimedOut
        } else {
            return None;
        };
        let id = task.id;
        self.task = None;
        Some((id, outcome))
    }
}

/// Gap between the finger pads when fully open (m): 2 cm of clearance on each side of the block.
pub const FINGER_OPEN_GAP: f64 = 0.08;
/// Gap the closing springs aim at (m): well inside the 4 cm block, so they press on it.
pub const FINGER_CLOSE_GAP: f64 = 0.006;
/// A close that ends below this gap (m) met nothing.
pub const FINGER_EMPTY_GAP: f64 = 0.012;
/// The fingers count as stopped below this gap rate (m/s)...
const FINGER_STILL_SPEED: f64 = 0.005;
/// ...for this many consecutive steps.
const FINGER_STILL_STEPS: u32 = 12;
const FINGER_TIMEOUT: f64 = 2.0;

/// What the fingers are driven towards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FingerGoal {
    /// Fully open.
    Open,
    /// Squeezing shut.
    Closed,
}

struct FingerTask {
    id: CommandId,
    elapsed: f64,
    still_steps: u32,
}

/// FINGCNT: drives both fingers with springs below their force limit, so the grip centres the block.
pub struct FingerController {
    goal: FingerGoal,
    task: Option<FingerTask>,
}

impl FingerController {
    pub(crate) fn new() -> Self {
        FingerController { goal: FingerGoal::Open, task: None }
    }

    /// The current goal of the fingers.
    pub fn goal(&self) -> FingerGoal {
        self.goal
    }

    /// Is a command running?
    pub fn busy(&self) -> bool {
        self.task.is_some()
    }

    pub(crate) fn command(&mut self, id: CommandId, cmd: Command) -> Vec<(CommandId, Outcome)> {
        let mut done = Vec::new();
        if let Some(old) = self.task.take() {
            done.push((old.id, Outcome::Preempted));
        }
        self.goal = match cmd {
            Command::FingerClose => FingerGoal::Closed,
            _ => FingerGoal::Open,
        };
        self.task = Some(FingerTask { id, elapsed: 0.0, still_steps: 0 });
        done
    }

    /// The pad gap the finger springs aim at.
    pub(crate) fn target_gap(&self) -> f64 {
        match self.goal {
            FingerGoal::Open => FINGER_OPEN_GAP,
            FingerGoal::Closed => FINGER_CLOSE_GAP,
        }
    }

    pub(crate) fn check(&mut self, readings: &Readings) -> Option<(CommandId, Outcome)> {
        let task = self.task.as_mut()?;
        task.elapsed += DT;
        let still = readings.finger_gap_rate.abs() < FINGER_STILL_SPEED;
        task.still_steps = if still { task.still_steps + 1 } else { 0 };
        let outcome = if task.still_steps >= FINGER_STILL_STEPS {
            match self.goal {
                FingerGoal::Open if readings.finger_gap >= FINGER_OPEN_GAP - 0.005 => Outcome::Opened,
                FingerGoal::Closed if readings.finger_forces.iter().all(|f| *f >= FINGER_ENTER) => {
                    Outcome::Gripped { forces: readings.finger_forces }
                }
                FingerGoal::Closed if readings.finger_gap < FINGER_EMPTY_GAP => Outcome::ClosedEmpty,
                _ => Outcome::Stalled { opening: readings.finger_gap },
            }
        } else if task.elapsed > FINGER_TIMEOUT {
            Outcome::TimedOut
        } else {
            return None;
        };
        let id = task.id;
        self.task = None;
        Some((id, outcome))
    }
}

/// Top pan/tilt rate of the eye (rad/s).
pub const EYE_MAX_RATE: f64 = 2.0;
/// A `LookAt` is done when both angles are this close to the goal (rad): 0.2°.
const EYE_GAZE_TOLERANCE: f64 = 0.0035;
/// Tracking is locked when the gaze is this close to the seen block (rad): 1°.
const EYE_LOCK_TOLERANCE: f64 = 0.0175;
/// Tracking gives up reporting (but keeps looking) after this long without seeing the block (s).
const EYE_FIND_TIMEOUT: f64 = 2.0;
const EYE_LOOK_TIMEOUT: f64 = 4.0;

/// Pan (azimuth about Z, from +X) and tilt (elevation, negative = down) of a direction.
pub fn gaze_angles(direction: Vec3) -> [f64; 2] {
    let horizontal = (direction[0] * direction[0] + direction[1] * direction[1]).sqrt();
    [direction[1].atan2(direction[0]), direction[2].atan2(horizontal)]
}

/// Unit gaze direction of pan/tilt angles.
pub fn gaze_direction(angles: [f64; 2]) -> Vec3 {
    let [pan, tilt] = angles;
    [tilt.cos() * pan.cos(), tilt.cos() * pan.sin(), tilt.sin()]
}

fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum EyeMode {
    Fixed([f64; 2]),
    Tracking,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum EyeTaskKind {
    LookAt,
    Track,
    Observe,
}

struct EyeTask {
    id: CommandId,
    kind: EyeTaskKind,
    elapsed: f64,
}

/// EYECNT: a pan/tilt camera at [`EYE_MOUNT`] whose gaze turns at a bounded rate.
pub struct EyeController {
    gaze: [f64; 2],
    mode: EyeMode,
    task: Option<EyeTask>,
}

impl EyeController {
    pub(crate) fn new(look_at: Vec3) -> Self {
        let gaze = gaze_angles(sub(look_at, EYE_MOUNT));
        EyeController { gaze, mode: EyeMode::Fixed(gaze), task: None }
    }

    /// Current pan and tilt (rad).
    pub fn gaze(&self) -> [f64; 2] {
        self.gaze
    }

    /// Is the eye following the block?
    pub fn tracking(&self) -> bool {
        self.mode == EyeMode::Tracking
    }

    /// Is a command running?
    pub fn busy(&self) -> bool {
        self.task.is_some()
    }

    pub(crate) fn command(&mut self, id: CommandId, cmd: Command) -> Vec<(CommandId, Outcome)> {
        let mut done = Vec::new();
        if let Some(old) = self.task.take() {
            done.push((old.id, Outcome::Preempted));
        }
        match cmd {
            Command::EyeLookAt { point } => {
                self.mode = EyeMode::Fixed(gaze_angles(sub(point, EYE_MOUNT)));
                self.task = Some(EyeTask { id, kind: EyeTaskKind::LookAt, elapsed: 0.0 });
            }
            Command::EyeTrack => {
                self.mode = EyeMode::Tracking;
                self.task = Some(EyeTask { id, kind: EyeTaskKind::Track, elapsed: 0.0 });
            }
            Command::EyeStopTracking => {
                self.mode = EyeMode::Fixed(self.gaze);
                done.push((id, Outcome::TrackingStopped));
            }
            Command::EyeObserve => {
                self.task = Some(EyeTask { id, kind: EyeTaskKind::Observe, elapsed: 0.0 });
            }
            _ => {}
        }
        done
    }

    fn goal(&self, readings: &Readings) -> [f64; 2] {
        match self.mode {
            EyeMode::Fixed(goal) => goal,
            EyeMode::Tracking => match readings.object_position {
                Some(p) => gaze_angles(sub(p, EYE_MOUNT)),
                None => self.gaze,
            },
        }
    }

    /// Turns the gaze one step toward its goal; `readings` are last step's (what the eye saw).
    pub(crate) fn actuate(&mut self, readings: &Readings) {
        let goal = self.goal(readings);
        let max_step = EYE_MAX_RATE * DT;
        for (angle, goal) in self.gaze.iter_mut().zip(goal) {
            let error = wrap_angle(goal - *angle);
            *angle = wrap_angle(*angle + error.clamp(-max_step, max_step));
        }
    }

    pub(crate) fn check(&mut self, readings: &Readings) -> Option<(CommandId, Outcome)> {
        let task = self.task.as_mut()?;
        task.elapsed += DT;
        let off_goal = |goal: [f64; 2], gaze: [f64; 2]| {
            wrap_angle(goal[0] - gaze[0]).abs().max(wrap_angle(goal[1] - gaze[1]).abs())
        };
        let outcome = match task.kind {
            EyeTaskKind::Observe => Outcome::Observed { position: readings.object_position },
            EyeTaskKind::LookAt => match self.mode {
                EyeMode::Fixed(goal) if off_goal(goal, self.gaze) <= EYE_GAZE_TOLERANCE => Outcome::Gazing,
                _ if task.elapsed > EYE_LOOK_TIMEOUT => Outcome::TimedOut,
                _ => return None,
            },
            EyeTaskKind::Track => match readings.object_position {
                Some(p) if off_goal(gaze_angles(sub(p, EYE_MOUNT)), self.gaze) <= EYE_LOCK_TOLERANCE => {
                    Outcome::Locked { position: p }
                }
                _ if task.elapsed > EYE_FIND_TIMEOUT => Outcome::NotFound,
                _ => return None,
            },
        };
        let id = task.id;
        self.task = None;
        Some((id, outcome))
    }
}
