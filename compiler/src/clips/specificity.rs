//! A rule's specificity (CLIPS 6.30's "rule complexity"), which the `simplicity` and
//! `complexity` strategies order activations by. The Basic Programming Guide (5.3) counts the
//! comparisons the left-hand side makes: one per constant or previously bound variable a field
//! is compared with, one per function call of a `:` or `=` constraint or a `test` CE (`and`,
//! `or` and `not` are not counted, their arguments are; calls nested in a call are not).
//!
//! What CLIPS 6.30 adds to that, found with the real `clips` (rules of known specificity on
//! facts asserted before and after the one being measured, ties going oldest first):
//! - each pattern counts one (its relation), also inside `not`, `exists` and `forall`;
//! - a rule whose first CE is a `test` counts one more (the pattern CLIPS puts before it);
//! - every occurrence of a bound variable counts, in its own pattern or a later one; binding
//!   one (its first occurrence) does not, nor do wildcards or the fact-address variable.
//!
//! The result is computed on one alternative of a rule split at `or`.

use std::collections::HashSet;

use super::ast::{Ce, Pattern, Sexpr, TermKind};

pub(crate) fn specificity(lhs: &[Ce]) -> u32 {
    let mut bound = HashSet::new();
    let leading_test = u32::from(matches!(lhs.first(), Some(Ce::Test(..))));
    leading_test + lhs.iter().map(|ce| ce_specificity(ce, &mut bound)).sum::<u32>()
}

fn ce_specificity(ce: &Ce, bound: &mut HashSet<String>) -> u32 {
    match ce {
        Ce::Pattern { pattern, .. } => {
            let constraints: Vec<_> = match pattern {
                Pattern::Template { slots, .. } => slots.iter().flat_map(|(_, cs)| cs).collect(),
                Pattern::Ordered { fields, .. } => fields.iter().collect(),
            };
            let mut n = 1;
            for term in constraints.into_iter().flat_map(|c| &c.terms) {
                n += match &term.kind {
                    TermKind::Constant(_) => 1,
                    TermKind::Variable(v) | TermKind::MultiVariable(v) => u32::from(!bound.insert(v.clone())),
                    TermKind::SingleWildcard | TermKind::MultiWildcard => 0,
                    TermKind::Predicate(e) | TermKind::ReturnValue(e) => calls(e),
                };
            }
            n
        }
        Ce::Not(inner, _) => ce_specificity(inner, bound),
        Ce::Exists(items, _)
        | Ce::Forall(items, _)
        | Ce::And(items, _)
        | Ce::Or(items, _)
        | Ce::Logical(items, _) => items.iter().map(|c| ce_specificity(c, bound)).sum(),
        Ce::Test(e, _) => calls(e),
    }
}

/// The function calls an expression counts: one, or its arguments' for `and`, `or`, `not`.
fn calls(e: &Sexpr) -> u32 {
    match e {
        Sexpr::Atom(..) => 0,
        Sexpr::Call(call) if matches!(call.function.text.as_str(), "and" | "or" | "not") => {
            call.args.iter().map(calls).sum()
        }
        Sexpr::Call(_) => 1,
    }
}
