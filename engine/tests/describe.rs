//! `Session::network_description`: the built network as plain data, shared nodes drawn once.

mod support;

use prodc_engine::{NodeKind, Session};
use prodc_ir::{CmpOp, Type};
use support::{ProgramBuilder, bind, cmp, int, is, sym, v};

/// Two rules sharing `order(item ?i) + stock(item == ?i)`; one adds a `not`, the other a test
/// node and a salience; a third negates a group (an NCC).
fn program() -> ProgramBuilder {
    let mut pb = ProgramBuilder::new();
    pb.template("order", &[("item", Type::Symbol), ("qty", Type::Int)]);
    pb.template("stock", &[("item", Type::Symbol), ("qty", Type::Int)]);
    pb.template("hold", &[("item", Type::Symbol)]);
    pb.rule("ship")
        .pattern("order", &[("item", bind("i")), ("qty", bind("q"))])
        .pattern("stock", &[("item", is(v("i"))), ("qty", cmp(CmpOp::Ge, v("q")))])
        .not(|r| {
            r.pattern("hold", &[("item", is(v("i")))]);
        })
        .done();
    pb.rule("big")
        .salience(5)
        .pattern("order", &[("item", bind("i")), ("qty", bind("q"))])
        .pattern("stock", &[("item", is(v("i"))), ("qty", cmp(CmpOp::Ge, v("q")))])
        .test(v("q").cmp(CmpOp::Gt, int(100)))
        .done();
    pb.rule("idle")
        .pattern("order", &[("item", is(sym("none")))])
        .not(|r| {
            r.pattern("stock", &[("item", bind("j"))]);
            r.pattern("hold", &[("item", is(v("j")))]);
        })
        .done();
    pb
}

#[test]
fn shared_nodes_appear_once_and_every_edge_names_live_nodes() {
    let s = Session::new(program().build()).expect("builds");
    let d = s.network_description();
    let (alphas, betas) = s.network_size();
    assert_eq!(d.nodes.len(), alphas + betas, "every alpha memory and beta node, once");
    for (i, n) in d.nodes.iter().enumerate() {
        assert_eq!(n.id as usize, i, "ids are positions");
    }
    let count = |k: NodeKind| d.nodes.iter().filter(|n| n.kind == k).count();
    assert_eq!(count(NodeKind::Terminal), 3);
    assert_eq!(count(NodeKind::Root), 1);
    assert_eq!(count(NodeKind::Not), 1);
    assert_eq!(count(NodeKind::Ncc), 1);
    assert_eq!(count(NodeKind::Test), 1);
    // ship and big share the order and stock joins: one stock join under the order join.
    let stock_joins: Vec<_> = d
        .nodes
        .iter()
        .filter(|n| n.kind == NodeKind::Join && n.label.starts_with("stock: item =="))
        .collect();
    assert_eq!(stock_joins.len(), 1, "{:#?}", d.nodes);
    assert!(d.edges.windows(2).all(|w| w[0] < w[1]), "sorted, no duplicates");
    assert!(d.edges.iter().all(|&(a, b)| (a as usize) < d.nodes.len() && (b as usize) < d.nodes.len()));
    // Every node but the root and the alpha memories has an incoming edge.
    for n in &d.nodes {
        let incoming = d.edges.iter().any(|&(_, to)| to == n.id);
        assert_eq!(incoming, !matches!(n.kind, NodeKind::Root | NodeKind::Alpha), "{n:?}");
    }
}

/// The whole description, as JSON: what a drawing tool receives.
#[test]
fn description_snapshot() {
    let s = Session::new(program().build()).expect("builds");
    insta::assert_json_snapshot!(s.network_description());
}
