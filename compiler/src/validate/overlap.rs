//! P0601: two rules of the same salience, in the same production system, that can fire on the
//! same facts; P0603: a pattern whose own constraints contradict, so its rule never fires.
//!
//! The criterion is sound: P0601 is reported only when the overlap is *certain*. Both rules must
//! have exact shapes (see [`super::shape`]: positive patterns and `not`s only, each template at
//! most once per rule, constraints that are bindings or constant `==`/`!=` the shape records);
//! for every template the two rules match positively, the per-slot intersection of their allowed
//! values must be non-empty; and every `not` must name a template that neither rule matches
//! positively. Then one fact per positively matched template, each constrained slot set to the
//! first value of its intersection and every other slot to anything, and no other fact,
//! activates both rules: that is the witness. Rules with joins, order comparisons, tests or
//! `exists` may still overlap; they are not reported (no false alarms).

use std::collections::{BTreeMap, BTreeSet};

use prodc_ir::{Program, RuleId, SlotId, TaskId, TemplateId, Value};

use super::shape::{RuleShape, SlotSets, intersect_into, per_template, render_facts, rule_shape};
use crate::diag::Diagnostic;

pub(super) fn check(program: &Program, out: &mut Vec<Diagnostic>) {
    let shapes: Vec<RuleShape> = program.rules.iter().map(|r| rule_shape(program, r)).collect();
    contradictions(program, &shapes, out);
    // The production system a rule belongs to (its task, or the top level), and its salience.
    let mut groups: BTreeMap<(Option<TaskId>, i32), Vec<RuleId>> = BTreeMap::new();
    for (i, rule) in program.rules.iter().enumerate() {
        groups.entry((rule.task, rule.salience)).or_default().push(RuleId(i as u32));
    }
    for rules in groups.values() {
        // Only exact shapes can overlap certainly; filtering first keeps large groups cheap.
        let rules: Vec<RuleId> = rules.iter().copied().filter(|r| shapes[r.index()].exact).collect();
        for (i, &a) in rules.iter().enumerate() {
            for &b in &rules[i + 1..] {
                let (sa, sb) = (&shapes[a.index()], &shapes[b.index()]);
                if !compatible(sa, sb) {
                    continue;
                }
                if let Some(witness) = certain_overlap(sa, sb) {
                    out.push(overlap_diagnostic(program, a, b, &witness));
                }
            }
        }
    }
}

/// Facts that activate both rules: one value per constrained slot, per template; and the
/// templates of which the working memory must hold no fact (for the rules' `not`s).
pub(super) struct Witness {
    facts: Vec<(TemplateId, BTreeMap<SlotId, Value>)>,
    absent: BTreeSet<TemplateId>,
}

/// Whether the patterns of `a` and `b` on a common template leave a common value on every slot
/// (the test [`certain_overlap`] makes, without building anything: most pairs fail it).
fn compatible(a: &RuleShape, b: &RuleShape) -> bool {
    a.patterns.iter().all(|pa| {
        b.patterns.iter().filter(|pb| pb.template == pa.template).all(|pb| {
            // Both lists are in slot order: walk them together.
            let (mut x, mut y) = (pa.compact.iter().peekable(), pb.compact.iter().peekable());
            while let (Some((sx, vx)), Some((sy, vy))) = (x.peek(), y.peek()) {
                match sx.cmp(sy) {
                    std::cmp::Ordering::Less => drop(x.next()),
                    std::cmp::Ordering::Greater => drop(y.next()),
                    std::cmp::Ordering::Equal => {
                        if !vx.meets(vy) {
                            return false;
                        }
                        x.next();
                        y.next();
                    }
                }
            }
            true
        })
    })
}

/// The witness facts when `a` and `b` certainly fire on the same facts.
pub(super) fn certain_overlap(a: &RuleShape, b: &RuleShape) -> Option<Witness> {
    if !a.exact || !b.exact {
        return None;
    }
    let mut merged: Vec<(TemplateId, SlotSets)> = per_template(&a.patterns);
    for (t, slots) in per_template(&b.patterns) {
        match merged.iter_mut().find(|(m, _)| *m == t) {
            Some((_, into)) => intersect_into(into, &slots),
            None => merged.push((t, slots)),
        }
    }
    // Each `not` holds when one of its templates is absent: pick the first one not matched.
    let mut absent = BTreeSet::new();
    for negated in a.negated.iter().chain(&b.negated) {
        absent.insert(*negated.iter().find(|t| !merged.iter().any(|(m, _)| m == *t))?);
    }
    let facts = merged
        .into_iter()
        .map(|(t, slots)| {
            let values: Option<BTreeMap<SlotId, Value>> =
                slots.into_iter().map(|(s, set)| set.into_iter().next().map(|v| (s, v))).collect();
            values.map(|v| (t, v))
        })
        .collect::<Option<_>>()?;
    Some(Witness { facts, absent })
}

fn overlap_diagnostic(program: &Program, a: RuleId, b: RuleId, witness: &Witness) -> Diagnostic {
    let (ra, rb) = (program.rule(a), program.rule(b));
    let place = match (ra.table, rb.table) {
        (Some(ta), Some(tb)) if ta == tb => {
            format!("in decision table {}, ", program.tables[ta.index()].name)
        }
        _ => String::new(),
    };
    let system = match ra.task {
        Some(t) => format!("in the production system of {}", program.task(t).name),
        None => "at the top level".to_string(),
    };
    let mut facts = render_facts(program, witness.facts.iter().map(|(t, slots)| (*t, slots)));
    if !witness.absent.is_empty() {
        let absent: Vec<&str> = witness.absent.iter().map(|&t| program.template(t).name.as_str()).collect();
        facts.push_str(&format!(", and no {} fact", super::join_alternatives(&absent)));
    }
    Diagnostic::warning(
        "P0601",
        format!(
            "{place}rules {} and {} can fire on the same facts at the same salience ({})",
            ra.name, rb.name, ra.salience
        ),
    )
    .primary(rb.span, format!("rule {} ...", rb.name))
    .secondary(ra.span, format!("... overlaps rule {} {system}", ra.name))
    .note(format!("witness: {facts}"))
    .note("which of the two fires first on these facts is up to the conflict resolution strategy")
    .help(format!(
        "tell {} and {} apart with a condition only one of them meets, or give one of them a higher salience",
        ra.name, rb.name
    ))
}

/// P0603: a positive pattern that no fact can match, because its constant constraints on one
/// slot leave no value (`hand: overlap, hand != overlap`, or `== a` and `== b`).
fn contradictions(program: &Program, shapes: &[RuleShape], out: &mut Vec<Diagnostic>) {
    for (rule, shape) in program.rules.iter().zip(shapes) {
        for p in &shape.patterns {
            let template = program.template(p.template);
            let empty: BTreeSet<&str> = p
                .slots
                .iter()
                .filter(|(_, set)| set.is_empty())
                .map(|(s, _)| template.slots[s.index()].name.as_str())
                .collect();
            let Some(first) = empty.first() else { continue };
            out.push(
                Diagnostic::warning(
                    "P0603",
                    format!(
                        "rule {} never fires: no {} fact can satisfy its constraints on {}",
                        rule.name, template.name, first
                    ),
                )
                .primary(p.span, format!("the constraints on {first} leave no value"))
                .help("drop one of the conflicting constraints"),
            );
        }
    }
}
