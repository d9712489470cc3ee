//! Robustness: randomly mangled copies of every `.rules` (and CLIPS) file in rules/ and tests/corpus/ never
//! make `prodc check` panic or exit with anything but 0 or 1, and every diagnostic it reports
//! has a registered code and a span inside the file.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::process::Command;

use prodc_ir::FileId;

/// xorshift64*: a small deterministic generator, so that a failure reproduces.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const FRAGMENTS: &[&str] = &[
    "{",
    "}",
    "(",
    ")",
    ";",
    ",",
    ":",
    "->",
    "<-",
    "?",
    "?x",
    "\"",
    "///",
    "//",
    ".",
    "::",
    "rule",
    "task",
    "when",
    "then",
    "not",
    "exists",
    "test",
    "state",
    "primitive",
    "on",
    "ack",
    "after 5ms",
    "done",
    "self.",
    "data.",
    "1e999",
    "99999999999999999999",
    "-",
    "é",
    "\u{1F916}",
    "\n",
    "\t",
    "level",
    "template",
    "enum",
];

fn mangle(text: &str, rng: &mut Rng) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let len = chars.len();
        let at = rng.below(len + 1);
        match rng.below(5) {
            0 => {
                let end = (at + 1 + rng.below(40)).min(len);
                chars.drain(at.min(end)..end);
            }
            1 => {
                let frag = FRAGMENTS[rng.below(FRAGMENTS.len())];
                chars.splice(at..at, frag.chars());
            }
            2 => {
                let end = (at + 1 + rng.below(80)).min(len);
                let copy: Vec<char> = chars[at.min(end)..end].to_vec();
                let to = rng.below(chars.len() + 1);
                chars.splice(to..to, copy);
            }
            3 if len > 1 => {
                let other = rng.below(len);
                chars.swap(at.min(len - 1), other);
            }
            _ => chars.truncate(at),
        }
    }
    chars.into_iter().collect()
}

/// Every file with one of `extensions` in rules/, rules/bench/ and tests/corpus/check/.
fn sources_with(extensions: &[&str]) -> Vec<(PathBuf, String)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["rules", "rules/bench", "rules/bench/clips", "tests/corpus/check", "tests/corpus/clips"] {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .expect("folder exists")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().and_then(|x| x.to_str()).is_some_and(|x| extensions.contains(&x)))
            .collect();
        entries.sort();
        for p in entries {
            let text = std::fs::read_to_string(&p).expect("readable");
            files.push((p, text));
        }
    }
    files
}

fn sources() -> Vec<(PathBuf, String)> {
    sources_with(&["rules"])
}

/// Checks 1,000 mangled copies of `files` with `check`: no panic, every diagnostic coded and
/// inside the copy, and most copies broken (or the test tests nothing).
fn mangled_copies_are_diagnosed(
    files: &[(PathBuf, String)],
    seed: u64,
    check: impl Fn(&str) -> Vec<prodc_compiler::Diagnostic>,
) {
    assert!(!files.is_empty(), "no sources to mangle");
    let mut rng = Rng(seed);
    let mut errors_seen = 0;
    for i in 0..1000 {
        let (path, text) = &files[i % files.len()];
        let mangled = mangle(text, &mut rng);
        let diagnostics = catch_unwind(AssertUnwindSafe(|| check(&mangled)))
            .unwrap_or_else(|_| panic!("check panicked on copy {i} of {}:\n{mangled}", path.display()));
        for d in &diagnostics {
            assert!(
                prodc_compiler::diag::explain(d.code).is_some(),
                "unregistered code {} on copy {i}",
                d.code
            );
            assert!(!d.labels.is_empty(), "{} has no span on copy {i}", d.code);
            for l in &d.labels {
                let (s, e) = (l.span.start as usize, l.span.end as usize);
                assert!(s <= e && e <= mangled.len(), "span {s}..{e} outside copy {i}");
                assert!(mangled.is_char_boundary(s) && mangled.is_char_boundary(e), "span not on characters");
            }
        }
        errors_seen += diagnostics.iter().any(|d| d.is_error()) as usize;
    }
    assert!(errors_seen > 500, "only {errors_seen} of 1000 mangled copies had errors");
}

#[test]
fn mangled_sources_get_coded_diagnostics_and_no_panic() {
    mangled_copies_are_diagnosed(&sources(), 0x5eed_cafe_f00d_d00d, |text| {
        prodc_compiler::check(FileId(0), text).diagnostics
    });
}

#[test]
fn mangled_clips_files_get_coded_diagnostics_and_no_panic() {
    use prodc_compiler::clips::FileKind;
    mangled_copies_are_diagnosed(&sources_with(&["clp", "bat"]), 0xc11b_5eed_0000_0006, |text| {
        // As batch files: constructs and commands both, so that lowering sees every construct.
        prodc_compiler::clips::check(FileId(0), text, FileKind::Batch)
    });
}

#[test]
fn the_binary_exits_0_or_1_and_prints_json_lines() {
    let files = sources();
    let dir = std::env::temp_dir().join(format!("prodc-mangled-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mut rng = Rng(0xdec0_de00_0000_0001);
    for i in 0..60 {
        let (_, text) = &files[i % files.len()];
        let path = dir.join(format!("copy{i}.rules"));
        std::fs::write(&path, mangle(text, &mut rng)).expect("write copy");
        let out = Command::new(env!("CARGO_BIN_EXE_prodc"))
            .args(["check", "--format", "json"])
            .arg(&path)
            .output()
            .expect("prodc runs");
        let code = out.status.code();
        assert!(matches!(code, Some(0 | 1)), "exit {code:?} on {}", path.display());
        for line in String::from_utf8(out.stdout).expect("utf-8").lines() {
            let v: serde_json::Value = serde_json::from_str(line).expect("each line is JSON");
            assert!(v["code"].as_str().is_some_and(|c| c.starts_with('P')), "no code in {line}");
            assert!(v["span"]["line"].as_u64().is_some_and(|l| l >= 1), "no span in {line}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
