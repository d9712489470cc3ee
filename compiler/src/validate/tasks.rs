//! P04xx: task state machines — initial state, reachability, trap states, events nobody
//! handles, acks nobody sends, timeouts and timers that cannot fire.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use prodc_ir::{Action, Level, Program, SignalId, SignalKind, StateId, Task, TaskId, Trigger};

use super::{ProgramExt, Site, join_alternatives, join_names, task_triggers};
use crate::diag::{Diagnostic, did_you_mean};

pub(super) fn check(program: &Program, sites: &[Site<'_>], out: &mut Vec<Diagnostic>) {
    for (t, task) in program.tasks.iter().enumerate() {
        let id = TaskId(t as u32);
        state_machine(task, out);
        awaited_acks(program, sites, id, out);
        timers(program, sites, id, out);
        shadowed_by_done(task, out);
    }
    unhandled_events(program, sites, out);
}

/// P0401, P0402, P0403.
fn state_machine(task: &Task, out: &mut Vec<Diagnostic>) {
    let Some(first) = task.states.first() else { return };
    let Some(initial) = task.initial else {
        out.push(
            Diagnostic::error("P0401", format!("task {} has states but no initial state", task.name))
                .primary(task.span, "the task's state machine has nowhere to start")
                .secondary(first.span, format!("state {} is the first one declared", first.name))
                .help(format!("name the state the task starts in: `initial {};`", first.name)),
        );
        return;
    };
    let reachable = reachable_states(task, initial);
    let initial_name = &task.states[initial.index()].name;
    for (s, state) in task.states.iter().enumerate() {
        if !reachable.contains(&StateId(s as u32)) {
            out.push(
                Diagnostic::warning(
                    "P0402",
                    format!(
                        "state {} of task {} is unreachable from its initial state {initial_name}",
                        state.name, task.name
                    ),
                )
                .primary(state.span, "no chain of transitions from the initial state leads here")
                .secondary(task.states[initial.index()].span, format!("{initial_name} is the initial state"))
                .help(format!(
                    "add a transition `-> {}` to a reachable state, or remove the state",
                    state.name
                )),
            );
        } else if s != initial.index() && state.transitions.is_empty() {
            out.push(
                Diagnostic::warning(
                    "P0403",
                    format!(
                        "state {} of task {} has no way out: once entered, the task stays in it for ever",
                        state.name, task.name
                    ),
                )
                .primary(state.span, "this state has no transitions")
                .note("task-level `on` handlers still run, but they cannot change the state")
                .help(format!("add a transition back to the idle state, e.g. `done -> {initial_name};`")),
            );
        }
    }
}

/// The states reachable from `initial` over the task's transitions (every transition counts,
/// whatever its trigger or guard).
fn reachable_states(task: &Task, initial: StateId) -> BTreeSet<StateId> {
    let mut seen = BTreeSet::from([initial]);
    let mut queue = VecDeque::from([initial]);
    while let Some(s) = queue.pop_front() {
        for tr in &task.states[s.index()].transitions {
            if seen.insert(tr.target) {
                queue.push_back(tr.target);
            }
        }
    }
    seen
}

/// Whether `task` reacts to event `event`: a transition or handler `on event`, or `event` in its
/// `accepts` list (how a control task, which has no states, declares what it handles).
pub(super) fn handles_event(task: &Task, event: SignalId) -> bool {
    task.accepts.contains(&event) || task_triggers(task).any(|(t, _)| t == Trigger::Event(event))
}

/// The events `task` reacts to, in signal order.
pub(super) fn handled_events(task: &Task) -> BTreeSet<SignalId> {
    let mut events: BTreeSet<SignalId> = task.accepts.iter().copied().collect();
    events.extend(task_triggers(task).filter_map(|(t, _)| match t {
        Trigger::Event(e) => Some(e),
        _ => None,
    }));
    events
}

/// Every `send` of the program: (sending site, event, receiver).
pub(super) fn sends<'s, 'a>(sites: &'s [Site<'a>]) -> impl Iterator<Item = (&'s Site<'a>, SignalId, TaskId)> {
    sites.iter().flat_map(|site| {
        site.actions.iter().filter_map(move |a| match a {
            Action::Send { signal, to, .. } => Some((site, *signal, *to)),
            _ => None,
        })
    })
}

/// The acks `task` answers with: those of its `ack` actions and, for a control task (whose
/// hardware implementation acknowledges for it), the declared ack of every event it handles.
fn acks_answered_by(program: &Program, sites: &[Site<'_>], task: TaskId) -> BTreeSet<SignalId> {
    let mut acks: BTreeSet<SignalId> = sites
        .iter()
        .filter(|s| s.task == Some(task))
        .flat_map(|s| s.actions)
        .filter_map(|a| match a {
            Action::Ack { signal, .. } => Some(*signal),
            _ => None,
        })
        .collect();
    let t = program.task(task);
    if t.level == Level::Control {
        acks.extend(handled_events(t).into_iter().filter_map(|e| program.signal(e).ack));
    }
    acks
}

/// P0404: a `send` whose receiver has no transition or handler on the event and does not
/// accept it.
fn unhandled_events(program: &Program, sites: &[Site<'_>], out: &mut Vec<Diagnostic>) {
    let mut reported = BTreeSet::new();
    for (site, event, to) in sends(sites) {
        let signal = program.signal(event);
        let receiver = program.task(to);
        if signal.kind != SignalKind::Event || handles_event(receiver, event) {
            continue;
        }
        if !reported.insert((site.span.file, site.span.start, site.span.end, event, to)) {
            continue;
        }
        let handled = handled_events(receiver);
        let mut d = Diagnostic::error(
            "P0404",
            format!("event {} is sent to {}, which never handles it", signal.name, receiver.name),
        )
        .primary(site.span, format!("{} sends {} to {}", site.describe(program), signal.name, receiver.name))
        .secondary(
            receiver.span,
            format!(
                "{} has no `on {}` transition or handler and does not accept it",
                receiver.name, signal.name
            ),
        );
        d = d.help(if receiver.states.is_empty() {
            format!("add it to {}'s list: `accepts {};`", receiver.name, signal.name)
        } else {
            format!(
                "add a transition `on {} -> State;` to a state of {} (or a task-level `on {} {{ }}` handler)",
                signal.name, receiver.name, signal.name
            )
        });
        let names: Vec<&str> = handled.iter().map(|&e| program.signal_name(e)).collect();
        if !names.is_empty() {
            d = d.note(format!("{} handles {}", receiver.name, join_names(&names)));
        }
        if let Some(close) = did_you_mean(&signal.name, names.iter().copied()) {
            d = d.note(format!("did you mean to send {close}?"));
        }
        out.push(d);
    }
}

/// P0405: `on ack A` in a task none of whose receivers ever answers with `A`.
///
/// A warning, not an error: the program keeps the communication rule, but the transition or
/// handler is dead code and the task waits in vain (like an unreachable state).
fn awaited_acks(program: &Program, sites: &[Site<'_>], task_id: TaskId, out: &mut Vec<Diagnostic>) {
    let task = program.task(task_id);
    let mut awaited: Vec<(SignalId, prodc_ir::Span)> = task_triggers(task)
        .filter_map(|(t, span)| match t {
            Trigger::Ack(a) => Some((a, span)),
            _ => None,
        })
        .collect();
    if awaited.is_empty() {
        return;
    }
    // Receiver -> events this task sends it, in handle order.
    let mut sent: BTreeMap<TaskId, BTreeSet<SignalId>> = BTreeMap::new();
    for (_, event, to) in sends(sites).filter(|(s, _, _)| s.task == Some(task_id)) {
        sent.entry(to).or_default().insert(event);
    }
    let answered: BTreeMap<TaskId, BTreeSet<SignalId>> =
        sent.keys().map(|&r| (r, acks_answered_by(program, sites, r))).collect();
    awaited.dedup();
    for (ack, span) in awaited {
        if answered.values().any(|acks| acks.contains(&ack)) {
            continue;
        }
        let ack_name = program.signal_name(ack);
        let mut d = Diagnostic::warning(
            "P0405",
            format!(
                "task {} waits for ack {ack_name}, but no task it sends events to ever answers with it",
                task.name
            ),
        )
        .primary(span, format!("this waits for {ack_name}, which never comes"));
        if sent.is_empty() {
            d = d.note(format!("{} sends no events", task.name));
        }
        for (to, events) in &sent {
            let receiver = program.task_name(*to);
            let events: Vec<&str> = events.iter().map(|&e| program.signal_name(e)).collect();
            let acks: Vec<&str> = answered[to].iter().map(|&a| program.signal_name(a)).collect();
            let answer = if acks.is_empty() {
                "which never acknowledges".to_string()
            } else {
                format!("which answers with {}", join_names(&acks))
            };
            d = d.note(format!("{} sends {} to {receiver}, {answer}", task.name, join_names(&events)));
        }
        let declaring: Vec<&str> = program
            .signals
            .iter()
            .filter(|s| s.kind == SignalKind::Event && s.ack == Some(ack))
            .map(|s| s.name.as_str())
            .collect();
        d = d.help(if declaring.is_empty() {
            format!(
                "no event declares `-> {ack_name}`: declare it on an event {} sends, e.g. `event E {{ }} -> {ack_name};`",
                task.name
            )
        } else {
            format!(
                "{ack_name} answers {}: make the receiver acknowledge with `ack {ack_name} {{ }};` while handling it",
                join_alternatives(&declaring)
            )
        });
        out.push(d);
    }
}

/// P0406, P0407, P0408, P0410: `on timeout E` and `on failed T` that cannot fire, and `after 0ms`.
fn timers(program: &Program, sites: &[Site<'_>], task_id: TaskId, out: &mut Vec<Diagnostic>) {
    let task = program.task(task_id);
    let sent_by_task: BTreeSet<SignalId> =
        sends(sites).filter(|(s, _, _)| s.task == Some(task_id)).map(|(_, e, _)| e).collect();
    for (trigger, span) in task_triggers(task) {
        match trigger {
            Trigger::Timeout(event) => {
                let signal = program.signal(event);
                if signal.timeout_ms.is_none() {
                    let ack = signal.ack.map(|a| program.signal_name(a)).unwrap_or("SomeAck");
                    let mut d = Diagnostic::warning(
                        "P0406",
                        format!(
                            "`on timeout {}` never fires: event {} declares no timeout",
                            signal.name, signal.name
                        ),
                    )
                    .primary(span, "this waits for a timeout that is never set")
                    .secondary(signal.span, format!("{} is declared here without `timeout`", signal.name))
                    .help(format!("declare one: `event {} {{ ... }} -> {ack} timeout 2s;`", signal.name));
                    if signal.ack.is_none() {
                        d = d.note("a timeout needs an ack to wait for: the event must name one with `->`");
                    }
                    out.push(d);
                }
                if !sent_by_task.contains(&event) {
                    out.push(
                        Diagnostic::warning(
                            "P0407",
                            format!(
                                "task {} waits for a timeout of event {}, but never sends {}",
                                task.name, signal.name, signal.name
                            ),
                        )
                        .primary(span, "this timeout can never come")
                        .help(format!(
                            "only the sender of an event gets its timeout: send {} from {} or remove this",
                            signal.name, task.name
                        )),
                    );
                }
            }
            Trigger::ChildFailed(child) if !task.children.contains(&child) => {
                let child = program.task(child);
                let mut d = Diagnostic::error(
                    "P0410",
                    format!(
                        "`on failed {}` never fires: {} is not a child of {}",
                        child.name, child.name, task.name
                    ),
                )
                .primary(span, "only a task's parent is told that it failed")
                .secondary(child.span, format!("{} is declared here", child.name));
                d = d.help(match child.parent {
                    Some(p) => format!(
                        "handle the failure in {}, the parent of {}",
                        program.task(p).name,
                        child.name
                    ),
                    None => format!("{} is a root task: nobody above it is told", child.name),
                });
                out.push(d);
            }
            Trigger::After(0) => out.push(
                Diagnostic::warning("P0408", "`after 0ms` fires as soon as the state is entered")
                    .primary(span, "a timer of zero")
                    .help("write `done -> State;`, which says so, or give the timer a duration"),
            ),
            _ => {}
        }
    }
}

/// P0409: transitions of a state that also has an unguarded `done`, which is taken as soon as
/// the entry has run: every other trigger, and any later `done`, can never fire.
fn shadowed_by_done(task: &Task, out: &mut Vec<Diagnostic>) {
    for state in &task.states {
        let Some(done_at) =
            state.transitions.iter().position(|t| t.trigger == Trigger::Done && t.guard.is_none())
        else {
            continue;
        };
        let done_span = state.transitions[done_at].span;
        for (i, tr) in state.transitions.iter().enumerate() {
            let dead = if tr.trigger == Trigger::Done { i > done_at } else { i != done_at };
            if dead {
                out.push(
                    Diagnostic::warning(
                        "P0409",
                        format!(
                            "this transition of state {} of task {} can never fire: the state is left at once by `done`",
                            state.name, task.name
                        ),
                    )
                    .primary(tr.span, "never taken")
                    .secondary(done_span, "this `done` has no guard, so it is taken as soon as the entry has run")
                    .help("give the `done` transition a guard (`done if ... -> S;`), or move this transition to another state"),
                );
            }
        }
    }
}
