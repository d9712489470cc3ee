//! P0400: every handle the validator follows is in range.
//!
//! The front end only hands over programs whose names resolved, so this never fires on a
//! program built from source; it exists so that a hand-built or corrupted IR gets a diagnostic
//! instead of an index-out-of-bounds panic in a later pass.

use prodc_ir::{Action, Condition, Constraint, Expr, Program, Type, Value};

use crate::diag::Diagnostic;

/// At most one P0400 diagnostic, naming the first dangling handle found.
pub(super) fn check(program: &Program) -> Vec<Diagnostic> {
    match first_dangling(program) {
        None => Vec::new(),
        Some((span, what)) => vec![
            Diagnostic::error("P0400", format!("malformed program: {what}"))
                .primary(span, "this item refers to something that does not exist")
                .note("this is a bug in whatever produced the IR, not in the .rules source"),
        ],
    }
}

fn first_dangling(p: &Program) -> Option<(prodc_ir::Span, String)> {
    let n_tasks = p.tasks.len();
    let n_signals = p.signals.len();
    let signal_ok = |id: prodc_ir::SignalId| id.index() < n_signals;
    let task_ok = |id: prodc_ir::TaskId| id.index() < n_tasks;

    for e in &p.enums {
        if e.variants.len() > usize::from(u16::MAX) {
            return Some((e.span, format!("enum {} has too many variants", e.name)));
        }
    }
    for t in &p.templates {
        for slot in &t.slots {
            if !type_ok(p, slot.ty) {
                return Some((slot.span, format!("slot {}.{} has an unknown enum type", t.name, slot.name)));
            }
        }
    }
    for s in &p.signals {
        if s.ack.is_some_and(|a| !signal_ok(a)) {
            return Some((s.span, format!("signal {} names an ack that does not exist", s.name)));
        }
    }
    for task in &p.tasks {
        let bad = |what: &str| Some((task.span, format!("task {} {what}", task.name)));
        if task.parent.is_some_and(|t| !task_ok(t)) || !task.children.iter().all(|&t| task_ok(t)) {
            return bad("refers to a task that does not exist");
        }
        let signals = task.accepts.iter().chain(&task.posts).chain(&task.registers);
        if !signals.copied().all(signal_ok) {
            return bad("refers to a signal that does not exist");
        }
        if task.initial.is_some_and(|s| s.index() >= task.states.len()) {
            return bad("has an initial state that does not exist");
        }
        if !task.rules.iter().all(|r| r.index() < p.rules.len()) {
            return bad("lists a rule that does not exist");
        }
        for state in &task.states {
            for tr in &state.transitions {
                if tr.target.index() >= task.states.len() {
                    return bad("has a transition to a state that does not exist");
                }
            }
        }
        for (trigger, span) in super::task_triggers(task) {
            if trigger.signal().is_some_and(|s| !signal_ok(s)) {
                return Some((
                    span,
                    format!("a trigger of task {} names a signal that does not exist", task.name),
                ));
            }
            if let prodc_ir::Trigger::ChildFailed(child) = trigger
                && child.index() >= p.tasks.len()
            {
                return Some((
                    span,
                    format!("a trigger of task {} names a task that does not exist", task.name),
                ));
            }
        }
        let actions = task
            .states
            .iter()
            .flat_map(|s| std::iter::once(&s.entry).chain(s.transitions.iter().map(|t| &t.actions)))
            .chain(task.handlers.iter().map(|h| &h.actions));
        for list in actions {
            if !list.iter().all(|a| action_ok(a, n_tasks, n_signals)) {
                return bad("has an action that refers to a task or signal that does not exist");
            }
        }
    }
    for rule in &p.rules {
        let bad = |what: &str| Some((rule.span, format!("rule {} {what}", rule.name)));
        if rule.task.is_some_and(|t| !task_ok(t)) || rule.table.is_some_and(|t| t.index() >= p.tables.len()) {
            return bad("belongs to a task or table that does not exist");
        }
        if !rule.conditions.iter().all(|c| condition_ok(p, c)) {
            return bad("has a pattern that refers to a template, slot or value that does not exist");
        }
        if !rule.actions.iter().all(|a| action_ok(a, n_tasks, n_signals)) {
            return bad("has an action that refers to a task or signal that does not exist");
        }
    }
    for table in &p.tables {
        if !table.rules.iter().all(|r| r.index() < p.rules.len()) {
            return Some((table.span, format!("table {} lists a rule that does not exist", table.name)));
        }
    }
    None
}

fn type_ok(p: &Program, ty: Type) -> bool {
    match ty {
        Type::Enum(e) => e.index() < p.enums.len(),
        _ => true,
    }
}

fn value_ok(p: &Program, v: &Value) -> bool {
    match v {
        Value::Enum(e, variant) => {
            p.enums.get(e.index()).is_some_and(|d| usize::from(*variant) < d.variants.len())
        }
        Value::Symbol(s) => (s.0 as usize) < p.symbols.len(),
        _ => true,
    }
}

fn condition_ok(p: &Program, c: &Condition) -> bool {
    match c {
        Condition::Pattern(pat) => {
            let Some(template) = p.templates.get(pat.template.index()) else { return false };
            pat.constraints.iter().all(|k| match k {
                Constraint::Bind { slot, .. } => slot.index() < template.slots.len(),
                Constraint::Test { .. } => true,
                Constraint::Compare { slot, rhs, .. } => {
                    slot.index() < template.slots.len() && !matches!(rhs, Expr::Const(v) if !value_ok(p, v))
                }
            })
        }
        Condition::Not(inner, _) | Condition::Exists(inner, _) => inner.iter().all(|c| condition_ok(p, c)),
        Condition::Test(..) => true,
    }
}

fn action_ok(a: &Action, n_tasks: usize, n_signals: usize) -> bool {
    match a {
        Action::Send { signal, to, .. } => signal.index() < n_signals && to.index() < n_tasks,
        Action::Ack { signal, .. } | Action::Post { signal, .. } => signal.index() < n_signals,
        _ => true,
    }
}
