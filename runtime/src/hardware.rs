//! The hardware interface of control tasks (Level::Control): the only robot-specific level.
//! A control task has no states; it is bound by name ([`prodc_ir::Task::binding`], or the task's
//! name) to an implementation of [`Hardware`]. The simulator implements it through an adapter;
//! tests use [`ScriptedHardware`].

use std::collections::BTreeMap;

use prodc_ir::{Program, SignalId, SignalKind, TaskId, Value};

use crate::transport::Endpoint;

/// An event a control task received and may acknowledge, by its id.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub id: u64,
    pub signal: SignalId,
    pub from: Endpoint,
}

/// What a hardware implementation asks the runtime to do.
#[derive(Clone, Debug, PartialEq)]
pub enum HardwareOutput {
    /// Acknowledge request `request` (to its sender).
    Ack { request: u64, signal: SignalId, args: Vec<Value> },
    /// Post a message to the Post-office.
    Post { signal: SignalId, args: Vec<Value> },
}

/// The hardware's view of the runtime during a call: the time, the program (to resolve signal
/// names) and a place to put acks and messages. They are routed after the call returns, under
/// the same communication rule as task actions.
pub struct HardwareCtx<'a> {
    program: &'a Program,
    task: TaskId,
    now_us: u64,
    pub(crate) out: Vec<HardwareOutput>,
}

impl<'a> HardwareCtx<'a> {
    pub(crate) fn new(program: &'a Program, task: TaskId, now_us: u64) -> HardwareCtx<'a> {
        HardwareCtx { program, task, now_us, out: Vec::new() }
    }
    /// Simulated time, in microseconds.
    pub fn now_us(&self) -> u64 {
        self.now_us
    }
    pub fn program(&self) -> &Program {
        self.program
    }
    /// The control task this implementation is serving.
    pub fn task(&self) -> TaskId {
        self.task
    }
    pub fn task_name(&self) -> &str {
        self.program.tasks.get(self.task.index()).map_or("?", |t| t.name.as_str())
    }
    pub fn signal_id(&self, name: &str) -> Option<SignalId> {
        self.program.signal_by_name(name)
    }
    pub fn signal_name(&self, id: SignalId) -> &str {
        self.program.signals.get(id.index()).map_or("?", |s| s.name.as_str())
    }
    pub fn ack(&mut self, request: u64, signal: SignalId, args: Vec<Value>) {
        self.out.push(HardwareOutput::Ack { request, signal, args });
    }
    pub fn post(&mut self, signal: SignalId, args: Vec<Value>) {
        self.out.push(HardwareOutput::Post { signal, args });
    }
}

/// A hardware implementation behind a control task. Every method may fail; a failure marks the
/// control task Failed (and the Supervisor applies its restart policy).
pub trait Hardware {
    /// The control task starts (also on a restart).
    fn start(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String>;
    /// An event arrived for the control task.
    fn on_event(&mut self, request: Request, args: &[Value], ctx: &mut HardwareCtx<'_>)
    -> Result<(), String>;
    /// Called on every tick of the control level, after the inbox is handled.
    fn tick(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String>;
    /// The control task is cancelled, failed or shut down: stop moving.
    fn stop(&mut self, _now_us: u64) {}
}

/// One scripted reply: when an event named `event` arrives, acknowledge it after `delay_us`
/// with the ack `ack` and these arguments.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptedReply {
    pub delay_us: u64,
    pub ack: String,
    pub args: Vec<Value>,
}

/// A [`Hardware`] that plays a script: replies to events after configured delays, posts
/// messages at configured times or periodically, and can be told to fail at a given time.
/// Events without a scripted reply are never acknowledged (that is how tests provoke timeouts).
#[derive(Clone, Debug, Default)]
pub struct ScriptedHardware {
    replies: BTreeMap<String, ScriptedReply>,
    /// (time, message, args), kept sorted by time then insertion.
    posts: Vec<(u64, String, Vec<Value>)>,
    periodic: Vec<(u64, String, Vec<Value>)>,
    fail_at_us: Option<u64>,
    // Run state, reset by `start`.
    due_acks: Vec<(u64, u64, SignalId, Vec<Value>)>,
    next_post: usize,
    started_at_us: u64,
    periodic_sent: Vec<u64>,
}

impl ScriptedHardware {
    pub fn new() -> ScriptedHardware {
        ScriptedHardware::default()
    }
    /// Acknowledge every `event` after `delay_us` with `ack { args }`.
    pub fn reply(mut self, event: &str, delay_us: u64, ack: &str, args: Vec<Value>) -> ScriptedHardware {
        self.replies.insert(event.to_string(), ScriptedReply { delay_us, ack: ack.to_string(), args });
        self
    }
    /// Post `message { args }` once, `at_us` after the task started.
    pub fn post_at(mut self, at_us: u64, message: &str, args: Vec<Value>) -> ScriptedHardware {
        let pos = self.posts.partition_point(|(t, ..)| *t <= at_us);
        self.posts.insert(pos, (at_us, message.to_string(), args));
        self
    }
    /// Post `message { args }` every `period_us` after the task started.
    pub fn post_every(mut self, period_us: u64, message: &str, args: Vec<Value>) -> ScriptedHardware {
        self.periodic.push((period_us.max(1), message.to_string(), args));
        self
    }
    /// Report a hardware error on the first tick at or after `at_us` (absolute time).
    pub fn fail_at(mut self, at_us: u64) -> ScriptedHardware {
        self.fail_at_us = Some(at_us);
        self
    }

    fn resolve(ctx: &HardwareCtx<'_>, name: &str) -> Result<SignalId, String> {
        ctx.signal_id(name).ok_or_else(|| format!("script names unknown signal `{name}`"))
    }
}

impl Hardware for ScriptedHardware {
    fn start(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String> {
        // Check the script against the program once, so typos fail loudly at start.
        for (event, reply) in &self.replies {
            Self::resolve(ctx, event)?;
            let ack = Self::resolve(ctx, &reply.ack)?;
            if ctx.program().signal(ack).kind != SignalKind::Ack {
                return Err(format!("scripted reply `{}` is not an ack", reply.ack));
            }
        }
        for (_, message, _) in self.posts.iter().chain(&self.periodic) {
            Self::resolve(ctx, message)?;
        }
        self.due_acks.clear();
        self.next_post = 0;
        self.started_at_us = ctx.now_us();
        self.periodic_sent = vec![0; self.periodic.len()];
        Ok(())
    }

    fn on_event(
        &mut self,
        request: Request,
        _args: &[Value],
        ctx: &mut HardwareCtx<'_>,
    ) -> Result<(), String> {
        if let Some(reply) = self.replies.get(ctx.signal_name(request.signal)) {
            let ack = Self::resolve(ctx, &reply.ack)?;
            self.due_acks.push((ctx.now_us() + reply.delay_us, request.id, ack, reply.args.clone()));
        }
        Ok(())
    }

    fn tick(&mut self, ctx: &mut HardwareCtx<'_>) -> Result<(), String> {
        let now = ctx.now_us();
        if self.fail_at_us.is_some_and(|t| now >= t) {
            return Err(format!("scripted hardware fault at {now} us"));
        }
        // Due acks in the order their events arrived.
        let (due, waiting): (Vec<_>, Vec<_>) = self.due_acks.drain(..).partition(|(t, ..)| *t <= now);
        self.due_acks = waiting;
        for (_, request, ack, args) in due {
            ctx.ack(request, ack, args);
        }
        let elapsed = now.saturating_sub(self.started_at_us);
        while let Some((at, message, args)) = self.posts.get(self.next_post) {
            if *at > elapsed {
                break;
            }
            let signal = Self::resolve(ctx, message)?;
            ctx.post(signal, args.clone());
            self.next_post += 1;
        }
        self.periodic_sent.resize(self.periodic.len(), 0);
        for ((period, message, args), sent) in self.periodic.iter().zip(&mut self.periodic_sent) {
            let due_count = elapsed / period;
            if due_count > *sent {
                *sent = due_count;
                let signal = Self::resolve(ctx, message)?;
                ctx.post(signal, args.clone());
            }
        }
        Ok(())
    }

    fn stop(&mut self, _now_us: u64) {
        self.due_acks.clear();
    }
}
