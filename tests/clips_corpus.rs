//! The CLIPS differential corpus (`tests/corpus/clips/`): every batch file run through the real
//! `prodc batch` must print exactly what CLIPS 6.30 printed for it (`NAME.out`, recorded by
//! `record.sh` and re-checked against CLIPS by `verify-clips.sh` in CI).
//!
//! `PENDING` lists the files prodc does not match yet, each with the reason; such a file must
//! still differ, so that one that starts to match is taken off the list.

use std::path::Path;
use std::process::Command;

fn pending(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("PENDING")).expect("tests/corpus/clips/PENDING");
    text.lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect()
}

#[test]
fn prodc_prints_what_clips_prints() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/clips");
    let pending = pending(&dir);
    let mut failures = Vec::new();
    insta::glob!("corpus/clips", "*.bat", |path| {
        let name = path.file_stem().and_then(|s| s.to_str()).expect("a file name").to_string();
        let expected = std::fs::read_to_string(path.with_extension("out")).expect("a recorded .out");
        let out = Command::new(env!("CARGO_BIN_EXE_prodc"))
            .arg("batch")
            .arg(path.file_name().expect("a file name"))
            .current_dir(&dir)
            .output()
            .expect("prodc runs");
        let got = String::from_utf8_lossy(&out.stdout);
        let matches = got == expected;
        match (matches, pending.contains(&name)) {
            (true, true) => failures.push(format!("{name}: matches CLIPS now; take it off PENDING")),
            (false, false) => {
                let first = got.lines().zip(expected.lines()).position(|(a, b)| a != b);
                let line = first.unwrap_or_else(|| got.lines().count().min(expected.lines().count()));
                failures.push(format!(
                    "{name}: differs from CLIPS at line {}:\n  prodc: {:?}\n  CLIPS: {:?}\n  stderr: {}",
                    line + 1,
                    got.lines().nth(line).unwrap_or("<end>"),
                    expected.lines().nth(line).unwrap_or("<end>"),
                    String::from_utf8_lossy(&out.stderr).lines().next().unwrap_or("")
                ))
            }
            _ => {}
        }
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
