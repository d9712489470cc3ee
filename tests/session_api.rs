//! The example of docs/testing.md, kept here so that the documentation stays true: a user's
//! snapshot test of their own rule firings through the session API.

use std::sync::Arc;

use prodc_engine::{Recorder, Session, Watch};
use prodc_ir::FileId;

#[test]
fn adults_are_counted_once() {
    let source = r#"
        template person { name: symbol, age: int }
        template adult { name: symbol }
        rule mark_adult {
            when person { name: ?n, age >= 18 } not adult { name: ?n }
            then insert adult { name: ?n };
        }
    "#;
    let mut program = prodc_compiler::compile(FileId(0), source).expect("checks");
    let (facts, symbols) = prodc_compiler::parse_facts(
        &program,
        FileId(1),
        "person { name: ann, age: 30 } person { name: bob, age: 12 }",
    )
    .expect("facts parse");
    program.symbols = symbols;
    let mut session = Session::new(Arc::new(program)).expect("builds");
    session.set_watch(Watch { facts: false, rules: true, activations: false, focus: false, globals: false });
    session.reset().expect("reset");
    for f in facts {
        session.insert(f.template, f.slots).expect("insert");
    }
    session.run(None, &mut Recorder::default()).expect("runs");
    insta::assert_snapshot!(session.take_trace_text());
}
