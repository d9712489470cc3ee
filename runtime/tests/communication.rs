//! The communication rule at run time: events down to children and across a level, acks back
//! to the sender, messages up through the Post-office to registered ancestors. Everything else
//! is refused with an error to the sender and a trace entry.

mod support;

use prodc_ir::eval::Effect;
use prodc_ir::{Level, Type, Value};
use prodc_runtime::{Config, Runtime, RuntimeError, ScriptedHardware, Status, TraceKind};
use support::{Builder, add, eye_script, fig6, int, started, vec3};

fn refusals(rt: &Runtime) -> Vec<(String, String)> {
    rt.trace()
        .iter()
        .filter_map(|e| match &e.what {
            TraceKind::Refused { action, reason } => Some((e.task.clone(), format!("{action}: {reason}"))),
            _ => None,
        })
        .collect()
}

#[test]
fn refused_routes_return_errors_and_are_traced() {
    let mut rt = started(fig6(), eye_script());
    let p = rt.program().clone();
    let sig = |n: &str| p.signal_by_name(n).unwrap();
    let task = |n: &str| p.task_by_name(n).unwrap();
    let lock = |to: &str, args: Vec<Value>| Effect::Send { signal: sig("Lock"), to: task(to), args };
    let target = || vec![vec3(0.0, 0.0, 0.0)];
    // (sender, effect, what the refusal must say); each is refused, none fails the sender.
    let cases: Vec<(&str, Effect, &str)> = vec![
        ("LOOK", lock("TOP", target()), "events go only to the sender's children and tasks of its own level"),
        (
            "TOP",
            Effect::Send { signal: sig("Detect"), to: task("EYECNT"), args: vec![] },
            "not a child of TOP",
        ),
        ("EYECNT", lock("LOOK", target()), "events go only to"),
        ("LOOK", lock("LOOK", target()), "does not send events to itself"),
        (
            "TOP",
            Effect::Send { signal: sig("Go"), to: task("LOOK"), args: vec![] },
            "LOOK does not accept `Go`",
        ),
        (
            "TOP",
            Effect::Send { signal: sig("Seen"), to: task("LOOK"), args: target() },
            "`Seen` is not an event",
        ),
        ("TOP", lock("LOOK", vec![]), "`Lock` has 1 field(s), got 0"),
        ("TOP", lock("LOOK", vec![Value::Bool(true)]), "field `target` of `Lock` is a Vec3"),
        ("TOP", lock("LOOK", vec![Value::Symbol(prodc_ir::Symbol(999))]), "names a symbol or enum variant"),
        ("MOVE", Effect::Ack { signal: sig("GoAck"), args: target() }, "no event is being handled"),
        ("LOOK", Effect::Post { signal: sig("Seen"), args: target() }, "LOOK does not declare `posts Seen`"),
        ("TOP", Effect::Post { signal: sig("Lock"), args: target() }, "`Lock` is not a message"),
    ];
    for (i, (from, effect, expected)) in cases.into_iter().enumerate() {
        match rt.inject(from, effect) {
            Err(RuntimeError::Refused(reason)) => assert!(reason.contains(expected), "case {i}: {reason}"),
            other => panic!("case {i} was not refused: {other:?}"),
        }
        let traced = refusals(&rt);
        assert_eq!(traced.len(), i + 1, "case {i} left no trace entry");
        assert_eq!(traced[i].0, from);
    }
    assert!(rt.tmdb().records().iter().all(|r| r.status == Status::Running));
    assert_eq!(rt.inject("NOPE", Effect::Print("x".into())), Err(RuntimeError::UnknownTask("NOPE".into())));
    assert_eq!(rt.send("LOOK", "Nope", vec![]), Err(RuntimeError::UnknownSignal("Nope".into())));
    // What the rule allows goes through: a parent to its child, and within a level.
    rt.inject("MOVE", Effect::Send { signal: sig("Analyze"), to: task("LOOK"), args: vec![] }).unwrap();
    rt.inject("TOP", lock("LOOK", target())).unwrap();
}

#[test]
fn a_refusal_in_a_tasks_own_action_fails_it_and_its_parent_hears() {
    let mut b = Builder::new();
    b.ack("PingAck", &[]).event("Ping", &[], Some("PingAck"), None);
    b.task("TOP", Level::Conscious, None).task("X", Level::Unconscious, Some("TOP"));
    b.state("TOP", "Idle", false, vec![]);
    b.on("TOP", "Idle", b.on_event("Ping"), None, vec![], "Idle");
    b.state("X", "Start", false, vec![b.send("Ping", vec![], "TOP")]);
    let mut rt = Runtime::new(b.build(), Config::default()).unwrap();
    rt.start().unwrap();
    let x = rt.query("X").unwrap();
    assert_eq!(x.status, Status::Failed);
    assert!(x.failure.as_deref().unwrap().contains("events go only to"), "{:?}", x.failure);
    assert_eq!(rt.query("TOP").unwrap().status, Status::Running);
    assert!(
        rt.trace()
            .iter()
            .any(|e| e.task == "TOP"
                && matches!(&e.what, TraceKind::ChildFailed { child, .. } if child == "X"))
    );
}

#[test]
fn a_full_inbox_refuses_the_next_signal() {
    let config = Config { inbox_capacity: 2, ..Config::default() };
    let mut rt = Runtime::new(fig6(), config).unwrap();
    rt.bind_hardware("eye", Box::new(eye_script()));
    rt.start().unwrap();
    // TOP's initial Lock already waits in LOOK's inbox; one more fits, the third is refused.
    let target = vec![vec3(0.0, 0.0, 0.0)];
    rt.send("LOOK", "Lock", target.clone()).unwrap();
    let err = rt.send("LOOK", "Lock", target).unwrap_err();
    assert!(matches!(&err, RuntimeError::Refused(r) if r.contains("inbox of LOOK is full")), "{err}");
    // Nothing is lost silently: the extra Lock that LOOK cannot take in state Lock is reported.
    rt.run_until(20_000).unwrap();
    assert!(rt.trace().iter().any(
        |e| e.task == "LOOK" && matches!(&e.what, TraceKind::Ignored { signal, .. } if signal == "Lock")
    ));
}

/// TOP -> A -> C1 and TOP -> B -> C2. A, B and TOP register `Seen`; TOP registers `Alarm`;
/// nobody registers `Noise`. C1 posts Seen and Alarm, C2 posts Seen and Noise.
fn post_office_program() -> std::sync::Arc<prodc_ir::Program> {
    let mut b = Builder::new();
    b.message("Seen", &[("pos", Type::Vec3)]).message("Alarm", &[]).message("Noise", &[]);
    b.task("TOP", Level::Conscious, None);
    b.task("A", Level::Unconscious, Some("TOP")).task("B", Level::Unconscious, Some("TOP"));
    b.task("C1", Level::Control, Some("A")).task("C2", Level::Control, Some("B"));
    b.posts("C1", &["Seen", "Alarm"]).posts("C2", &["Seen", "Noise"]);
    for t in ["TOP", "A", "B"] {
        b.var(t, "seen", Value::Int(0)).register(t, "Seen");
        let count = b.set(t, "seen", add(b.self_var(t, "seen"), int(1)));
        b.handler(t, b.on_message("Seen"), vec![count]);
    }
    b.var("TOP", "alarms", Value::Int(0)).register("TOP", "Alarm");
    let alarm = b.set("TOP", "alarms", add(b.self_var("TOP", "alarms"), int(1)));
    b.handler("TOP", b.on_message("Alarm"), vec![alarm]);
    b.build()
}

#[test]
fn the_post_office_delivers_upward_to_registered_ancestors_only() {
    let mut rt = Runtime::new(post_office_program(), Config::default()).unwrap();
    rt.bind_hardware(
        "C1",
        Box::new(ScriptedHardware::new().post_at(5_000, "Seen", vec![vec3(1.0, 2.0, 3.0)]).post_at(
            5_000,
            "Alarm",
            vec![],
        )),
    );
    rt.bind_hardware(
        "C2",
        Box::new(ScriptedHardware::new().post_at(10_000, "Seen", vec![vec3(0.0, 0.0, 0.0)]).post_at(
            10_000,
            "Noise",
            vec![],
        )),
    );
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    let posts: Vec<(String, String, Vec<String>)> = rt
        .trace()
        .iter()
        .filter_map(|e| match &e.what {
            TraceKind::Post { signal, to, .. } => Some((e.task.clone(), signal.clone(), to.clone())),
            _ => None,
        })
        .collect();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert_eq!(
        posts,
        vec![
            ("C1".into(), "Seen".into(), s(&["A", "TOP"])),
            ("C1".into(), "Alarm".into(), s(&["TOP"])),
            ("C2".into(), "Seen".into(), s(&["B", "TOP"])),
            ("C2".into(), "Noise".into(), s(&[])),
        ]
    );
    // B registered Seen but is no ancestor of C1: it got only C2's.
    assert_eq!(rt.task_var("A", "seen"), Some(&Value::Int(1)));
    assert_eq!(rt.task_var("B", "seen"), Some(&Value::Int(1)));
    assert_eq!(rt.task_var("TOP", "seen"), Some(&Value::Int(2)));
    assert_eq!(rt.task_var("TOP", "alarms"), Some(&Value::Int(1)));
    let text = prodc_runtime::render_entries(rt.trace());
    assert!(text.contains("post Noise -> (no registered upper task)"), "{text}");
}

#[test]
fn acks_answer_the_event_being_served_even_from_a_later_state() {
    // Fig. 6 semantics: TermL is entered on EYECNT's ack, yet its `ack LockAck` goes to TOP.
    let mut rt = started(fig6(), eye_script());
    rt.run_until(300_000).unwrap();
    assert_eq!(rt.query("LOOK").unwrap().state.as_deref(), Some("Idle"));
    let id = rt.send("LOOK", "ULock", vec![]).unwrap();
    rt.run_until(600_000).unwrap();
    let acks = rt.supervisor_acks();
    assert_eq!(acks.len(), 1);
    assert_eq!(acks[0].request, id);
    assert_eq!(rt.program().signal(acks[0].signal).name, "ULockAck");
    assert_eq!(rt.program().task(acks[0].from).name, "LOOK");
}
