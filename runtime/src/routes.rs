//! Counting communication routes, to check the paper's claim that its rule keeps the amount of
//! communication linear in the number of tasks (Sec. II-B).
//!
//! A *route* is an ordered pair of tasks (sender, receiver) with a kind (event, ack, message)
//! that the program actually declares: an event route for every `send E to T` in a task's
//! actions or its production rules; an ack route back along every event route whose event
//! names an ack; a message route from every task that `posts M` to every ancestor that
//! `register`s M (the Post-office delivers only upward). What the rule merely *permits* (every
//! parent→child pair plus every same-level pair) grows quadratically with the width of a level,
//! and unrestricted communication as n·(n−1); both are reported next to the declared count.

use std::collections::BTreeSet;

use prodc_ir::{Action, Program, SignalKind, TaskId};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RouteCount {
    pub tasks: usize,
    pub events: usize,
    pub acks: usize,
    pub messages: usize,
    /// Event routes the communication rule would allow: parent→child and same-level pairs.
    pub permitted_by_rule: usize,
    /// Every ordered pair of distinct tasks.
    pub unrestricted: usize,
}

impl RouteCount {
    /// Declared routes of every kind.
    pub fn total(&self) -> usize {
        self.events + self.acks + self.messages
    }
}

/// The declared routes of `program` (see the module doc for the definition).
pub fn declared_routes(program: &Program) -> RouteCount {
    let mut events = BTreeSet::new();
    let mut acks = BTreeSet::new();
    let mut note_sends = |from: TaskId, actions: &[Action]| {
        for a in actions {
            if let Action::Send { signal, to, .. } = a {
                events.insert((from, *to));
                if program.signals.get(signal.index()).is_some_and(|s| s.ack.is_some()) {
                    acks.insert((*to, from));
                }
            }
        }
    };
    for (i, task) in program.tasks.iter().enumerate() {
        let from = TaskId(i as u32);
        for state in &task.states {
            note_sends(from, &state.entry);
            for tr in &state.transitions {
                note_sends(from, &tr.actions);
            }
        }
        for h in &task.handlers {
            note_sends(from, &h.actions);
        }
        for rule in &task.rules {
            if let Some(rule) = program.rules.get(rule.index()) {
                note_sends(from, &rule.actions);
            }
        }
    }
    let mut messages = BTreeSet::new();
    for (i, task) in program.tasks.iter().enumerate() {
        for &m in &task.posts {
            if program.signals.get(m.index()).is_none_or(|s| s.kind != SignalKind::Message) {
                continue;
            }
            for ancestor in ancestors(program, TaskId(i as u32)) {
                if program.task(ancestor).registers.contains(&m) {
                    messages.insert((i, ancestor));
                }
            }
        }
    }
    let n = program.tasks.len();
    let mut permitted = 0;
    for task in &program.tasks {
        let peers = program.tasks.iter().filter(|t| t.level == task.level).count() - 1;
        permitted += task.children.len() + peers;
    }
    RouteCount {
        tasks: n,
        events: events.len(),
        acks: acks.len(),
        messages: messages.len(),
        permitted_by_rule: permitted,
        unrestricted: n * n.saturating_sub(1),
    }
}

/// The ancestors of `task`, nearest first. Stops at a cycle or a handle out of range (a malformed
/// program), never loops.
pub fn ancestors(program: &Program, task: TaskId) -> Vec<TaskId> {
    let mut out = Vec::new();
    let mut cur = program.tasks.get(task.index()).and_then(|t| t.parent);
    while let Some(p) = cur {
        let Some(parent) = program.tasks.get(p.index()) else { break };
        if p == task || out.contains(&p) {
            break;
        }
        out.push(p);
        cur = parent.parent;
    }
    out
}
