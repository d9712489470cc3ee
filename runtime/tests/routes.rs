//! The paper's claim (Sec. II-B): under its communication rule the amount of communication
//! grows linearly with the number of tasks. Routes are counted as `prodc_runtime::routes`
//! defines them: the (sender, receiver, kind) pairs a program declares, and those a run uses.

mod support;

use std::sync::Arc;

use prodc_ir::{Level, Program, Trigger, Type};
use prodc_runtime::{Config, Runtime, ScriptedHardware, Status, declared_routes};
use support::Builder;

/// A Fig. 5-shaped hierarchy of exactly `n` tasks: TOP, `u = (n - 1) / 5` unconscious tasks
/// (at least one), the rest control tasks dealt round-robin to them. TOP commands every
/// unconscious task; each commands its control children and cooperates with the next
/// unconscious task (as MOVE does with LOOK); every control task posts a `Report` its parent
/// registered for.
fn hierarchy(n: usize) -> Arc<Program> {
    let mut b = Builder::new();
    b.ack("Done", &[]).event("Task", &[], Some("Done"), Some(1000));
    b.ack("CmdAck", &[]).event("Cmd", &[("x", Type::Float)], Some("CmdAck"), Some(1000));
    b.ack("CoopAck", &[]).event("Coop", &[], Some("CoopAck"), Some(1000));
    b.message("Report", &[("x", Type::Float)]);
    let u = ((n - 1) / 5).max(1);
    b.task("TOP", Level::Conscious, None);
    let unconscious: Vec<String> = (0..u).map(|i| format!("U{i}")).collect();
    for name in &unconscious {
        b.task(name, Level::Unconscious, Some("TOP"));
    }
    let mut children: Vec<Vec<String>> = vec![Vec::new(); u];
    for i in 0..n - 1 - u {
        let name = format!("C{i}");
        b.task(&name, Level::Control, Some(&unconscious[i % u]));
        b.accepts(&name, &["Cmd"]).posts(&name, &["Report"]);
        children[i % u].push(name);
    }
    let to_all: Vec<_> = unconscious.iter().map(|name| b.send("Task", vec![], name)).collect();
    b.state("TOP", "Run", false, to_all);
    for (i, name) in unconscious.iter().enumerate() {
        b.register(name, "Report");
        b.handler(name, b.on_message("Report"), vec![]);
        b.handler(name, b.on_event("Coop"), vec![b.ack_action("CoopAck", vec![])]);
        let mut work: Vec<_> = children[i]
            .iter()
            .map(|c| b.send("Cmd", vec![("x", support::c(prodc_ir::Value::Float(1.0)))], c))
            .collect();
        if i + 1 < u {
            work.push(b.send("Coop", vec![], &unconscious[i + 1]));
        }
        b.state(name, "Idle", false, vec![]);
        b.state(name, "Work", true, work);
        b.state(name, "Term", true, vec![b.ack_action("Done", vec![])]);
        b.on(name, "Idle", b.on_event("Task"), None, vec![], "Work");
        b.on(name, "Work", Trigger::After(20), None, vec![], "Term");
        b.on(name, "Term", Trigger::Done, None, vec![], "Idle");
    }
    b.build()
}

#[test]
fn declared_routes_grow_linearly_and_permitted_pairs_do_not() {
    let mut table = String::from(
        "tasks  events  acks  messages  declared  declared/task  permitted_by_rule  unrestricted\n",
    );
    let mut per_task = Vec::new();
    for n in [10, 100, 1000] {
        let p = hierarchy(n);
        assert_eq!(p.tasks.len(), n);
        let r = declared_routes(&p);
        per_task.push(r.total() as f64 / n as f64);
        table.push_str(&format!(
            "{:>5}  {:>6}  {:>4}  {:>8}  {:>8}  {:>13.2}  {:>17}  {:>12}\n",
            n,
            r.events,
            r.acks,
            r.messages,
            r.total(),
            r.total() as f64 / n as f64,
            r.permitted_by_rule,
            r.unrestricted
        ));
    }
    // Linear: routes per task stay within a narrow band from 10 to 1,000 tasks (they tend to
    // 3.2: n events and acks each, plus u - 1 of each between cooperating tasks, plus 4n/5
    // messages)...
    assert!(per_task.iter().all(|&k| (2.5..3.25).contains(&k)), "{per_task:?}");
    // ...while what the rule merely permits grows with the square of a level's width.
    insta::assert_snapshot!("route_counts", table);
}

#[test]
fn a_run_of_1000_tasks_uses_exactly_the_declared_routes() {
    let p = hierarchy(1000);
    let declared = declared_routes(&p);
    // TOP collects ~200 `Done` acks in one tick: room for them all (with the default 64, the
    // rest are refused, which `a_full_inbox_refuses_the_next_signal` covers).
    let mut rt = Runtime::new(p.clone(), Config { inbox_capacity: 256, ..Config::default() }).unwrap();
    for task in p.tasks.iter().filter(|t| t.level == Level::Control) {
        let hw = ScriptedHardware::new().reply("Cmd", 0, "CmdAck", vec![]).post_at(
            1_000,
            "Report",
            vec![prodc_ir::Value::Float(0.5)],
        );
        rt.bind_hardware(&task.name, Box::new(hw));
    }
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    let failed: Vec<_> = rt.tmdb().records().iter().filter(|r| r.status != Status::Running).collect();
    assert!(failed.is_empty(), "{:?}", failed.first());
    let used = rt.used_routes();
    let count = |kind: &str| used.iter().filter(|(.., k)| *k == kind).count();
    assert_eq!(
        (count("event"), count("ack"), count("message")),
        (declared.events, declared.acks, declared.messages)
    );
    assert_eq!(used.len(), declared.total());
    // And every unconscious task finished its primitive task and acknowledged TOP.
    assert!(
        rt.tmdb()
            .records()
            .iter()
            .filter(|r| r.level == "unconscious")
            .all(|r| r.state.as_deref() == Some("Idle"))
    );
}
