//! P06xx: overlapping rules, decision-table gaps, contradictory patterns.

use prodc_ir::{CmpOp, Condition, Expr, Level, TemplateId, Type, Value};

use super::builder::{B, codes, render};
use super::check;

/// The sensor templates of Table 1: one fact per sensor.
struct Sensors {
    b: B,
    vision: TemplateId,
    wrist: TemplateId,
    finger: TemplateId,
}

fn sensors() -> Sensors {
    let mut b = B::new();
    let hand = b.enumeration("HandObject", &["overlap", "separate"]);
    let motion = b.enumeration("Motion", &["moving", "stopped"]);
    let contact = b.enumeration("Contact", &["reaction", "free"]);
    let vision = b.template(
        "vision",
        &[("hand", Type::Enum(hand)), ("object", Type::Enum(motion)), ("destination", Type::Bool)],
    );
    let wrist = b.template("wrist", &[("state", Type::Enum(contact))]);
    let finger = b.template("finger", &[("state", Type::Enum(contact))]);
    Sensors { b, vision, wrist, finger }
}

/// Table 1 of the paper as printed (our reading in the design brief): Move and Put down carry
/// the same sensor state.
const TABLE_1: &[(&str, [&str; 5])] = &[
    ("home", ["separate", "stopped", "false", "free", "free"]),
    ("reaching", ["overlap", "stopped", "false", "free", "free"]),
    ("grasp", ["overlap", "stopped", "false", "free", "reaction"]),
    ("pick_up", ["overlap", "moving", "false", "reaction", "reaction"]),
    ("move", ["overlap", "moving", "true", "reaction", "reaction"]),
    ("put_down", ["overlap", "moving", "true", "reaction", "reaction"]),
    ("release", ["overlap", "stopped", "true", "free", "free"]),
    ("move_up", ["separate", "stopped", "true", "free", "free"]),
];

fn table_1(extra: impl Fn(&mut Sensors, &str) -> Vec<Condition>) -> B {
    let mut s = sensors();
    let top = s.b.task("TOP", Level::Conscious);
    let mut rules = Vec::new();
    for (name, [hand, object, destination, wrist, finger]) in TABLE_1 {
        let mut when = vec![
            s.b.eq(s.vision, &[("hand", hand), ("object", object), ("destination", destination)]),
            s.b.eq(s.wrist, &[("state", wrist)]),
            s.b.eq(s.finger, &[("state", finger)]),
        ];
        when.extend(extra(&mut s, name));
        rules.push(s.b.rule(name, Some(top), 0, when, vec![]));
    }
    s.b.table("pick_and_place", &rules);
    s.b
}

#[test]
fn table_1_as_printed_overlaps_and_has_gaps() {
    let b = table_1(|_, _| vec![]);
    let d = check(&b);
    assert_eq!(codes(&d), ["P0601", "P0602"], "{}", render(&d));
    assert_eq!(
        d[0].message,
        "in decision table pick_and_place, rules move and put_down can fire on the same facts at the same salience (0)"
    );
    assert_eq!(
        d[0].notes[0],
        "witness: vision { hand: overlap, object: moving, destination: true } wrist { state: reaction } finger { state: reaction }"
    );
    assert_eq!(
        d[1].message,
        "decision table pick_and_place leaves 25 of 32 combinations of its enum and bool conditions uncovered"
    );
    insta::assert_snapshot!(render(&d));
}

#[test]
fn table_1_with_a_support_sensor_has_no_overlap() {
    let b = table_1(|s, name| {
        let support = match s.b.p.template_by_name("support") {
            Some(t) => t,
            None => s.b.template("support", &[("on_table", Type::Bool)]),
        };
        match name {
            "move" => vec![s.b.eq(support, &[("on_table", "false")])],
            "put_down" => vec![s.b.eq(support, &[("on_table", "true")])],
            _ => vec![],
        }
    });
    let d = check(&b);
    assert_eq!(codes(&d), ["P0602"], "{}", render(&d));
    // 64 combinations; six rules cover two each (they ignore the support), move and put down one.
    assert_eq!(
        d[0].message,
        "decision table pick_and_place leaves 50 of 64 combinations of its enum and bool conditions uncovered"
    );
}

#[test]
fn inequalities_and_templates_used_by_one_rule_only() {
    let mut s = sensors();
    let a = vec![s.b.pat(s.vision, &[("hand", CmpOp::Ne, "separate")])];
    s.b.rule("a", None, 0, a, vec![]);
    let b = vec![s.b.eq(s.vision, &[("object", "moving")]), s.b.eq(s.finger, &[("state", "reaction")])];
    s.b.rule("b", None, 0, b, vec![]);
    let d = check(&s.b);
    assert_eq!(codes(&d), ["P0601"], "{}", render(&d));
    assert_eq!(d[0].message, "rules a and b can fire on the same facts at the same salience (0)");
    assert_eq!(d[0].notes[0], "witness: vision { hand: overlap, object: moving } finger { state: reaction }");
    assert_eq!(d[0].labels[1].message, "... overlaps rule a at the top level");
}

#[test]
fn disjoint_rules_different_saliences_and_different_tasks_do_not_overlap() {
    let mut s = sensors();
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule("a", None, 0, vec![c], vec![]);
    let c = s.b.pat(s.vision, &[("hand", CmpOp::Ne, "overlap")]);
    s.b.rule("disjoint", None, 0, vec![c], vec![]);
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule("higher", None, 5, vec![c], vec![]);
    let top = s.b.task("TOP", Level::Conscious);
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule("in_top", Some(top), 0, vec![c], vec![]);
    assert_eq!(render(&check(&s.b)), "");
}

#[test]
fn rules_the_analysis_does_not_understand_are_never_reported() {
    let mut s = sensors();
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule("a", None, 0, vec![c], vec![]);
    // The same pattern plus a test: may or may not overlap, so not reported.
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule(
        "tested",
        None,
        0,
        vec![c, Condition::Test(Expr::Const(Value::Bool(true)), Default::default())],
        vec![],
    );
    // Two patterns of one template may match two facts.
    let c1 = s.b.eq(s.vision, &[("hand", "overlap")]);
    let c2 = s.b.eq(s.vision, &[("object", "moving")]);
    s.b.rule("twice", None, 0, vec![c1, c2], vec![]);
    assert_eq!(render(&check(&s.b)), "");
}

#[test]
fn a_not_holds_when_its_template_is_absent() {
    let mut s = sensors();
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule("plain", None, 0, vec![c], vec![]);
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    let n = s.b.eq(s.finger, &[("state", "reaction")]);
    s.b.rule("negated", None, 0, vec![c, Condition::Not(vec![n], Default::default())], vec![]);
    // When the other rule matches the negated template, the overlap depends on the finger fact's
    // value: possible, not certain, so not reported.
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    let f = s.b.eq(s.finger, &[("state", "free")]);
    s.b.rule("with_finger", None, 1, vec![c, f], vec![]);
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    let n = s.b.eq(s.finger, &[("state", "reaction")]);
    s.b.rule("negated_too", None, 1, vec![c, Condition::Not(vec![n], Default::default())], vec![]);
    let d = check(&s.b);
    assert_eq!(codes(&d), ["P0601"], "{}", render(&d));
    assert_eq!(d[0].message, "rules plain and negated can fire on the same facts at the same salience (0)");
    assert_eq!(d[0].notes[0], "witness: vision { hand: overlap }, and no finger fact");
}

#[test]
fn equalities_on_other_types_pin_the_slot() {
    let mut b = B::new();
    let t = b.template("counter", &[("n", Type::Int), ("on", Type::Bool)]);
    let c = b.eq(t, &[("n", "3")]);
    b.rule("three", None, 0, vec![c], vec![]);
    let c = b.eq(t, &[("n", "4")]);
    b.rule("four", None, 0, vec![c], vec![]);
    let c = b.eq(t, &[("n", "3"), ("on", "true")]);
    b.rule("three_on", None, 0, vec![c], vec![]);
    // An order comparison is not understood.
    let c = b.pat(t, &[("n", CmpOp::Gt, "2")]);
    b.rule("big", None, 0, vec![c], vec![]);
    let d = check(&b);
    assert_eq!(codes(&d), ["P0601"], "{}", render(&d));
    assert_eq!(d[0].message, "rules three and three_on can fire on the same facts at the same salience (0)");
    assert_eq!(d[0].notes[0], "witness: counter { n: 3, on: true }");
}

#[test]
fn contradictory_patterns_never_fire_and_overlap_nothing() {
    let mut s = sensors();
    let c = s.b.pat(s.vision, &[("hand", CmpOp::Eq, "overlap"), ("hand", CmpOp::Ne, "overlap")]);
    s.b.rule("odd", None, 0, vec![c], vec![]);
    let c = s.b.eq(s.vision, &[("hand", "overlap")]);
    s.b.rule("fine", None, 0, vec![c], vec![]);
    let d = check(&s.b);
    assert_eq!(codes(&d), ["P0603"], "{}", render(&d));
    assert_eq!(d[0].message, "rule odd never fires: no vision fact can satisfy its constraints on hand");
}

#[test]
fn gap_lists_are_capped_and_in_order() {
    let mut b = B::new();
    let slots: Vec<(&str, Type)> = ["a", "b", "c", "d", "e"].iter().map(|&n| (n, Type::Bool)).collect();
    let s = b.template("s", &slots);
    let c = b.eq(s, &[("a", "true"), ("b", "true"), ("c", "true"), ("d", "true"), ("e", "true")]);
    let r = b.rule("all_true", None, 0, vec![c], vec![]);
    b.table("t", &[r]);
    let d = check(&b);
    assert_eq!(codes(&d), ["P0602"]);
    assert_eq!(
        d[0].message,
        "decision table t leaves 31 of 32 combinations of its enum and bool conditions uncovered"
    );
    assert_eq!(d[0].notes.len(), 18);
    assert_eq!(d[0].notes[0], "uncovered: s { a: false, b: false, c: false, d: false, e: false }");
    assert_eq!(d[0].notes[1], "uncovered: s { a: false, b: false, c: false, d: false, e: true }");
    assert_eq!(d[0].notes[15], "uncovered: s { a: false, b: true, c: true, d: true, e: true }");
    assert_eq!(d[0].notes[16], "and 15 more");
    assert_eq!(d[0].notes[17], "the table's conditions range over s.a, s.b, s.c, s.d, s.e");
}

#[test]
fn covered_tables_are_quiet_even_when_rules_test_more() {
    let mut b = B::new();
    let s = b.template("s", &[("a", Type::Bool), ("n", Type::Int)]);
    let c = b.eq(s, &[("a", "true")]);
    let yes = b.rule("yes", None, 0, vec![c], vec![]);
    // The numeric constraint may keep `no` from firing; the gap check does not claim it.
    let c = b.pat(s, &[("a", CmpOp::Ne, "true"), ("n", CmpOp::Gt, "3")]);
    let no = b.rule("no", None, 0, vec![c], vec![]);
    b.table("t", &[yes, no]);
    assert_eq!(render(&check(&b)), "");
}
