//! `prodc graph`: LOOK's state machine is Fig. 6 of the paper, Miss Manners's Rete network
//! shares its nodes, a CLIPS program's network is drawn too, and Graphviz accepts every graph.

use std::process::{Command, Stdio};

fn prodc(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_prodc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("prodc runs");
    (out.status.code(), String::from_utf8(out.stdout).expect("utf-8"))
}

#[test]
fn look_state_machine_is_fig_6() {
    let (code, dot) = prodc(&["graph", "rules/grasp.rules", "--task", "LOOK"]);
    assert_eq!(code, Some(0));
    insta::assert_snapshot!(dot);
}

#[test]
fn manners_rete_network() {
    let (code, dot) = prodc(&["graph", "rules/bench/manners.rules"]);
    assert_eq!(code, Some(0));
    insta::assert_snapshot!(dot);
}

/// A CLIPS program's network: views named (`length(implied)`), the test's filter at the second
/// join (`3 tests`), the test itself after the third.
#[test]
fn clips_program_rete_network() {
    let (code, dot) = prodc(&["graph", "rules/bench/clips/join3.clp"]);
    assert_eq!(code, Some(0));
    insta::assert_snapshot!(dot);
}

#[test]
fn graphviz_accepts_every_task_graph_and_the_hierarchy() {
    if Command::new("dot").arg("-V").stderr(Stdio::null()).status().is_err() {
        eprintln!("graphviz is not installed here; .ci/run installs it");
        return;
    }
    let mut graphs = vec![
        prodc(&["graph", "rules/grasp.rules", "--hierarchy"]).1,
        prodc(&["graph", "rules/grasp.rules"]).1,
        prodc(&["graph", "rules/bench/manners.rules"]).1,
        prodc(&["graph", "rules/bench/clips/waltz.clp"]).1,
    ];
    for task in ["TOP", "LOOK", "MOVE", "CATCH", "FINGCNT"] {
        graphs.push(prodc(&["graph", "rules/grasp.rules", "--task", task]).1);
    }
    for g in graphs {
        let mut child = Command::new("dot")
            .arg("-Tsvg")
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("dot runs");
        std::io::Write::write_all(&mut child.stdin.take().expect("stdin"), g.as_bytes()).expect("write");
        let out = child.wait_with_output().expect("dot finishes");
        assert!(out.status.success(), "dot rejected:\n{g}\n{}", String::from_utf8_lossy(&out.stderr));
    }
}

#[test]
fn an_unknown_task_is_a_usage_error_naming_the_tasks() {
    let out = Command::new(env!("CARGO_BIN_EXE_prodc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["graph", "rules/grasp.rules", "--task", "LOK"])
        .output()
        .expect("prodc runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("its tasks are: TOP, LOOK, MOVE, CATCH"));
}
