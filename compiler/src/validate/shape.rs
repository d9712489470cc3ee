//! The shape of a rule's left-hand side as the rule analyses (P06xx) see it: for each positive
//! pattern, the set of values each slot may take, from its constant `==` / `!=` constraints.
//!
//! What is recorded (and so understood exactly):
//! - `slot == c` and `slot != c` on an enum or bool slot: the slot's values are the enum's
//!   variants (`false`, `true` for a bool), and the constraint keeps `{c}` or all but `c`;
//! - `slot == c` on a slot of any other type: the slot is pinned to `c`;
//! - `slot: ?x` on a variable's first occurrence: no restriction.
//!
//! A `not` is recorded by the templates of the patterns directly inside it: it certainly holds
//! in a working memory with no fact of one of them, whatever else it says.
//!
//! Everything else makes the shape *inexact*: a join (`Compare` with a variable right-hand
//! side), an order comparison, a comparison with a non-constant expression, `!=` on a type with
//! an open set of values, `exists`, `test`, and two patterns of the same template in one rule
//! (they may match two different facts). An inexact shape over-approximates the facts the rule
//! fires on: the recorded constraints are necessary, not sufficient.

use std::collections::{BTreeMap, BTreeSet};

use prodc_ir::{CmpOp, Condition, Constraint, Expr, Program, Rule, SlotId, Span, TemplateId, Type, Value};

/// Allowed values per constrained slot; a slot that is absent may take any value.
pub(super) type SlotSets = BTreeMap<SlotId, BTreeSet<Value>>;

#[derive(Clone, Debug)]
pub(super) struct PatternShape {
    pub template: TemplateId,
    pub slots: SlotSets,
    /// `slots` again, in slot order, in the form [`Compact::meets`] tests quickly.
    pub compact: Vec<(SlotId, Compact)>,
    pub span: Span,
}

/// A slot's allowed values in a form that is cheap to intersect: a bit mask over the values of
/// an enum or bool slot (bit `i` for the `i`-th), or the values themselves for other types.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Compact {
    Mask(u128),
    Values(BTreeSet<Value>),
}

impl Compact {
    /// Whether the two sets share a value.
    pub fn meets(&self, other: &Compact) -> bool {
        match (self, other) {
            (Compact::Mask(a), Compact::Mask(b)) => a & b != 0,
            (Compact::Values(a), Compact::Values(b)) => a.iter().any(|v| b.contains(v)),
            // One slot has one type: mixed forms cannot happen; answer conservatively.
            _ => true,
        }
    }

    fn of(set: &BTreeSet<Value>) -> Compact {
        let index = |v: &Value| match v {
            Value::Bool(b) => Some(u32::from(*b)),
            Value::Enum(_, i) if *i < 128 => Some(u32::from(*i)),
            _ => None,
        };
        // Distinct values have distinct bits, so their sum is their union.
        let bits: Option<u128> = set.iter().map(|v| index(v).map(|i| 1u128 << i)).sum();
        match bits {
            Some(mask) => Compact::Mask(mask),
            None => Compact::Values(set.clone()),
        }
    }
}

#[derive(Clone, Debug)]
pub(super) struct RuleShape {
    /// The rule's positive top-level patterns, in order.
    pub patterns: Vec<PatternShape>,
    /// For each `not` of the rule, the templates of the patterns directly inside it.
    pub negated: Vec<BTreeSet<TemplateId>>,
    /// Every condition is a positive pattern or a `not`, every constraint of a positive pattern
    /// is recorded, and no template appears twice: the rule fires on the facts that satisfy
    /// `patterns` whenever, for each `not`, one of its templates has no fact.
    pub exact: bool,
}

/// The values of an enum or bool slot, in order; `None` for the types with an open set.
pub(super) fn domain(program: &Program, ty: Type) -> Option<Vec<Value>> {
    match ty {
        Type::Bool => Some(vec![Value::Bool(false), Value::Bool(true)]),
        Type::Enum(e) => {
            let n = program.enum_def(e).variants.len();
            Some((0..n).map(|v| Value::Enum(e, v as u16)).collect())
        }
        _ => None,
    }
}

pub(super) fn rule_shape(program: &Program, rule: &Rule) -> RuleShape {
    let mut shape = RuleShape { patterns: Vec::new(), negated: Vec::new(), exact: true };
    let mut templates = BTreeSet::new();
    for condition in &rule.conditions {
        match condition {
            Condition::Pattern(p) => {
                let template = program.template(p.template);
                let mut slots = SlotSets::new();
                for constraint in &p.constraints {
                    let Constraint::Compare { slot, op, rhs, .. } = constraint else { continue };
                    let ty = template.slots[slot.index()].ty;
                    let allowed = match rhs {
                        Expr::Const(v) if v.ty() == ty => allowed_values(program, ty, *op, v),
                        _ => None,
                    };
                    match allowed {
                        Some(allowed) => {
                            let set = slots.entry(*slot).or_insert_with(|| allowed.clone());
                            set.retain(|v| allowed.contains(v));
                        }
                        None => shape.exact = false,
                    }
                }
                if !templates.insert(p.template) {
                    shape.exact = false;
                }
                let compact = slots.iter().map(|(s, set)| (*s, Compact::of(set))).collect();
                shape.patterns.push(PatternShape { template: p.template, slots, compact, span: p.span });
            }
            Condition::Not(inner, _) => shape.negated.push(
                inner
                    .iter()
                    .filter_map(|c| match c {
                        Condition::Pattern(p) => Some(p.template),
                        _ => None,
                    })
                    .collect(),
            ),
            Condition::Exists(..) | Condition::Test(..) => shape.exact = false,
        }
    }
    shape
}

/// The values `slot op c` allows, when the shape can record it.
fn allowed_values(program: &Program, ty: Type, op: CmpOp, c: &Value) -> Option<BTreeSet<Value>> {
    match (op, domain(program, ty)) {
        (CmpOp::Eq, _) => Some(BTreeSet::from([c.clone()])),
        (CmpOp::Ne, Some(all)) => Some(all.into_iter().filter(|v| v != c).collect()),
        _ => None,
    }
}

/// The patterns of a shape merged per template, in order of first appearance: the "one fact per
/// template" reading of Table 1 (one fact per sensor), where patterns of the same template must
/// match the same fact.
pub(super) fn per_template(patterns: &[PatternShape]) -> Vec<(TemplateId, SlotSets)> {
    let mut merged: Vec<(TemplateId, SlotSets)> = Vec::new();
    for p in patterns {
        let at = match merged.iter().position(|(t, _)| *t == p.template) {
            Some(at) => at,
            None => {
                merged.push((p.template, SlotSets::new()));
                merged.len() - 1
            }
        };
        intersect_into(&mut merged[at].1, &p.slots);
    }
    merged
}

/// `into &= other`, slot by slot.
pub(super) fn intersect_into(into: &mut SlotSets, other: &SlotSets) {
    for (slot, allowed) in other {
        match into.get_mut(slot) {
            Some(set) => set.retain(|v| allowed.contains(v)),
            None => {
                into.insert(*slot, allowed.clone());
            }
        }
    }
}

/// `vision { hand: overlap, object: moving } finger { state: reaction }`.
pub(super) fn render_facts<'a>(
    program: &Program,
    facts: impl IntoIterator<Item = (TemplateId, &'a BTreeMap<SlotId, Value>)>,
) -> String {
    let rendered: Vec<String> = facts
        .into_iter()
        .map(|(t, slots)| {
            let template = program.template(t);
            if slots.is_empty() {
                return format!("{} {{ }}", template.name);
            }
            let slots: Vec<String> = slots
                .iter()
                .map(|(s, v)| format!("{}: {}", template.slots[s.index()].name, v.display(program)))
                .collect();
            format!("{} {{ {} }}", template.name, slots.join(", "))
        })
        .collect();
    rendered.join(" ")
}
