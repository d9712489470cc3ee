//! The Supervisor: start-up order, TMDB, scheduling, timeouts, failures, restarts, cancellation.

mod support;

use std::sync::Arc;

use prodc_ir::{Level, Program, RestartPolicy, Trigger, Value};
use prodc_runtime::{Config, Runtime, RuntimeError, ScriptedHardware, Status, TraceKind};
use support::{Builder, add, div, eye_script, fig6, int, started, states_of};

fn with_restart(program: Arc<Program>, task: &str, policy: RestartPolicy) -> Arc<Program> {
    let mut p = (*program).clone();
    let id = p.task_by_name(task).unwrap();
    p.tasks[id.index()].restart = policy;
    Arc::new(p)
}

fn kinds_of(rt: &Runtime, task: &str) -> Vec<String> {
    rt.trace()
        .iter()
        .filter(|e| e.task == task)
        .map(|e| serde_json::to_value(&e.what).unwrap()["kind"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn start_up_follows_the_paper() {
    let mut config = Config::default();
    config.nodes.insert("EYECNT".into(), "eye-cpu".into());
    let mut rt = Runtime::new(fig6(), config).unwrap();
    // ① and ②: the Supervisor is up and the TMDB written, nothing runs yet.
    assert!(rt.tmdb().records().iter().all(|r| r.status == Status::Registered));
    assert_eq!(rt.step(), Err(RuntimeError::NotStarted));
    assert_eq!(rt.bindings(), [("EYECNT".to_string(), "eye".to_string())]);
    rt.bind_hardware("eye", Box::new(eye_script()));
    rt.start().unwrap();
    assert_eq!(rt.start(), Err(RuntimeError::AlreadyStarted));
    let order: Vec<String> = rt
        .trace()
        .iter()
        .take(16)
        .map(|e| {
            let kind = serde_json::to_value(&e.what).unwrap()["kind"].as_str().unwrap().to_string();
            format!("{} {kind}", e.task)
        })
        .collect();
    assert_eq!(
        order,
        [
            "supervisor supervisor_start",
            "TOP tmdb_write",
            "LOOK tmdb_write",
            "MOVE tmdb_write",
            "EYECNT tmdb_write",
            // ③ every node ("computer") starts,
            "supervisor node_start",
            "supervisor node_start",
            // ④ TOP executes, ⑤ its children start automatically (and theirs), before TOP runs.
            "TOP task_start",
            "LOOK task_start",
            "EYECNT task_start",
            "EYECNT running",
            "LOOK state",
            "LOOK running",
            "MOVE task_start",
            "MOVE state",
            "MOVE running",
        ]
    );
    assert_eq!(rt.query("EYECNT").unwrap().node, "eye-cpu");
    assert!(rt.tmdb().records().iter().all(|r| r.status == Status::Running));
}

#[test]
fn the_tmdb_answers_queries() {
    let mut rt = started(fig6(), eye_script());
    rt.run_until(230_000).unwrap();
    let look = rt.query("LOOK").unwrap();
    assert_eq!((look.level.as_str(), look.parent.as_deref()), ("unconscious", Some("TOP")));
    assert_eq!(look.children, ["EYECNT"]);
    assert_eq!(rt.tmdb().with_status(Status::Running), ["TOP", "LOOK", "MOVE", "EYECNT"]);
    assert!(rt.query("NOPE").is_none());
    rt.run_until(1_000_000).unwrap();
    insta::assert_snapshot!("tmdb_after_fig6", rt.tmdb().render());
    rt.shutdown();
    assert_eq!(rt.tmdb().with_status(Status::Terminated).len(), 4);
}

#[test]
fn levels_tick_at_their_own_rates() {
    let mut rt = started(fig6(), eye_script());
    let times: Vec<u64> = (0..7).map(|_| rt.step().unwrap()).collect();
    // 240 Hz control ticks; 60 Hz unconscious ticks fall on every fourth of them.
    assert_eq!(times, [0, 4_166, 8_333, 12_500, 16_666, 20_833, 25_000]);
    let config = Config { rates_hz: [10, 20, 40], ..Config::default() };
    let mut rt = Runtime::new(fig6(), config).unwrap();
    rt.bind_hardware("eye", Box::new(eye_script()));
    rt.start().unwrap();
    rt.run_until(1_000_000).unwrap();
    // Same story, slower: TOP (10 Hz) sees LockAck at its 100 ms tick.
    let locked = rt
        .trace()
        .iter()
        .find(|e| e.task == "TOP" && matches!(&e.what, TraceKind::State { to, .. } if to == "Locked"));
    assert_eq!(locked.unwrap().t_us, 100_000);
    assert!(matches!(
        Runtime::new(fig6(), Config { rates_hz: [0, 1, 1], ..Config::default() }),
        Err(RuntimeError::Config(_))
    ));
}

#[test]
fn an_unanswered_event_times_out_at_its_sender() {
    // EYECNT never answers ObservationStart: LOOK gives up after 500 ms, TOP after 2 s.
    let eye = ScriptedHardware::new();
    let mut rt = started(fig6(), eye);
    rt.run_until(3_000_000).unwrap();
    assert_eq!(states_of(&rt, "LOOK"), ["->Idle", "Idle->Lock", "Lock->Idle"]);
    assert_eq!(states_of(&rt, "TOP"), ["->Start", "Start->GaveUp"]);
    let timeouts: Vec<(u64, String, String)> = rt
        .trace()
        .iter()
        .filter_map(|e| match &e.what {
            TraceKind::Timeout { signal, reason, .. } => {
                Some((e.t_us, e.task.clone() + " " + signal, reason.clone()))
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        timeouts,
        [
            (500_000, "LOOK ObservationStart".into(), "not acknowledged in time".into()),
            (2_000_000, "TOP Lock".into(), "not acknowledged in time".into())
        ]
    );
}

#[test]
fn an_ack_after_the_timeout_is_reported_and_ignored() {
    let eye = ScriptedHardware::new().reply("ObservationStart", 600_000, "ObservationStarted", vec![]);
    let mut rt = started(fig6(), eye);
    rt.run_until(700_000).unwrap();
    assert_eq!(states_of(&rt, "LOOK"), ["->Idle", "Idle->Lock", "Lock->Idle"]);
    let late = rt.trace().iter().find(|e| matches!(e.what, TraceKind::LateAck { .. })).unwrap();
    assert_eq!((late.task.as_str(), late.t_us), ("LOOK", 616_666));
}

#[test]
fn terminating_a_task_cancels_its_subtree_and_its_requesters_recover() {
    let eye = ScriptedHardware::new(); // LOOK will be busy in Lock, TOP waiting for LockAck
    let program = with_restart(fig6(), "LOOK", RestartPolicy::Limit(3));
    let mut rt = started(program, eye);
    rt.run_until(40_000).unwrap();
    assert_eq!(rt.terminate("LOOK").unwrap(), ["EYECNT", "LOOK"]);
    assert_eq!(rt.query("LOOK").unwrap().status, Status::Cancelled);
    assert_eq!(rt.query("EYECNT").unwrap().status, Status::Cancelled);
    assert_eq!(rt.tmdb().with_status(Status::Running), ["TOP", "MOVE"]);
    assert_eq!(rt.terminate("LOOK"), Err(RuntimeError::NotRunning("LOOK".into(), Status::Cancelled)));
    assert!(
        matches!(rt.send("LOOK", "ULock", vec![]), Err(RuntimeError::Refused(r)) if r.contains("LOOK is not running"))
    );
    rt.run_until(200_000).unwrap();
    // TOP's outstanding Lock times out at once (its receiver is gone) and TOP takes its recovery.
    let timeout =
        rt.trace().iter().find(|e| e.task == "TOP" && matches!(e.what, TraceKind::Timeout { .. })).unwrap();
    assert_eq!(timeout.t_us, 50_000);
    assert!(
        matches!(&timeout.what, TraceKind::Timeout { reason, .. } if reason == "receiver LOOK cancelled")
    );
    assert_eq!(rt.query("TOP").unwrap().state.as_deref(), Some("GaveUp"));
    // Cancellation is not failure: no restart.
    assert_eq!(rt.query("LOOK").unwrap().restarts, 0);
    assert!(kinds_of(&rt, "LOOK").iter().all(|k| k != "restart" && k != "failed"));
}

/// TOP pokes W; W divides by its `n` (0) when poked and so fails.
fn crashing_program(restart: RestartPolicy) -> Arc<Program> {
    let mut b = Builder::new();
    b.ack("PokeAck", &[]).event("Poke", &[], Some("PokeAck"), Some(10_000));
    b.task("TOP", Level::Conscious, None).task("W", Level::Unconscious, Some("TOP"));
    b.var("TOP", "recovered", Value::Int(0));
    b.state("TOP", "Start", false, vec![b.send("Poke", vec![], "W")]);
    b.state(
        "TOP",
        "Recover",
        false,
        vec![b.set("TOP", "recovered", add(b.self_var("TOP", "recovered"), int(1)))],
    );
    b.on("TOP", "Start", b.on_timeout("Poke"), None, vec![], "Recover");
    b.var("W", "n", Value::Int(0)).var("W", "pokes", Value::Int(0));
    b.state("W", "Idle", false, vec![]);
    b.state("W", "Crash", true, vec![b.set("W", "n", div(int(10), b.self_var("W", "n")))]);
    let count = b.set("W", "pokes", add(b.self_var("W", "pokes"), int(1)));
    b.on("W", "Idle", b.on_event("Poke"), None, vec![count], "Crash");
    if let RestartPolicy::Limit(n) = restart {
        b.restart("W", n);
    }
    b.build()
}

fn restarts_in_trace(rt: &Runtime, task: &str) -> Vec<(u32, u32)> {
    rt.trace()
        .iter()
        .filter(|e| e.task == task)
        .filter_map(|e| match e.what {
            TraceKind::Restart { attempt, limit } => Some((attempt, limit)),
            _ => None,
        })
        .collect()
}

#[test]
fn a_failed_task_is_restarted_up_to_its_limit_and_its_parent_recovers() {
    let mut rt = Runtime::new(crashing_program(RestartPolicy::Limit(1)), Config::default()).unwrap();
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    // W failed on TOP's Poke, TOP's request timed out at once and TOP recovered; W was restarted.
    assert_eq!(rt.query("TOP").unwrap().state.as_deref(), Some("Recover"));
    let timeout = rt.trace().iter().find(|e| matches!(e.what, TraceKind::Timeout { .. })).unwrap();
    assert!(matches!(&timeout.what, TraceKind::Timeout { reason, .. } if reason == "receiver W failed"));
    assert_eq!(timeout.t_us, 50_000);
    let w = rt.query("W").unwrap();
    assert_eq!((w.status, w.restarts, w.state.as_deref()), (Status::Running, 1, Some("Idle")));
    assert_eq!(
        rt.task_var("W", "pokes"),
        Some(&Value::Int(0)),
        "a restart starts from the initial variables"
    );
    assert_eq!(restarts_in_trace(&rt, "W"), [(1, 1)]);
    // The second failure exhausts the policy: W stays Failed.
    rt.send("W", "Poke", vec![]).unwrap();
    rt.run_until(300_000).unwrap();
    let w = rt.query("W").unwrap();
    assert_eq!((w.status, w.restarts), (Status::Failed, 1));
    assert!(w.failure.as_deref().unwrap().contains("division by zero"), "{:?}", w.failure);
    let told = rt
        .trace()
        .iter()
        .filter(|e| e.task == "TOP" && matches!(e.what, TraceKind::ChildFailed { .. }))
        .count();
    assert_eq!(told, 2);
}

#[test]
fn without_a_restart_policy_a_failed_task_stays_failed() {
    let mut rt = Runtime::new(crashing_program(RestartPolicy::Never), Config::default()).unwrap();
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    assert_eq!(rt.query("W").unwrap().status, Status::Failed);
    assert!(restarts_in_trace(&rt, "W").is_empty());
    assert_eq!(rt.task_var("TOP", "recovered"), Some(&Value::Int(1)));
    rt.shutdown();
    assert_eq!(rt.query("W").unwrap().status, Status::Failed, "shutdown leaves a failed task failed");
    assert_eq!(rt.query("TOP").unwrap().status, Status::Terminated);
}

#[test]
fn a_hardware_fault_fails_the_control_task_and_the_supervisor_restarts_it() {
    let program = with_restart(fig6(), "EYECNT", RestartPolicy::Limit(2));
    let mut rt = started(program, eye_script().fail_at(30_000));
    rt.run_until(100_000).unwrap();
    let eye = rt.query("EYECNT").unwrap();
    assert_eq!((eye.status, eye.restarts), (Status::Failed, 2));
    assert!(eye.failure.as_deref().unwrap().contains("scripted hardware fault"));
    assert_eq!(restarts_in_trace(&rt, "EYECNT"), [(1, 2), (2, 2)]);
    let failures: Vec<u64> = rt
        .trace()
        .iter()
        .filter(|e| e.task == "EYECNT" && matches!(e.what, TraceKind::Failed { .. }))
        .map(|e| e.t_us)
        .collect();
    assert_eq!(failures, [33_333, 37_500, 41_666]);
    // LOOK is told each time and keeps running.
    let told = rt
        .trace()
        .iter()
        .filter(|e| e.task == "LOOK" && matches!(e.what, TraceKind::ChildFailed { .. }))
        .count();
    assert_eq!((told, rt.query("LOOK").unwrap().status), (3, Status::Running));
    // An event to the failed EYECNT is undeliverable: LOOK's request times out at once and LOOK
    // goes back to Idle through its own `on timeout Detect`.
    let timeout =
        rt.trace().iter().find(|e| e.task == "LOOK" && matches!(e.what, TraceKind::Timeout { .. })).unwrap();
    assert!(
        matches!(&timeout.what, TraceKind::Timeout { signal, reason, .. }
        if signal == "Detect" && reason.ends_with("EYECNT is not running (Failed)")),
        "{timeout:?}"
    );
    assert_eq!(rt.query("LOOK").unwrap().state.as_deref(), Some("Idle"));
}

#[test]
fn a_control_task_without_hardware_fails_at_start() {
    let mut rt = Runtime::new(fig6(), Config::default()).unwrap();
    rt.start().unwrap();
    let eye = rt.query("EYECNT").unwrap();
    assert_eq!(eye.status, Status::Failed);
    assert_eq!(eye.failure.as_deref(), Some("no hardware is bound to `eye`"));
}

#[test]
fn malformed_programs_and_configs_are_errors() {
    let mut p = (*fig6()).clone();
    p.tasks[0].children.clear();
    let err = Runtime::new(Arc::new(p), Config::default()).err().unwrap();
    assert!(
        matches!(&err, RuntimeError::InvalidProgram(m) if m.contains("does not list it as a child")),
        "{err}"
    );
    let mut p = (*fig6()).clone();
    p.tasks[1].states[0].transitions[0].target = prodc_ir::StateId(99);
    assert!(matches!(Runtime::new(Arc::new(p), Config::default()), Err(RuntimeError::InvalidProgram(_))));
    let mut config = Config::default();
    config.nodes.insert("NOPE".into(), "x".into());
    assert!(matches!(Runtime::new(fig6(), config), Err(RuntimeError::Config(_))));
    let config = Config { inbox_capacity: 0, ..Config::default() };
    assert!(matches!(Runtime::new(fig6(), config), Err(RuntimeError::Config(_))));
}

#[test]
fn re_entering_a_state_restarts_its_timers() {
    let mut b = Builder::new();
    b.task("BLINK", Level::Unconscious, None);
    b.var("BLINK", "n", Value::Int(0));
    b.state("BLINK", "On", false, vec![]);
    let count = b.set("BLINK", "n", add(b.self_var("BLINK", "n"), int(1)));
    b.on("BLINK", "On", Trigger::After(30), None, vec![count], "On");
    let mut rt = Runtime::new(b.build(), Config::default()).unwrap();
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    // At 60 Hz: fires at 33.3 ms, then 30 ms after each re-entry: 66.6 and 100 ms.
    let timers: Vec<u64> =
        rt.trace().iter().filter(|e| matches!(e.what, TraceKind::Timer { .. })).map(|e| e.t_us).collect();
    assert_eq!(timers, [33_333, 66_666, 100_000]);
    assert_eq!(rt.task_var("BLINK", "n"), Some(&Value::Int(3)));
}

#[test]
fn a_done_cycle_fails_the_task_instead_of_hanging() {
    let mut b = Builder::new();
    b.task("LOOP", Level::Unconscious, None);
    b.state("LOOP", "A", false, vec![]).state("LOOP", "B", false, vec![]);
    b.on("LOOP", "A", Trigger::Done, None, vec![], "B").on("LOOP", "B", Trigger::Done, None, vec![], "A");
    let mut rt = Runtime::new(b.build(), Config { max_done_chain: 8, ..Config::default() }).unwrap();
    rt.start().unwrap();
    let r = rt.query("LOOP").unwrap();
    assert_eq!(r.status, Status::Failed);
    assert!(r.failure.as_deref().unwrap().contains("done cycle"));
}

#[test]
fn host_functions_are_called_and_their_failures_fail_the_task() {
    let build = || {
        let mut b = Builder::new();
        b.task("T", Level::Unconscious, None);
        b.var("T", "x", Value::Int(0));
        b.state("T", "S", false, vec![]);
        let mut p = (*b.build()).clone();
        p.functions.push(prodc_ir::HostFn {
            name: "twice".into(),
            doc: None,
            params: vec![("x".into(), prodc_ir::Type::Int)],
            ret: Some(prodc_ir::Type::Int),
            span: prodc_ir::Span::default(),
        });
        let twice = |e| prodc_ir::Expr::Call(prodc_ir::FnId(0), vec![e]);
        p.tasks[0].states[0].entry = vec![
            prodc_ir::Action::Set { var: prodc_ir::TaskVarId(0), value: twice(int(21)) },
            prodc_ir::Action::Call { func: prodc_ir::FnId(0), args: vec![int(-1)] },
        ];
        Arc::new(p)
    };
    let mut rt = Runtime::new(build(), Config::default()).unwrap();
    rt.register_function(
        "twice",
        Box::new(|args| match args {
            [Value::Int(i)] if *i >= 0 => Ok(Value::Int(i * 2)),
            _ => Err("twice wants a non-negative int".into()),
        }),
    );
    rt.start().unwrap();
    assert_eq!(rt.task_var("T", "x"), Some(&Value::Int(42)));
    let t = rt.query("T").unwrap();
    assert_eq!(t.status, Status::Failed);
    assert_eq!(t.failure.as_deref(), Some("host function failed: twice wants a non-negative int"));
    // Without the function registered the first call already fails.
    let mut rt = Runtime::new(build(), Config::default()).unwrap();
    rt.start().unwrap();
    assert_eq!(
        rt.query("T").unwrap().failure.as_deref(),
        Some("host function failed: host function `twice` is not provided")
    );
}

#[test]
fn a_parent_handles_its_childs_failure_before_the_timeouts_it_causes() {
    let mut p = (*crashing_program(RestartPolicy::Never)).clone();
    let top = p.task_by_name("TOP").unwrap();
    let w = p.task_by_name("W").unwrap();
    // TOP: `on failed W -> Mourn;` in Start, before its `on timeout Poke -> Recover;`.
    let mourn = prodc_ir::State {
        name: "Mourn".into(),
        doc: None,
        primitive: false,
        entry: vec![],
        transitions: vec![],
        span: prodc_ir::Span::default(),
    };
    p.tasks[top.index()].states.push(mourn);
    let to_mourn = prodc_ir::Transition {
        trigger: Trigger::ChildFailed(w),
        guard: None,
        actions: vec![],
        target: p.tasks[top.index()].state_by_name("Mourn").unwrap(),
        span: prodc_ir::Span::default(),
    };
    p.tasks[top.index()].states[0].transitions.insert(0, to_mourn);
    let mut rt = Runtime::new(Arc::new(p), Config::default()).unwrap();
    rt.start().unwrap();
    rt.run_until(100_000).unwrap();
    assert_eq!(rt.query("TOP").unwrap().state.as_deref(), Some("Mourn"));
    assert_eq!(rt.task_var("TOP", "recovered"), Some(&Value::Int(0)), "the failure came first");
    let top_kinds = kinds_of(&rt, "TOP");
    let at = |k: &str| top_kinds.iter().position(|x| x == k).unwrap();
    assert!(at("child_failed") < at("timeout"), "{top_kinds:?}");
    let entered = rt
        .trace()
        .iter()
        .find_map(|e| match &e.what {
            TraceKind::State { to, trigger, .. } if e.task == "TOP" && to == "Mourn" => Some(trigger.clone()),
            _ => None,
        })
        .unwrap();
    assert_eq!(entered, "failed W");
    // The timeout that follows finds no transition in Mourn and is reported, not lost.
    assert!(rt.trace().iter().any(|e| e.task == "TOP"
        && matches!(&e.what, TraceKind::Ignored { signal, state } if signal == "timeout Poke" && state.as_deref() == Some("Mourn"))));
}

#[test]
fn the_supervisor_starts_a_stopped_task_again_with_its_subtree() {
    let mut rt = started(fig6(), eye_script());
    rt.run_until(40_000).unwrap();
    assert_eq!(rt.start_task("LOOK"), Err(RuntimeError::AlreadyRunning("LOOK".into(), Status::Running)));
    rt.terminate("LOOK").unwrap();
    assert_eq!(rt.start_task("EYECNT"), Err(RuntimeError::ParentNotRunning("EYECNT".into(), "LOOK".into())));
    rt.start_task("LOOK").unwrap();
    for task in ["LOOK", "EYECNT"] {
        assert_eq!(rt.query(task).unwrap().status, Status::Running, "{task}");
    }
    assert_eq!(rt.query("LOOK").unwrap().state.as_deref(), Some("Idle"));
    // It works again: the Supervisor's Lock goes through LOOK to EYECNT and is acknowledged.
    let id = rt.send("LOOK", "Lock", vec![support::vec3(0.3, 0.0, 0.1)]).unwrap();
    rt.run_until(200_000).unwrap();
    assert!(rt.supervisor_acks().iter().any(|a| a.request == id), "{:?}", rt.supervisor_acks());
    assert_eq!(rt.start_task("NOBODY"), Err(RuntimeError::UnknownTask("NOBODY".into())));
}

#[test]
fn the_supervisors_own_requests_time_out_like_a_tasks() {
    // EYECNT never answers, so LOOK never acknowledges the Supervisor's Lock.
    let mut rt = started(fig6(), ScriptedHardware::new());
    let late = rt.send("LOOK", "Lock", vec![support::vec3(0.3, 0.0, 0.1)]).unwrap();
    rt.run_until(3_000_000).unwrap();
    let timeouts = rt.supervisor_timeouts();
    assert_eq!(timeouts.len(), 1, "{timeouts:?}");
    assert_eq!((timeouts[0].request, timeouts[0].reason.as_str()), (late, "not acknowledged in time"));
    let lock_timeout_us = rt.program().signal(timeouts[0].signal).timeout_ms.unwrap() * 1000;
    assert!(timeouts[0].at_us >= lock_timeout_us && timeouts[0].at_us < lock_timeout_us + 20_000);
    assert!(rt.supervisor_acks().is_empty());
    // A receiver that stops abandons the Supervisor's request at once.
    let abandoned = rt.send("LOOK", "Lock", vec![support::vec3(0.3, 0.0, 0.1)]).unwrap();
    rt.run_until(3_100_000).unwrap();
    rt.terminate("LOOK").unwrap();
    rt.step().unwrap();
    let last = rt.supervisor_timeouts().last().unwrap();
    assert_eq!((last.request, last.reason.as_str()), (abandoned, "receiver LOOK cancelled"));
    let traced =
        rt.trace().iter().filter(|e| e.task == "supervisor" && matches!(e.what, TraceKind::Timeout { .. }));
    assert_eq!(traced.count(), 2);
}
