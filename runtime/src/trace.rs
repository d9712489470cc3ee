//! The run trace: every event, ack, message, state change, timer, refusal and rule-firing count,
//! stamped with simulated time, as JSON lines (one object per line, fields in declaration order)
//! and as readable text.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// One line of the trace. Values are rendered as the language writes them (`vec(1.0, 2.0, 0.0)`,
/// enum variant names), so the trace reads without the program at hand.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceEntry {
    /// Simulated time in microseconds.
    pub t_us: u64,
    /// The task the entry is about (`"supervisor"` for the Supervisor itself).
    pub task: String,
    #[serde(flatten)]
    pub what: TraceKind,
}

/// What happened. Serialized with a `kind` tag, then the variant's fields in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TraceKind {
    SupervisorStart {
        tasks: usize,
    },
    /// The task's row written into the TMDB at start-up.
    TmdbWrite {
        level: String,
        parent: Option<String>,
        node: String,
    },
    NodeStart {
        node: String,
    },
    /// The task is starting (status Starting); `attempt` counts restarts.
    TaskStart {
        attempt: u32,
    },
    /// The task's start-up finished: it is Running.
    Running,
    /// A state change; `from` is `None` when the initial state is entered.
    State {
        from: Option<String>,
        to: String,
        trigger: String,
    },
    /// An event sent; `id` is its request id, which its ack answers.
    Event {
        id: u64,
        signal: String,
        to: String,
        args: String,
    },
    /// An acknowledge sent back to the sender of request `id`.
    Ack {
        id: u64,
        signal: String,
        to: String,
        args: String,
    },
    /// A message handed to the Post-office and the registered upper tasks it reached.
    Post {
        signal: String,
        to: Vec<String>,
        args: String,
    },
    /// An event the receiver handled in no handler and no transition of its current state.
    Ignored {
        signal: String,
        state: Option<String>,
    },
    /// An ack arriving after its request was answered, timed out or abandoned.
    LateAck {
        id: u64,
        signal: String,
    },
    /// `after Nms` fired.
    Timer {
        after_ms: u64,
    },
    /// Request `id` was not acknowledged in time (or its receiver stopped: `reason`).
    Timeout {
        id: u64,
        signal: String,
        reason: String,
    },
    /// Something a task (or the Supervisor's API) tried that the communication rule or a
    /// capacity forbids. The sender gets an error.
    Refused {
        action: String,
        reason: String,
    },
    SetVar {
        var: String,
        value: String,
    },
    Print {
        text: String,
    },
    /// A rule of the task's production system fires; its effects follow.
    Fired {
        rule: String,
    },
    Failed {
        reason: String,
    },
    /// The parent's note that a child failed (its outstanding requests to it time out).
    ChildFailed {
        child: String,
        reason: String,
    },
    Restart {
        attempt: u32,
        limit: u32,
    },
    Cancelled,
    Terminated,
    /// Signals waiting in the inbox of a task that stopped: reported, never lost silently.
    Dropped {
        count: usize,
        reason: String,
    },
}

/// Serializes entries as JSON lines.
pub fn to_jsonl(entries: &[TraceEntry]) -> String {
    let mut out = String::new();
    for e in entries {
        // A TraceEntry holds only strings and integers: serializing it cannot fail.
        if let Ok(line) = serde_json::to_string(e) {
            out.push_str(&line);
            out.push('\n');
        }
    }
    out
}

/// Renders JSON-lines trace text readably, optionally keeping only the entries that concern
/// `filter_task` (as the subject, the receiver or a recipient). Lines that are not trace
/// entries are reported in place, never dropped.
pub fn render_trace(jsonl: &str, filter_task: Option<&str>) -> String {
    let mut out = String::new();
    for (n, line) in jsonl.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<TraceEntry>(line) {
            Ok(e) => {
                if filter_task.is_none_or(|f| concerns(&e, f)) {
                    out.push_str(&render_entry(&e));
                    out.push('\n');
                }
            }
            Err(err) => {
                let _ = writeln!(out, "line {}: not a trace entry ({err})", n + 1);
            }
        }
    }
    out
}

/// Renders entries readably (the same text [`render_trace`] gives for their JSON lines).
pub fn render_entries(entries: &[TraceEntry]) -> String {
    entries.iter().map(|e| render_entry(e) + "\n").collect()
}

/// Whether an entry concerns `task`: as its subject, the receiver of its event or ack, a
/// recipient of its message, the failed child, or the parent in a TMDB row.
pub fn concerns(e: &TraceEntry, task: &str) -> bool {
    e.task == task
        || match &e.what {
            TraceKind::Event { to, .. } | TraceKind::Ack { to, .. } => to == task,
            TraceKind::Post { to, .. } => to.iter().any(|t| t == task),
            TraceKind::ChildFailed { child, .. } => child == task,
            TraceKind::TmdbWrite { parent, .. } => parent.as_deref() == Some(task),
            _ => false,
        }
}

/// One entry as `[  12.500 ms] TASK      what`.
pub fn render_entry(e: &TraceEntry) -> String {
    let ms = e.t_us / 1000;
    let frac = e.t_us % 1000;
    let what = match &e.what {
        TraceKind::SupervisorStart { tasks } => format!("supervisor start ({tasks} tasks)"),
        TraceKind::TmdbWrite { level, parent, node } => {
            format!("tmdb write: {level}, parent {}, node {node}", parent.as_deref().unwrap_or("-"))
        }
        TraceKind::NodeStart { node } => format!("node {node} start"),
        TraceKind::TaskStart { attempt } if *attempt == 0 => "start".to_string(),
        TraceKind::TaskStart { attempt } => format!("start (restart {attempt})"),
        TraceKind::Running => "running".to_string(),
        TraceKind::State { from: None, to, trigger } => format!("state -> {to} ({trigger})"),
        TraceKind::State { from: Some(from), to, trigger } => format!("state {from} -> {to} ({trigger})"),
        TraceKind::Event { id, signal, to, args } => format!("event #{id} {signal}{args} -> {to}"),
        TraceKind::Ack { id, signal, to, args } => format!("ack #{id} {signal}{args} -> {to}"),
        TraceKind::Post { signal, to, args } if to.is_empty() => {
            format!("post {signal}{args} -> (no registered upper task)")
        }
        TraceKind::Post { signal, to, args } => format!("post {signal}{args} -> {}", to.join(", ")),
        TraceKind::Ignored { signal, state } => {
            format!("ignored {signal} in state {}", state.as_deref().unwrap_or("-"))
        }
        TraceKind::LateAck { id, signal } => format!("late ack #{id} {signal} (no longer awaited)"),
        TraceKind::Timer { after_ms } => format!("timer after {after_ms}ms"),
        TraceKind::Timeout { id, signal, reason } => format!("timeout #{id} {signal}: {reason}"),
        TraceKind::Refused { action, reason } => format!("REFUSED {action}: {reason}"),
        TraceKind::SetVar { var, value } => format!("set {var} = {value}"),
        TraceKind::Print { text } => format!("print {text:?}"),
        TraceKind::Fired { rule } => format!("fire {rule}"),
        TraceKind::Failed { reason } => format!("FAILED: {reason}"),
        TraceKind::ChildFailed { child, reason } => format!("child {child} failed: {reason}"),
        TraceKind::Restart { attempt, limit } => format!("restart {attempt}/{limit}"),
        TraceKind::Cancelled => "cancelled".to_string(),
        TraceKind::Terminated => "terminated".to_string(),
        TraceKind::Dropped { count, reason } => format!("dropped {count} queued signal(s): {reason}"),
    };
    format!("[{ms:>6}.{frac:03} ms] {:<10} {what}", e.task)
}
