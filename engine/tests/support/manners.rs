//! Miss Manners (the OPS5 benchmark) as IR, following `design.md` §6 and CLIPS 6.30's
//! `manners.clp` rule for rule. Seating facts record `path_done` as a bool.

use std::sync::Arc;

use prodc_engine::{Session, clips_facts};
use prodc_ir::{CmpOp, Program, Type};

use super::{ProgramBuilder, bind, cmp, int, is, sym, v};

pub fn program() -> ProgramBuilder {
    let mut pb = ProgramBuilder::new();
    let (i, s, b) = (Type::Int, Type::Symbol, Type::Bool);
    pb.template("guest", &[("name", s), ("sex", s), ("hobby", s)]);
    pb.template("last_seat", &[("seat", i)]);
    pb.template(
        "seating",
        &[("seat1", i), ("name1", s), ("name2", s), ("seat2", i), ("id", i), ("pid", i), ("path_done", b)],
    );
    pb.template("context", &[("state", s)]);
    pb.template("path", &[("id", i), ("name", s), ("seat", i)]);
    pb.template("chosen", &[("id", i), ("name", s), ("hobby", s)]);
    pb.template("count", &[("c", i)]);

    pb.rule("assign_first_seat")
        .fact_pattern("f1", "context", &[("state", is(sym("start")))])
        .pattern("guest", &[("name", bind("n"))])
        .fact_pattern("f3", "count", &[("c", bind("c"))])
        .insert(
            "seating",
            &[
                ("seat1", int(1)),
                ("name1", v("n")),
                ("name2", v("n")),
                ("seat2", int(1)),
                ("id", v("c")),
                ("pid", int(0)),
                ("path_done", super::E::Bool(true)),
            ],
        )
        .insert("path", &[("id", v("c")), ("name", v("n")), ("seat", int(1))])
        .modify("f3", "count", &[("c", v("c").add(int(1)))])
        .print(&[super::E::Str("seat 1 "), v("n"), super::E::Str(" "), v("n"), super::E::Str(" 1 "), v("c")])
        .modify("f1", "context", &[("state", sym("assign_seats"))])
        .done();

    pb.rule("find_seating")
        .fact_pattern("f1", "context", &[("state", is(sym("assign_seats")))])
        .pattern(
            "seating",
            &[
                ("seat1", bind("seat1")),
                ("seat2", bind("seat2")),
                ("name2", bind("n2")),
                ("id", bind("id")),
                ("pid", bind("pid")),
                ("path_done", is(super::E::Bool(true))),
            ],
        )
        .pattern("guest", &[("name", is(v("n2"))), ("sex", bind("s1")), ("hobby", bind("h1"))])
        .pattern("guest", &[("name", bind("g2")), ("sex", cmp(CmpOp::Ne, v("s1"))), ("hobby", is(v("h1")))])
        .fact_pattern("f5", "count", &[("c", bind("c"))])
        .not(|r| {
            r.pattern("path", &[("id", is(v("id"))), ("name", is(v("g2")))]);
        })
        .not(|r| {
            r.pattern("chosen", &[("id", is(v("id"))), ("name", is(v("g2"))), ("hobby", is(v("h1")))]);
        })
        .insert(
            "seating",
            &[
                ("seat1", v("seat2")),
                ("name1", v("n2")),
                ("name2", v("g2")),
                ("seat2", v("seat2").add(int(1))),
                ("id", v("c")),
                ("pid", v("id")),
                ("path_done", super::E::Bool(false)),
            ],
        )
        .insert("path", &[("id", v("c")), ("name", v("g2")), ("seat", v("seat2").add(int(1)))])
        .insert("chosen", &[("id", v("id")), ("name", v("g2")), ("hobby", v("h1"))])
        .modify("f5", "count", &[("c", v("c").add(int(1)))])
        .print(&[
            super::E::Str("seat "),
            v("seat2"),
            super::E::Str(" "),
            v("n2"),
            super::E::Str(" "),
            v("g2"),
        ])
        .modify("f1", "context", &[("state", sym("make_path"))])
        .done();

    pb.rule("make_path")
        .pattern("context", &[("state", is(sym("make_path")))])
        .pattern(
            "seating",
            &[("id", bind("id")), ("pid", bind("pid")), ("path_done", is(super::E::Bool(false)))],
        )
        .pattern("path", &[("id", is(v("pid"))), ("name", bind("n1")), ("seat", bind("s"))])
        .not(|r| {
            r.pattern("path", &[("id", is(v("id"))), ("name", is(v("n1")))]);
        })
        .insert("path", &[("id", v("id")), ("name", v("n1")), ("seat", v("s"))])
        .done();

    pb.rule("path_done")
        .fact_pattern("f1", "context", &[("state", is(sym("make_path")))])
        .fact_pattern("f2", "seating", &[("path_done", is(super::E::Bool(false)))])
        .modify("f2", "seating", &[("path_done", super::E::Bool(true))])
        .modify("f1", "context", &[("state", sym("check_done"))])
        .done();

    pb.rule("are_we_done")
        .fact_pattern("f1", "context", &[("state", is(sym("check_done")))])
        .pattern("last_seat", &[("seat", bind("l_seat"))])
        .pattern("seating", &[("seat2", is(v("l_seat")))])
        .print(&[super::E::Str("Yes, we are done!!")])
        .modify("f1", "context", &[("state", sym("print_results"))])
        .done();

    pb.rule("continue")
        .fact_pattern("f1", "context", &[("state", is(sym("check_done")))])
        .modify("f1", "context", &[("state", sym("assign_seats"))])
        .done();

    pb.rule("print_results")
        .pattern("context", &[("state", is(sym("print_results")))])
        .pattern("seating", &[("id", bind("id")), ("seat2", bind("s2"))])
        .pattern("last_seat", &[("seat", is(v("s2")))])
        .fact_pattern("f4", "path", &[("id", is(v("id"))), ("name", bind("n")), ("seat", bind("s"))])
        .retract("f4")
        .print(&[v("n"), super::E::Str(" "), v("s")])
        .done();

    pb.rule("all_done").pattern("context", &[("state", is(sym("print_results")))]).halt().done();
    pb
}

pub fn data_path(n: usize) -> String {
    format!("{}/../../shared/bench-data/manners/manners{n}.fct", env!("CARGO_MANIFEST_DIR"))
}

/// The Manners program and a session with the `mannersN.fct` facts asserted, in file order.
pub fn session(n: usize) -> (Arc<Program>, Session) {
    let mut pb = program();
    let text = std::fs::read_to_string(data_path(n)).expect("manners data");
    let facts = clips_facts::read_facts(&text, &mut pb.program).expect("facts parse");
    let program = pb.build();
    let mut session = Session::new(program.clone()).expect("manners builds");
    for (t, slots) in facts {
        session.insert(t, slots).expect("insert");
    }
    (program, session)
}
