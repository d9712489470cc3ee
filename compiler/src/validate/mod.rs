//! The validator: checks on a lowered [`Program`] that need whole-program knowledge — task
//! state machines (P04xx), the paper's communication rule and the hierarchy (P05xx), and rule
//! analysis over enum and bool slots (P06xx). Like naga's validator, it runs on the IR, after
//! name resolution and type checking have succeeded.
//!
//! Layout: `wellformed` first makes sure every handle the other passes follow is in range (a
//! program that fails it gets one P0400 diagnostic and nothing else, so that no later pass can
//! index out of bounds); then `tasks` (P04xx), `communication` and `hierarchy` (P05xx),
//! `overlap` and `tables` (P06xx, over the rule shapes of `shape`) each add their findings.
//! [`validate`] sorts them by primary span, then code, then message, so the output does not
//! depend on the order the passes run in; every map is ordered, so equal inputs give equal
//! outputs.
//!
//! Decisions worth knowing (each code's explanation in [`CODES`] says more):
//! - The sender of an action is the task whose state, transition or handler holds it, or the
//!   task of the rule (`Rule::task`); a top-level rule cannot send, ack or post (P0502).
//! - A control task acknowledges implicitly, with the declared ack, every event it accepts;
//!   other tasks only with their `ack` actions. An awaited ack that no receiver of the task's
//!   events answers with is a warning (P0405): the program is consistent, the transition dead.
//! - Reachability (P0402) follows every transition, whatever its trigger or guard; a state with
//!   no way out (P0403) is a reachable, non-initial state without transitions.
//! - Overlaps (P0601) are reported only when certain, and decision-table gaps (P0602) only when
//!   no rule can cover them; both read one fact per template (Table 1: one fact per sensor).
//!   See `shape` for what the analysis understands.

mod codes;
mod communication;
mod hierarchy;
mod overlap;
mod shape;
mod tables;
mod tasks;
mod wellformed;

#[cfg(test)]
mod tests;

use prodc_ir::{Action, Program, Rule, RuleId, Span, StateId, TaskId, Trigger};

use crate::diag::Diagnostic;

pub use codes::CODES;

/// Every diagnostic the validator finds in `program`, sorted by primary span, then code.
pub fn validate(program: &Program) -> Vec<Diagnostic> {
    let mut out = wellformed::check(program);
    if out.is_empty() {
        let sites = action_sites(program);
        tasks::check(program, &sites, &mut out);
        communication::check(program, &sites, &mut out);
        hierarchy::check(program, &mut out);
        overlap::check(program, &mut out);
        tables::check(program, &mut out);
    }
    out.sort_by(|a, b| {
        let (sa, sb) = (a.span(), b.span());
        (sa.file, sa.start, sa.end, a.code, &a.message).cmp(&(sb.file, sb.start, sb.end, b.code, &b.message))
    });
    out
}

/// Where a list of actions lives: what the communication checks need to know to find the
/// sending task and to point at the source (actions carry no spans of their own).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Place {
    /// The entry actions of a state.
    Entry(StateId),
    /// The actions of one of a state's transitions.
    Transition(StateId),
    /// A task-level `on` handler.
    Handler,
    /// The right-hand side of a rule.
    Rule(RuleId),
}

/// One list of actions and where it is.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Site<'a> {
    /// The task that runs the actions: the owner of the state, transition or handler, or the
    /// rule's task (`None` for a top-level rule).
    pub task: Option<TaskId>,
    pub place: Place,
    /// The span of the state, transition, handler or rule that holds the actions.
    pub span: Span,
    pub actions: &'a [Action],
}

impl Site<'_> {
    /// "the entry of state Lock of LOOK", "rule reach", ... for labels.
    pub fn describe(&self, program: &Program) -> String {
        let owner = |task: Option<TaskId>| task.map(|t| program.task(t).name.as_str()).unwrap_or("");
        match self.place {
            Place::Entry(s) => {
                let task = owner(self.task);
                format!("the entry of state {} of {task}", program.task_state_name(self.task, s))
            }
            Place::Transition(s) => {
                let task = owner(self.task);
                format!("a transition of state {} of {task}", program.task_state_name(self.task, s))
            }
            Place::Handler => format!("an `on` handler of {}", owner(self.task)),
            Place::Rule(r) => format!("rule {}", program.rule(r).name),
        }
    }
}

/// Small lookups the passes share.
trait ProgramExt {
    fn task_state_name(&self, task: Option<TaskId>, state: StateId) -> &str;
    fn signal_name(&self, id: prodc_ir::SignalId) -> &str;
    fn task_name(&self, id: TaskId) -> &str;
}

impl ProgramExt for Program {
    fn task_state_name(&self, task: Option<TaskId>, state: StateId) -> &str {
        task.map(|t| self.task(t).states[state.index()].name.as_str()).unwrap_or("")
    }
    fn signal_name(&self, id: prodc_ir::SignalId) -> &str {
        &self.signal(id).name
    }
    fn task_name(&self, id: TaskId) -> &str {
        &self.task(id).name
    }
}

/// Every list of actions in the program, in program order: per task its states (entry, then
/// transitions) and handlers, then every rule.
pub(crate) fn action_sites(program: &Program) -> Vec<Site<'_>> {
    let mut sites = Vec::new();
    for (t, task) in program.tasks.iter().enumerate() {
        let task_id = Some(TaskId(t as u32));
        for (s, state) in task.states.iter().enumerate() {
            let s = StateId(s as u32);
            sites.push(Site {
                task: task_id,
                place: Place::Entry(s),
                span: state.span,
                actions: &state.entry,
            });
            for tr in &state.transitions {
                sites.push(Site {
                    task: task_id,
                    place: Place::Transition(s),
                    span: tr.span,
                    actions: &tr.actions,
                });
            }
        }
        for h in &task.handlers {
            sites.push(Site { task: task_id, place: Place::Handler, span: h.span, actions: &h.actions });
        }
    }
    for (r, rule) in program.rules.iter().enumerate() {
        sites.push(rule_site(RuleId(r as u32), rule));
    }
    sites
}

fn rule_site(id: RuleId, rule: &Rule) -> Site<'_> {
    Site { task: rule.task, place: Place::Rule(id), span: rule.span, actions: &rule.actions }
}

/// Every trigger of a task's transitions and handlers, with the span of the transition or
/// handler that names it.
pub(crate) fn task_triggers(task: &prodc_ir::Task) -> impl Iterator<Item = (Trigger, Span)> + '_ {
    let transitions = task.states.iter().flat_map(|s| s.transitions.iter().map(|t| (t.trigger, t.span)));
    transitions.chain(task.handlers.iter().map(|h| (h.trigger, h.span)))
}

/// "A, B and C", for messages that list names.
pub(crate) fn join_names<S: AsRef<str>>(names: &[S]) -> String {
    join_with(names, "and")
}

/// "A, B or C".
pub(crate) fn join_alternatives<S: AsRef<str>>(names: &[S]) -> String {
    join_with(names, "or")
}

fn join_with<S: AsRef<str>>(names: &[S], conjunction: &str) -> String {
    match names {
        [] => String::new(),
        [one] => one.as_ref().to_string(),
        [init @ .., last] => {
            let init: Vec<&str> = init.iter().map(|s| s.as_ref()).collect();
            format!("{} {conjunction} {}", init.join(", "), last.as_ref())
        }
    }
}
