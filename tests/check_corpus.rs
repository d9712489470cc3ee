//! `prodc check` on the corpus in tests/corpus/check/ (`.rules`, and CLIPS `.clp` / `.bat`): each file's diagnostics, as the real
//! binary prints them, are a snapshot.

use std::process::Command;

#[test]
fn check_corpus() {
    insta::glob!("corpus/check/*.{rules,clp,bat}", |path| {
        let root = env!("CARGO_MANIFEST_DIR");
        let relative = path.strip_prefix(root).expect("corpus inside the package");
        let output = Command::new(env!("CARGO_BIN_EXE_prodc"))
            .current_dir(root)
            .arg("check")
            .arg(relative)
            .output()
            .expect("prodc runs");
        let stdout = String::from_utf8_lossy(&output.stdout);
        let stderr = String::from_utf8_lossy(&output.stderr);
        insta::assert_snapshot!(format!("exit: {:?}\n{stderr}\n{stdout}", output.status.code()));
    });
}
