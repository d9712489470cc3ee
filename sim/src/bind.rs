//! The control tasks of the paper's Fig. 5 (FINGCNT, ARMCNT, EYECNT) as the runtime's
//! [`Hardware`], all three over one shared [`Scene`].
//!
//! The scene lives in a [`Rig`] behind `Rc<RefCell<..>>`. Physics is time-driven: whichever
//! binding the runtime calls first at an instant steps the scene (fixed dt 1/240 s) up to the
//! runtime's clock, and the completions of that step are kept in the rig until the binding that
//! issued the command takes them. No wall clock is read anywhere.
//!
//! Events map to scene commands by signal name; acks and sensor messages are built from the
//! program's own declarations (field names, enum variants by name), so a program whose vocabulary
//! does not match the scene fails at start with a clear error instead of sending wrong values.
//!
//! Failure policy: an arm move that ends `Unreachable` or `TimedOut`, a track that finds nothing,
//! and any `Preempted` command are not acknowledged: the sender's ack timeout is its error path
//! (the program declares one on every control event). A close that stalls part-way *is*
//! acknowledged (`Closed` with the opening): the sensors then tell TOP what happened, which
//! recovers faster than a timeout.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::rc::Rc;

use prodc_ir::{Program, SignalId, Type, Value};
use prodc_runtime::{Hardware, HardwareCtx, Request};

use crate::config::{DT, Vec3};
use crate::controllers::{Command, CommandId, Completion, ControllerKind, Outcome};
use crate::perception::{HandObject, ObjectMotion, Reaction};
use crate::scene::Scene;

/// How often a sensor message is re-posted when nothing changed (µs).
pub const SENSOR_REFRESH_US: u64 = 200_000;

/// The scene shared by the three control tasks, and the completions not yet taken.
pub struct Rig {
    scene: Scene,
    /// Physics steps taken since time zero.
    steps: u64,
    /// Completions waiting for the binding that issued the command.
    completions: Vec<Completion>,
    /// The block's position as the eye last saw it since observation started.
    last_seen: Option<Vec3>,
}

/// The rig as the bindings and the mission driver share it.
pub type SharedRig = Rc<RefCell<Rig>>;

impl Rig {
    pub fn new(scene: Scene) -> Rig {
        Rig { scene, steps: 0, completions: Vec::new(), last_seen: None }
    }

    pub fn shared(scene: Scene) -> SharedRig {
        Rc::new(RefCell::new(Rig::new(scene)))
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// Steps the scene to the runtime time `now_us` (rounded to the nearest physics step, since
    /// the runtime's 240 Hz ticks fall on whole microseconds).
    pub fn advance_to(&mut self, now_us: u64) {
        let target = (u128::from(now_us) * 240 + 500_000) / 1_000_000;
        let target = u64::try_from(target).unwrap_or(u64::MAX);
        debug_assert!((DT * 240.0 - 1.0).abs() < 1e-12, "the rig assumes a 240 Hz scene");
        while self.steps < target {
            let done = self.scene.step();
            self.completions.extend(done);
            self.steps += 1;
            if self.scene.eye().tracking()
                && let Some(p) = self.scene.readings().object_position
            {
                self.last_seen = Some(p);
            }
        }
    }

    fn take(&mut self, controller: ControllerKind) -> Vec<Completion> {
        let (mine, others) = std::mem::take(&mut self.completions)
            .into_iter()
            .partition(|c: &Completion| c.controller == controller);
        self.completions = others;
        mine
    }

    fn command(&mut self, command: Command) -> Result<CommandId, String> {
        self.scene.command(command).map_err(|e| e.to_string())
    }
}

/// A value for a message or ack field, before it is typed against the program.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Raw {
    Variant(&'static str),
    Float(f64),
    Bool(bool),
    Vec3(Vec3),
}

/// Builds the arguments of `signal` from named raw values, in the signal's field order. Every
/// field must be given, with a matching type; an enum field takes the variant of that name.
fn build_args(program: &Program, signal: SignalId, values: &[(&str, Raw)]) -> Result<Vec<Value>, String> {
    let def = program.signals.get(signal.index()).ok_or("unknown signal id")?;
    let mut args = Vec::with_capacity(def.fields.len());
    for field in &def.fields {
        let raw =
            values.iter().find(|(name, _)| *name == field.name).map(|(_, raw)| *raw).ok_or_else(|| {
                format!("`{}` has a field `{}` the simulator does not provide", def.name, field.name)
            })?;
        let value = match (field.ty, raw) {
            (Type::Enum(e), Raw::Variant(variant)) => {
                let enum_def = program.enums.get(e.index()).ok_or("unknown enum id")?;
                let index = enum_def.variants.iter().position(|v| v == variant).ok_or_else(|| {
                    format!(
                        "`{}.{}` is of enum `{}`, which has no variant `{variant}` (it has {})",
                        def.name,
                        field.name,
                        enum_def.name,
                        enum_def.variants.join(", ")
                    )
                })?;
                Value::Enum(e, u16::try_from(index).map_err(|_| "enum too large")?)
            }
            (Type::Float, Raw::Float(x)) => Value::Float(x),
            (Type::Bool, Raw::Bool(b)) => Value::Bool(b),
            (Type::Vec3, Raw::Vec3(v)) => Value::Vec3(v),
            (ty, raw) => {
                return Err(format!(
                    "`{}.{}` is declared {ty:?}, but the simulator gives {raw:?}",
                    def.name, field.name
                ));
            }
        };
        args.push(value);
    }
    Ok(args)
}

fn signal(ctx: &HardwareCtx<'_>, name: &str) -> Result<SignalId, String> {
    ctx.signal_id(name).ok_or_else(|| format!("{}: the program declares no signal `{name}`", ctx.task_name()))
}

fn float_arg(args: &[Value], index: usize) -> Option<f64> {
    match args.get(index) {
        Some(Value::Float(x)) => Some(*x),
        Some(Value::Int(i)) => Some(*i as f64),
        _ => None,
    }
}

fn vec_arg(args: &[Value], index: usize) -> Option<Vec3> {
    match args.get(index) {
        Some(Value::Vec3(v)) => Some(*v),
        _ => None,
    }
}

/// Which of the three control tasks a binding serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Finger,
    Arm,
    Eye,
}

impl Role {
    fn controller(self) -> ControllerKind {
        match self {
            Role::Finger => ControllerKind::Finger,
            Role::Arm => ControllerKind::Arm,
            Role::Eye => ControllerKind::Eye,
        }
    }

    /// The binding name the program's control task has (its name, by default).
    pub fn binding_name(self) -> &'static str {
        match self {
            Role::Finger => "FINGCNT",
            Role::Arm => "ARMCNT",
            Role::Eye => "EYECNT",
        }
    }

    fn message(self) -> &'static str {
        match self {
            Role::Finger => "FingerState",
            Role::Arm => "WristState",
            Role::Eye => "VisionState",
        }
    }
}

/// What an outstanding command acknowledges when it completes.
#[derive(Clone, Copy, Debug)]
struct Outstanding {
    request: u64,
    /// The event that asked for it, by name (the ack is looked up from it).
    event: &'static str,
}

/// One control task bound to the shared rig.
pub struct SimHardware {
    rig: SharedRig,
    role: Role,
    outstanding: BTreeMap<CommandId, Outstanding>,
    /// When the sensor message was last posted, and its discrete values (variants, flags).
    last_post: Option<(u64, Vec<Raw>)>,
}

impl SimHardware {
    pub fn new(rig: SharedRig, role: Role) -> SimHardware {
        SimHardware { rig, role, outstanding: BTreeMap::new(), last_post: None }
    }

    /// The three bindings over one rig: (binding name, hardware).
    pub fn all(rig: &SharedRig) -> Vec<(&'static str, SimHardware)> {
        [Role::Finger, Role::Arm, Role::Eye]
            .into_iter()
            .map(|role| (role.binding_name(), SimHardware::new(Rc::clone(rig), role)))
            .collect()
    }

    /// The sensor message's named values, from the scene's facts and readings.
    fn sensor_values(&self) -> Vec<(&'static str, Raw)> {
        let rig = self.rig.borrow();
        let facts = rig.scene.facts();
        let readings = rig.scene.readings();
        let reaction = |r: Reaction| match r {
            Reaction::Reaction => Raw::Variant("reaction"),
            Reaction::Free => Raw::Variant("free"),
        };
        match self.role {
            Role::Finger => vec![
                ("state", reaction(facts.finger)),
                ("force", Raw::Float(readings.finger_forces[0].min(readings.finger_forces[1]))),
            ],
            Role::Arm => vec![("state", reaction(facts.wrist)), ("force", Raw::Float(readings.wrist_load))],
            Role::Eye => {
                // `seen`: the eye is locked on and has a position for the block (current, or the
                // last one while the hand hides it); before observation starts, nothing is seen.
                let seen = rig.scene.eye().tracking() && rig.last_seen.is_some();
                vec![
                    (
                        "hand",
                        Raw::Variant(match facts.hand_object {
                            HandObject::Overlap => "overlap",
                            HandObject::Separate => "separate",
                        }),
                    ),
                    (
                        "object",
                        Raw::Variant(match facts.object {
                            ObjectMotion::Move => "moving",
                            ObjectMotion::Stop => "stopped",
                        }),
                    ),
                    ("place", Raw::Variant(if facts.destination { "destination" } else { "elsewhere" })),
                    ("support", Raw::Variant(if facts.supported { "on_table" } else { "lifted" })),
                    ("object_pos", Raw::Vec3(rig.last_seen.unwrap_or([0.0; 3]))),
                    ("seen", Raw::Bool(seen)),
                ]
            }
        }
    }

    /// Posts the sensor message when its facts changed or the refresh period passed. Forces
    /// and positions are carried along but do not count as a change (they vary every step); the
    /// message is only built when it is due.
    fn post_sensors(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String> {
        let values = self.sensor_values();
        let discrete: Vec<Raw> = values
            .iter()
            .map(|(_, raw)| *raw)
            .filter(|raw| matches!(raw, Raw::Variant(_) | Raw::Bool(_)))
            .collect();
        let now = ctx.now_us();
        let due = match &self.last_post {
            None => true,
            Some((at, previous)) => *previous != discrete || now.saturating_sub(*at) >= SENSOR_REFRESH_US,
        };
        if due {
            let message = signal(ctx, self.role.message())?;
            let args = build_args(ctx.program(), message, &values)?;
            ctx.post(message, args);
            self.last_post = Some((now, discrete));
        }
        Ok(())
    }

    fn issue(&mut self, command: Command, request: u64, event: &'static str) -> Result<(), String> {
        let id = self.rig.borrow_mut().command(command)?;
        self.outstanding.insert(id, Outstanding { request, event });
        Ok(())
    }

    /// The ack for a finished command, if it is acknowledged: (ack name, named values).
    fn ack_for(&self, event: &str, outcome: Outcome) -> Option<(&'static str, Vec<(&'static str, Raw)>)> {
        let gap = || Raw::Float(self.rig.borrow().scene.readings().finger_gap);
        match (event, outcome) {
            ("MoveTo", Outcome::Reached { position }) => {
                Some(("MoveDone", vec![("pos", Raw::Vec3(position))]))
            }
            ("Close", Outcome::Gripped { .. } | Outcome::ClosedEmpty | Outcome::Stalled { .. }) => {
                Some(("Closed", vec![("width", gap())]))
            }
            ("Open", Outcome::Opened) => Some(("Opened", vec![("width", gap())])),
            ("ObservationStart", Outcome::Locked { .. }) => Some(("ObservationStarted", vec![])),
            ("ObservationEnd", Outcome::TrackingStopped) => Some(("ObservationEnded", vec![])),
            ("Locate", Outcome::Observed { position }) => {
                let last = self.rig.borrow().last_seen;
                let pos = position.or(last);
                Some((
                    "Located",
                    vec![("pos", Raw::Vec3(pos.unwrap_or([0.0; 3]))), ("seen", Raw::Bool(pos.is_some()))],
                ))
            }
            _ => None,
        }
    }
}

impl Hardware for SimHardware {
    fn start(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String> {
        self.outstanding.clear();
        self.last_post = None;
        self.rig.borrow_mut().advance_to(ctx.now_us());
        // Check the program's vocabulary for every signal this role uses, so a mismatch fails
        // loudly at start rather than on the first command.
        let (events, acks): (&[&str], &[&str]) = match self.role {
            Role::Finger => (&["Close", "Open"], &["Closed", "Opened"]),
            Role::Arm => (&["MoveTo"], &["MoveDone"]),
            Role::Eye => (
                &["ObservationStart", "ObservationEnd", "Locate"],
                &["ObservationStarted", "ObservationEnded", "Located"],
            ),
        };
        for name in events.iter().chain(acks) {
            signal(ctx, name)?;
        }
        self.post_sensors(ctx)
    }

    fn on_event(
        &mut self,
        request: Request,
        args: &[Value],
        ctx: &mut HardwareCtx<'_>,
    ) -> Result<(), String> {
        self.rig.borrow_mut().advance_to(ctx.now_us());
        let name = ctx.signal_name(request.signal).to_string();
        let bad = |what: &str| format!("{}: `{name}` needs {what}", ctx.task_name());
        match (self.role, name.as_str()) {
            (Role::Arm, "MoveTo") => {
                let target = vec_arg(args, 0).ok_or_else(|| bad("a vec3 target"))?;
                self.issue(Command::ArmMoveTo { target }, request.id, "MoveTo")
            }
            (Role::Finger, "Close") => {
                // The gripper squeezes with its fixed spring force; `force` is accepted as the
                // program's request but the scene has no force command.
                float_arg(args, 0).ok_or_else(|| bad("a float force"))?;
                self.issue(Command::FingerClose, request.id, "Close")
            }
            (Role::Finger, "Open") => self.issue(Command::FingerOpen, request.id, "Open"),
            (Role::Eye, "ObservationStart") => {
                self.rig.borrow_mut().last_seen = None;
                self.issue(Command::EyeTrack, request.id, "ObservationStart")
            }
            (Role::Eye, "ObservationEnd") => {
                self.issue(Command::EyeStopTracking, request.id, "ObservationEnd")
            }
            (Role::Eye, "Locate") => self.issue(Command::EyeObserve, request.id, "Locate"),
            _ => Err(format!("{} cannot handle event `{name}`", ctx.task_name())),
        }
    }

    fn tick(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String> {
        let completions = {
            let mut rig = self.rig.borrow_mut();
            rig.advance_to(ctx.now_us());
            rig.take(self.role.controller())
        };
        for done in completions {
            let Some(outstanding) = self.outstanding.remove(&done.id) else { continue };
            if let Some((ack, values)) = self.ack_for(outstanding.event, done.outcome) {
                let ack = signal(ctx, ack)?;
                let args = build_args(ctx.program(), ack, &values)?;
                ctx.ack(outstanding.request, ack, args);
            }
        }
        self.post_sensors(ctx)
    }

    fn stop(&mut self, _now_us: u64) {
        self.outstanding.clear();
        let mut rig = self.rig.borrow_mut();
        // Stop moving: a cancelled or failed arm task must not leave the arm driving.
        if self.role == Role::Arm {
            let _ = rig.command(Command::ArmStop);
        }
    }
}
