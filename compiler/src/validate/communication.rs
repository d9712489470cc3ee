//! P0501-P0508: the paper's communication rule (Sec. II-B). Events go only to the sender's own
//! children or to tasks of its own level; acknowledges only back to the sender of an event the
//! task accepts; messages only upward, through the Post-office, to tasks that registered.

use std::collections::{BTreeMap, BTreeSet};

use prodc_ir::{Action, Program, SignalId, SignalKind, Task, TaskId, Trigger};

use super::tasks::handled_events;
use super::{ProgramExt, Site, join_names, task_triggers};
use crate::diag::Diagnostic;

pub(super) fn check(program: &Program, sites: &[Site<'_>], out: &mut Vec<Diagnostic>) {
    for site in sites {
        match site.task {
            None => outside_any_task(program, site, out),
            Some(task) => {
                event_directions(program, site, task, out);
                acks_back_to_sender(program, site, task, out);
                posts_declared(program, site, task, out);
            }
        }
    }
    registrations(program, sites, out);
}

/// The children of `task`: those it lists and those that name it as their parent.
pub(super) fn children_of(program: &Program, task: TaskId) -> BTreeSet<TaskId> {
    let mut children: BTreeSet<TaskId> = program.task(task).children.iter().copied().collect();
    children.extend(
        program
            .tasks
            .iter()
            .enumerate()
            .filter(|(_, t)| t.parent == Some(task))
            .map(|(i, _)| TaskId(i as u32)),
    );
    children
}

/// The parent of `task`: its `parent`, or else the task that lists it among its children
/// (when the two disagree the hierarchy pass reports it; this keeps the message checks from
/// piling more errors on top).
fn parent_of(program: &Program, task: TaskId) -> Option<TaskId> {
    program
        .task(task)
        .parent
        .or_else(|| program.tasks.iter().position(|t| t.children.contains(&task)).map(|i| TaskId(i as u32)))
}

/// The ancestors of `task`, nearest first; stops at a cycle (reported by the hierarchy pass).
pub(super) fn ancestors_of(program: &Program, task: TaskId) -> Vec<TaskId> {
    let mut chain = Vec::new();
    let mut next = parent_of(program, task);
    while let Some(p) = next {
        if p == task || chain.contains(&p) {
            break;
        }
        chain.push(p);
        next = parent_of(program, p);
    }
    chain
}

/// P0502: a top-level rule sends, acks or posts, but only a task can.
fn outside_any_task(program: &Program, site: &Site<'_>, out: &mut Vec<Diagnostic>) {
    for action in site.actions {
        let (verb, signal) = match action {
            Action::Send { signal, .. } => ("sends event", *signal),
            Action::Ack { signal, .. } => ("acknowledges with", *signal),
            Action::Post { signal, .. } => ("posts message", *signal),
            _ => continue,
        };
        let name = program.signal_name(signal);
        out.push(
            Diagnostic::error(
                "P0502",
                format!("{} {verb} {name}, but it belongs to no task", site.describe(program)),
            )
            .primary(site.span, "a top-level rule has no task to communicate from")
            .note("events, acknowledges and messages travel between tasks; the sender is the task that holds the rule")
            .help("move the rule into the conscious task whose production system should run it"),
        );
    }
}

/// P0501: events go only to the sender's own children or to tasks of its own level.
fn event_directions(program: &Program, site: &Site<'_>, sender: TaskId, out: &mut Vec<Diagnostic>) {
    let from = program.task(sender);
    for action in site.actions {
        let Action::Send { signal, to, .. } = action else { continue };
        let receiver = program.task(*to);
        if program.signal(*signal).kind != SignalKind::Event
            || receiver.level == from.level
            || children_of(program, sender).contains(to)
        {
            continue;
        }
        let relation = if ancestors_of(program, sender).contains(to) {
            format!("{} is above {}", receiver.name, from.name)
        } else {
            format!("{} is not one of {}'s children", receiver.name, from.name)
        };
        let mut d = Diagnostic::error(
            "P0501",
            format!(
                "{} ({}) sends event {} to {} ({}), which is neither one of its children nor a task of its level",
                from.name,
                from.level.name(),
                program.signal_name(*signal),
                receiver.name,
                receiver.level.name()
            ),
        )
        .primary(site.span, format!("{} sends {} here", site.describe(program), program.signal_name(*signal)))
        .secondary(receiver.span, relation)
        .note("the communication rule: an event goes down to a child or across to a task of the same level");
        d = d.help(if ancestors_of(program, sender).contains(to) {
            format!(
                "to tell a task above it, {} posts a message that {} registers for",
                from.name, receiver.name
            )
        } else {
            format!(
                "send it through {}'s parent, or make {} a child of {}",
                receiver.name, receiver.name, from.name
            )
        });
        out.push(d);
    }
}

/// P0503: an `ack` must be the declared ack of an event the task accepts: acknowledges only go
/// back to the sender of an event.
fn acks_back_to_sender(program: &Program, site: &Site<'_>, task_id: TaskId, out: &mut Vec<Diagnostic>) {
    let task = program.task(task_id);
    for action in site.actions {
        let Action::Ack { signal, .. } = action else { continue };
        let accepted = handled_events(task);
        if accepted.iter().any(|&e| program.signal(e).ack == Some(*signal)) {
            continue;
        }
        let ack_name = program.signal_name(*signal);
        let mut d = Diagnostic::error(
            "P0503",
            format!(
                "task {} acknowledges with {ack_name}, but accepts no event answered by {ack_name}",
                task.name
            ),
        )
        .primary(site.span, format!("{} sends ack {ack_name}", site.describe(program)));
        let owners: Vec<&str> = program
            .signals
            .iter()
            .filter(|s| s.kind == SignalKind::Event && s.ack == Some(*signal))
            .map(|s| s.name.as_str())
            .collect();
        if !owners.is_empty() {
            d = d.note(format!(
                "{ack_name} answers {}, which {} does not accept",
                join_names(&owners),
                task.name
            ));
        }
        let answers: Vec<String> = accepted
            .iter()
            .filter_map(|&e| {
                program
                    .signal(e)
                    .ack
                    .map(|a| format!("{} (for {})", program.signal_name(a), program.signal_name(e)))
            })
            .collect();
        d = d.help(if answers.is_empty() {
            format!("{} accepts no event with an ack, so it has nobody to acknowledge", task.name)
        } else {
            format!("{} may acknowledge with {}", task.name, join_names(&answers))
        });
        out.push(d);
    }
}

/// P0504: `post M` requires `M` in the task's `posts`.
fn posts_declared(program: &Program, site: &Site<'_>, task_id: TaskId, out: &mut Vec<Diagnostic>) {
    let task = program.task(task_id);
    for action in site.actions {
        let Action::Post { signal, .. } = action else { continue };
        if task.posts.contains(signal) {
            continue;
        }
        let name = program.signal_name(*signal);
        out.push(
            Diagnostic::error(
                "P0504",
                format!("task {} posts message {name} without declaring it", task.name),
            )
            .primary(site.span, format!("{} posts {name}", site.describe(program)))
            .secondary(task.span, format!("{}'s `posts` list does not name {name}", task.name))
            .help(format!("declare it in task {}: `posts {name};`", task.name)),
        );
    }
}

/// Who posts each message: tasks that declare it in `posts` or have a `post` action for it.
fn posters(program: &Program, sites: &[Site<'_>]) -> BTreeMap<SignalId, BTreeSet<TaskId>> {
    let mut posters: BTreeMap<SignalId, BTreeSet<TaskId>> = BTreeMap::new();
    for (i, task) in program.tasks.iter().enumerate() {
        for &m in &task.posts {
            posters.entry(m).or_default().insert(TaskId(i as u32));
        }
    }
    for site in sites {
        let Some(task) = site.task else { continue };
        for action in site.actions {
            if let Action::Post { signal, .. } = action {
                posters.entry(*signal).or_default().insert(task);
            }
        }
    }
    posters
}

/// P0505, P0506, P0507, P0508: Post-office registrations.
fn registrations(program: &Program, sites: &[Site<'_>], out: &mut Vec<Diagnostic>) {
    let posters = posters(program, sites);
    let nobody = BTreeSet::new();
    for (t, task) in program.tasks.iter().enumerate() {
        let id = TaskId(t as u32);
        let registered: BTreeSet<SignalId> = task.registers.iter().copied().collect();
        for &m in &registered {
            let name = program.signal_name(m);
            let by = posters.get(&m).unwrap_or(&nobody);
            if by.is_empty() {
                out.push(
                    Diagnostic::warning(
                        "P0506",
                        format!("task {} registers for message {name}, which no task posts", task.name),
                    )
                    .primary(task.span, format!("{} waits for {name} at the Post-office", task.name))
                    .help(format!(
                        "declare `posts {name};` in the descendant of {} that produces it",
                        task.name
                    )),
                );
            } else if !by.iter().any(|&p| ancestors_of(program, p).contains(&id)) {
                let names: Vec<&str> = by.iter().map(|&p| program.task_name(p)).collect();
                let mut d = Diagnostic::error(
                    "P0505",
                    format!(
                        "task {} registers for message {name}, but only {} posts it, and messages travel upward only",
                        task.name,
                        join_names(&names)
                    ),
                )
                .primary(task.span, format!("{} is not above any task that posts {name}", task.name));
                for &p in by {
                    d = d.secondary(
                        program.task(p).span,
                        format!(
                            "{} posts {name} but is not a descendant of {}",
                            program.task_name(p),
                            task.name
                        ),
                    );
                }
                d = d.help(format!(
                    "register for {name} in an ancestor of {}, or send an event to {} instead",
                    join_names(&names),
                    task.name
                ));
                out.push(d);
            }
        }
        for (trigger, span) in task_triggers(task) {
            let Trigger::Message(m) = trigger else { continue };
            if registered.contains(&m) {
                continue;
            }
            let name = program.signal_name(m);
            out.push(
                Diagnostic::error(
                    "P0508",
                    format!("task {} handles message {name} but does not register for it", task.name),
                )
                .primary(span, format!("{name} is never delivered to {}", task.name))
                .note("the Post-office delivers a message only to the tasks that registered for it")
                .help(format!("add `register {name};` to task {}", task.name)),
            );
        }
    }
    for (&m, by) in &posters {
        for &p in by {
            if ancestors_of(program, p).iter().any(|a| program.task(*a).registers.contains(&m)) {
                continue;
            }
            let poster: &Task = program.task(p);
            let name = program.signal_name(m);
            let mut d = Diagnostic::warning(
                "P0507",
                format!(
                    "message {name} posted by {} is lost: no task above {} registers for it",
                    poster.name, poster.name
                ),
            )
            .primary(poster.span, format!("{} posts {name}", poster.name));
            d = d.help(match parent_of(program, p) {
                Some(parent) => {
                    format!("add `register {name};` to {} or another ancestor", program.task_name(parent))
                }
                None => {
                    format!("{} has no parent: only tasks above it can receive its messages", poster.name)
                }
            });
            out.push(d);
        }
    }
}
