//! The production system inside the conscious task (Fig. 7): messages and acks rewrite working
//! memory through TOP's handlers, the rules run, and their effects are routed like task actions.

mod support;

use std::sync::Arc;

use prodc_ir::eval::Effect;
use prodc_ir::{
    Action, Expr, FieldId, Handler, Program, SignalId, SlotDef, SlotId, Span, Template, TemplateId, Trigger,
    Type, Value,
};
use prodc_runtime::{Config, Runtime, Status, TraceKind};
use support::{FakeProductionSystem, FakeRule, eye_script, fig6, states_of, vec3};

const SENSORS: TemplateId = TemplateId(0);
const SEEN: SlotId = SlotId(0);
const POS: SlotId = SlotId(1);
const LOCKED: SlotId = SlotId(2);

/// Fig. 6's hierarchy with a TOP that has no states: its handlers rewrite `sensors` and its
/// rules decide.
fn rule_driven_top() -> Arc<Program> {
    let mut p = (*fig6()).clone();
    let slot = |name: &str, ty: Type, default: Value| SlotDef {
        name: name.into(),
        ty,
        default,
        span: Span::default(),
    };
    p.templates.push(Template {
        name: "sensors".into(),
        doc: None,
        slots: vec![
            slot("seen", Type::Bool, Value::Bool(false)),
            slot("pos", Type::Vec3, vec3(0.0, 0.0, 0.0)),
            slot("locked", Type::Bool, Value::Bool(false)),
        ],
        views: Vec::new(),
        segments: None,
        span: Span::default(),
    });
    let sig = |n: &str| p.signal_by_name(n).unwrap();
    let (seen, lock_ack, ulock_ack) = (sig("Seen"), sig("LockAck"), sig("ULockAck"));
    let top = &mut p.tasks[0];
    top.states.clear();
    top.initial = None;
    top.registers.push(seen);
    let rewrite = |slots: Vec<(SlotId, Expr)>| Action::Rewrite { template: SENSORS, slots };
    let on = |trigger, actions| Handler { trigger, actions, span: Span::default() };
    top.handlers = vec![
        on(
            Trigger::Message(seen),
            vec![rewrite(vec![(SEEN, Expr::Const(Value::Bool(true))), (POS, Expr::Data(FieldId(0)))])],
        ),
        on(Trigger::Ack(lock_ack), vec![rewrite(vec![(LOCKED, Expr::Const(Value::Bool(true)))])]),
        on(
            Trigger::Ack(ulock_ack),
            vec![Action::Print { parts: vec![Expr::Const(Value::Str("released".into()))] }],
        ),
    ];
    Arc::new(p)
}

fn is_true(slot: SlotId) -> impl Fn(&support::Memory) -> bool {
    move |wm| wm.get(&(SENSORS, slot)) == Some(&Value::Bool(true))
}

fn run(program: Arc<Program>, rules: Vec<FakeRule>) -> Runtime {
    let mut rt = Runtime::new(program, Config::default()).unwrap();
    rt.bind_hardware("eye", Box::new(eye_script()));
    rt.set_production_system("TOP", Box::new(FakeProductionSystem::new(rules))).unwrap();
    rt.start().unwrap();
    rt.run_until(1_000_000).unwrap();
    rt
}

fn effect(p: &Program, signal: &str, to: &str, args: Vec<Value>) -> Effect {
    let signal: SignalId = p.signal_by_name(signal).unwrap();
    Effect::Send { signal, to: p.task_by_name(to).unwrap(), args }
}

#[test]
fn sensor_messages_rewrite_working_memory_and_rules_command_the_unconscious_tasks() {
    let program = rule_driven_top();
    let rules = vec![
        FakeRule::new(
            "lock_on_seen",
            is_true(SEEN),
            vec![effect(&program, "Lock", "LOOK", vec![vec3(0.3, 0.0, 0.1)])],
        ),
        FakeRule::new(
            "release_when_locked",
            is_true(LOCKED),
            vec![effect(&program, "ULock", "LOOK", vec![])],
        ),
    ];
    let rt = run(program, rules);
    let top: Vec<String> = rt
        .trace()
        .iter()
        .filter(|e| e.task == "TOP")
        .filter_map(|e| match &e.what {
            TraceKind::Fired { rule } => Some(format!("{} fire {rule}", e.t_us)),
            TraceKind::Event { signal, to, .. } => Some(format!("{} event {signal} -> {to}", e.t_us)),
            TraceKind::Print { text } => Some(format!("{} print {text}", e.t_us)),
            _ => None,
        })
        .collect();
    // Seen (posted at 8.3 ms) reaches TOP at its 50 ms tick; LockAck at 100 ms; ULockAck at 150 ms.
    // Each firing is traced by name before its effects.
    assert_eq!(
        top,
        [
            "50000 fire lock_on_seen",
            "50000 event Lock -> LOOK",
            "100000 fire release_when_locked",
            "100000 event ULock -> LOOK",
            "150000 print released"
        ]
    );
    assert_eq!(
        states_of(&rt, "LOOK"),
        ["->Idle", "Idle->Lock", "Lock->TermL", "TermL->Idle", "Idle->ULock", "ULock->TermU", "TermU->Idle"]
    );
}

#[test]
fn a_rule_breaking_the_communication_rule_fails_the_conscious_task() {
    let program = rule_driven_top();
    let rules = vec![FakeRule::new("bad", is_true(SEEN), vec![effect(&program, "Detect", "EYECNT", vec![])])];
    let rt = run(program, rules);
    let top = rt.query("TOP").unwrap();
    assert_eq!(top.status, Status::Failed);
    let reason = top.failure.as_deref().unwrap();
    assert!(reason.starts_with("rule bad: event Detect to EYECNT: events go only to"), "{reason}");
    // Its subtree is cancelled with it.
    assert_eq!(rt.tmdb().with_status(Status::Cancelled), ["LOOK", "MOVE", "EYECNT"]);
}

#[test]
fn rewriting_without_a_production_system_is_a_task_error() {
    let mut rt = Runtime::new(rule_driven_top(), Config::default()).unwrap();
    rt.bind_hardware("eye", Box::new(eye_script()));
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    let top = rt.query("TOP").unwrap();
    assert_eq!(top.status, Status::Failed);
    assert_eq!(top.failure.as_deref(), Some("task `TOP` has no production system"));
}
