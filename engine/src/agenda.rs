//! Conflict-resolution order: the key every activation is sorted by on the agenda.
//!
//! An activation remembers its rule, its salience, the `stamp` of the working-memory change
//! that created it (one stamp per insert, retract or modify, increasing) and the time tags of
//! its token's facts. Its [`AgendaKey`] orders, in this priority:
//!
//! 1. salience, highest first;
//! 2. the strategy's order (below);
//! 3. rule id, lowest (declared first) first;
//! 4. the token's time tags in pattern order, lexicographically: a total order, so the agenda is
//!    deterministic even between activations the strategy cannot tell apart.
//!
//! "Recency" below means the token's time tags sorted newest first and compared
//! lexicographically, a token that runs out of tags first losing to the longer one (OPS5 LEX).
//! "Pattern-order recency" compares the tags in pattern order instead, newest first, the longer
//! token again winning a tie on the shorter one's length.
//!
//! - `Depth` (default, as CLIPS): newest stamp first; among activations of one change, by
//!   pattern-order recency. With it, Miss Manners seats every guest exactly as CLIPS 6.30 does.
//! - `Breadth`: oldest stamp first; among activations of one change, the reverse of `Depth`.
//! - `Lex`: recency, then newest stamp first (CLIPS's `lex` order).
//! - `Mea`: the time tag of the first pattern's fact first (newest first), then as `Lex`.

use std::cmp::Reverse;

use prodc_ir::RuleId;
use smallvec::SmallVec;

/// Inline up to 8 tags: an activation's key costs no allocation for rules of up to 6 patterns.
type Tags = SmallVec<[u64; 8]>;

/// Conflict-resolution strategy (CLIPS names).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Strategy {
    #[default]
    Depth,
    Breadth,
    Lex,
    Mea,
}

#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct AgendaKey {
    salience: Reverse<i32>,
    order: Tags,
    rule: RuleId,
    tags: Tags,
}

/// Encodes "newest first, longer wins" as an ascending sequence.
fn recency(sorted_desc: &[u64], out: &mut Tags) {
    out.extend(sorted_desc.iter().map(|t| u64::MAX - 1 - t));
    out.push(u64::MAX);
}

pub(crate) fn agenda_key(
    strategy: Strategy,
    salience: i32,
    rule: RuleId,
    stamp: u64,
    tags: &[u64],
) -> AgendaKey {
    let mut desc = Tags::from_slice(tags);
    desc.sort_unstable_by(|a, b| b.cmp(a));
    let mut order = Tags::new();
    match strategy {
        Strategy::Depth => {
            order.push(u64::MAX - stamp);
            recency(tags, &mut order);
        }
        Strategy::Breadth => {
            order.push(stamp);
            order.extend(tags.iter().map(|t| t + 1));
            order.push(0);
        }
        Strategy::Lex => {
            recency(&desc, &mut order);
            order.push(u64::MAX - stamp);
        }
        Strategy::Mea => {
            order.push(tags.first().map_or(u64::MAX, |t| u64::MAX - 1 - t));
            recency(&desc, &mut order);
            order.push(u64::MAX - stamp);
        }
    }
    AgendaKey { salience: Reverse(salience), order, rule, tags: Tags::from_slice(tags) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(s: Strategy, stamp: u64, tags: &[u64]) -> AgendaKey {
        agenda_key(s, 0, RuleId(0), stamp, tags)
    }

    #[test]
    fn depth_prefers_newer_changes_then_pattern_order_recency() {
        assert!(key(Strategy::Depth, 5, &[1]) < key(Strategy::Depth, 4, &[9]));
        assert!(key(Strategy::Depth, 5, &[7, 3]) < key(Strategy::Depth, 5, &[7]));
        // Pattern order, not sorted: the first pattern's newer fact decides.
        assert!(key(Strategy::Depth, 5, &[7, 1]) < key(Strategy::Depth, 5, &[2, 7]));
        assert!(key(Strategy::Breadth, 5, &[2, 7]) < key(Strategy::Breadth, 5, &[7, 1]));
    }

    #[test]
    fn breadth_is_oldest_first_and_lex_ignores_stamps_first() {
        assert!(key(Strategy::Breadth, 4, &[9]) < key(Strategy::Breadth, 5, &[1]));
        assert!(key(Strategy::Lex, 1, &[9]) < key(Strategy::Lex, 5, &[8, 7]));
        assert!(key(Strategy::Mea, 1, &[9, 1]) < key(Strategy::Mea, 1, &[8, 10]));
        let high = agenda_key(Strategy::Depth, 10, RuleId(3), 0, &[]);
        assert!(high < key(Strategy::Depth, 99, &[99]));
    }
}
