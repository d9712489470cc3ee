//! LOOK's cycle of Fig. 6, driven by TOP and MOVE, with a scripted EYECNT.

mod support;

use prodc_runtime::{TraceKind, render_entries, render_trace};
use support::{eye_script, fig6, started, states_of};

#[test]
fn look_runs_the_primitive_tasks_of_fig6() {
    let mut rt = started(fig6(), eye_script());
    rt.run_until(1_000_000).unwrap();

    // Every primitive task returns to Idle, in the order TOP and MOVE ask for them.
    assert_eq!(
        states_of(&rt, "LOOK"),
        [
            "->Idle",
            "Idle->Lock",
            "Lock->TermL",
            "TermL->Idle",
            "Idle->Analyze",
            "Analyze->TermA",
            "TermA->Idle",
            "Idle->ULock",
            "ULock->TermU",
            "TermU->Idle"
        ]
    );
    assert_eq!(states_of(&rt, "TOP"), ["->Start", "Start->Locked", "Locked->Release", "Release->Finished"]);

    // TermL and TermU acknowledge to TOP, who sent Lock and ULock; TermA to MOVE, who sent Analyze.
    let acks: Vec<(String, String)> = rt
        .trace()
        .iter()
        .filter(|e| e.task == "LOOK")
        .filter_map(|e| match &e.what {
            TraceKind::Ack { signal, to, .. } => Some((signal.clone(), to.clone())),
            _ => None,
        })
        .collect();
    let expected = [("LockAck", "TOP"), ("AnalyzeAck", "MOVE"), ("ULockAck", "TOP")];
    assert_eq!(acks, expected.map(|(s, t)| (s.to_string(), t.to_string())));
    // The position EYECNT detected travels LOOK -> MOVE -> TOP.
    assert_eq!(rt.task_var("MOVE", "goal"), Some(&support::vec3(0.31, 0.02, 0.1)));
    assert!(
        rt.trace().iter().all(|e| !matches!(e.what, TraceKind::Refused { .. } | TraceKind::Failed { .. }))
    );

    insta::assert_snapshot!("fig6_trace", render_entries(rt.trace()));
}

#[test]
fn same_inputs_give_a_byte_identical_trace() {
    let run = || {
        let mut rt = started(fig6(), eye_script());
        rt.run_until(1_000_000).unwrap();
        rt.trace_jsonl()
    };
    let (a, b) = (run(), run());
    assert!(a.lines().count() > 40);
    assert_eq!(a, b);
}

#[test]
fn jsonl_renders_like_the_entries_and_filters_by_task() {
    let mut rt = started(fig6(), eye_script());
    rt.run_until(1_000_000).unwrap();
    let jsonl = rt.trace_jsonl();
    assert_eq!(render_trace(&jsonl, None), render_entries(rt.trace()));
    // Fields come in a stable order: time, task, kind, then the kind's own fields.
    let first_event = jsonl.lines().find(|l| l.contains("\"kind\":\"event\"")).unwrap();
    assert_eq!(
        first_event,
        r#"{"t_us":0,"task":"TOP","kind":"event","id":1,"signal":"Lock","to":"LOOK","args":" {target: vec(0.3, 0.0, 0.1)}"}"#
    );
    let eye = render_trace(&jsonl, Some("EYECNT"));
    assert!(eye.lines().all(|l| l.contains("EYECNT")), "{eye}");
    assert!(eye.contains("event #2 ObservationStart"));
    assert!(eye.contains("post Seen"));
    let broken = render_trace("{\"t_us\": 1}\nnot json\n", None);
    assert_eq!(broken.lines().count(), 2);
    assert!(broken.starts_with("line 1: not a trace entry"));
}
