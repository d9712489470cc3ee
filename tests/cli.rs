//! The command line's contract: exit codes, `explain`, and the programs in rules/.

use std::process::{Command, Output};

fn prodc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prodc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("prodc runs")
}

#[test]
fn the_programs_in_rules_check_clean_of_errors() {
    let out = prodc(&["check", "rules/grasp.rules", "rules/table1_literal.rules"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn grasp_rules_has_no_warnings_either() {
    let out = prodc(&["check", "rules/grasp.rules"]);
    assert_eq!(String::from_utf8_lossy(&out.stdout), "");
    assert!(String::from_utf8_lossy(&out.stderr).contains("no problems"));
}

#[test]
fn literal_table_1_gets_the_move_put_down_overlap_with_witness_facts() {
    let out = prodc(&["check", "--format", "json", "rules/table1_literal.rules"]);
    assert_eq!(out.status.code(), Some(0));
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .expect("utf-8")
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect();
    let overlap = lines
        .iter()
        .find(|d| {
            let m = d["message"].as_str().unwrap_or("");
            d["severity"] == "warning" && m.contains("move") && m.contains("put_down")
        })
        .expect("an overlap warning naming move and put_down");
    let notes: Vec<&str> =
        overlap["notes"].as_array().expect("notes").iter().filter_map(|n| n.as_str()).collect();
    let witness = notes.iter().find(|n| n.starts_with("witness")).expect("a witness note");
    for fact in ["hand: overlap", "object: moving", "place: destination", "wrist { state: reaction }"] {
        assert!(witness.contains(fact), "witness {witness:?} lacks {fact}");
    }
}

#[test]
fn a_missing_file_is_a_usage_error() {
    let out = prodc(&["check", "no/such/file.rules"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read no/such/file.rules"));
}

#[test]
fn explain_prints_every_registered_code() {
    for code in ["P0101", "P0301", "p0303"] {
        let out = prodc(&["explain", code]);
        assert_eq!(out.status.code(), Some(0), "explain {code}");
        assert!(String::from_utf8_lossy(&out.stdout).starts_with(&code.to_uppercase()));
    }
    let out = prodc(&["explain", "P9999"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn every_registered_code_has_a_title_and_an_example() {
    for info in prodc_compiler::diag::codes() {
        assert!(info.code.len() == 5 && info.code.starts_with('P'), "{}", info.code);
        assert!(!info.title.is_empty(), "{} has no title", info.code);
        assert!(info.explanation.lines().count() >= 3, "{} explains too little", info.code);
    }
    let mut codes: Vec<&str> = prodc_compiler::diag::codes().map(|c| c.code).collect();
    let n = codes.len();
    codes.sort_unstable();
    codes.dedup();
    assert_eq!(codes.len(), n, "a code is registered twice");
}

#[test]
fn a_compiled_program_runs_like_its_source_and_damage_is_refused() {
    let dir = std::env::temp_dir().join(format!("prodc-compile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let compiled = dir.join("joins.prodc");
    let compiled_s = compiled.to_str().expect("utf-8 path");
    let out = prodc(&["compile", "tests/corpus/run/joins.rules", "-o", compiled_s]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    // The network drawn from the compiled file's image is the one built from the source.
    assert_eq!(
        prodc(&["graph", "tests/corpus/run/joins.rules"]).stdout,
        prodc(&["graph", compiled_s]).stdout
    );
    let facts = ["--facts", "tests/corpus/run/joins.facts"];
    let from_source = prodc(&[&["run", "tests/corpus/run/joins.rules"][..], &facts].concat());
    let from_compiled = prodc(&[&["run", compiled_s][..], &facts].concat());
    assert_eq!(from_source.status.code(), Some(0));
    assert_eq!(from_source.stdout, from_compiled.stdout);

    let json = dir.join("grasp.json");
    let out = prodc(&["compile", "rules/grasp.rules", "--emit", "json", "-o", json.to_str().expect("path")]);
    assert_eq!(out.status.code(), Some(0));
    let value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("written")).expect("JSON");
    assert_eq!(value["program"]["tasks"].as_array().map(Vec::len), Some(7));
    // The Rete networks, readable: the whole program's, and one per task (null for tasks that
    // are not conscious).
    assert!(value["network"]["nodes"].as_array().is_some_and(|n| n.len() > 1));
    assert_eq!(value["task_networks"].as_array().map(Vec::len), Some(7));

    // Without a facts file (the program's own facts), and a mission whose conscious tasks'
    // sessions come from the file's images.
    for source in ["tests/corpus/run/modify_loop.rules", "rules/grasp.rules"] {
        let out = prodc(&["compile", source, "-o", compiled_s]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        let from_source = prodc(&["run", source]);
        let from_compiled = prodc(&["run", compiled_s]);
        assert_eq!(from_source.status.code(), Some(0), "{source}");
        assert_eq!(from_source.stdout, from_compiled.stdout, "{source}");
    }

    // A network that does not fit its program (another program's) is refused, named as such.
    let other = prodc_ir::compiled::decode(&std::fs::read(&compiled).expect("compiled")).expect("decodes");
    let out = prodc(&["compile", "tests/corpus/run/joins.rules", "-o", compiled_s]);
    assert_eq!(out.status.code(), Some(0));
    let mut mixed =
        prodc_ir::compiled::decode(&std::fs::read(&compiled).expect("compiled")).expect("decodes");
    mixed.network = other.network;
    std::fs::write(&compiled, prodc_ir::compiled::encode(&mixed)).expect("write");
    let out = prodc(&[&["run", compiled_s][..], &facts].concat());
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("malformed network image"), "{out:?}");
    let out = prodc(&["compile", "tests/corpus/run/joins.rules", "-o", compiled_s]);
    assert_eq!(out.status.code(), Some(0));

    let mut bytes = std::fs::read(&compiled).expect("compiled");
    let last = bytes.len() - 1;
    bytes[last] ^= 0xff;
    std::fs::write(&compiled, &bytes).expect("write");
    let out = prodc(&["run", compiled_s]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("damaged"));
    bytes[8] = bytes[8].wrapping_add(1);
    std::fs::write(&compiled, &bytes).expect("write");
    let out = prodc(&["run", compiled_s]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("format version"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_batch_files_errors_show_where_they_happen_among_its_output() {
    let dir = std::env::temp_dir().join(format!("prodc-cli-order-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("bad.clp"), "(defclass thing (is-a USER))\n").expect("write");
    let batch = "(printout t \"before\" crlf)\n(load bad.clp)\n(printout t \"after\" crlf)\n(exit)\n";
    std::fs::write(dir.join("order.bat"), batch).expect("write");
    // One pipe for both streams, as a terminal shows them.
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!("'{}' batch order.bat 2>&1", env!("CARGO_BIN_EXE_prodc")))
        .current_dir(&dir)
        .output()
        .expect("sh runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let at = |s: &str| text.find(s).unwrap_or_else(|| panic!("{s:?} missing in {text}"));
    assert!(at("before") < at("defclass") && at("defclass") < at("after"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}
