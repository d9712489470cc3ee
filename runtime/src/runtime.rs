//! The Supervisor and the task runtime: TMDB, Post-office, scheduling, state machines, faults.
//!
//! Everything runs on one simulated clock in integer microseconds. Each level has its own rate;
//! tick `k` of a level running at `hz` falls at `k * 1_000_000 / hz` µs (no accumulated
//! rounding). At an instant where several levels are due they run conscious, unconscious,
//! control, and within a level by task id. On its turn a task handles the signals that were in
//! its inbox when the turn began (each run to completion), then its expired ack timeouts, then
//! at most one `after` timer.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

use prodc_ir::eval::{self, Effect, Env, EvalError};
use prodc_ir::{
    Action, FieldId, FnId, Level, Program, RestartPolicy, SignalId, SignalKind, SlotId, StateId, TaskId,
    TaskVarId, TemplateId, Trigger, Type, Value, VarId,
};

use crate::hardware::{Hardware, HardwareCtx, HardwareOutput, Request};
use crate::production::{Firing, ProductionSystem};
use crate::tmdb::{Status, TaskRecord, Tmdb};
use crate::trace::{TraceEntry, TraceKind, to_jsonl};
use crate::transport::{Endpoint, Envelope, InProcess, Transport, TransportError};

/// The node of a task that [`Config::nodes`] does not place.
pub const LOCAL_NODE: &str = "local";

/// How the runtime is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Tick rates in Hz, by level: conscious, unconscious, control.
    pub rates_hz: [u32; 3],
    /// Signals a task's inbox holds; one more is refused with an error to its sender.
    pub inbox_capacity: usize,
    /// Task name → node name. Tasks not listed run on [`LOCAL_NODE`].
    pub nodes: BTreeMap<String, String>,
    /// Consecutive `done` transitions one signal may cause before the task is failed (a `done`
    /// cycle would otherwise never return).
    pub max_done_chain: usize,
}

impl Default for Config {
    fn default() -> Config {
        Config { rates_hz: [20, 60, 240], inbox_capacity: 64, nodes: BTreeMap::new(), max_done_chain: 64 }
    }
}

impl Config {
    pub fn rate_hz(&self, level: Level) -> u32 {
        self.rates_hz[level_index(level)]
    }
}

fn level_index(level: Level) -> usize {
    match level {
        Level::Conscious => 0,
        Level::Unconscious => 1,
        Level::Control => 2,
    }
}

const LEVELS: [Level; 3] = [Level::Conscious, Level::Unconscious, Level::Control];

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RuntimeError {
    #[error("invalid program: {0}")]
    InvalidProgram(String),
    #[error("bad configuration: {0}")]
    Config(String),
    #[error("unknown task `{0}`")]
    UnknownTask(String),
    #[error("unknown signal `{0}`")]
    UnknownSignal(String),
    /// The communication rule or a capacity forbids it; the trace has a `refused` entry.
    #[error("refused: {0}")]
    Refused(String),
    #[error("task `{0}` is not running (status {1:?})")]
    NotRunning(String, Status),
    #[error("task `{0}` is already running (status {1:?})")]
    AlreadyRunning(String, Status),
    #[error("task `{0}` cannot start while its parent `{1}` is not running")]
    ParentNotRunning(String, String),
    #[error("the runtime has not been started")]
    NotStarted,
    #[error("the runtime was already started")]
    AlreadyStarted,
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// A host function, callable from expressions (`f(x)`) and actions (`call f(x)`).
pub type HostFunction = Box<dyn Fn(&[Value]) -> Result<Value, String>>;

/// An event a task accepted: what `ack` answers.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Incoming {
    id: u64,
    from: Endpoint,
    signal: SignalId,
}

/// An event a task sent and whose ack it awaits.
#[derive(Clone, Debug)]
struct Pending {
    signal: SignalId,
    to: TaskId,
    args: Vec<Value>,
    deadline_us: Option<u64>,
    /// Set when the receiver stopped: the request times out at once, for this reason.
    abandoned: Option<String>,
}

impl Pending {
    /// Why the request times out: its receiver stopped, or its deadline passed.
    fn timeout_reason(&self) -> String {
        self.abandoned.clone().unwrap_or_else(|| "not acknowledged in time".into())
    }
}

/// The requests of `pending` that time out at `now` (deadline passed or receiver stopped), in
/// request order.
fn due_requests(pending: &BTreeMap<u64, Pending>, now: u64) -> Vec<u64> {
    pending
        .iter()
        .filter(|(_, p)| p.abandoned.is_some() || p.deadline_us.is_some_and(|d| d <= now))
        .map(|(id, _)| *id)
        .collect()
}

/// The signal that triggered a handler or transition: `data.field` reads it.
#[derive(Clone, Debug)]
struct Data {
    args: Vec<Value>,
}

#[derive(Default)]
struct TaskRt {
    vars: Vec<Value>,
    state: Option<StateId>,
    entered_at_us: u64,
    current_request: Option<Incoming>,
    inbox: VecDeque<Envelope>,
    pending: BTreeMap<u64, Pending>,
    /// For control tasks: events received and not yet acknowledged, by request id.
    open_requests: BTreeMap<u64, Incoming>,
    restart_due: bool,
    /// Children whose failure the Supervisor reported and this task has not yet handled
    /// (`on failed CHILD`), in order of failure.
    failed_children: VecDeque<TaskId>,
}

/// What a signal did to a task.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Handled {
    Nothing,
    /// Only task-level handlers ran.
    Handler,
    /// A transition was taken (handlers may have run before it).
    Transition,
}

/// Who asked for an effect. A refusal is always traced; what else happens depends on it:
/// the API caller gets an `Err` for every refusal, while task code fails only for a breach of
/// the communication rule (a programming error). An undeliverable event (receiver not running,
/// inbox full) becomes an immediate timeout of the request at the sending task, which its
/// `on timeout` transitions handle; an undeliverable ack or message is traced and dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Origin {
    Task,
    Api,
}

/// Why an effect was refused.
enum Refusal {
    /// The communication rule (or a type) forbids it.
    Breach(String),
    /// It is allowed but cannot be delivered now.
    Undeliverable(String),
}

/// What evaluating one task action yields.
enum Step {
    Effect(Effect),
    Rewrite(TemplateId, Vec<(SlotId, Value)>),
    Insert(TemplateId, Vec<(SlotId, Value)>),
    Halt,
}

/// An ack that reached the Supervisor (answering an event sent through [`Runtime::send`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SupervisorAck {
    pub request: u64,
    pub signal: SignalId,
    pub from: TaskId,
    pub args: Vec<Value>,
    pub at_us: u64,
}

/// An event sent through [`Runtime::send`] whose ack did not come in time, or whose receiver
/// stopped before answering.
#[derive(Clone, Debug, PartialEq)]
pub struct SupervisorTimeout {
    pub request: u64,
    pub signal: SignalId,
    pub to: TaskId,
    pub reason: String,
    pub at_us: u64,
}

/// The Supervisor: holds the TMDB and the Post-office, runs every task on the simulated clock.
pub struct Runtime {
    program: Arc<Program>,
    config: Config,
    now_us: u64,
    started: bool,
    tmdb: Tmdb,
    tasks: Vec<TaskRt>,
    by_level: [Vec<TaskId>; 3],
    level_ticks: [u64; 3],
    transport: Box<dyn Transport>,
    hardware: BTreeMap<String, Box<dyn Hardware>>,
    hardware_owner: BTreeMap<String, TaskId>,
    production: BTreeMap<TaskId, Box<dyn ProductionSystem>>,
    functions: BTreeMap<String, HostFunction>,
    next_id: u64,
    trace: Vec<TraceEntry>,
    supervisor_acks: Vec<SupervisorAck>,
    /// Events the Supervisor sent and whose acks it awaits, by request id.
    supervisor_pending: BTreeMap<u64, Pending>,
    supervisor_timeouts: Vec<SupervisorTimeout>,
    used_routes: BTreeSet<(String, String, &'static str)>,
}

impl Runtime {
    /// Steps ① and ② of the start-up (Sec. III): the Supervisor starts and writes every task's
    /// information into the TMDB. Nothing runs until [`Runtime::start`].
    pub fn new(program: Arc<Program>, config: Config) -> Result<Runtime, RuntimeError> {
        Runtime::with_transport(program, config, Box::new(InProcess::new()))
    }

    pub fn with_transport(
        program: Arc<Program>,
        config: Config,
        transport: Box<dyn Transport>,
    ) -> Result<Runtime, RuntimeError> {
        validate_program(&program).map_err(RuntimeError::InvalidProgram)?;
        if config.rates_hz.contains(&0) {
            return Err(RuntimeError::Config("every level needs a rate above 0 Hz".into()));
        }
        if config.inbox_capacity == 0 {
            return Err(RuntimeError::Config("the inbox capacity must be at least 1".into()));
        }
        if let Some(name) = config.nodes.keys().find(|n| program.task_by_name(n).is_none()) {
            return Err(RuntimeError::Config(format!("`nodes` places unknown task `{name}`")));
        }
        let mut rt = Runtime {
            tasks: (0..program.tasks.len()).map(|_| TaskRt::default()).collect(),
            by_level: Default::default(),
            program,
            config,
            now_us: 0,
            started: false,
            tmdb: Tmdb::default(),
            level_ticks: [0; 3],
            transport,
            hardware: BTreeMap::new(),
            hardware_owner: BTreeMap::new(),
            production: BTreeMap::new(),
            functions: BTreeMap::new(),
            next_id: 1,
            trace: Vec::new(),
            supervisor_acks: Vec::new(),
            supervisor_pending: BTreeMap::new(),
            supervisor_timeouts: Vec::new(),
            used_routes: BTreeSet::new(),
        };
        rt.log_supervisor(TraceKind::SupervisorStart { tasks: rt.program.tasks.len() });
        let program = Arc::clone(&rt.program);
        for (i, task) in program.tasks.iter().enumerate() {
            let node = rt.config.nodes.get(&task.name).cloned().unwrap_or_else(|| LOCAL_NODE.to_string());
            let parent = task.parent.map(|p| program.task(p).name.clone());
            rt.tmdb.records.push(TaskRecord {
                name: task.name.clone(),
                level: task.level.name().to_string(),
                parent: parent.clone(),
                children: task.children.iter().map(|c| program.task(*c).name.clone()).collect(),
                node: node.clone(),
                state: None,
                status: Status::Registered,
                last_activity_us: 0,
                restarts: 0,
                failure: None,
            });
            rt.by_level[level_index(task.level)].push(TaskId(i as u32));
            rt.log(
                TaskId(i as u32),
                TraceKind::TmdbWrite { level: task.level.name().to_string(), parent, node },
            );
        }
        Ok(rt)
    }

    /// Binds a hardware implementation to the control tasks whose binding (or name) is `name`.
    pub fn bind_hardware(&mut self, name: &str, hardware: Box<dyn Hardware>) {
        self.hardware.insert(name.to_string(), hardware);
    }

    /// The hardware each control task needs bound: (task, binding name), in task order.
    pub fn bindings(&self) -> Vec<(String, String)> {
        (0..self.program.tasks.len() as u32)
            .map(TaskId)
            .filter(|t| self.program.task(*t).level == Level::Control)
            .map(|t| (self.program.task(t).name.clone(), self.binding(t)))
            .collect()
    }

    /// Gives the conscious task `task` its production system.
    pub fn set_production_system(
        &mut self,
        task: &str,
        system: Box<dyn ProductionSystem>,
    ) -> Result<(), RuntimeError> {
        let id = self.task_id(task)?;
        self.production.insert(id, system);
        Ok(())
    }

    /// Provides the declared host function `name`.
    pub fn register_function(&mut self, name: &str, f: HostFunction) {
        self.functions.insert(name.to_string(), f);
    }

    /// Steps ③ to ⑤ of the start-up: every node starts, then each root task (TOP) executes, and
    /// each task starts its children as it starts.
    pub fn start(&mut self) -> Result<(), RuntimeError> {
        if self.started {
            return Err(RuntimeError::AlreadyStarted);
        }
        self.started = true;
        let nodes: BTreeSet<String> = self.tmdb.records.iter().map(|r| r.node.clone()).collect();
        for node in nodes {
            self.transport.add_node(&node)?;
            self.log_supervisor(TraceKind::NodeStart { node });
        }
        let roots: Vec<TaskId> = (0..self.program.tasks.len() as u32)
            .map(TaskId)
            .filter(|t| self.program.task(*t).parent.is_none())
            .collect();
        for root in roots {
            self.launch(root);
        }
        Ok(())
    }

    pub fn program(&self) -> &Arc<Program> {
        &self.program
    }
    pub fn now_us(&self) -> u64 {
        self.now_us
    }
    pub fn tmdb(&self) -> &Tmdb {
        &self.tmdb
    }
    /// The TMDB row of the task named `name`.
    pub fn query(&self, name: &str) -> Option<&TaskRecord> {
        self.tmdb.query(name)
    }
    pub fn trace(&self) -> &[TraceEntry] {
        &self.trace
    }
    pub fn trace_jsonl(&self) -> String {
        to_jsonl(&self.trace)
    }
    /// Acks that answered events sent through [`Runtime::send`].
    pub fn supervisor_acks(&self) -> &[SupervisorAck] {
        &self.supervisor_acks
    }
    /// Events sent through [`Runtime::send`] that timed out, as tasks' requests do.
    pub fn supervisor_timeouts(&self) -> &[SupervisorTimeout] {
        &self.supervisor_timeouts
    }
    /// Every (sender, receiver, kind) that carried at least one signal so far.
    pub fn used_routes(&self) -> &BTreeSet<(String, String, &'static str)> {
        &self.used_routes
    }
    /// The value of a task variable, by name.
    pub fn task_var(&self, task: &str, var: &str) -> Option<&Value> {
        let id = self.program.task_by_name(task)?;
        let index = self.program.task(id).vars.iter().position(|v| v.name == var)?;
        self.tasks[id.index()].vars.get(index)
    }

    /// The Supervisor sends event `event` to task `to` ("send the data to another task").
    /// The Supervisor stands outside the hierarchy, so any task may receive it; the ack comes
    /// back to [`Runtime::supervisor_acks`]. Returns the request id.
    pub fn send(&mut self, to: &str, event: &str, args: Vec<Value>) -> Result<u64, RuntimeError> {
        if !self.started {
            return Err(RuntimeError::NotStarted);
        }
        let to = self.task_id(to)?;
        let signal =
            self.program.signal_by_name(event).ok_or_else(|| RuntimeError::UnknownSignal(event.into()))?;
        self.send_event(Endpoint::Supervisor, signal, to, args, Origin::Api).map_err(RuntimeError::Refused)
    }

    /// Performs `effect` as if task `from` had run it, for tools and tests. A refusal is traced
    /// and returned; unlike a refusal in the task's own actions it does not fail the task.
    pub fn inject(&mut self, from: &str, effect: Effect) -> Result<(), RuntimeError> {
        if !self.started {
            return Err(RuntimeError::NotStarted);
        }
        let id = self.task_id(from)?;
        let status = self.tmdb.records[id.index()].status;
        if !status.is_live() {
            return Err(RuntimeError::NotRunning(from.into(), status));
        }
        self.apply_effect(id, effect, Origin::Api).map_err(RuntimeError::Refused)
    }

    /// Cancels the task named `name` and its whole subtree (children first). Cancellation is not
    /// failure: the tasks end Cancelled, no restart policy applies, and the outstanding requests
    /// other tasks sent them time out at once. Returns the cancelled tasks, in cancel order.
    pub fn terminate(&mut self, name: &str) -> Result<Vec<String>, RuntimeError> {
        let id = self.task_id(name)?;
        let status = self.tmdb.records[id.index()].status;
        if !status.is_live() {
            return Err(RuntimeError::NotRunning(name.into(), status));
        }
        let mut cancelled = Vec::new();
        self.stop_subtree(id, Status::Cancelled, &mut cancelled);
        Ok(cancelled.into_iter().map(|t| self.program.task(t).name.clone()).collect())
    }

    /// Starts the task named `name` again after it stopped (cancelled, terminated or failed),
    /// with its subtree, from its initial variables and state, as at start-up. The task's
    /// parent must be running; a root task can always start. Its restart count is kept.
    pub fn start_task(&mut self, name: &str) -> Result<(), RuntimeError> {
        if !self.started {
            return Err(RuntimeError::NotStarted);
        }
        let id = self.task_id(name)?;
        let status = self.tmdb.records[id.index()].status;
        if status.is_live() {
            return Err(RuntimeError::AlreadyRunning(name.into(), status));
        }
        if let Some(parent) = self.program.task(id).parent
            && !self.tmdb.records[parent.index()].status.is_live()
        {
            return Err(RuntimeError::ParentNotRunning(name.into(), self.program.task(parent).name.clone()));
        }
        self.launch(id);
        Ok(())
    }

    /// Ends the run: every live task is Terminated (children first).
    pub fn shutdown(&mut self) {
        let roots: Vec<TaskId> = (0..self.tasks.len() as u32)
            .map(TaskId)
            .filter(|t| self.program.task(*t).parent.is_none())
            .collect();
        let mut stopped = Vec::new();
        for root in roots {
            let status = self.tmdb.records[root.index()].status;
            if status.is_live() || status == Status::Registered {
                self.stop_subtree(root, Status::Terminated, &mut stopped);
            }
        }
    }

    /// The Supervisor's requests time out as tasks' do: at their deadline, or at once when the
    /// receiver stopped. Each is traced (`timeout`, subject `supervisor`) and kept.
    fn expire_supervisor_requests(&mut self) {
        let now = self.now_us;
        for id in due_requests(&self.supervisor_pending, now) {
            let Some(p) = self.supervisor_pending.remove(&id) else { continue };
            let reason = p.timeout_reason();
            let signal = self.program.signal(p.signal).name.clone();
            self.log_supervisor(TraceKind::Timeout { id, signal, reason: reason.clone() });
            self.supervisor_timeouts.push(SupervisorTimeout {
                request: id,
                signal: p.signal,
                to: p.to,
                reason,
                at_us: now,
            });
        }
    }

    /// The time of the next tick of any level.
    pub fn next_tick_us(&self) -> u64 {
        LEVELS.iter().map(|l| self.tick_time(*l)).min().unwrap_or(u64::MAX)
    }

    fn tick_time(&self, level: Level) -> u64 {
        let i = level_index(level);
        let t = u128::from(self.level_ticks[i]) * 1_000_000 / u128::from(self.config.rates_hz[i]);
        u64::try_from(t).unwrap_or(u64::MAX)
    }

    /// Advances the clock to the next tick and runs every level due then. Returns the time.
    pub fn step(&mut self) -> Result<u64, RuntimeError> {
        if !self.started {
            return Err(RuntimeError::NotStarted);
        }
        let now = self.next_tick_us();
        self.now_us = self.now_us.max(now);
        for level in LEVELS {
            if self.tick_time(level) != now {
                continue;
            }
            let tasks = self.by_level[level_index(level)].clone();
            for t in tasks {
                self.turn(t);
            }
            self.level_ticks[level_index(level)] += 1;
        }
        self.expire_supervisor_requests();
        Ok(now)
    }

    /// Runs every tick up to and including `t_us`, then sets the clock to `t_us`.
    pub fn run_until(&mut self, t_us: u64) -> Result<(), RuntimeError> {
        while self.next_tick_us() <= t_us {
            self.step()?;
        }
        self.now_us = self.now_us.max(t_us);
        Ok(())
    }

    // ----- start, stop, fail ---------------------------------------------------------------

    fn launch(&mut self, t: TaskId) {
        let program = Arc::clone(&self.program);
        let task = program.task(t);
        let attempt = self.tmdb.records[t.index()].restarts;
        self.set_status(t, Status::Starting);
        self.tmdb.records[t.index()].failure = None;
        self.log(t, TraceKind::TaskStart { attempt });
        let rt = &mut self.tasks[t.index()];
        rt.vars = task.vars.iter().map(|v| v.init.clone()).collect();
        rt.state = None;
        rt.current_request = None;
        rt.pending.clear();
        rt.open_requests.clear();
        rt.restart_due = false;
        rt.failed_children.clear();
        for &child in &task.children {
            self.launch(child);
        }
        let result =
            if task.level == Level::Control { self.start_hardware(t) } else { self.start_machine(t) };
        if let Err(reason) = result {
            self.fail(t, reason);
            return;
        }
        if self.tmdb.records[t.index()].status == Status::Starting {
            self.set_status(t, Status::Running);
            self.log(t, TraceKind::Running);
            if let Err(reason) = self.run_production(t) {
                self.fail(t, reason);
            }
        }
    }

    fn start_machine(&mut self, t: TaskId) -> Result<(), String> {
        if let Some(ps) = self.production.get_mut(&t) {
            ps.reset()?;
        }
        match self.program.task(t).initial {
            Some(initial) => self.enter(t, initial, None, "initial".into(), None),
            None => Ok(()),
        }
    }

    fn binding(&self, t: TaskId) -> String {
        let task = self.program.task(t);
        task.binding.clone().unwrap_or_else(|| task.name.clone())
    }

    fn start_hardware(&mut self, t: TaskId) -> Result<(), String> {
        let name = self.binding(t);
        match self.hardware_owner.get(&name) {
            Some(&owner) if owner != t => {
                return Err(format!(
                    "hardware `{name}` is already driven by `{}`",
                    self.program.task(owner).name
                ));
            }
            _ => {}
        }
        let program = Arc::clone(&self.program);
        let Some(hw) = self.hardware.get_mut(&name) else {
            return Err(format!("no hardware is bound to `{name}`"));
        };
        let mut ctx = HardwareCtx::new(&program, t, self.now_us);
        hw.start(&mut ctx)?;
        self.hardware_owner.insert(name, t);
        self.apply_hardware_outputs(t, ctx.out)
    }

    /// Stops `t` and its live descendants (descendants first) with `status`.
    fn stop_subtree(&mut self, t: TaskId, status: Status, stopped: &mut Vec<TaskId>) {
        let program = Arc::clone(&self.program);
        for &child in &program.task(t).children {
            let child_status = self.tmdb.records[child.index()].status;
            if child_status.is_live() || child_status == Status::Registered {
                self.stop_subtree(child, status, stopped);
            }
            // A failed child waiting for a restart stays down with its parent.
            self.tasks[child.index()].restart_due = false;
        }
        self.set_status(t, status);
        self.tasks[t.index()].restart_due = false;
        let reason = match status {
            Status::Cancelled => {
                self.log(t, TraceKind::Cancelled);
                "cancelled"
            }
            _ => {
                self.log(t, TraceKind::Terminated);
                "terminated"
            }
        };
        self.release(t, reason);
        stopped.push(t);
    }

    /// What every stop has in common: queued signals are reported and dropped, the hardware
    /// stops, and requests others sent to `t` are abandoned (they time out at their senders).
    fn release(&mut self, t: TaskId, reason: &str) {
        let rt = &mut self.tasks[t.index()];
        let dropped = rt.inbox.len();
        rt.inbox.clear();
        rt.failed_children.clear();
        rt.pending.clear();
        rt.open_requests.clear();
        if dropped > 0 {
            self.log(t, TraceKind::Dropped { count: dropped, reason: reason.to_string() });
        }
        if self.program.task(t).level == Level::Control {
            let name = self.binding(t);
            if self.hardware_owner.get(&name) == Some(&t) {
                self.hardware_owner.remove(&name);
                if let Some(hw) = self.hardware.get_mut(&name) {
                    hw.stop(self.now_us);
                }
            }
        }
        let why = format!("receiver {} {reason}", self.program.task(t).name);
        let awaited = self.tasks.iter_mut().flat_map(|o| o.pending.values_mut());
        for p in awaited.chain(self.supervisor_pending.values_mut()) {
            if p.to == t && p.abandoned.is_none() {
                p.abandoned = Some(why.clone());
            }
        }
    }

    /// A task failed: it is marked Failed, its subtree is cancelled, its parent is told, and the
    /// Supervisor schedules a restart if the policy allows one.
    fn fail(&mut self, t: TaskId, reason: String) {
        if !self.tmdb.records[t.index()].status.is_live() {
            return;
        }
        let program = Arc::clone(&self.program);
        let task = program.task(t);
        self.set_status(t, Status::Failed);
        self.tmdb.records[t.index()].failure = Some(reason.clone());
        self.log(t, TraceKind::Failed { reason: reason.clone() });
        let mut stopped = Vec::new();
        for &child in &task.children {
            if self.tmdb.records[child.index()].status.is_live() {
                self.stop_subtree(child, Status::Cancelled, &mut stopped);
            }
        }
        self.release(t, "failed");
        if let Some(parent) = task.parent {
            self.log(parent, TraceKind::ChildFailed { child: task.name.clone(), reason });
            if self.tmdb.records[parent.index()].status.is_live() {
                self.tasks[parent.index()].failed_children.push_back(t);
            }
        }
        if let RestartPolicy::Limit(limit) = task.restart
            && self.tmdb.records[t.index()].restarts < limit
        {
            self.tasks[t.index()].restart_due = true;
        }
    }

    fn restart(&mut self, t: TaskId) {
        let limit = match self.program.task(t).restart {
            RestartPolicy::Limit(n) => n,
            RestartPolicy::Never => 0,
        };
        let record = &mut self.tmdb.records[t.index()];
        record.restarts += 1;
        let attempt = record.restarts;
        self.log(t, TraceKind::Restart { attempt, limit });
        self.launch(t);
    }

    fn set_status(&mut self, t: TaskId, status: Status) {
        let r = &mut self.tmdb.records[t.index()];
        r.status = status;
        r.last_activity_us = self.now_us;
    }

    // ----- a task's turn -------------------------------------------------------------------

    fn turn(&mut self, t: TaskId) {
        if self.tasks[t.index()].restart_due {
            // The parent may have stopped since the failure: then the child stays down.
            let parent_live =
                self.program.task(t).parent.is_none_or(|p| self.tmdb.records[p.index()].status.is_live());
            if parent_live {
                self.restart(t);
            } else {
                self.tasks[t.index()].restart_due = false;
            }
        }
        if self.tmdb.records[t.index()].status != Status::Running {
            return;
        }
        let result = if self.program.task(t).level == Level::Control {
            self.hardware_turn(t)
        } else {
            self.machine_turn(t)
        };
        if let Err(reason) = result {
            self.fail(t, reason);
        }
    }

    fn machine_turn(&mut self, t: TaskId) -> Result<(), String> {
        let queued = self.tasks[t.index()].inbox.len();
        for _ in 0..queued {
            let Some(envelope) = self.tasks[t.index()].inbox.pop_front() else { break };
            self.touch(t);
            self.receive(t, envelope)?;
            self.run_production(t)?;
        }
        // Failures of children the Supervisor reported, before the timeouts those failures
        // cause, so that `on failed CHILD` sees the failure first. Not handling one is not an
        // error: the `child_failed` entry already records that the parent was told.
        while let Some(child) = self.tasks[t.index()].failed_children.pop_front() {
            self.touch(t);
            let label = format!("failed {}", self.program.task(child).name);
            self.dispatch(t, Trigger::ChildFailed(child), None, label)?;
            self.run_production(t)?;
        }
        // Expired requests, in request order.
        for id in due_requests(&self.tasks[t.index()].pending, self.now_us) {
            let Some(p) = self.tasks[t.index()].pending.remove(&id) else { continue };
            let reason = p.timeout_reason();
            let signal_name = self.program.signal(p.signal).name.clone();
            self.log(t, TraceKind::Timeout { id, signal: signal_name.clone(), reason });
            self.touch(t);
            let data = Data { args: p.args };
            let handled =
                self.dispatch(t, Trigger::Timeout(p.signal), Some(data), format!("timeout {signal_name}"))?;
            if handled == Handled::Nothing {
                let state = self.state_name(t);
                self.log(t, TraceKind::Ignored { signal: format!("timeout {signal_name}"), state });
            }
            self.run_production(t)?;
        }
        self.after_timers(t)
    }

    fn after_timers(&mut self, t: TaskId) -> Result<(), String> {
        let Some(state) = self.tasks[t.index()].state else { return Ok(()) };
        let program = Arc::clone(&self.program);
        let in_state_us = self.now_us.saturating_sub(self.tasks[t.index()].entered_at_us);
        let mut best: Option<(u64, usize)> = None;
        for (i, tr) in program.task(t).states[state.index()].transitions.iter().enumerate() {
            let Trigger::After(ms) = tr.trigger else { continue };
            if ms.saturating_mul(1000) > in_state_us || best.is_some_and(|(b, _)| b <= ms) {
                continue;
            }
            if self.guard_holds(t, tr.guard.as_ref(), None)? {
                best = Some((ms, i));
            }
        }
        if let Some((ms, i)) = best {
            self.log(t, TraceKind::Timer { after_ms: ms });
            self.touch(t);
            self.take_transition(t, state, i, None, format!("after {ms}ms"))?;
            self.run_production(t)?;
        }
        Ok(())
    }

    fn touch(&mut self, t: TaskId) {
        self.tmdb.records[t.index()].last_activity_us = self.now_us;
    }

    fn receive(&mut self, t: TaskId, envelope: Envelope) -> Result<(), String> {
        let name = self.program.signal(envelope.signal).name.clone();
        let data = Data { args: envelope.args };
        match envelope.kind {
            SignalKind::Event => {
                let incoming = Incoming { id: envelope.id, from: envelope.from, signal: envelope.signal };
                // The event is the one being handled while its handlers and transition run. It
                // stays the task's current request (what later `ack`s answer) only if it moved
                // the state machine: a task-level handler answers within itself and must not
                // take over the request the current primitive task serves.
                let previous = self.tasks[t.index()].current_request.replace(incoming);
                let label = format!("on {name} #{}", envelope.id);
                let handled = self.dispatch(t, Trigger::Event(envelope.signal), Some(data), label)?;
                if handled != Handled::Transition {
                    self.tasks[t.index()].current_request = previous;
                }
                if handled == Handled::Nothing {
                    let state = self.state_name(t);
                    self.log(t, TraceKind::Ignored { signal: name, state });
                }
            }
            SignalKind::Ack => {
                let id = envelope.reply_to.unwrap_or(0);
                if self.tasks[t.index()].pending.remove(&id).is_none() {
                    self.log(t, TraceKind::LateAck { id, signal: name });
                    return Ok(());
                }
                let label = format!("on ack {name} #{id}");
                if self.dispatch(t, Trigger::Ack(envelope.signal), Some(data), label)? == Handled::Nothing {
                    let state = self.state_name(t);
                    self.log(t, TraceKind::Ignored { signal: format!("ack {name}"), state });
                }
            }
            SignalKind::Message => {
                let label = format!("on message {name}");
                if self.dispatch(t, Trigger::Message(envelope.signal), Some(data), label)? == Handled::Nothing
                {
                    let state = self.state_name(t);
                    self.log(t, TraceKind::Ignored { signal: format!("message {name}"), state });
                }
            }
        }
        Ok(())
    }

    /// Runs the task-level handlers for `trigger`, then the first transition of the current
    /// state whose trigger matches and whose guard holds.
    fn dispatch(
        &mut self,
        t: TaskId,
        trigger: Trigger,
        data: Option<Data>,
        label: String,
    ) -> Result<Handled, String> {
        let program = Arc::clone(&self.program);
        let task = program.task(t);
        let mut handled = Handled::Nothing;
        for handler in task.handlers.iter().filter(|h| h.trigger == trigger) {
            handled = Handled::Handler;
            self.run_actions(t, &handler.actions, data.as_ref())?;
        }
        let Some(state) = self.tasks[t.index()].state else { return Ok(handled) };
        for (i, tr) in task.states[state.index()].transitions.iter().enumerate() {
            if tr.trigger == trigger && self.guard_holds(t, tr.guard.as_ref(), data.as_ref())? {
                self.take_transition(t, state, i, data, label)?;
                return Ok(Handled::Transition);
            }
        }
        Ok(handled)
    }

    fn take_transition(
        &mut self,
        t: TaskId,
        from: StateId,
        index: usize,
        data: Option<Data>,
        label: String,
    ) -> Result<(), String> {
        let program = Arc::clone(&self.program);
        let tr = &program.task(t).states[from.index()].transitions[index];
        self.run_actions(t, &tr.actions, data.as_ref())?;
        self.enter(t, tr.target, Some(from), label, data)
    }

    /// Enters `target`: its entry actions run with the data of the signal that led here, then
    /// `done` transitions are followed.
    fn enter(
        &mut self,
        t: TaskId,
        target: StateId,
        from: Option<StateId>,
        label: String,
        data: Option<Data>,
    ) -> Result<(), String> {
        let program = Arc::clone(&self.program);
        let task = program.task(t);
        let mut from = from;
        let mut target = target;
        let mut label = label;
        for _ in 0..=self.config.max_done_chain {
            self.log(
                t,
                TraceKind::State {
                    from: from.map(|s| task.states[s.index()].name.clone()),
                    to: task.states[target.index()].name.clone(),
                    trigger: label,
                },
            );
            let rt = &mut self.tasks[t.index()];
            rt.state = Some(target);
            rt.entered_at_us = self.now_us;
            self.tmdb.records[t.index()].state = Some(task.states[target.index()].name.clone());
            let state = &task.states[target.index()];
            self.run_actions(t, &state.entry, data.as_ref())?;
            let mut next = None;
            for tr in state.transitions.iter().filter(|tr| tr.trigger == Trigger::Done) {
                if self.guard_holds(t, tr.guard.as_ref(), data.as_ref())? {
                    next = Some(tr);
                    break;
                }
            }
            let Some(tr) = next else { return Ok(()) };
            self.run_actions(t, &tr.actions, data.as_ref())?;
            from = Some(target);
            target = tr.target;
            label = "done".into();
        }
        Err(format!(
            "more than {} consecutive `done` transitions (a done cycle?)",
            self.config.max_done_chain
        ))
    }

    fn guard_holds(
        &self,
        t: TaskId,
        guard: Option<&prodc_ir::Expr>,
        data: Option<&Data>,
    ) -> Result<bool, String> {
        match guard {
            None => Ok(true),
            Some(g) => eval::eval_bool(g, &self.env(t, data)).map_err(|e| format!("guard: {e}")),
        }
    }

    fn state_name(&self, t: TaskId) -> Option<String> {
        self.tasks[t.index()].state.map(|s| self.program.task(t).states[s.index()].name.clone())
    }

    fn env<'a>(&'a self, t: TaskId, data: Option<&'a Data>) -> TaskEnv<'a> {
        TaskEnv {
            program: &self.program,
            vars: &self.tasks[t.index()].vars,
            data,
            functions: &self.functions,
        }
    }

    // ----- actions and effects -------------------------------------------------------------

    fn run_actions(&mut self, t: TaskId, actions: &[Action], data: Option<&Data>) -> Result<(), String> {
        for action in actions {
            // Evaluate first (borrowing the task's variables), then apply (mutating them).
            let step = self.eval_action(t, action, data)?;
            match step {
                Step::Effect(effect) => self.apply_effect(t, effect, Origin::Task)?,
                Step::Rewrite(template, slots) => self.production_of(t)?.rewrite(template, &slots)?,
                Step::Insert(template, slots) => self.production_of(t)?.insert(template, &slots)?,
                Step::Halt => self.production_of(t)?.halt(),
            }
        }
        Ok(())
    }

    fn production_of(&mut self, t: TaskId) -> Result<&mut Box<dyn ProductionSystem>, String> {
        let name = &self.program.task(t).name;
        self.production.get_mut(&t).ok_or_else(|| format!("task `{name}` has no production system"))
    }

    fn eval_action(&self, t: TaskId, action: &Action, data: Option<&Data>) -> Result<Step, String> {
        let env = self.env(t, data);
        let ev = |e: &prodc_ir::Expr| eval::eval(e, &env).map_err(|e| e.to_string());
        let fields = |signal: SignalId, args: &[(FieldId, prodc_ir::Expr)]| -> Result<Vec<Value>, String> {
            let sig = self.program.signals.get(signal.index()).ok_or("unknown signal")?;
            let mut values: Vec<Value> = sig.fields.iter().map(|f| f.default.clone()).collect();
            for (field, e) in args {
                let slot = values
                    .get_mut(field.index())
                    .ok_or_else(|| format!("`{}` has no field #{}", sig.name, field.0))?;
                *slot = ev(e)?;
            }
            Ok(values)
        };
        let slots = |items: &[(SlotId, prodc_ir::Expr)]| -> Result<Vec<(SlotId, Value)>, String> {
            items.iter().map(|(s, e)| Ok((*s, ev(e)?))).collect()
        };
        Ok(match action {
            Action::Send { signal, to, args } => {
                Step::Effect(Effect::Send { signal: *signal, to: *to, args: fields(*signal, args)? })
            }
            Action::Ack { signal, args } => {
                Step::Effect(Effect::Ack { signal: *signal, args: fields(*signal, args)? })
            }
            Action::Post { signal, args } => {
                Step::Effect(Effect::Post { signal: *signal, args: fields(*signal, args)? })
            }
            Action::Set { var, value } => Step::Effect(Effect::Set { var: *var, value: ev(value)? }),
            Action::Call { func, args } => Step::Effect(Effect::Call {
                func: *func,
                args: args.iter().map(ev).collect::<Result<_, _>>()?,
            }),
            Action::Print { parts } => {
                let mut text = String::new();
                for p in parts {
                    match ev(p)? {
                        Value::Str(s) => text.push_str(&s),
                        v => text.push_str(&v.display(&*self.program).to_string()),
                    }
                }
                Step::Effect(Effect::Print(text))
            }
            Action::Rewrite { template, slots: s } => Step::Rewrite(*template, slots(s)?),
            Action::Insert { template, slots: s, logical: false, .. } => Step::Insert(*template, slots(s)?),
            Action::Insert { logical: true, .. } => {
                return Err("`insert logical` needs a rule activation; a task action has none".into());
            }
            Action::Modify { .. } | Action::Retract { .. } => {
                return Err("`modify` and `retract` need a fact variable bound by a rule".into());
            }
            Action::Halt => Step::Halt,
            Action::Exit => return Err("`exit` is a CLIPS action: it runs only in rules".into()),
            // The `.rules` language has no procedural actions: only CLIPS programs, which run
            // in the engine, have them.
            Action::Bind { .. }
            | Action::SetGlobal { .. }
            | Action::If { .. }
            | Action::While { .. }
            | Action::ForEach { .. }
            | Action::Break
            | Action::Return(_)
            | Action::CallProc { .. }
            | Action::FactQuery { .. }
            | Action::FactSet { .. }
            | Action::Sort { .. }
            | Action::Write { .. }
            | Action::Reset
            | Action::Duplicate { .. } => {
                return Err("procedural CLIPS actions run only in rules, not in task actions".into());
            }
        })
    }

    /// Routes an effect of task `from` (from its actions, its rules or the API). A refusal is
    /// traced and returned.
    fn apply_effect(&mut self, from: TaskId, effect: Effect, origin: Origin) -> Result<(), String> {
        match effect {
            Effect::Send { signal, to, args } => {
                self.send_event(Endpoint::Task(from), signal, to, args, origin).map(|_| ())
            }
            Effect::Ack { signal, args } => match self.tasks[from.index()].current_request {
                Some(request) => self.send_ack(from, request, signal, args, origin),
                None => {
                    let what = format!("ack {}", self.signal_name(signal));
                    Err(self.refuse(
                        Endpoint::Task(from),
                        what,
                        "no event is being handled to acknowledge".into(),
                    ))
                }
            },
            Effect::Post { signal, args } => self.post(from, signal, args, origin),
            Effect::Set { var, value } => {
                let program = Arc::clone(&self.program);
                let def = program
                    .task(from)
                    .vars
                    .get(var.index())
                    .ok_or_else(|| format!("task variable #{} does not exist", var.0))?;
                let value = conform(value, def.ty)
                    .filter(|v| known_value(&program, v))
                    .ok_or_else(|| format!("`{}` holds a {:?}", def.name, def.ty))?;
                let shown = value.display(&*program).to_string();
                self.tasks[from.index()].vars[var.index()] = value;
                self.log(from, TraceKind::SetVar { var: def.name.clone(), value: shown });
                Ok(())
            }
            Effect::Call { func, args } => {
                self.env(from, None).call(func, &args).map(|_| ()).map_err(|e| e.to_string())
            }
            Effect::Print(text) => {
                self.log(from, TraceKind::Print { text });
                Ok(())
            }
            Effect::Write { router, parts } => {
                let mut text = String::new();
                for v in &parts {
                    prodc_ir::funcs::write_value(&mut text, v, &self.program.symbols, false);
                }
                self.log(from, TraceKind::Print { text: format!("{router}: {text}") });
                Ok(())
            }
        }
    }

    fn signal_name(&self, signal: SignalId) -> String {
        self.program.signals.get(signal.index()).map_or_else(|| format!("#{}", signal.0), |s| s.name.clone())
    }

    fn endpoint_name(&self, e: Endpoint) -> String {
        match e {
            Endpoint::Supervisor => "supervisor".into(),
            Endpoint::Task(t) => self.program.task(t).name.clone(),
        }
    }

    fn refuse(&mut self, by: Endpoint, action: String, reason: String) -> String {
        let entry = TraceEntry {
            t_us: self.now_us,
            task: self.endpoint_name(by),
            what: TraceKind::Refused { action: action.clone(), reason: reason.clone() },
        };
        self.trace.push(entry);
        format!("{action}: {reason}")
    }

    /// Checks arguments against a signal's fields (an int may fill a float field).
    fn check_args(&self, signal: SignalId, args: Vec<Value>) -> Result<Vec<Value>, String> {
        let sig = self.program.signal(signal);
        if args.len() != sig.fields.len() {
            return Err(format!(
                "`{}` has {} field(s), got {} value(s)",
                sig.name,
                sig.fields.len(),
                args.len()
            ));
        }
        if let Some(bad) = args.iter().find(|v| !known_value(&self.program, v)) {
            return Err(format!("{bad:?} names a symbol or enum variant the program does not have"));
        }
        args.into_iter()
            .zip(&sig.fields)
            .map(|(v, f)| {
                conform(v, f.ty)
                    .ok_or_else(|| format!("field `{}` of `{}` is a {:?}", f.name, sig.name, f.ty))
            })
            .collect()
    }

    fn send_event(
        &mut self,
        from: Endpoint,
        signal: SignalId,
        to: TaskId,
        args: Vec<Value>,
        origin: Origin,
    ) -> Result<u64, String> {
        let program = Arc::clone(&self.program);
        let what = format!(
            "event {} to {}",
            self.signal_name(signal),
            program.tasks.get(to.index()).map_or("?", |t| t.name.as_str())
        );
        let checked = (|| -> Result<Vec<Value>, Refusal> {
            let breach = |m: String| Refusal::Breach(m);
            let sig = program.signals.get(signal.index()).ok_or_else(|| breach("unknown signal".into()))?;
            if sig.kind != SignalKind::Event {
                return Err(breach(format!("`{}` is not an event", sig.name)));
            }
            let target = program.tasks.get(to.index()).ok_or_else(|| breach("unknown receiver".into()))?;
            if let Endpoint::Task(f) = from {
                let sender = program.task(f);
                if f == to {
                    return Err(breach("a task does not send events to itself".to_string()));
                }
                if target.parent != Some(f) && target.level != sender.level {
                    return Err(breach(format!(
                        "events go only to the sender's children and tasks of its own level; {} is a {} task and not a child of {}",
                        target.name,
                        target.level.name(),
                        sender.name
                    )));
                }
            }
            if !target.accepts.contains(&signal) {
                return Err(breach(format!("{} does not accept `{}`", target.name, sig.name)));
            }
            let args = self.check_args(signal, args.clone()).map_err(breach)?;
            let status = self.tmdb.records[to.index()].status;
            if !status.is_live() && status != Status::Registered {
                return Err(Refusal::Undeliverable(format!("{} is not running ({status:?})", target.name)));
            }
            if self.tasks[to.index()].inbox.len() >= self.config.inbox_capacity {
                let cap = self.config.inbox_capacity;
                return Err(Refusal::Undeliverable(format!(
                    "the inbox of {} is full ({cap} signals)",
                    target.name
                )));
            }
            Ok(args)
        })();
        let args = match (checked, from, origin) {
            (Ok(args), ..) => args,
            (Err(Refusal::Undeliverable(reason)), Endpoint::Task(f), Origin::Task) => {
                // The sender learns it through its own timeout handling, at its next turn.
                let refused = self.refuse(from, what, reason);
                let id = self.next_id;
                self.next_id += 1;
                let pending = Pending { signal, to, args, deadline_us: None, abandoned: Some(refused) };
                self.tasks[f.index()].pending.insert(id, pending);
                return Ok(id);
            }
            (Err(Refusal::Breach(reason) | Refusal::Undeliverable(reason)), ..) => {
                return Err(self.refuse(from, what, reason));
            }
        };
        let id = self.next_id;
        self.next_id += 1;
        let sig = program.signal(signal);
        let shown = render_args(&program, signal, &args);
        let entry = TraceEntry {
            t_us: self.now_us,
            task: self.endpoint_name(from),
            what: TraceKind::Event {
                id,
                signal: sig.name.clone(),
                to: program.task(to).name.clone(),
                args: shown,
            },
        };
        self.trace.push(entry);
        if sig.ack.is_some() || sig.timeout_ms.is_some() {
            let deadline_us = sig.timeout_ms.map(|ms| self.now_us.saturating_add(ms.saturating_mul(1000)));
            let pending = Pending { signal, to, args: args.clone(), deadline_us, abandoned: None };
            match from {
                Endpoint::Task(f) => self.tasks[f.index()].pending.insert(id, pending),
                Endpoint::Supervisor => self.supervisor_pending.insert(id, pending),
            };
        }
        let envelope = Envelope {
            id,
            kind: SignalKind::Event,
            signal,
            from,
            to: Endpoint::Task(to),
            args,
            reply_to: None,
            sent_at_us: self.now_us,
        };
        self.deliver(envelope).map(|_| id)
    }

    fn send_ack(
        &mut self,
        from: TaskId,
        request: Incoming,
        signal: SignalId,
        args: Vec<Value>,
        origin: Origin,
    ) -> Result<(), String> {
        let program = Arc::clone(&self.program);
        let what = format!("ack {} to {}", self.signal_name(signal), self.endpoint_name(request.from));
        let mut full = false;
        let checked = (|| -> Result<Vec<Value>, String> {
            let sig = program.signals.get(signal.index()).ok_or("unknown signal")?;
            if sig.kind != SignalKind::Ack {
                return Err(format!("`{}` is not an ack", sig.name));
            }
            let event = program.signal(request.signal);
            if let Some(expected) = event.ack
                && expected != signal
            {
                return Err(format!(
                    "`{}` is answered by `{}`, not `{}`",
                    event.name,
                    program.signal(expected).name,
                    sig.name
                ));
            }
            let args = self.check_args(signal, args.clone())?;
            if let Endpoint::Task(s) = request.from
                && self.tasks[s.index()].inbox.len() >= self.config.inbox_capacity
            {
                full = true;
                return Err(format!("the inbox of {} is full", program.task(s).name));
            }
            Ok(args)
        })();
        let args = match checked {
            Ok(args) => args,
            Err(reason) => {
                let refused = self.refuse(Endpoint::Task(from), what, reason);
                // An ack that does not fit is the requester's problem: its request times out.
                return if full && origin == Origin::Task { Ok(()) } else { Err(refused) };
            }
        };
        let id = self.next_id;
        self.next_id += 1;
        let entry = TraceEntry {
            t_us: self.now_us,
            task: program.task(from).name.clone(),
            what: TraceKind::Ack {
                id: request.id,
                signal: program.signal(signal).name.clone(),
                to: self.endpoint_name(request.from),
                args: render_args(&program, signal, &args),
            },
        };
        self.trace.push(entry);
        match request.from {
            Endpoint::Supervisor => {
                self.note_route(Endpoint::Task(from), Endpoint::Supervisor, "ack");
                if self.supervisor_pending.remove(&request.id).is_none() {
                    let signal = program.signal(signal).name.clone();
                    self.log_supervisor(TraceKind::LateAck { id: request.id, signal });
                    return Ok(());
                }
                self.supervisor_acks.push(SupervisorAck {
                    request: request.id,
                    signal,
                    from,
                    args,
                    at_us: self.now_us,
                });
                Ok(())
            }
            Endpoint::Task(s) => {
                let status = self.tmdb.records[s.index()].status;
                if !status.is_live() {
                    // The requester stopped: nobody awaits this ack any more. Reported, not lost.
                    let reason = format!("its receiver {} is {status:?}", program.task(s).name);
                    self.log(from, TraceKind::Dropped { count: 1, reason });
                    return Ok(());
                }
                let envelope = Envelope {
                    id,
                    kind: SignalKind::Ack,
                    signal,
                    from: Endpoint::Task(from),
                    to: request.from,
                    args,
                    reply_to: Some(request.id),
                    sent_at_us: self.now_us,
                };
                self.deliver(envelope)
            }
        }
    }

    /// The Post-office: delivers a message to every live ancestor of the poster that registered
    /// for it (only upper tasks receive messages).
    fn post(
        &mut self,
        from: TaskId,
        signal: SignalId,
        args: Vec<Value>,
        origin: Origin,
    ) -> Result<(), String> {
        let program = Arc::clone(&self.program);
        let what = format!("post {}", self.signal_name(signal));
        let checked = (|| -> Result<Vec<Value>, String> {
            let sig = program.signals.get(signal.index()).ok_or("unknown signal")?;
            if sig.kind != SignalKind::Message {
                return Err(format!("`{}` is not a message", sig.name));
            }
            if !program.task(from).posts.contains(&signal) {
                return Err(format!("{} does not declare `posts {}`", program.task(from).name, sig.name));
            }
            self.check_args(signal, args.clone())
        })();
        let args = match checked {
            Ok(args) => args,
            Err(reason) => return Err(self.refuse(Endpoint::Task(from), what, reason)),
        };
        let recipients: Vec<TaskId> = crate::routes::ancestors(&program, from)
            .into_iter()
            .filter(|a| {
                program.task(*a).registers.contains(&signal) && self.tmdb.records[a.index()].status.is_live()
            })
            .collect();
        let (room, full): (Vec<TaskId>, Vec<TaskId>) = recipients
            .into_iter()
            .partition(|a| self.tasks[a.index()].inbox.len() < self.config.inbox_capacity);
        let entry = TraceEntry {
            t_us: self.now_us,
            task: program.task(from).name.clone(),
            what: TraceKind::Post {
                signal: program.signal(signal).name.clone(),
                to: room.iter().map(|a| program.task(*a).name.clone()).collect(),
                args: render_args(&program, signal, &args),
            },
        };
        self.trace.push(entry);
        for a in room {
            let id = self.next_id;
            self.next_id += 1;
            let envelope = Envelope {
                id,
                kind: SignalKind::Message,
                signal,
                from: Endpoint::Task(from),
                to: Endpoint::Task(a),
                args: args.clone(),
                reply_to: None,
                sent_at_us: self.now_us,
            };
            self.deliver(envelope)?;
        }
        if !full.is_empty() {
            let names: Vec<&str> = full.iter().map(|a| program.task(*a).name.as_str()).collect();
            let reason = format!("the inbox of {} is full", names.join(", "));
            let refused = self.refuse(Endpoint::Task(from), what, reason);
            if origin == Origin::Api {
                return Err(refused);
            }
        }
        Ok(())
    }

    /// Hands an envelope to the transport and moves what arrived into the receivers' inboxes.
    fn deliver(&mut self, envelope: Envelope) -> Result<(), String> {
        let Endpoint::Task(to) = envelope.to else { return Ok(()) };
        let node = self.tmdb.records[to.index()].node.clone();
        let from = envelope.from;
        let kind = match envelope.kind {
            SignalKind::Event => "event",
            SignalKind::Ack => "ack",
            SignalKind::Message => "message",
        };
        if let Err(e) = self.transport.send(&node, envelope) {
            return Err(self.refuse(
                from,
                format!("{kind} to {}", self.program.task(to).name),
                e.to_string(),
            ));
        }
        self.note_route(from, Endpoint::Task(to), kind);
        for arrived in self.transport.receive(&node) {
            if let Endpoint::Task(r) = arrived.to {
                self.tasks[r.index()].inbox.push_back(arrived);
            }
        }
        Ok(())
    }

    fn note_route(&mut self, from: Endpoint, to: Endpoint, kind: &'static str) {
        let key = (self.endpoint_name(from), self.endpoint_name(to), kind);
        self.used_routes.insert(key);
    }

    fn run_production(&mut self, t: TaskId) -> Result<(), String> {
        let Some(mut ps) = self.production.remove(&t) else { return Ok(()) };
        // Effects of fired rules are routed like task actions, from this task.
        let result = ps.run(&mut |firing| match firing {
            Firing::Rule(rule) => {
                self.log(t, TraceKind::Fired { rule });
                Ok(())
            }
            Firing::Effect(effect) => self.apply_effect(t, effect, Origin::Task),
        });
        self.production.insert(t, ps);
        result.map(drop)
    }

    // ----- control tasks -------------------------------------------------------------------

    fn hardware_turn(&mut self, t: TaskId) -> Result<(), String> {
        let program = Arc::clone(&self.program);
        let name = self.binding(t);
        let queued = self.tasks[t.index()].inbox.len();
        for _ in 0..queued {
            let Some(envelope) = self.tasks[t.index()].inbox.pop_front() else { break };
            self.touch(t);
            if envelope.kind != SignalKind::Event {
                let signal = self.signal_name(envelope.signal);
                self.log(t, TraceKind::Ignored { signal, state: None });
                continue;
            }
            let incoming = Incoming { id: envelope.id, from: envelope.from, signal: envelope.signal };
            self.tasks[t.index()].open_requests.insert(envelope.id, incoming);
            let request = Request { id: envelope.id, signal: envelope.signal, from: envelope.from };
            let mut ctx = HardwareCtx::new(&program, t, self.now_us);
            let hw =
                self.hardware.get_mut(&name).ok_or_else(|| format!("no hardware is bound to `{name}`"))?;
            hw.on_event(request, &envelope.args, &mut ctx)?;
            self.apply_hardware_outputs(t, ctx.out)?;
        }
        let mut ctx = HardwareCtx::new(&program, t, self.now_us);
        let hw = self.hardware.get_mut(&name).ok_or_else(|| format!("no hardware is bound to `{name}`"))?;
        hw.tick(&mut ctx)?;
        if !ctx.out.is_empty() {
            self.touch(t);
        }
        self.apply_hardware_outputs(t, ctx.out)
    }

    fn apply_hardware_outputs(&mut self, t: TaskId, outputs: Vec<HardwareOutput>) -> Result<(), String> {
        for out in outputs {
            match out {
                HardwareOutput::Ack { request, signal, args } => {
                    match self.tasks[t.index()].open_requests.remove(&request) {
                        Some(incoming) => self.send_ack(t, incoming, signal, args, Origin::Task)?,
                        None => {
                            let what = format!("ack {}", self.signal_name(signal));
                            let reason = format!("request #{request} is not open");
                            return Err(self.refuse(Endpoint::Task(t), what, reason));
                        }
                    }
                }
                HardwareOutput::Post { signal, args } => self.post(t, signal, args, Origin::Task)?,
            }
        }
        Ok(())
    }

    // ----- helpers -------------------------------------------------------------------------

    fn task_id(&self, name: &str) -> Result<TaskId, RuntimeError> {
        self.program.task_by_name(name).ok_or_else(|| RuntimeError::UnknownTask(name.into()))
    }

    fn log(&mut self, t: TaskId, what: TraceKind) {
        let task = self.program.task(t).name.clone();
        self.trace.push(TraceEntry { t_us: self.now_us, task, what });
    }

    fn log_supervisor(&mut self, what: TraceKind) {
        self.trace.push(TraceEntry { t_us: self.now_us, task: "supervisor".into(), what });
    }
}

/// `{field: value, ...}`, or nothing for a signal without fields.
fn render_args(program: &Program, signal: SignalId, args: &[Value]) -> String {
    let sig = program.signal(signal);
    if args.is_empty() {
        return String::new();
    }
    let parts: Vec<String> =
        sig.fields.iter().zip(args).map(|(f, v)| format!("{}: {}", f.name, v.display(program))).collect();
    format!(" {{{}}}", parts.join(", "))
}

/// Whether the symbols and enum variants `value` names exist, so that rendering it cannot fail.
fn known_value(program: &Program, value: &Value) -> bool {
    match value {
        Value::Symbol(s) => (s.0 as usize) < program.symbols.len(),
        Value::Enum(e, v) => program.enums.get(e.index()).is_some_and(|d| usize::from(*v) < d.variants.len()),
        _ => true,
    }
}

/// `value` as a value of type `ty` (an int widens to a float), or `None` if it is not one.
fn conform(value: Value, ty: Type) -> Option<Value> {
    match (value, ty) {
        (Value::Int(i), Type::Float) => Some(Value::Float(i as f64)),
        (v, ty) if v.ty() == ty => Some(v),
        _ => None,
    }
}

/// Expressions in task actions see the task's variables, the triggering signal's fields and
/// the registered host functions.
struct TaskEnv<'a> {
    program: &'a Program,
    vars: &'a [Value],
    data: Option<&'a Data>,
    functions: &'a BTreeMap<String, HostFunction>,
}

impl Env for TaskEnv<'_> {
    fn var(&self, _var: VarId) -> Result<Value, EvalError> {
        Err(EvalError::Unavailable("rule variables"))
    }
    fn task_var(&self, var: TaskVarId) -> Result<Value, EvalError> {
        self.vars.get(var.index()).cloned().ok_or(EvalError::Unavailable("undeclared task variables"))
    }
    fn data(&self, field: FieldId) -> Result<Value, EvalError> {
        let data = self.data.ok_or(EvalError::Unavailable("`data` fields (no signal triggered this)"))?;
        data.args
            .get(field.index())
            .cloned()
            .ok_or(EvalError::Unavailable("fields the triggering signal lacks"))
    }
    fn call(&self, func: FnId, args: &[Value]) -> Result<Value, EvalError> {
        let decl =
            self.program.functions.get(func.index()).ok_or(EvalError::Unavailable("undeclared functions"))?;
        let f = self
            .functions
            .get(&decl.name)
            .ok_or_else(|| EvalError::Host(format!("host function `{}` is not provided", decl.name)))?;
        f(args).map_err(EvalError::Host)
    }
}

/// Checks every handle the runtime follows, so that a malformed program is an error here and
/// never an index panic later.
fn validate_program(p: &Program) -> Result<(), String> {
    let sig_ok = |s: SignalId| s.index() < p.signals.len();
    for (i, task) in p.tasks.iter().enumerate() {
        let me = TaskId(i as u32);
        let name = &task.name;
        if p.tasks[..i].iter().any(|t| t.name == *name) {
            return Err(format!("two tasks are named `{name}`"));
        }
        if let Some(parent) = task.parent {
            let pt = p.tasks.get(parent.index()).ok_or_else(|| format!("`{name}` has an unknown parent"))?;
            if !pt.children.contains(&me) {
                return Err(format!(
                    "`{name}` names parent `{}`, which does not list it as a child",
                    pt.name
                ));
            }
        }
        for &c in &task.children {
            let ct = p.tasks.get(c.index()).ok_or_else(|| format!("`{name}` has an unknown child"))?;
            if ct.parent != Some(me) {
                return Err(format!("`{name}` lists child `{}`, whose parent is another task", ct.name));
            }
        }
        let top = crate::routes::ancestors(p, me).last().copied().unwrap_or(me);
        if p.tasks.get(top.index()).is_none_or(|t| t.parent.is_some()) {
            return Err(format!("the parent chain of `{name}` is a cycle"));
        }
        if !task.accepts.iter().chain(&task.posts).chain(&task.registers).all(|s| sig_ok(*s)) {
            return Err(format!("`{name}` names an unknown signal"));
        }
        if task.initial.is_some_and(|s| s.index() >= task.states.len()) {
            return Err(format!("`{name}` has an unknown initial state"));
        }
        if task.level != Level::Control && task.initial.is_none() && !task.states.is_empty() {
            return Err(format!("`{name}` has states but no initial state"));
        }
        let mut actions: Vec<&Action> = task.handlers.iter().flat_map(|h| &h.actions).collect();
        for h in &task.handlers {
            check_trigger(p, h.trigger).map_err(|e| format!("`{name}`, a task-level handler: {e}"))?;
        }
        for state in &task.states {
            actions.extend(&state.entry);
            for tr in &state.transitions {
                if tr.target.index() >= task.states.len() {
                    return Err(format!("`{name}`, state `{}`: transition to an unknown state", state.name));
                }
                check_trigger(p, tr.trigger).map_err(|e| format!("`{name}`, state `{}`: {e}", state.name))?;
                actions.extend(&tr.actions);
            }
        }
        for a in actions {
            check_action(p, task, a).map_err(|e| format!("`{name}`: {e}"))?;
        }
    }
    Ok(())
}

fn check_trigger(p: &Program, trigger: Trigger) -> Result<(), String> {
    match trigger {
        _ if trigger.signal().is_some_and(|s| s.index() >= p.signals.len()) => {
            Err("a trigger names an unknown signal".into())
        }
        Trigger::ChildFailed(t) if t.index() >= p.tasks.len() => {
            Err("a trigger names an unknown task".into())
        }
        _ => Ok(()),
    }
}

fn check_action(p: &Program, task: &prodc_ir::Task, a: &Action) -> Result<(), String> {
    let signal_fields = |s: SignalId, args: &[(FieldId, prodc_ir::Expr)]| -> Result<(), String> {
        let sig = p.signals.get(s.index()).ok_or("an action names an unknown signal")?;
        if args.iter().any(|(f, _)| f.index() >= sig.fields.len()) {
            return Err(format!("an action names an unknown field of `{}`", sig.name));
        }
        Ok(())
    };
    let template_slots = |t: TemplateId, slots: &[(SlotId, prodc_ir::Expr)]| -> Result<(), String> {
        let tpl = p.templates.get(t.index()).ok_or("an action names an unknown template")?;
        if slots.iter().any(|(s, _)| s.index() >= tpl.slots.len()) {
            return Err(format!("an action names an unknown slot of `{}`", tpl.name));
        }
        Ok(())
    };
    match a {
        Action::Send { signal, to, args } => {
            if to.index() >= p.tasks.len() {
                return Err("`send` to an unknown task".into());
            }
            signal_fields(*signal, args)
        }
        Action::Ack { signal, args } | Action::Post { signal, args } => signal_fields(*signal, args),
        Action::Set { var, .. } if var.index() >= task.vars.len() => {
            Err("`set` of an unknown variable".into())
        }
        Action::Insert { template, slots, .. } | Action::Rewrite { template, slots } => {
            template_slots(*template, slots)
        }
        _ => Ok(()),
    }
}
