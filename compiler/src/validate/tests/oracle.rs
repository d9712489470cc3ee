//! The rule analyses against brute force. Random tables of rules whose constraints are all
//! constant `==`/`!=` on enum and bool slots (the fragment the analyses decide exactly), checked
//! by enumerating every combination of slot values: the overlapping pairs (P0601) and the
//! uncovered combinations (P0602: their count and the first one listed) must agree.

use std::collections::BTreeSet;

use prodc_ir::{CmpOp, Condition, Constraint, Expr, Program, Type, Value};

use super::builder::{B, render};
use super::random::Rng;
use crate::diag::Diagnostic;

/// The slots of the generated programs: (template, slot, number of values).
const SLOTS: [(usize, usize, u16); 4] = [(0, 0, 3), (0, 1, 2), (1, 0, 3), (1, 1, 2)];

fn random_table(rng: &mut Rng) -> Program {
    let mut b = B::new();
    let e = b.enumeration("E", &["a", "b", "c"]);
    let t1 = b.template("t1", &[("p", Type::Enum(e)), ("q", Type::Bool)]);
    let t2 = b.template("t2", &[("r", Type::Enum(e)), ("s", Type::Bool)]);
    let templates = [t1, t2];
    let n_rules = 1 + rng.below(6);
    let mut rules = Vec::new();
    for i in 0..n_rules {
        let mut conditions = Vec::new();
        for (t, &template) in templates.iter().enumerate() {
            if !rng.chance(70) {
                continue;
            }
            let mut constraints = Vec::new();
            for &(_, slot, n) in SLOTS.iter().filter(|s| s.0 == t) {
                for _ in 0..rng.below(3) {
                    let index = rng.below(n as usize) as u16;
                    let value = if n == 2 { Value::Bool(index == 1) } else { Value::Enum(e, index) };
                    let op = if rng.chance(50) { CmpOp::Eq } else { CmpOp::Ne };
                    let rhs = Expr::Const(value);
                    constraints.push(Constraint::Compare {
                        slot: prodc_ir::SlotId(slot as u32),
                        op,
                        rhs,
                        span: Default::default(),
                    });
                }
            }
            conditions.push(Condition::Pattern(prodc_ir::Pattern {
                template,
                fact_var: None,
                constraints,
                span: Default::default(),
                own_alpha: false,
            }));
        }
        rules.push(b.rule(&format!("r{i}"), None, 0, conditions, vec![]));
    }
    b.table("t", &rules);
    b.build()
}

/// A combination gives each of [`SLOTS`] a value index.
fn matches(program: &Program, rule: usize, combination: &[u16]) -> bool {
    program.rules[rule].conditions.iter().all(|c| {
        let Condition::Pattern(p) = c else { unreachable!("only patterns are generated") };
        p.constraints.iter().all(|k| {
            let Constraint::Compare { slot, op, rhs: Expr::Const(v), .. } = k else { unreachable!() };
            let at = SLOTS.iter().position(|s| s.0 == p.template.index() && s.1 == slot.index()).unwrap();
            let index = match v {
                Value::Bool(b) => u16::from(*b),
                Value::Enum(_, i) => *i,
                _ => unreachable!(),
            };
            (combination[at] == index) == (*op == CmpOp::Eq)
        })
    })
}

fn all_combinations() -> Vec<Vec<u16>> {
    let mut out = vec![vec![]];
    for &(_, _, n) in &SLOTS {
        out = out.into_iter().flat_map(|c| (0..n).map(move |v| [c.clone(), vec![v]].concat())).collect();
    }
    out
}

/// The slots some rule constrains: the table's dimensions.
fn dimensions(program: &Program) -> Vec<usize> {
    let mut dims = BTreeSet::new();
    for rule in &program.rules {
        for c in &rule.conditions {
            let Condition::Pattern(p) = c else { continue };
            for k in &p.constraints {
                let Constraint::Compare { slot, .. } = k else { continue };
                dims.insert(
                    SLOTS.iter().position(|s| s.0 == p.template.index() && s.1 == slot.index()).unwrap(),
                );
            }
        }
    }
    dims.into_iter().collect()
}

#[test]
fn overlaps_and_gaps_agree_with_brute_force() {
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let (mut overlaps_seen, mut gaps_seen) = (0, 0);
    for round in 0..300 {
        let program = random_table(&mut rng);
        let diags = super::super::validate(&program);
        let context = || format!("round {round}:\n{}\n{program:#?}", render(&diags));
        let combos = all_combinations();
        let n = program.rules.len();

        let expected: BTreeSet<(usize, usize)> = (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .filter(|&(a, b)| combos.iter().any(|c| matches(&program, a, c) && matches(&program, b, c)))
            .collect();
        let reported: BTreeSet<(usize, usize)> = diags
            .iter()
            .filter(|d| d.code == "P0601")
            .map(|d| {
                // "... rules r1 and r3 can fire ...": the first two words `r<number>`.
                let rules: Vec<usize> =
                    d.message.split_whitespace().filter_map(|w| w.strip_prefix('r')?.parse().ok()).collect();
                (rules[0], rules[1])
            })
            .collect();
        assert_eq!(reported, expected, "{}", context());
        overlaps_seen += expected.len();

        // Gaps, over the dimensions only (combinations that differ elsewhere are one).
        let dims = dimensions(&program);
        let projected: BTreeSet<Vec<u16>> =
            combos.iter().map(|c| dims.iter().map(|&d| c[d]).collect()).collect();
        let uncovered: Vec<&Vec<u16>> = projected
            .iter()
            .filter(|p| {
                // Any full combination with this projection decides it: the rules only look at dims.
                let full = combos.iter().find(|c| dims.iter().map(|&d| c[d]).eq(p.iter().copied())).unwrap();
                !(0..n).any(|r| matches(&program, r, full))
            })
            .collect();
        let gap: Vec<&Diagnostic> = diags.iter().filter(|d| d.code == "P0602").collect();
        if uncovered.is_empty() || dims.is_empty() {
            assert!(gap.is_empty(), "{}", context());
            continue;
        }
        gaps_seen += 1;
        assert_eq!(gap.len(), 1, "{}", context());
        let prefix =
            format!("decision table t leaves {} of {} combinations", uncovered.len(), projected.len());
        assert!(gap[0].message.starts_with(&prefix), "{prefix}\n{}", context());
        let first = uncovered[0];
        let names = ["p", "q", "r", "s"];
        for (k, &d) in dims.iter().enumerate() {
            let value = if SLOTS[d].2 == 2 {
                (if first[k] == 1 { "true" } else { "false" }).to_string()
            } else {
                ["a", "b", "c"][first[k] as usize].to_string()
            };
            let text = format!("{}: {value}", names[d]);
            assert!(gap[0].notes[0].contains(&text), "{text} not in {}\n{}", gap[0].notes[0], context());
        }
    }
    // The generator produces both kinds of finding often enough to mean something.
    assert!(overlaps_seen > 100 && gaps_seen > 100, "{overlaps_seen} overlaps, {gaps_seen} gaps");
}
