//! A node whose memory has more hash indices than a token keeps bucket ids for (two): tokens
//! leave the others by their keys. Three rules share the join on `a` and join `b` on three
//! different slots; facts come and go and the conflict set stays what it should be.

mod support;

use prodc_engine::{NullHost, Session};
use prodc_ir::{Type, Value};
use support::{ProgramBuilder, bind, is, v};

#[test]
fn tokens_leave_indices_past_the_bucket_ids_they_keep() {
    let mut pb = ProgramBuilder::new();
    let a = pb.template("a", &[("x", Type::Int), ("y", Type::Int), ("z", Type::Int)]);
    let b = pb.template("b", &[("k", Type::Int)]);
    for (rule, slot) in [("by_x", "x"), ("by_y", "y"), ("by_z", "z")] {
        pb.rule(rule).pattern("a", &[(slot, bind("s"))]).pattern("b", &[("k", is(v("s")))]).done();
    }
    let mut s = Session::new(pb.build()).expect("builds");
    let mut a_facts = Vec::new();
    for i in 0..6 {
        a_facts.push(s.insert(a, vec![Value::Int(i), Value::Int(i + 1), Value::Int(i + 2)]).expect("insert"));
    }
    let b_facts: Vec<_> = (0..8).map(|k| s.insert(b, vec![Value::Int(k)]).expect("insert")).collect();
    // Each `a` i matches b i, b i+1 and b i+2 through its three rules.
    assert_eq!(s.conflict_set().len(), 18);
    for &f in a_facts.iter().step_by(2) {
        s.retract(f).expect("retract");
    }
    assert_eq!(s.conflict_set().len(), 9);
    // The `b`s the retracted `a`s keyed on find only the remaining `a`s.
    s.retract(b_facts[3]).expect("retract");
    // Left: a1 (x1 y2 z3), a3 (x3 y4 z5), a5 (x5 y6 z7); b3 took a1's by_z and a3's by_x.
    let rest = s.conflict_set();
    assert!(rest.iter().all(|(_, facts)| !facts.contains(&b_facts[3])));
    assert_eq!(rest.len(), 7);
    for &f in a_facts.iter().skip(1).step_by(2) {
        s.retract(f).expect("retract");
    }
    assert!(s.conflict_set().is_empty());
    assert_eq!(s.run(None, &mut NullHost).expect("runs").fired, 0);
}
