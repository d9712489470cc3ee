//! The `join2` benchmark's workload at one size, for profiling how the per-fact cost grows:
//! `join_scale N` inserts N/2 `a(k, v)` and N/2 `b(k, j)` facts (each b joins one a) into a
//! session with the rule `a(k ?k), b(k == ?k)`, and prints the time per fact.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Instant;

use prodc_engine::Session;
use prodc_ir::{Type, Value};
use support::{ProgramBuilder, bind, is, v};

fn main() {
    let n: i64 = support::size_arg("join_scale", 1_000_000);
    let mut pb = ProgramBuilder::new();
    let a = pb.template("a", &[("k", Type::Int), ("v", Type::Int)]);
    let b = pb.template("b", &[("k", Type::Int), ("j", Type::Int)]);
    pb.rule("join").pattern("a", &[("k", bind("k"))]).pattern("b", &[("k", is(v("k")))]).done();
    let mut s = Session::new(pb.build()).expect("builds");
    let start = Instant::now();
    for i in 0..n / 2 {
        s.insert(a, vec![Value::Int(i), Value::Int(i)]).expect("insert");
        s.insert(b, vec![Value::Int(i), Value::Int(i)]).expect("insert");
    }
    let per_fact = start.elapsed().as_secs_f64() / n as f64;
    println!("{n} facts: {:.2} µs per fact, {} activations", per_fact * 1e6, s.agenda().len());
    // Dropping a million-fact session is not part of the figure.
    std::mem::forget(s);
}
