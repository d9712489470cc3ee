//! Tests of the validator on IR built in Rust (the `.rules` corpus comes with the parser).

mod builder;
mod corpus;
mod oracle;
mod random;
mod rules;

use prodc_ir::{Level, Program, SignalId, StateId, TaskId, Trigger};

use self::builder::{B, ack, codes, post, render, send};
use super::{CODES, validate};
use crate::diag::Severity;

/// The paper's Fig. 5/6 in miniature: TOP commands LOOK, LOOK drives EYECNT, EYECNT posts what
/// it sees. Valid as built; tests break one thing each.
struct Paper {
    b: B,
    top: TaskId,
    look: TaskId,
    eyecnt: TaskId,
    lock: SignalId,
    lock_ack: SignalId,
    obs_start: SignalId,
    seen: SignalId,
    look_idle: StateId,
    look_lock: StateId,
}

fn paper() -> Paper {
    let mut b = B::new();
    let obs_started = b.ack("ObservationStarted");
    let obs_start = b.event("ObservationStart", Some(obs_started), Some(500));
    let lock_ack = b.ack("LockAck");
    let lock = b.event("Lock", Some(lock_ack), Some(2000));
    let seen = b.message("Seen");

    let top = b.task("TOP", Level::Conscious);
    let look = b.task("LOOK", Level::Unconscious);
    let eyecnt = b.task("EYECNT", Level::Control);
    b.child(top, look);
    b.child(look, eyecnt);

    let start = b.state(top, "Start");
    let wait = b.state(top, "Wait");
    b.entry(top, start, vec![send(lock, look)]);
    b.on(top, start, Trigger::Done, wait);
    b.on(top, wait, Trigger::Ack(lock_ack), start);
    b.on(top, wait, Trigger::Timeout(lock), start);

    b.t(look).registers.push(seen);
    b.handler(look, Trigger::Message(seen), vec![]);
    let look_idle = b.state(look, "Idle");
    let look_lock = b.state(look, "Lock");
    let term_l = b.state(look, "TermL");
    b.on(look, look_idle, Trigger::Event(lock), look_lock);
    b.accept(look, lock);
    b.entry(look, look_lock, vec![send(obs_start, eyecnt)]);
    b.on(look, look_lock, Trigger::Ack(obs_started), term_l);
    b.on(look, look_lock, Trigger::Timeout(obs_start), look_idle);
    b.entry(look, term_l, vec![ack(lock_ack)]);
    b.on(look, term_l, Trigger::Done, look_idle);

    b.accept(eyecnt, obs_start);
    b.t(eyecnt).posts.push(seen);
    Paper { b, top, look, eyecnt, lock, lock_ack, obs_start, seen, look_idle, look_lock }
}

fn check(b: &B) -> Vec<crate::diag::Diagnostic> {
    validate(&b.build())
}

#[test]
fn the_paper_example_is_clean() {
    let p = paper();
    assert_eq!(render(&check(&p.b)), "");
}

#[test]
fn output_is_sorted_and_deterministic() {
    let mut p = paper();
    // Several independent problems, built in an order unlike their spans'.
    let orphan = p.b.state(p.look, "Orphan");
    p.b.on(p.look, p.look_lock, Trigger::After(0), p.look_idle);
    p.b.entry(p.top, StateId(0), vec![send(p.obs_start, p.eyecnt)]);
    p.b.t(p.look).registers.clear();
    let _ = orphan;
    let first = check(&p.b);
    assert_eq!(first, check(&p.b));
    let keys: Vec<_> = first.iter().map(|d| (d.span().start, d.code)).collect();
    let mut sorted = keys.clone();
    sorted.sort();
    assert_eq!(keys, sorted);
    assert!(first.len() >= 4, "{}", render(&first));
}

#[test]
fn codes_are_registered_once_in_order_with_examples_and_fixes() {
    let mut previous = "";
    for c in CODES {
        assert!(c.code > previous, "{} out of order", c.code);
        assert!(["P04", "P05", "P06"].iter().any(|r| c.code.starts_with(r)), "{} out of range", c.code);
        assert!(c.explanation.contains("Fix:"), "{} has no fix", c.code);
        assert!(!c.title.is_empty());
        previous = c.code;
    }
    assert!(crate::diag::explain("p0601").is_some());
}

#[test]
fn dangling_handles_give_one_p0400_and_nothing_else() {
    let mut p = paper();
    p.b.entry(p.top, StateId(0), vec![send(p.lock, TaskId(99))]);
    p.b.t(p.look).initial = None; // would be P0401, but the program is not analysed
    let mut program: Program = p.b.build();
    assert_eq!(codes(&validate(&program)), ["P0400"]);
    program.tasks[0].states[0].entry.clear();
    program.tasks[0].states[0].transitions[0].target = StateId(7);
    let d = validate(&program);
    assert_eq!(codes(&d), ["P0400"]);
    assert!(d[0].message.contains("TOP has a transition to a state that does not exist"), "{}", d[0].message);
}

// ---- P04xx: state machines ----

#[test]
fn missing_initial_state() {
    let mut p = paper();
    p.b.t(p.look).initial = None;
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0401"]);
    assert_eq!(d[0].message, "task LOOK has states but no initial state");
    assert_eq!(d[0].help.as_deref(), Some("name the state the task starts in: `initial Idle;`"));
    assert!(d[0].is_error());
}

#[test]
fn unreachable_and_trap_states() {
    let mut p = paper();
    let analyze = p.b.state(p.look, "Analyze");
    p.b.on(p.look, analyze, Trigger::Done, p.look_idle);
    let stuck = p.b.state(p.look, "Stuck");
    p.b.on(p.look, p.look_idle, Trigger::After(100), stuck);
    // An initial state without transitions is an idle task, not a trap.
    let ctl = p.b.task("ARMCNT", Level::Control);
    p.b.child(p.look, ctl);
    p.b.state(ctl, "Resting");
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0402", "P0403"], "{}", render(&d));
    assert_eq!(d[0].message, "state Analyze of task LOOK is unreachable from its initial state Idle");
    assert_eq!(d[0].severity, Severity::Warning);
    assert_eq!(
        d[1].message,
        "state Stuck of task LOOK has no way out: once entered, the task stays in it for ever"
    );
    assert_eq!(d[1].help.as_deref(), Some("add a transition back to the idle state, e.g. `done -> Idle;`"));
}

#[test]
fn an_unreachable_state_without_transitions_is_reported_once() {
    let mut p = paper();
    p.b.state(p.look, "Island");
    assert_eq!(codes(&check(&p.b)), ["P0402"]);
}

#[test]
fn event_nobody_handles() {
    let mut p = paper();
    let end_ack = p.b.ack("ObservationEnded");
    let obs_end = p.b.event("ObservationEnd", Some(end_ack), None);
    let term = p.b.state(p.look, "ULock");
    p.b.on(p.look, p.look_idle, Trigger::After(10), term);
    p.b.entry(p.look, term, vec![send(obs_end, p.eyecnt)]);
    p.b.on(p.look, term, Trigger::Done, p.look_idle);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0404"], "{}", render(&d));
    assert_eq!(d[0].message, "event ObservationEnd is sent to EYECNT, which never handles it");
    assert_eq!(d[0].labels[0].message, "the entry of state ULock of LOOK sends ObservationEnd to EYECNT");
    assert_eq!(d[0].help.as_deref(), Some("add it to EYECNT's list: `accepts ObservationEnd;`"));
    assert_eq!(d[0].notes, ["EYECNT handles ObservationStart", "did you mean to send ObservationStart?"]);
    // Declaring it fixes it.
    p.b.accept(p.eyecnt, obs_end);
    assert_eq!(codes(&check(&p.b)), [] as [&str; 0]);
}

#[test]
fn event_nobody_handles_suggests_a_close_name_and_handlers_count() {
    let mut p = paper();
    let lok = p.b.event("Lok", None, None);
    p.b.entry(p.top, StateId(0), vec![send(lok, p.look)]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0404"]);
    assert_eq!(d[0].notes, ["LOOK handles Lock", "did you mean to send Lock?"]);
    assert_eq!(
        d[0].help.as_deref(),
        Some("add a transition `on Lok -> State;` to a state of LOOK (or a task-level `on Lok { }` handler)")
    );
    // A task-level handler handles it.
    p.b.handler(p.look, Trigger::Event(lok), vec![]);
    assert!(check(&p.b).is_empty());
}

#[test]
fn ack_awaited_but_never_sent() {
    let mut p = paper();
    let started = p.b.ack("Started");
    p.b.on(p.look, p.look_lock, Trigger::Ack(started), p.look_idle);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0405"], "{}", render(&d));
    assert_eq!(d[0].severity, Severity::Warning);
    assert_eq!(
        d[0].message,
        "task LOOK waits for ack Started, but no task it sends events to ever answers with it"
    );
    assert_eq!(d[0].notes, ["LOOK sends ObservationStart to EYECNT, which answers with ObservationStarted"]);
    assert!(d[0].help.as_deref().unwrap().starts_with("no event declares `-> Started`"));
}

#[test]
fn explicit_acks_of_a_task_with_states_count_and_missing_ones_are_reported() {
    let mut p = paper();
    // LOOK acks LockAck explicitly (TermL); drop it and TOP's `on ack LockAck` is dead.
    p.b.t(p.look).states[2].entry.clear();
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0405"], "{}", render(&d));
    assert_eq!(d[0].notes, ["TOP sends Lock to LOOK, which never acknowledges"]);
    assert_eq!(
        d[0].help.as_deref(),
        Some("LockAck answers Lock: make the receiver acknowledge with `ack LockAck { };` while handling it")
    );
}

#[test]
fn timeouts_that_cannot_fire_and_zero_timers() {
    let mut p = paper();
    let plain = p.b.event("Plain", None, None);
    p.b.accept(p.look, plain);
    p.b.handler(p.look, Trigger::Event(plain), vec![]);
    p.b.entry(p.top, StateId(0), vec![send(plain, p.look)]);
    p.b.on(p.top, StateId(1), Trigger::Timeout(plain), StateId(0));
    p.b.on(p.look, p.look_lock, Trigger::Timeout(p.lock), p.look_idle);
    p.b.on(p.look, p.look_lock, Trigger::After(0), p.look_idle);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0406", "P0407", "P0408"], "{}", render(&d));
    assert_eq!(d[0].message, "`on timeout Plain` never fires: event Plain declares no timeout");
    assert_eq!(d[0].notes, ["a timeout needs an ack to wait for: the event must name one with `->`"]);
    assert_eq!(d[1].message, "task LOOK waits for a timeout of event Lock, but never sends Lock");
    assert_eq!(d[2].message, "`after 0ms` fires as soon as the state is entered");
}

#[test]
fn transitions_after_an_unguarded_done_are_dead() {
    let mut p = paper();
    // TOP's Start: `done -> Wait` first; add an event transition and a second `done`.
    p.b.on(p.top, StateId(0), Trigger::Ack(p.lock_ack), StateId(1));
    p.b.on(p.top, StateId(0), Trigger::Done, StateId(0));
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0409", "P0409"], "{}", render(&d));
    assert_eq!(
        d[0].message,
        "this transition of state Start of task TOP can never fire: the state is left at once by `done`"
    );
    // A guarded `done` shadows nothing.
    let mut p = paper();
    p.b.t(p.top).states[0].transitions[0].guard = Some(prodc_ir::Expr::Const(prodc_ir::Value::Bool(true)));
    p.b.on(p.top, StateId(0), Trigger::Ack(p.lock_ack), StateId(1));
    assert!(check(&p.b).is_empty(), "{}", render(&check(&p.b)));
}

// ---- P05xx: communication ----

#[test]
fn events_go_only_to_children_and_the_same_level() {
    let mut p = paper();
    // TOP -> EYECNT skips a level: EYECNT is LOOK's child.
    p.b.entry(p.top, StateId(0), vec![send(p.obs_start, p.eyecnt)]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0501"], "{}", render(&d));
    assert_eq!(
        d[0].message,
        "TOP (conscious) sends event ObservationStart to EYECNT (control), which is neither one of its children nor a task of its level"
    );
    assert_eq!(d[0].labels[1].message, "EYECNT is not one of TOP's children");

    // Upward: LOOK -> TOP.
    let mut p = paper();
    let up = p.b.event("Up", None, None);
    p.b.handler(p.top, Trigger::Event(up), vec![]);
    p.b.handler(p.look, Trigger::Message(p.seen), vec![send(up, p.top)]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0501"], "{}", render(&d));
    assert_eq!(d[0].labels[1].message, "TOP is above LOOK");
    assert_eq!(
        d[0].help.as_deref(),
        Some("to tell a task above it, LOOK posts a message that TOP registers for")
    );

    // Across the same level: fine.
    let mut p = paper();
    let mv = p.b.task("MOVE", Level::Unconscious);
    p.b.child(p.top, mv);
    let analyze = p.b.event("Analyze", None, None);
    p.b.handler(mv, Trigger::Event(analyze), vec![]);
    p.b.accept(mv, analyze);
    p.b.handler(p.look, Trigger::Event(p.lock), vec![send(analyze, mv)]);
    assert!(check(&p.b).is_empty(), "{}", render(&check(&p.b)));
}

#[test]
fn top_level_rules_cannot_communicate() {
    let mut p = paper();
    let r = vec![send(p.lock, p.look), post(p.seen)];
    p.b.rule("go", None, 0, vec![], r);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0502", "P0502"], "{}", render(&d));
    // Same span and code: ordered by message.
    assert_eq!(d[0].message, "rule go posts message Seen, but it belongs to no task");
    assert_eq!(d[1].message, "rule go sends event Lock, but it belongs to no task");
    // The same rule inside TOP sends fine (TOP does not declare `posts Seen`: keep only the send).
    let mut p = paper();
    p.b.rule("go", Some(p.top), 0, vec![], vec![send(p.lock, p.look)]);
    assert!(check(&p.b).is_empty(), "{}", render(&check(&p.b)));
}

#[test]
fn acks_only_answer_accepted_events() {
    let mut p = paper();
    p.b.entry(p.look, p.look_idle, vec![ack(p.lock_ack)]); // fine: LOOK accepts Lock
    let analyze_ack = p.b.ack("AnalyzeAck");
    let _analyze = p.b.event("Analyze", Some(analyze_ack), None);
    p.b.handler(p.look, Trigger::Event(p.lock), vec![ack(analyze_ack)]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0503"], "{}", render(&d));
    assert_eq!(
        d[0].message,
        "task LOOK acknowledges with AnalyzeAck, but accepts no event answered by AnalyzeAck"
    );
    assert_eq!(d[0].notes, ["AnalyzeAck answers Analyze, which LOOK does not accept"]);
    assert_eq!(d[0].help.as_deref(), Some("LOOK may acknowledge with LockAck (for Lock)"));
}

#[test]
fn posts_must_be_declared() {
    let mut p = paper();
    let other = p.b.message("Other");
    p.b.handler(p.eyecnt, Trigger::Event(p.obs_start), vec![post(other)]);
    p.b.t(p.look).registers.push(other);
    p.b.handler(p.look, Trigger::Message(other), vec![]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0504"], "{}", render(&d));
    assert_eq!(d[0].message, "task EYECNT posts message Other without declaring it");
    assert_eq!(d[0].help.as_deref(), Some("declare it in task EYECNT: `posts Other;`"));
}

#[test]
fn registrations_and_lost_messages() {
    let mut p = paper();
    let mv = p.b.task("MOVE", Level::Unconscious);
    p.b.child(p.top, mv);
    // MOVE registers for Seen, but EYECNT is below LOOK, not MOVE.
    p.b.t(mv).registers.push(p.seen);
    // Nobody posts Gripped.
    let gripped = p.b.message("Gripped");
    p.b.t(mv).registers.push(gripped);
    // Moved is posted by MOVE; nobody above registers.
    let moved = p.b.message("Moved");
    p.b.t(mv).posts.push(moved);
    // LOOK handles a message it did not register for.
    p.b.handler(p.look, Trigger::Message(moved), vec![]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0505", "P0506", "P0507", "P0508"], "{}", render(&d));
    assert_eq!(
        d[0].message,
        "task MOVE registers for message Seen, but only EYECNT posts it, and messages travel upward only"
    );
    assert_eq!(d[0].labels[1].message, "EYECNT posts Seen but is not a descendant of MOVE");
    assert_eq!(d[1].message, "task MOVE registers for message Gripped, which no task posts");
    assert_eq!(d[2].message, "message Moved posted by MOVE is lost: no task above MOVE registers for it");
    assert_eq!(d[2].help.as_deref(), Some("add `register Moved;` to TOP or another ancestor"));
    assert_eq!(d[3].message, "task LOOK handles message Moved but does not register for it");
}

// ---- P051x: hierarchy ----

#[test]
fn a_child_has_one_parent_and_links_agree() {
    let mut p = paper();
    let mv = p.b.task("MOVE", Level::Unconscious);
    p.b.child(p.top, mv);
    p.b.t(mv).children.push(p.eyecnt); // EYECNT now listed by LOOK and MOVE
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0510"], "{}", render(&d));
    assert_eq!(d[0].message, "task EYECNT has 2 parents, LOOK and MOVE, but a task has exactly one parent");
    assert_eq!(d[0].labels.len(), 3);
    assert_eq!(d[0].labels[2].message, "MOVE lists it among its children");

    // `parent MOVE;` in a child that TOP lists: two parents as well.
    let mut p = paper();
    let mv = p.b.task("MOVE", Level::Unconscious);
    p.b.child(p.top, mv);
    p.b.t(p.look).parent = Some(mv);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0510"], "{}", render(&d));
    assert_eq!(d[0].message, "task LOOK has 2 parents, TOP and MOVE, but a task has exactly one parent");
    assert_eq!(d[0].labels[2].message, "MOVE is named by its `parent`");

    let mut p = paper();
    p.b.t(p.top).children.clear();
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0511"], "{}", render(&d));
    assert_eq!(
        d[0].message,
        "task LOOK names TOP as its parent, but TOP does not list it among its children"
    );

    let mut p = paper();
    p.b.t(p.eyecnt).parent = None;
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0511"], "{}", render(&d));
    assert_eq!(d[0].message, "task LOOK lists EYECNT as a child, but EYECNT names no parent");
}

#[test]
fn cycles_are_named() {
    let mut b = B::new();
    let a = b.task("A", Level::Unconscious);
    let c = b.task("C", Level::Unconscious);
    let d_ = b.task("D", Level::Unconscious);
    b.child(a, c);
    b.child(c, d_);
    b.child(d_, a);
    let d = check(&b);
    assert_eq!(codes(&d), ["P0512"], "{}", render(&d));
    assert_eq!(d[0].message, "the task hierarchy has a cycle: A -> C -> D -> A");
    assert_eq!(d[0].labels.len(), 3);
}

#[test]
fn a_self_parent_is_a_cycle() {
    let mut b = B::new();
    let a = b.task("A", Level::Conscious);
    b.child(a, a);
    assert_eq!(check(&b)[0].message, "the task hierarchy has a cycle: A -> A");
}

#[test]
fn levels_go_down_the_hierarchy() {
    let mut b = B::new();
    let arm = b.task("ARMCNT", Level::Control);
    let mv = b.task("MOVE", Level::Unconscious);
    b.child(arm, mv);
    let d = check(&b);
    assert_eq!(codes(&d), ["P0513"]);
    assert_eq!(
        d[0].message,
        "task MOVE is unconscious but its parent ARMCNT is control: a child's level must be the same as its parent's or lower"
    );
}

#[test]
fn rules_live_in_conscious_tasks() {
    let mut p = paper();
    p.b.rule("home", Some(p.look), 0, vec![], vec![]);
    p.b.rule("plan", Some(p.top), 0, vec![], vec![]);
    let d = check(&p.b);
    assert_eq!(codes(&d), ["P0514"]);
    assert_eq!(
        d[0].message,
        "rule home is inside task LOOK, which is unconscious: only conscious tasks run production rules"
    );
}

#[test]
fn snapshot_of_a_broken_hierarchy() {
    let mut p = paper();
    let arm = p.b.task("ARMCNT", Level::Control);
    let mv = p.b.task("MOVE", Level::Unconscious);
    p.b.child(arm, mv);
    p.b.entry(p.top, StateId(0), vec![send(p.obs_start, p.eyecnt)]);
    p.b.rule("reflex", Some(mv), 5, vec![], vec![]);
    p.b.t(p.look).registers.clear();
    insta::assert_snapshot!(render(&check(&p.b)));
}
