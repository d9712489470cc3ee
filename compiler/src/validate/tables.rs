//! P0602: the combinations of enum and bool slot values that no rule of a decision table covers.
//!
//! The dimensions of a table are the enum and bool slots that some rule of it constrains with a
//! constant `==` or `!=` in a positive pattern. A combination gives every dimension a value and
//! stands for one fact per template (the Table 1 reading: one fact per sensor). A rule covers the
//! combinations its recorded constraints allow (see [`super::shape`]); whatever else it tests
//! (numbers, joins, `not`, ...) is ignored, so a rule may cover less than that, never more. A
//! combination is reported only when no rule covers it even so: the gaps listed are certain.
//!
//! Uncovered combinations are kept as a list of disjoint boxes (one set of values per
//! dimension, as a bit mask): the full box minus each rule's box. It stays small for tables
//! written by hand; past [`MAX_BOXES`] the table is not analysed. Slots of enums with more than
//! 128 variants are not made dimensions (their constraints are ignored, which only hides gaps).

use std::collections::{BTreeMap, BTreeSet};

use prodc_ir::{DecisionTable, Program, SlotId, TemplateId, Value};

use super::shape::{domain, per_template, render_facts, rule_shape};
use crate::diag::Diagnostic;

/// How many uncovered combinations a diagnostic lists.
const LISTED: usize = 16;
/// The most boxes the subtraction may hold before giving up on a table.
const MAX_BOXES: usize = 20_000;
/// The most values a dimension may have: one bit each in a [`Cube`] entry.
const MAX_VALUES: usize = 128;

pub(super) fn check(program: &Program, out: &mut Vec<Diagnostic>) {
    for table in &program.tables {
        if let Some(d) = gaps(program, table) {
            out.push(d);
        }
    }
}

/// A set of combinations: for each dimension, the values (bit `i` for the `i`-th value of its
/// domain) it allows.
type Cube = Vec<u128>;

struct Dimension {
    template: TemplateId,
    slot: SlotId,
    values: Vec<Value>,
}

fn gaps(program: &Program, table: &DecisionTable) -> Option<Diagnostic> {
    let rules: BTreeSet<_> = table.rules.iter().copied().collect();
    let shapes: Vec<_> =
        rules.iter().map(|&r| per_template(&rule_shape(program, program.rule(r)).patterns)).collect();

    let mut keys: BTreeSet<(TemplateId, SlotId)> = BTreeSet::new();
    for merged in &shapes {
        for (t, slots) in merged {
            keys.extend(slots.keys().map(|s| (*t, *s)));
        }
    }
    let dims: Vec<Dimension> = keys
        .into_iter()
        .filter_map(|(template, slot)| {
            let values = domain(program, program.template(template).slots[slot.index()].ty)?;
            (values.len() <= MAX_VALUES).then_some(Dimension { template, slot, values })
        })
        .collect();
    if dims.is_empty() {
        return None;
    }
    let full: Cube = dims.iter().map(|d| mask_below(d.values.len())).collect();
    let total = size(&full);

    let mut uncovered = vec![full.clone()];
    for merged in &shapes {
        let cover: Cube = dims
            .iter()
            .zip(&full)
            .map(|(d, &all)| {
                let slots = merged.iter().find(|(t, _)| *t == d.template).and_then(|(_, s)| s.get(&d.slot));
                match slots {
                    Some(allowed) => d
                        .values
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| allowed.contains(v))
                        .fold(0, |mask, (i, _)| mask | 1 << i),
                    None => all,
                }
            })
            .collect();
        let mut next = Vec::with_capacity(uncovered.len());
        for c in uncovered {
            if c.iter().zip(&cover).any(|(x, y)| x & y == 0) {
                next.push(c);
            } else {
                subtract(&c, &cover, &mut next);
            }
        }
        uncovered = next;
        if uncovered.len() > MAX_BOXES {
            return None;
        }
    }
    let missing: u128 = uncovered.iter().map(size).fold(0, u128::saturating_add);
    if missing == 0 {
        return None;
    }

    let mut first: Vec<Vec<u32>> = uncovered.iter().flat_map(|c| first_combinations(c, LISTED)).collect();
    first.sort();
    first.truncate(LISTED);
    let mut d = Diagnostic::warning(
        "P0602",
        format!(
            "decision table {} leaves {missing} of {total} combinations of its enum and bool conditions uncovered",
            table.name
        ),
    )
    .primary(table.span, format!("no rule of {} fires on these combinations", table.name));
    for combination in &first {
        d = d.note(format!("uncovered: {}", render_combination(program, &dims, combination)));
    }
    if missing > first.len() as u128 {
        d = d.note(format!("and {} more", missing - first.len() as u128));
    }
    let slots: Vec<String> = dims
        .iter()
        .map(|d| {
            let t = program.template(d.template);
            format!("{}.{}", t.name, t.slots[d.slot.index()].name)
        })
        .collect();
    Some(d.note(format!("the table's conditions range over {}", slots.join(", "))).help(
        "add a rule for each uncovered combination, or a catch-all rule of lower salience for the rest",
    ))
}

fn mask_below(n: usize) -> u128 {
    if n >= 128 { u128::MAX } else { (1u128 << n) - 1 }
}

fn size(cube: &Cube) -> u128 {
    cube.iter().map(|m| u128::from(m.count_ones())).fold(1, u128::saturating_mul)
}

/// Pushes `a` minus `b` (which meet), as disjoint boxes: for each dimension `i` in turn, the
/// part of `a` that agrees with `b` on the dimensions before `i` and leaves `b` on `i`.
fn subtract(a: &Cube, b: &Cube, out: &mut Vec<Cube>) {
    let mut piece = a.clone();
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let outside = x & !y;
        if outside != 0 {
            piece[i] = outside;
            out.push(piece.clone());
        }
        // The following pieces agree with `b` here.
        piece[i] = x & y;
    }
}

/// The first `n` combinations of a box, in lexicographic order of value indices.
fn first_combinations(cube: &Cube, n: usize) -> Vec<Vec<u32>> {
    let values: Vec<Vec<u32>> =
        cube.iter().map(|&m| (0..128).filter(|i| m >> i & 1 == 1).collect()).collect();
    if values.iter().any(|v| v.is_empty()) {
        return Vec::new();
    }
    let mut at = vec![0usize; values.len()];
    let mut found = Vec::new();
    'outer: while found.len() < n {
        found.push(at.iter().zip(&values).map(|(&i, v)| v[i]).collect());
        // An odometer, last dimension fastest.
        for d in (0..at.len()).rev() {
            at[d] += 1;
            if at[d] < values[d].len() {
                continue 'outer;
            }
            at[d] = 0;
        }
        break;
    }
    found
}

fn render_combination(program: &Program, dims: &[Dimension], combination: &[u32]) -> String {
    let mut facts: Vec<(TemplateId, BTreeMap<SlotId, Value>)> = Vec::new();
    for (d, &i) in dims.iter().zip(combination) {
        if facts.last().is_none_or(|(t, _)| *t != d.template) {
            facts.push((d.template, BTreeMap::new()));
        }
        if let Some((_, slots)) = facts.last_mut() {
            slots.insert(d.slot, d.values[i as usize].clone());
        }
    }
    render_facts(program, facts.iter().map(|(t, s)| (*t, s)))
}
