//! `prodc run FILE --facts FILE.facts --watch facts,activations` on the corpus in
//! tests/corpus/run/: each program's firing trace, as the real binary prints it, is a snapshot.
//! A `.facts` file beside a `.rules` file holds the facts it runs on (none if absent).

use std::process::Command;

#[test]
fn run_corpus() {
    insta::glob!("corpus/run/*.rules", |path| {
        let root = env!("CARGO_MANIFEST_DIR");
        let relative = path.strip_prefix(root).expect("corpus inside the package");
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_prodc"));
        cmd.current_dir(root).arg("run").arg(relative).args(["--watch", "facts,activations"]);
        let facts = relative.with_extension("facts");
        if std::path::Path::new(root).join(&facts).exists() {
            cmd.arg("--facts").arg(&facts);
        }
        let output = cmd.output().expect("prodc runs");
        let stdout = String::from_utf8_lossy(&output.stdout);
        let stderr = String::from_utf8_lossy(&output.stderr);
        insta::assert_snapshot!(format!("exit: {:?}\n{stderr}{stdout}", output.status.code()));
    });
}
