//! `prodc supervise` over the scripts in tests/corpus/supervise/: each script's first line names
//! the program (`# program: PATH`, relative to the package); the whole transcript the real
//! binary prints, against the real simulator, is a snapshot.

use std::process::Command;

#[test]
fn supervise_scripts() {
    insta::glob!("corpus/supervise/*.script", |path| {
        let root = env!("CARGO_MANIFEST_DIR");
        let script = std::fs::read_to_string(path).expect("script reads");
        let program = script
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# program: "))
            .expect("a script starts with `# program: PATH`");
        let output = Command::new(env!("CARGO_BIN_EXE_prodc"))
            .current_dir(root)
            .args(["supervise", program, "--script"])
            .arg(path.strip_prefix(root).expect("corpus inside the package"))
            .output()
            .expect("prodc runs");
        let stdout = String::from_utf8_lossy(&output.stdout);
        let stderr = String::from_utf8_lossy(&output.stderr);
        insta::assert_snapshot!(format!("exit: {:?}\nstderr: {stderr}\n{stdout}", output.status.code()));
    });
}
