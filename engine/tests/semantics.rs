//! Semantics of the engine, one behaviour per test, asserted as rendered traces (insta
//! snapshots in `tests/snapshots/`). Programs are built in Rust with `support::ProgramBuilder`.

mod support;

use std::sync::Arc;

use prodc_engine::{EngineError, FactId, Recorder, Session, StopReason, Strategy, Watch};
use prodc_ir::eval::Effect;
use prodc_ir::{CmpOp, Program, SlotId, Type, Value};
use support::{E, ProgramBuilder, bind, cmp, int, is, sym, v};

fn session(program: &Arc<Program>) -> Session {
    let mut s = support::new_session(program.clone()).expect("builds");
    s.set_watch(Watch::all());
    s
}

fn run(s: &mut Session) -> String {
    s.run(None, &mut Recorder::default()).expect("runs");
    s.take_trace_text()
}

/// A symbol the program interned (the builder interns every symbol a rule or `syms` names).
fn sy(p: &Program, name: &str) -> Value {
    Value::Symbol(p.symbols.get(name).unwrap_or_else(|| panic!("symbol {name} not interned")))
}

fn put(s: &mut Session, template: &str, slots: Vec<Value>) -> FactId {
    let t = s.program().template_by_name(template).expect("template");
    s.insert(t, slots).expect("insert")
}

fn syms(pb: &mut ProgramBuilder, names: &[&str]) {
    for n in names {
        pb.sym(n);
    }
}

fn person_program() -> ProgramBuilder {
    let mut pb = ProgramBuilder::new();
    pb.template("person", &[("name", Type::Symbol), ("age", Type::Int), ("limit", Type::Int)]);
    pb.template("note", &[("name", Type::Symbol), ("text", Type::Str)]);
    syms(&mut pb, &["ann", "bob", "cid"]);
    pb
}

#[test]
fn alpha_constant_and_intra_pattern_tests() {
    let mut pb = person_program();
    pb.rule("adult")
        .pattern("person", &[("name", bind("n")), ("age", cmp(CmpOp::Ge, int(18)))])
        .insert("note", &[("name", v("n")), ("text", E::Str("adult"))])
        .done();
    // `limit < ?a` with ?a bound in the same pattern: an intra-pattern (alpha) test.
    pb.rule("over_limit")
        .pattern("person", &[("name", bind("n")), ("age", bind("a")), ("limit", cmp(CmpOp::Lt, v("a")))])
        .insert("note", &[("name", v("n")), ("text", E::Str("over"))])
        .done();
    pb.rule("bob").pattern("person", &[("name", is(sym("bob")))]).print(&[E::Str("hello bob")]).done();
    let p = pb.build();
    let mut s = session(&p);
    put(&mut s, "person", vec![sy(&p, "bob"), Value::Int(30), Value::Int(40)]);
    put(&mut s, "person", vec![sy(&p, "ann"), Value::Int(12), Value::Int(5)]);
    put(&mut s, "person", vec![sy(&p, "cid"), Value::Int(50), Value::Int(10)]);
    insta::assert_snapshot!("alpha_tests", run(&mut s));
}

fn family_program() -> ProgramBuilder {
    let mut pb = ProgramBuilder::new();
    pb.template("parent", &[("p", Type::Symbol), ("c", Type::Symbol)]);
    pb.template("grand", &[("g", Type::Symbol), ("c", Type::Symbol)]);
    pb.template("age", &[("who", Type::Symbol), ("years", Type::Int)]);
    syms(&mut pb, &["ann", "bob", "cid", "dan", "eve"]);
    pb
}

#[test]
fn hashed_joins_beta_tests_and_test_conditions() {
    let mut pb = family_program();
    // parent(?x, ?y), parent(?y, ?z): a hashed equality join on ?y.
    pb.rule("grandparent")
        .pattern("parent", &[("p", bind("x")), ("c", bind("y"))])
        .pattern("parent", &[("p", is(v("y"))), ("c", bind("z"))])
        .insert("grand", &[("g", v("x")), ("c", v("z"))])
        .done();
    // A cross-pattern `>` (beta test) and a `test` condition.
    pb.rule("older_parent")
        .pattern("parent", &[("p", bind("x")), ("c", bind("y"))])
        .pattern("age", &[("who", is(v("x"))), ("years", bind("a"))])
        .pattern("age", &[("who", is(v("y"))), ("years", cmp(CmpOp::Lt, v("a")))])
        .test(v("a").cmp(CmpOp::Ge, int(60)))
        .print(&[v("x"), E::Str(" is over 60 and older than "), v("y")])
        .done();
    let p = pb.build();
    let mut s = session(&p);
    for (a, b) in [("ann", "bob"), ("bob", "cid"), ("bob", "dan"), ("eve", "ann")] {
        put(&mut s, "parent", vec![sy(&p, a), sy(&p, b)]);
    }
    for (who, years) in [("ann", 61), ("bob", 35), ("eve", 59)] {
        put(&mut s, "age", vec![sy(&p, who), Value::Int(years)]);
    }
    insta::assert_snapshot!("joins", run(&mut s));
}

#[test]
fn not_and_exists_single_and_grouped() {
    let mut pb = family_program();
    pb.rule("childless")
        .pattern("parent", &[("c", bind("x"))])
        .not(|r| {
            r.pattern("parent", &[("p", is(v("x")))]);
        })
        .done();
    pb.rule("has_grandchild")
        .pattern("age", &[("who", bind("x"))])
        .exists(|r| {
            r.pattern("parent", &[("p", is(v("x"))), ("c", bind("y"))])
                .pattern("parent", &[("p", is(v("y")))]);
        })
        .done();
    pb.rule("no_young_child")
        .pattern("age", &[("who", bind("x"))])
        .not(|r| {
            r.pattern("parent", &[("p", is(v("x"))), ("c", bind("y"))])
                .pattern("age", &[("who", is(v("y"))), ("years", cmp(CmpOp::Lt, int(10)))]);
        })
        .done();
    pb.rule("some_parent")
        .exists(|r| {
            r.pattern("parent", &[]);
        })
        .done();
    let p = pb.build();
    let mut s = session(&p);
    let par = |s: &mut Session, a: &str, b: &str| put(s, "parent", vec![sy(&p, a), sy(&p, b)]);
    put(&mut s, "age", vec![sy(&p, "ann"), Value::Int(61)]);
    let ab = par(&mut s, "ann", "bob");
    let bc = par(&mut s, "bob", "cid");
    put(&mut s, "age", vec![sy(&p, "cid"), Value::Int(5)]);
    par(&mut s, "ann", "dan");
    // ann now has a child under 10: `no_young_child` for ann goes, and comes back.
    let ac = par(&mut s, "ann", "cid");
    s.retract(ac).expect("retract");
    s.retract(bc).expect("retract");
    s.retract(ab).expect("retract");
    let mut text = s.take_trace_text();
    text.push_str("-- agenda --\n");
    for a in s.agenda() {
        text.push_str(&format!("{} {:?}\n", a.name, a.tags));
    }
    insta::assert_snapshot!("not_exists", text);
}

fn strategy_program() -> Arc<Program> {
    let mut pb = ProgramBuilder::new();
    pb.template("a", &[("n", Type::Int)]);
    pb.template("b", &[("n", Type::Int)]);
    pb.rule("one").pattern("a", &[("n", bind("x"))]).done();
    pb.rule("two").pattern("a", &[("n", bind("x"))]).pattern("b", &[("n", bind("y"))]).done();
    pb.rule("urgent").salience(10).pattern("b", &[("n", is(int(2)))]).done();
    pb.build()
}

/// All four orders are CLIPS 6.30's `(agenda)` for the same rules and facts (`Depth` and
/// `Breadth` through CLIPS's creation order among one change's activations: docs/engine.md).
#[test]
fn strategies_order_the_agenda_as_documented() {
    let p = strategy_program();
    let mut out = String::new();
    for strategy in [Strategy::Depth, Strategy::Breadth, Strategy::Lex, Strategy::Mea] {
        let mut s = support::new_session(p.clone()).expect("builds");
        s.set_strategy(strategy);
        let t = |n: &str| p.template_by_name(n).expect("t");
        s.insert(t("a"), vec![Value::Int(1)]).expect("insert");
        s.insert(t("b"), vec![Value::Int(1)]).expect("insert");
        s.insert(t("a"), vec![Value::Int(2)]).expect("insert");
        s.insert(t("b"), vec![Value::Int(2)]).expect("insert");
        out.push_str(&format!("{strategy:?}:\n"));
        for a in s.agenda() {
            out.push_str(&format!("  {} {:?}\n", a.name, a.tags));
        }
        // Switching strategy re-sorts the agenda in place.
        s.set_strategy(Strategy::Depth);
        let first = s.agenda().first().map(|a| (a.name.clone(), a.tags.clone()));
        assert_eq!(first, Some(("urgent".to_string(), vec![4])));
    }
    insta::assert_snapshot!("strategies", out);
}

#[test]
fn refraction_modify_and_duplicates() {
    let mut pb = ProgramBuilder::new();
    pb.template("counter", &[("n", Type::Int)]);
    pb.template("seen", &[("n", Type::Int)]);
    pb.rule("count_up")
        .fact_pattern("f", "counter", &[("n", bind("n")), ("n", cmp(CmpOp::Lt, int(3)))])
        .modify("f", "counter", &[("n", v("n").add(int(1)))])
        .done();
    pb.rule("see").pattern("counter", &[("n", bind("n"))]).insert("seen", &[("n", v("n"))]).done();
    let p = pb.build();
    let mut s = session(&p);
    let c = put(&mut s, "counter", vec![Value::Int(0)]);
    let text = run(&mut s);
    // modify kept the id; the fact now has the last time tag.
    let fact = s.fact(c).expect("alive");
    assert_eq!(fact.slots, vec![Value::Int(3)]);
    // Duplicates: asserting an identical fact returns the existing one and changes nothing.
    let t = p.template_by_name("seen").expect("t");
    let before = s.fact_count();
    // `count_up` (declared first) wins every tie with `see`, so only the final value is seen.
    let seen3 = s.facts().find(|(_, f)| f.template == t && f.slots == vec![Value::Int(3)]).map(|(id, _)| id);
    assert!(seen3.is_some());
    assert_eq!(s.insert(t, vec![Value::Int(3)]).ok(), seen3);
    assert_eq!(s.fact_count(), before);
    // Refraction: nothing fires again without a change.
    assert_eq!(s.run(None, &mut Recorder::default()).expect("runs").fired, 0);
    insta::assert_snapshot!("refraction_modify", text);
}

#[test]
fn logical_support_truth_maintenance() {
    let mut pb = ProgramBuilder::new();
    pb.template("door", &[("open", Type::Bool)]);
    pb.template("light", &[("room", Type::Int)]);
    pb.template("alarm", &[("level", Type::Int)]);
    pb.rule("light_on_open")
        .pattern("door", &[("open", is(E::Bool(true)))])
        .insert_logical("light", &[("room", int(1))])
        .done();
    pb.rule("alarm_on_light").pattern("light", &[]).insert_logical("alarm", &[("level", int(2))]).done();
    let p = pb.build();
    let mut s = session(&p);
    let d1 = put(&mut s, "door", vec![Value::Bool(true)]);
    let mut text = run(&mut s);
    // Retracting the support retracts the light, and (chained) the alarm.
    text.push_str("-- retract the door --\n");
    s.retract(d1).expect("retract");
    text.push_str(&s.take_trace_text());
    assert_eq!(s.fact_count(), 0);
    // Supported logically and asserted unconditionally: it stays.
    text.push_str("-- door again, light also unconditional --\n");
    let d2 = put(&mut s, "door", vec![Value::Bool(true)]);
    text.push_str(&run(&mut s));
    put(&mut s, "light", vec![Value::Int(1)]);
    s.retract(d2).expect("retract");
    text.push_str(&s.take_trace_text());
    let left: Vec<_> = s.facts().map(|(_, f)| p.templates[f.template.index()].name.clone()).collect();
    assert_eq!(left, vec!["light", "alarm"]);
    insta::assert_snapshot!("logical", text);
}

#[test]
fn add_and_remove_rules_on_a_running_session() {
    let mut pb = family_program();
    pb.rule("grandparent")
        .pattern("parent", &[("p", bind("x")), ("c", bind("y"))])
        .pattern("parent", &[("p", is(v("y"))), ("c", bind("z"))])
        .insert_logical("grand", &[("g", v("x")), ("c", v("z"))])
        .done();
    // Built but not installed: added later, it must see the facts asserted before.
    let extra = pb
        .rule("parent_of_grandparent")
        .pattern("parent", &[("p", bind("w")), ("c", bind("x"))])
        .pattern("grand", &[("g", is(v("x")))])
        .take();
    let p = pb.build();
    let mut s = session(&p);
    for (a, b) in [("ann", "bob"), ("bob", "cid"), ("eve", "ann")] {
        put(&mut s, "parent", vec![sy(&p, a), sy(&p, b)]);
    }
    let mut text = run(&mut s);
    text.push_str("-- add parent_of_grandparent --\n");
    let id = s.add_rule(extra).expect("adds");
    text.push_str(&s.take_trace_text());
    text.push_str(&format!("{}", s.matches(id)));
    text.push_str("-- remove grandparent (its logical facts go) --\n");
    s.remove_rule(prodc_ir::RuleId(0)).expect("removes");
    text.push_str(&s.take_trace_text());
    assert!(s.remove_rule(prodc_ir::RuleId(0)).is_err());
    insta::assert_snapshot!("add_remove", text);
}

#[test]
fn node_sharing_between_rules_with_common_prefixes() {
    let mut pb = family_program();
    for name in ["r1", "r2", "r3"] {
        pb.rule(name)
            .pattern("parent", &[("p", bind("x")), ("c", bind("y"))])
            .pattern("parent", &[("p", is(v("y"))), ("c", bind("z"))])
            .done();
    }
    let shared = support::new_session(pb.build()).expect("builds").network_size();
    let mut pb = family_program();
    pb.rule("r1")
        .pattern("parent", &[("p", bind("x")), ("c", bind("y"))])
        .pattern("parent", &[("p", is(v("y"))), ("c", bind("z"))])
        .done();
    let single = support::new_session(pb.build()).expect("builds").network_size();
    // One alpha memory; root + two joins shared; one terminal per rule.
    assert_eq!(single, (1, 4));
    assert_eq!(shared, (1, 6));
}

#[test]
fn salience_halt_and_limit() {
    let mut pb = ProgramBuilder::new();
    pb.template("job", &[("n", Type::Int)]);
    pb.rule("low").salience(-5).pattern("job", &[("n", bind("n"))]).done();
    pb.rule("high").salience(5).pattern("job", &[("n", bind("n"))]).done();
    pb.rule("stop").pattern("job", &[("n", is(int(99)))]).halt().done();
    let p = pb.build();
    let mut s = session(&p);
    for n in [1, 99, 2] {
        put(&mut s, "job", vec![Value::Int(n)]);
    }
    s.take_trace();
    let out = s.run(Some(2), &mut Recorder::default()).expect("runs");
    assert_eq!(out.reason, StopReason::Limit);
    let mut text = s.take_trace_text();
    let out = s.run(None, &mut Recorder::default()).expect("runs");
    assert_eq!(out.reason, StopReason::Halt);
    text.push_str("-- run again after the limit --\n");
    text.push_str(&s.take_trace_text());
    // high 2, high 99 | high 1, stop 99 (halt): the `low` activations never fire.
    assert_eq!(s.fired(), 4);
    assert_eq!(s.agenda().iter().filter(|a| a.name == "low").count(), 3);
    insta::assert_snapshot!("salience_halt", text);
}

#[test]
fn effects_reach_the_host_with_defaults_filled() {
    let mut pb = ProgramBuilder::new();
    pb.template("reading", &[("value", Type::Float)]);
    pb.function("scale", &[Type::Float], Some(Type::Float));
    pb.function("beep", &[Type::Int], None);
    pb.message("Report", &[("value", Type::Float), ("level", Type::Int)]);
    pb.rule("report")
        .pattern("reading", &[("value", bind("x"))])
        .test(E::Call("scale", vec![v("x")]).cmp(CmpOp::Gt, E::Float(1.0)))
        .post("Report", &[("value", E::Call("scale", vec![v("x")]))])
        .call("beep", &[int(2)])
        .print(&[E::Str("reading "), v("x")])
        .done();
    let p = pb.build();
    let mut s = session(&p);
    s.register_fn("scale", |args| match args {
        [Value::Float(x)] => Ok(Value::Float(x * 10.0)),
        _ => Err("scale takes a float".into()),
    })
    .expect("declared");
    assert!(matches!(s.register_fn("nope", |_| Ok(Value::Int(0))), Err(EngineError::UnknownFunction(_))));
    put(&mut s, "reading", vec![Value::Float(0.05)]);
    put(&mut s, "reading", vec![Value::Float(0.5)]);
    let mut host = Recorder::default();
    s.run(None, &mut host).expect("runs");
    assert_eq!(
        host.0,
        vec![
            Effect::Post { signal: prodc_ir::SignalId(0), args: vec![Value::Float(5.0), Value::Int(0)] },
            Effect::Call { func: prodc_ir::FnId(1), args: [Value::Int(2)].into_iter().collect() },
            Effect::Print("reading 0.5".into()),
        ]
    );
    insta::assert_snapshot!("effects", s.take_trace_text());
}

#[test]
fn errors_name_the_rule_and_never_panic() {
    let mut pb = ProgramBuilder::new();
    pb.template("n", &[("v", Type::Int)]);
    pb.template("out", &[("v", Type::Int)]);
    pb.rule("divide").pattern("n", &[("v", bind("x"))]).insert("out", &[("v", int(10).div(v("x")))]).done();
    pb.message("M", &[]);
    pb.rule("tell").pattern("out", &[]).post("M", &[]).done();
    let p = pb.build();
    let mut s = support::new_session(p.clone()).expect("builds");
    let n = p.template_by_name("n").expect("t");
    // Validation.
    assert!(matches!(s.insert(n, vec![]), Err(EngineError::Arity { .. })));
    assert!(matches!(s.insert(n, vec![Value::Bool(true)]), Err(EngineError::SlotType { .. })));
    assert!(matches!(s.insert(prodc_ir::TemplateId(9), vec![]), Err(EngineError::UnknownTemplate(9))));
    let f = s.insert(n, vec![Value::Int(0)]).expect("insert");
    assert!(matches!(s.modify(f, &[(SlotId(3), Value::Int(1))]), Err(EngineError::UnknownSlot { .. })));
    // Division by zero in an action.
    let err = s.run(None, &mut Recorder::default()).expect_err("fails");
    assert_eq!(err.to_string(), "rule `divide`: division by zero");
    s.modify(f, &[(SlotId(0), Value::Int(5))]).expect("modify");
    // A failing host.
    struct Failing;
    impl prodc_engine::Host for Failing {
        fn effect(&mut self, _: Effect) -> Result<(), String> {
            Err("link down".into())
        }
    }
    let err = s.run(None, &mut Failing).expect_err("fails");
    assert_eq!(err.to_string(), "rule `tell`: the host failed: link down");
    s.retract(f).expect("retract");
    assert!(matches!(s.retract(f), Err(EngineError::UnknownFact(_))));
}

#[test]
fn rewrite_reset_and_rules_without_patterns() {
    let mut pb = ProgramBuilder::new();
    pb.template("sensor", &[("hand", Type::Symbol), ("force", Type::Float)]);
    syms(&mut pb, &["overlap", "separate"]);
    pb.fact("sensor", &[("hand", sym("separate"))]);
    pb.rule("start").print(&[E::Str("started")]).done();
    pb.rule("grasp")
        .pattern("sensor", &[("hand", is(sym("overlap"))), ("force", bind("f"))])
        .print(&[E::Str("grasp with "), v("f")])
        .done();
    pb.rule("nothing_seen")
        .not(|r| {
            r.pattern("sensor", &[]);
        })
        .print(&[E::Str("no sensor fact")])
        .done();
    let p = pb.build();
    let mut s = session(&p);
    let mut text = String::from("-- new --\n");
    text.push_str(&s.take_trace_text());
    s.reset().expect("reset");
    text.push_str("-- reset --\n");
    text.push_str(&run(&mut s));
    let t = p.template_by_name("sensor").expect("t");
    let id =
        s.rewrite(t, &[(SlotId(0), sy(&p, "overlap")), (SlotId(1), Value::Float(2.5))]).expect("rewrite");
    assert_eq!(s.facts().count(), 1);
    assert_eq!(s.fact(id).map(|f| f.time_tag), Some(2));
    text.push_str("-- rewrite --\n");
    text.push_str(&run(&mut s));
    s.retract(id).expect("retract");
    let id2 = s.rewrite(t, &[(SlotId(1), Value::Float(1.0))]).expect("rewrite inserts");
    assert_eq!(s.fact(id2).map(|f| f.slots.clone()), Some(vec![sy(&p, "nil"), Value::Float(1.0)]));
    text.push_str("-- rewrite with no fact inserts one --\n");
    text.push_str(&run(&mut s));
    insta::assert_snapshot!("rewrite_reset", text);
}

#[test]
fn for_task_keeps_only_the_tasks_rules() {
    let mut pb = ProgramBuilder::new();
    pb.template("x", &[]);
    pb.program.tasks.push(prodc_ir::Task {
        name: "TOP".into(),
        doc: None,
        level: prodc_ir::Level::Conscious,
        parent: None,
        children: vec![],
        accepts: vec![],
        posts: vec![],
        registers: vec![],
        vars: vec![],
        states: vec![],
        initial: None,
        handlers: vec![],
        rules: vec![prodc_ir::RuleId(1)],
        restart: prodc_ir::RestartPolicy::Never,
        binding: None,
        span: prodc_ir::Span::default(),
    });
    pb.rule("global").pattern("x", &[]).done();
    let mut r = pb.rule("mine");
    r.pattern("x", &[]);
    r.rule.task = Some(prodc_ir::TaskId(0));
    r.done();
    let p = pb.build();
    let mut s = support::task_session(p.clone(), prodc_ir::TaskId(0)).expect("builds");
    s.insert(prodc_ir::TemplateId(0), vec![]).expect("insert");
    let names: Vec<String> = s.agenda().into_iter().map(|a| a.name).collect();
    assert_eq!(names, vec!["mine"]);
    assert!(matches!(support::task_session(p, prodc_ir::TaskId(4)), Err(EngineError::UnknownTask(4))));
}

#[test]
fn matches_report_like_clips() {
    let mut pb = family_program();
    let id = pb
        .rule("grandparent")
        .pattern("parent", &[("p", bind("x")), ("c", bind("y"))])
        .pattern("parent", &[("p", is(v("y"))), ("c", bind("z"))])
        .not(|r| {
            r.pattern("grand", &[("g", is(v("x"))), ("c", is(v("z")))]);
        })
        .done();
    let p = pb.build();
    let mut s = support::new_session(p.clone()).expect("builds");
    for (a, b) in [("ann", "bob"), ("bob", "cid"), ("bob", "dan")] {
        put(&mut s, "parent", vec![sy(&p, a), sy(&p, b)]);
    }
    put(&mut s, "grand", vec![sy(&p, "ann"), sy(&p, "dan")]);
    insta::assert_snapshot!("matches", s.matches(id).to_string());
}

#[test]
fn unlinking_keeps_insert_cost_flat_in_the_rule_count() {
    let mut pb = ProgramBuilder::new();
    let a = pb.template("a", &[("k", Type::Int)]);
    let b = pb.template("b", &[("k", Type::Int)]);
    for i in 0..1000 {
        pb.rule(&format!("r{i}"))
            .pattern("a", &[("k", is(int(i))), ("k", bind("k"))])
            .pattern("b", &[("k", is(v("k")))])
            .done();
    }
    let mut s = support::new_session(pb.build()).expect("builds");
    let visits = |s: &mut Session, t, k| {
        let before = s.match_visits();
        s.insert(t, vec![Value::Int(k)]).expect("insert");
        s.match_visits() - before
    };
    // No `a` yet: every join on `b` is right-unlinked, so a `b` visits nothing.
    assert_eq!(visits(&mut s, b, 5), 0);
    // `a k=5` reaches one alpha memory (constant dispatch): its join from the root, that
    // join's child (which finds `b k=5`) and the terminal.
    assert_eq!(visits(&mut s, a, 5), 3);
    // Now one of the 1000 joins on `b` is linked.
    assert_eq!(visits(&mut s, b, 6), 1);
    assert_eq!(s.agenda().len(), 1);
}

/// A `not` keeps one blocker per record: a new token stops at the first fact that blocks it, a
/// new fact is tested only against unblocked records, and a fact that goes makes only the
/// records it blocked look again. Counting every blocker instead costs about N^2 join tests
/// for N items here.
#[test]
fn not_tests_one_blocker_per_record() {
    const N: i64 = 200;
    let mut pb = ProgramBuilder::new();
    let item = pb.template("item", &[("k", Type::Int)]);
    pb.function("counted", &[Type::Int], Some(Type::Int));
    // The smallest item: no item with a smaller key (the test calls the host, which counts).
    pb.rule("smallest")
        .pattern("item", &[("k", bind("k"))])
        .not(|r| {
            r.pattern("item", &[("k", cmp(CmpOp::Lt, E::Call("counted", vec![v("k")])))]);
        })
        .done();
    let mut s = support::new_session(pb.build()).expect("builds");
    let tests = std::rc::Rc::new(std::cell::Cell::new(0u64));
    let counter = tests.clone();
    s.register_fn("counted", move |args| {
        counter.set(counter.get() + 1);
        Ok(args[0].clone())
    })
    .expect("declared");
    let items: Vec<FactId> = (0..N).map(|k| s.insert(item, vec![Value::Int(k)]).expect("insert")).collect();
    let smallest = |s: &Session| -> Vec<Vec<FactId>> { s.agenda().into_iter().map(|a| a.facts).collect() };
    assert_eq!(smallest(&s), vec![vec![items[0]]]);
    // Each item: one test against the only unblocked record (item 0's), one to find its blocker
    // (item 0, first in the memory).
    assert!((N as u64..=2 * N as u64).contains(&tests.get()), "{} tests to insert {N} items", tests.get());
    tests.set(0);
    // Item 0 blocked every other record: each finds item 1 first, but item 1's own, which
    // looks through the whole memory and finds none.
    s.retract(items[0]).expect("retract");
    assert_eq!(smallest(&s), vec![vec![items[1]]]);
    assert!(tests.get() <= 2 * N as u64, "{} tests to retract the smallest", tests.get());
}

#[test]
fn constants_of_another_numeric_type_compare_numerically() {
    let mut pb = ProgramBuilder::new();
    pb.template("m", &[("f", Type::Float)]);
    // `f == 0` on a float slot: not hashed (Int(0) and Float(0.0) hash apart), still equal.
    pb.rule("zero").pattern("m", &[("f", is(int(0)))]).done();
    pb.rule("one").pattern("m", &[("f", is(E::Float(1.0)))]).done();
    let p = pb.build();
    let mut s = support::new_session(p).expect("builds");
    let m = prodc_ir::TemplateId(0);
    s.insert(m, vec![Value::Float(0.0)]).expect("insert");
    s.insert(m, vec![Value::Float(1.0)]).expect("insert");
    let mut names: Vec<String> = s.agenda().into_iter().map(|a| a.name).collect();
    names.sort();
    assert_eq!(names, vec!["one", "zero"]);
}

/// Every case again, each session loaded from the round-tripped network image of the one built
/// from the rules (what a compiled file holds): the same snapshots and assertions must hold.
mod from_image {
    macro_rules! again {
        ($($case:ident),* $(,)?) => {$(
            #[test]
            fn $case() {
                let _on = super::support::FromImage::on();
                super::$case();
            }
        )*};
    }

    again!(
        alpha_constant_and_intra_pattern_tests,
        hashed_joins_beta_tests_and_test_conditions,
        not_and_exists_single_and_grouped,
        strategies_order_the_agenda_as_documented,
        refraction_modify_and_duplicates,
        logical_support_truth_maintenance,
        add_and_remove_rules_on_a_running_session,
        node_sharing_between_rules_with_common_prefixes,
        salience_halt_and_limit,
        effects_reach_the_host_with_defaults_filled,
        errors_name_the_rule_and_never_panic,
        rewrite_reset_and_rules_without_patterns,
        for_task_keeps_only_the_tasks_rules,
        matches_report_like_clips,
        unlinking_keeps_insert_cost_flat_in_the_rule_count,
        constants_of_another_numeric_type_compare_numerically,
    );
}
