//! Conflict-resolution order: the key every activation is sorted by on the agenda.
//!
//! An activation remembers its rule, its salience, the `stamp` of the working-memory change
//! that created it (one stamp per insert, retract or modify, increasing) and the time tags of
//! its token's facts. Its [`AgendaKey`] orders, in this priority:
//!
//! 1. salience, highest first;
//! 2. the strategy's order (below);
//! 3. rule id, lowest (declared first) first;
//! 4. the token's time tags in pattern order, lexicographically, each with the fact's split
//!    ordinal (`FactStore::tie_tag`: the splits of one fact in the order CLIPS makes them): a
//!    total order, so the agenda is deterministic even between activations the strategy cannot
//!    tell apart.
//!
//! "Recency" below means the token's time tags sorted newest first and compared
//! lexicographically, a token that runs out of tags first losing to the longer one (OPS5 LEX).
//! "Creation order" is the order in which CLIPS 6.30 would make one change's activations: the
//! network's `creation_key`, passed in as `tie` (docs/engine.md, "Creation order"). CLIPS gives
//! each activation an increasing time tag and takes the newest first (depth) or the oldest
//! (breadth); the engine propagates in another order, so it computes CLIPS's instead.
//!
//! - `Depth` (default, as CLIPS): newest stamp first; among activations of one change, the
//!   reverse of creation order. With it, Miss Manners seats every guest exactly as CLIPS 6.30.
//! - `Breadth`: oldest stamp first; among activations of one change, creation order.
//! - `Lex`: recency, then newest stamp first (CLIPS's `lex` order).
//! - `Mea`: the time tag of the first pattern's fact first (newest first), then as `Lex`.
//! - `Simplicity` / `Complexity`: the rule's specificity (`Rule::specificity`), lowest /
//!   highest first, then as `Breadth`: CLIPS 6.30 puts a new activation below those of equal
//!   specificity (checked with the real `clips`; the manual's "above" is not what it does).

use std::collections::BTreeMap;

use prodc_ir::RuleId;
use smallvec::SmallVec;

/// The tags sorted for recency, inline (no allocation for rules of up to 8 patterns).
type Tags = SmallVec<[u64; 8]>;

/// Conflict-resolution strategy (CLIPS names).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Strategy {
    #[default]
    Depth,
    Breadth,
    Lex,
    Mea,
    Simplicity,
    Complexity,
}

impl Strategy {
    pub const ALL: [Strategy; 6] = [
        Strategy::Depth,
        Strategy::Breadth,
        Strategy::Lex,
        Strategy::Mea,
        Strategy::Simplicity,
        Strategy::Complexity,
    ];

    /// The strategy's name, as CLIPS's `get-strategy` gives it.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Depth => "depth",
            Strategy::Breadth => "breadth",
            Strategy::Lex => "lex",
            Strategy::Mea => "mea",
            Strategy::Simplicity => "simplicity",
            Strategy::Complexity => "complexity",
        }
    }

    pub fn from_name(name: &str) -> Option<Strategy> {
        Strategy::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The four components above packed into one sequence of words, compared lexicographically:
/// salience (reversed), the strategy's order, the rule id, the tags. The packing keeps the
/// field-by-field order because the strategy part is prefix-free (every variant ends with a
/// terminator that cannot occur earlier in it, or has a fixed length after one), so one
/// component never runs into the next. Every key has more than [`GROUP`] words (salience, at
/// least two of the strategy's, the rule id). The engine builds keys into one reused buffer
/// (`agenda_key_into`); the agenda copies the words it keeps into its own buffers.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct AgendaKey(pub(crate) Vec<u64>);

/// Encodes "newest first, longer wins" as an ascending sequence.
fn recency(sorted_desc: &[u64], out: &mut Vec<u64>) {
    out.extend(sorted_desc.iter().map(|t| u64::MAX - 1 - t));
    out.push(u64::MAX);
}

#[allow(clippy::too_many_arguments)]
#[cfg(test)]
pub(crate) fn agenda_key(
    strategy: Strategy,
    salience: i32,
    specificity: u32,
    rule: RuleId,
    stamp: u64,
    tags: &[u64],
    tie_tags: &[u64],
    tie: &[u64],
) -> AgendaKey {
    let mut order = Vec::new();
    agenda_key_into(strategy, salience, specificity, rule, stamp, tags, tie_tags, tie, &mut order);
    AgendaKey(order)
}

/// The key's words, into `order` (cleared first): no allocation once the buffer has grown.
/// `specificity` is the rule's (`Rule::specificity`); only simplicity and complexity read it.
/// `tags` are the time tags of its conditions in order (`TiePlan::condition_tags`); only lex
/// and mea read them.
#[allow(clippy::too_many_arguments)]
pub(crate) fn agenda_key_into(
    strategy: Strategy,
    salience: i32,
    specificity: u32,
    rule: RuleId,
    stamp: u64,
    tags: &[u64],
    tie_tags: &[u64],
    tie: &[u64],
    order: &mut Vec<u64>,
) {
    // Lex and MEA compare the tags sorted; depth and breadth do not need the copy.
    let sorted_desc = || {
        let mut desc = Tags::from_slice(tags);
        desc.sort_unstable_by(|a, b| b.cmp(a));
        desc
    };
    order.clear();
    order.push(salience_word(salience));
    let breadth = |order: &mut Vec<u64>| {
        order.push(stamp);
        order.extend(tie);
        order.push(u64::MAX);
    };
    match strategy {
        Strategy::Depth => {
            order.push(u64::MAX - stamp);
            // Reversed creation order. The terminator keeps keys apart from the rule id; a tie
            // word can be u64::MAX too, which makes no order less total or deterministic.
            order.extend(tie.iter().map(|w| u64::MAX - w));
            order.push(u64::MAX);
        }
        Strategy::Breadth => breadth(order),
        Strategy::Simplicity => {
            order.push(u64::from(specificity));
            breadth(order);
        }
        Strategy::Complexity => {
            order.push(u64::MAX - u64::from(specificity));
            breadth(order);
        }
        // Lex and MEA: equal tags go by the rules' complexity, the more complex first, then
        // the activation made first (CLIPS's `ComparePartialMatches` and `PlaceLEXActivation`).
        Strategy::Lex => {
            recency(&sorted_desc(), order);
            order.push(u64::MAX - u64::from(specificity));
            breadth(order);
        }
        Strategy::Mea => {
            order.push(tags.first().map_or(u64::MAX, |t| u64::MAX - 1 - t));
            recency(&sorted_desc(), order);
            order.push(u64::MAX - u64::from(specificity));
            breadth(order);
        }
    }
    order.push(rule.0 as u64);
    order.extend_from_slice(tie_tags);
    debug_assert!(order.len() > GROUP);
}

/// The first [`GROUP`] words of the key `agenda_key_into` makes, which do not depend on the
/// creation key or the tie tags: what an activation is filed under before its whole key is
/// known (`Agenda::insert_lazy`). `scratch` is a buffer to build the key in.
pub(crate) fn agenda_group(
    strategy: Strategy,
    salience: i32,
    specificity: u32,
    stamp: u64,
    tags: &[u64],
    scratch: &mut Vec<u64>,
) -> [u64; GROUP] {
    let second = match strategy {
        Strategy::Depth => u64::MAX - stamp,
        Strategy::Breadth => stamp,
        Strategy::Simplicity => u64::from(specificity),
        Strategy::Complexity => u64::MAX - u64::from(specificity),
        // The recency words: not worth writing twice (test `agenda_group_is_the_keys_lead`).
        Strategy::Lex | Strategy::Mea => {
            agenda_key_into(strategy, salience, specificity, RuleId(0), stamp, tags, &[], &[], scratch);
            return [scratch[0], scratch[1]];
        }
    };
    [salience_word(salience), second]
}

/// Highest salience first: i32::MAX - salience is non-negative and reverses the order.
fn salience_word(salience: i32) -> u64 {
    (i32::MAX as i64 - salience as i64) as u64
}

/// How many leading key words make an agenda group: salience and the strategy's first word
/// (with depth and breadth, the change's stamp; with simplicity and complexity, the
/// specificity, so a group gets activations of many changes and is sorted again when one
/// arrives after it was taken from).
const GROUP: usize = 2;

/// The agenda: activations grouped by their keys' first [`GROUP`] words, in a B-tree of groups;
/// within a group, entries in arrival order until the group is first taken from, then sorted.
/// With depth and breadth a group is one working-memory change's activations at one salience:
/// all arrive while that change propagates, before anything is taken, so adding an
/// activation is an append (no comparison, no allocation once the buffers have grown) and each
/// group is sorted at most once, only if it reaches the top alive. Many groups die unsorted
/// (Manners' `count` modify makes a change's worth of activations that the next modify removes).
///
/// Lazy keys: an entry may arrive with its group's words only (`insert_lazy`); the rest of its
/// key is asked of the caller (`key_of`: the whole key into the buffer) when its group is first
/// sorted. An entry that dies before, or is alone in its group when taken, never has it
/// made (a modify loop's one activation per change; half of Manners' activations).
///
/// Lazy deletion: removing an activation only counts it out (its id leaves the caller's live
/// set); dead entries are skipped when they reach the top, dropped before a group is sorted, and
/// dropped wholesale when they outnumber the live ones. The order is the keys' total order, so it
/// is the same as a sorted map's.
pub(crate) struct Agenda<T> {
    groups: BTreeMap<[u64; GROUP], Group<T>>,
    /// The group activations were last added to, outside the map (never also in it): one
    /// change's activations and the firing that takes one cost no B-tree operation.
    hot: Option<([u64; GROUP], Group<T>)>,
    live: usize,
    entries: usize,
    /// Emptied groups, kept for their buffers: a change's activations then cost no
    /// reallocation as its group grows.
    spare: Vec<Group<T>>,
    /// The buffers a group's words are laid out in when it is sorted (`Group::sort`) and a lazy
    /// entry's key is made in.
    scratch: Scratch,
}

/// One group's entries and the rest of their keys (the words after the group's), all entries'
/// words in one buffer.
struct Group<T> {
    entries: Vec<Entry<T>>,
    /// The words of the entries whose keys are known, in the entries' order.
    words: Vec<u64>,
    /// Entries are sorted best last (popped from the end); false once one arrives unsorted.
    sorted: bool,
}

impl<T> Default for Group<T> {
    fn default() -> Self {
        Group { entries: Vec::new(), words: Vec::new(), sorted: true }
    }
}

/// An entry: its key words are `words[start..start + len]` of its group, none (`len` 0) while
/// its key is not known yet (a known key has words past the group's: the rule id at least);
/// the id breaks ties between a dead entry and a live one with an equal key (an activation
/// removed and made again by the same change).
#[derive(Clone, Copy, Debug)]
struct Entry<T> {
    start: u32,
    len: u32,
    id: T,
}

impl<T: Ord + Copy> Group<T> {
    fn key(&self, e: &Entry<T>) -> &[u64] {
        &self.words[e.start as usize..(e.start + e.len) as usize]
    }

    fn push(&mut self, rest: &[u64], id: T) {
        let start = self.words.len() as u32;
        self.words.extend_from_slice(rest);
        self.entries.push(Entry { start, len: rest.len() as u32, id });
        self.sorted = self.entries.len() == 1;
    }

    /// Keeps the live entries and their words, in place (entries are in the order of their
    /// words, so each moves only towards the front); returns how many were dropped.
    fn retain(&mut self, is_live: &impl Fn(T) -> bool) -> usize {
        let before = self.entries.len();
        let (mut kept, mut end) = (0, 0);
        for i in 0..self.entries.len() {
            let e = self.entries[i];
            if is_live(e.id) {
                let from = e.start as usize;
                self.words.copy_within(from..from + e.len as usize, end);
                self.entries[kept] = Entry { start: end as u32, ..e };
                kept += 1;
                end += e.len as usize;
            }
        }
        self.entries.truncate(kept);
        self.words.truncate(end);
        before - kept
    }

    /// Makes the keys of the entries that have none (`key_of`, into `buf`: the whole key), at
    /// the end of the words, out of the entries' order: the caller sorts the group next, which
    /// lays them out again. Returns whether it made any.
    fn fill_keys(&mut self, key_of: &mut impl FnMut(T, &mut Vec<u64>), buf: &mut Vec<u64>) -> bool {
        let mut made = false;
        for e in self.entries.iter_mut().filter(|e| e.len == 0) {
            key_of(e.id, buf);
            let start = self.words.len() as u32;
            self.words.extend_from_slice(rest_of(buf));
            (e.start, e.len) = (start, self.words.len() as u32 - start);
            made = true;
        }
        made
    }

    /// Sorts the entries best last: by key (ascending is better), then id; their words are
    /// laid out again in that order, in `scratch`, which gets the old buffer in exchange: a
    /// group's words are as large as its change's activations (Manners: thousands), and a
    /// fresh buffer per sort cost an allocation and, for the next group, its growth again.
    fn sort(&mut self, scratch: &mut Vec<u64>) {
        let mut entries = std::mem::take(&mut self.entries);
        entries.sort_unstable_by(|a, b| (self.key(b), b.id).cmp(&(self.key(a), a.id)));
        scratch.clear();
        for e in &mut entries {
            let start = scratch.len() as u32;
            scratch.extend_from_slice(self.key(e));
            e.start = start;
        }
        std::mem::swap(&mut self.words, scratch);
        self.entries = entries;
        self.sorted = true;
    }
}

/// The words of a whole key past its group's (one word if the caller gave no key: a token that
/// is no activation, which is never live).
fn rest_of(key: &[u64]) -> &[u64] {
    key.get(GROUP..).filter(|r| !r.is_empty()).unwrap_or(&[u64::MAX])
}

/// The buffers `pop_from` works in.
#[derive(Default)]
struct Scratch {
    words: Vec<u64>,
    key: Vec<u64>,
}

/// The best live entry of `group`, taken off (dead ones on the way dropped), with the agenda's
/// counts of entries and live ones.
fn pop_from<T: Ord + Copy>(
    group: &mut Group<T>,
    entries: &mut usize,
    live: &mut usize,
    scratch: &mut Scratch,
    is_live: &impl Fn(T) -> bool,
    key_of: &mut impl FnMut(T, &mut Vec<u64>),
) -> Option<T> {
    if !group.sorted {
        *entries -= group.retain(is_live);
        group.fill_keys(key_of, &mut scratch.key);
        group.sort(&mut scratch.words);
    }
    while let Some(e) = group.entries.pop() {
        *entries -= 1;
        if is_live(e.id) {
            *live = live.saturating_sub(1);
            return Some(e.id);
        }
    }
    None
}

/// Keeps an emptied group's buffers for a later group (a few: they are as large as the largest
/// groups were).
fn keep_spare<T>(spare: &mut Vec<Group<T>>, mut group: Group<T>) {
    if spare.len() < 8 {
        group.entries.clear();
        group.words.clear();
        group.sorted = true;
        spare.push(group);
    }
}

impl<T: Ord + Copy> Default for Agenda<T> {
    fn default() -> Self {
        Agenda {
            groups: BTreeMap::new(),
            hot: None,
            live: 0,
            entries: 0,
            spare: Vec::new(),
            scratch: Scratch::default(),
        }
    }
}

impl<T: Ord + Copy> Agenda<T> {
    /// How many live entries there are.
    pub fn len(&self) -> usize {
        self.live
    }

    pub fn insert(&mut self, key: &AgendaKey, id: T, is_live: impl Fn(T) -> bool) {
        self.insert_words(&key.0, id, is_live);
    }

    /// `insert` of a key's words (from `agenda_key_into`). `is_live` tells live ids from dead
    /// ones, as for `pop`: a hot group that is replaced with only dead entries left is dropped
    /// at once instead of going into the map (a modify loop's change removes the previous
    /// change's one activation and makes one: without this, each left a dead group behind).
    pub fn insert_words(&mut self, key: &[u64], id: T, is_live: impl Fn(T) -> bool) {
        let mut group = [0; GROUP];
        group.copy_from_slice(&key[..GROUP]);
        self.insert_entry(group, &key[GROUP..], id, is_live);
    }

    /// An entry filed under its group's words (`agenda_group`) alone: the rest of its key is
    /// made when needed (see Lazy keys above).
    pub fn insert_lazy(&mut self, group: [u64; GROUP], id: T, is_live: impl Fn(T) -> bool) {
        self.insert_entry(group, &[], id, is_live);
    }

    /// `rest`: the key's words past the group's, empty for a key not known yet.
    fn insert_entry(&mut self, group: [u64; GROUP], rest: &[u64], id: T, is_live: impl Fn(T) -> bool) {
        self.live += 1;
        self.entries += 1;
        match &mut self.hot {
            Some((k, g)) if *k == group => return g.push(rest, id),
            _ => {}
        }
        if let Some(g) = self.groups.get_mut(&group) {
            return g.push(rest, id);
        }
        // A new group becomes the hot one; the one it replaces goes into the map.
        let mut g = self.spare.pop().unwrap_or_default();
        g.push(rest, id);
        if let Some((k, old)) = self.hot.replace((group, g)) {
            // Each group stops being the hot one once: its entries are looked at once here.
            if old.entries.iter().any(|e| is_live(e.id)) {
                self.groups.insert(k, old);
            } else {
                self.entries -= old.entries.len();
                keep_spare(&mut self.spare, old);
            }
        }
    }

    /// Counts one live entry out: the caller no longer reports `id` as live. Compacts when
    /// dead entries are more than half the agenda.
    pub fn remove(&mut self, is_live: impl Fn(T) -> bool) {
        self.live = self.live.saturating_sub(1);
        if self.entries > 2 * self.live + 64 {
            self.retain(is_live);
        }
    }

    /// The first live entry, taken off (`is_live` tells live ids from dead ones; `key_of` makes
    /// the whole key of an entry inserted lazily).
    pub fn pop(
        &mut self,
        is_live: impl Fn(T) -> bool,
        mut key_of: impl FnMut(T, &mut Vec<u64>),
    ) -> Option<T> {
        loop {
            let hot_first = match (&self.hot, self.groups.first_key_value()) {
                (None, None) => return None,
                (Some((k, _)), Some((first, _))) => k < first,
                (hot, _) => hot.is_some(),
            };
            let found = if hot_first {
                let (_, group) = self.hot.as_mut().expect("hot group");
                let found = pop_from(
                    group,
                    &mut self.entries,
                    &mut self.live,
                    &mut self.scratch,
                    &is_live,
                    &mut key_of,
                );
                if group.entries.is_empty() {
                    let (_, group) = self.hot.take().expect("hot group");
                    keep_spare(&mut self.spare, group);
                }
                found
            } else {
                let mut first = self.groups.first_entry().expect("a group");
                let found = pop_from(
                    first.get_mut(),
                    &mut self.entries,
                    &mut self.live,
                    &mut self.scratch,
                    &is_live,
                    &mut key_of,
                );
                if first.get().entries.is_empty() {
                    keep_spare(&mut self.spare, first.remove());
                }
                found
            };
            if found.is_some() {
                return found;
            }
        }
    }

    /// Every group, in key order.
    fn all_groups(&self) -> Vec<(&[u64; GROUP], &Group<T>)> {
        let mut all: Vec<_> = self.groups.iter().chain(self.hot.iter().map(|(k, g)| (k, g))).collect();
        all.sort_unstable_by_key(|&(k, _)| *k);
        all
    }

    /// The live entries in order (`key_of` as for `pop`; the keys it makes are not kept).
    pub fn sorted(&self, is_live: impl Fn(T) -> bool, mut key_of: impl FnMut(T, &mut Vec<u64>)) -> Vec<T> {
        let mut out = Vec::new();
        let mut buf = Vec::new();
        for (_, group) in self.all_groups() {
            let mut live: Vec<(Vec<u64>, T)> = Vec::new();
            for e in group.entries.iter().filter(|e| is_live(e.id)) {
                let rest = match e.len {
                    0 => {
                        key_of(e.id, &mut buf);
                        rest_of(&buf).to_vec()
                    }
                    _ => group.key(e).to_vec(),
                };
                live.push((rest, e.id));
            }
            live.sort_unstable();
            out.extend(live.into_iter().map(|(_, id)| id));
        }
        out
    }

    /// Makes the key of every live entry inserted lazily (`is_live` and `key_of` as for `pop`),
    /// while what it reads is still what it was when the entry came; drops the dead ones.
    pub fn fill_keys(&mut self, is_live: impl Fn(T) -> bool, mut key_of: impl FnMut(T, &mut Vec<u64>)) {
        self.retain(is_live);
        let Scratch { words, key } = &mut self.scratch;
        for group in self.groups.values_mut().chain(self.hot.iter_mut().map(|(_, g)| g)) {
            // Sorted, so that the words are in the entries' order again.
            if group.fill_keys(&mut key_of, key) {
                group.sort(words);
            }
        }
    }

    /// Rebuilds the agenda from its live entries with new keys.
    pub fn rekey(&mut self, mut key: impl FnMut(T) -> Option<AgendaKey>) {
        let old = std::mem::take(&mut self.groups);
        let hot = self.hot.take();
        self.live = 0;
        self.entries = 0;
        for (_, group) in old.into_iter().chain(hot) {
            for e in group.entries {
                if let Some(k) = key(e.id) {
                    // Only live entries are given keys.
                    self.insert(&k, e.id, |_| true);
                }
            }
        }
    }

    fn retain(&mut self, is_live: impl Fn(T) -> bool) {
        for group in self.groups.values_mut().chain(self.hot.iter_mut().map(|(_, g)| g)) {
            self.entries -= group.retain(&is_live);
        }
        let (kept, emptied) =
            std::mem::take(&mut self.groups).into_iter().partition(|(_, g)| !g.entries.is_empty());
        self.groups = kept;
        for (_, group) in Vec::from_iter(emptied) {
            keep_spare(&mut self.spare, group);
        }
        if self.hot.as_ref().is_some_and(|(_, g)| g.entries.is_empty()) {
            let (_, group) = self.hot.take().expect("hot group");
            keep_spare(&mut self.spare, group);
        }
        self.live = self.entries;
    }

    pub fn clear(&mut self) {
        self.groups.clear();
        self.hot = None;
        self.live = 0;
        self.entries = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(s: Strategy, stamp: u64, tags: &[u64]) -> AgendaKey {
        agenda_key(s, 0, 0, RuleId(0), stamp, tags, tags, tags)
    }

    #[test]
    fn depth_prefers_newer_changes_then_later_creation() {
        assert!(key(Strategy::Depth, 5, &[1]) < key(Strategy::Depth, 4, &[9]));
        assert!(key(Strategy::Depth, 5, &[7, 3]) < key(Strategy::Depth, 5, &[7]));
        // The tie words (here the tags) compare in order, reversed for depth.
        assert!(key(Strategy::Depth, 5, &[7, 1]) < key(Strategy::Depth, 5, &[2, 7]));
        assert!(key(Strategy::Breadth, 5, &[2, 7]) < key(Strategy::Breadth, 5, &[7, 1]));
    }

    #[test]
    fn breadth_is_oldest_first_and_lex_ignores_stamps_first() {
        assert!(key(Strategy::Breadth, 4, &[9]) < key(Strategy::Breadth, 5, &[1]));
        assert!(key(Strategy::Lex, 1, &[9]) < key(Strategy::Lex, 5, &[8, 7]));
        assert!(key(Strategy::Mea, 1, &[9, 1]) < key(Strategy::Mea, 1, &[8, 10]));
        let high = agenda_key(Strategy::Depth, 10, 0, RuleId(3), 0, &[], &[], &[]);
        assert!(high < key(Strategy::Depth, 99, &[99]));
    }

    /// The packed key orders field by field: the rule id decides only between equal strategy
    /// orders, whatever the lengths, and negative salience sorts below zero.
    #[test]
    fn packed_keys_compare_field_by_field() {
        for s in Strategy::ALL {
            let a = agenda_key(s, 0, 0, RuleId(1), 5, &[7, 3], &[7, 3], &[7, 3]);
            let b = agenda_key(s, 0, 0, RuleId(0), 5, &[7, 3], &[7, 3], &[7, 3]);
            assert!(b < a, "{s:?}: rule id breaks the tie");
            // A longer token with a later rule: the order decides before the rule id is reached.
            let long = agenda_key(s, 0, 0, RuleId(9), 5, &[7, 3], &[7, 3], &[7, 3]);
            let short = agenda_key(s, 0, 0, RuleId(0), 5, &[7], &[7], &[7]);
            assert!(long < short, "{s:?}");
            let low = agenda_key(s, -1, 0, RuleId(0), 5, &[1], &[1], &[1]);
            assert!(agenda_key(s, 0, 0, RuleId(0), 5, &[1], &[1], &[1]) < low);
        }
        assert!(key(Strategy::Depth, 5, &[7, 3]) < key(Strategy::Depth, 5, &[7]));
        assert!(key(Strategy::Lex, 5, &[7, 3]) < key(Strategy::Lex, 5, &[7]));
    }

    /// Simplicity: the less specific rule first whatever the stamps; equals oldest first.
    /// Complexity the other way round.
    #[test]
    fn simplicity_and_complexity_order_by_specificity_then_oldest() {
        let k = |s, spec, stamp| agenda_key(s, 0, spec, RuleId(0), stamp, &[1], &[1], &[1]);
        assert!(k(Strategy::Simplicity, 1, 9) < k(Strategy::Simplicity, 2, 1));
        assert!(k(Strategy::Simplicity, 1, 1) < k(Strategy::Simplicity, 1, 9));
        assert!(k(Strategy::Complexity, 2, 9) < k(Strategy::Complexity, 1, 1));
        assert!(k(Strategy::Complexity, 2, 1) < k(Strategy::Complexity, 2, 9));
    }

    /// The heap pops in key order, skips removed entries, and compacts without losing live ones;
    /// entries inserted lazily (every other one) take their places when their keys are made.
    #[test]
    fn heap_agenda_pops_live_entries_in_key_order() {
        let key_of = |i: u32| key(Strategy::Depth, u64::from(i % 7), &[u64::from(i)]);
        let fill = |i: u32, out: &mut Vec<u64>| {
            out.clear();
            out.extend_from_slice(&key_of(i).0);
        };
        let mut agenda: Agenda<u32> = Agenda::default();
        let mut live = std::collections::BTreeSet::new();
        for i in 0..200u32 {
            match i % 2 {
                0 => agenda.insert(&key_of(i), i, |_| true),
                _ => {
                    let group = agenda_group(Strategy::Depth, 0, 0, u64::from(i % 7), &[], &mut Vec::new());
                    agenda.insert_lazy(group, i, |_| true);
                }
            }
            live.insert(i);
        }
        for i in (0..200u32).filter(|i| i % 3 != 0) {
            live.remove(&i);
            agenda.remove(|id| live.contains(&id));
        }
        let order = agenda.sorted(|id| live.contains(&id), fill);
        let mut expected: Vec<u32> = live.iter().copied().collect();
        expected.sort_by_key(|&i| key_of(i));
        assert_eq!(order, expected);
        let mut popped = Vec::new();
        while let Some(id) = agenda.pop(|id| live.contains(&id), fill) {
            live.remove(&id);
            popped.push(id);
        }
        assert_eq!(popped, expected);
    }

    /// An activation's group is its whole key's first words, whatever the rest.
    #[test]
    fn agenda_group_is_the_keys_lead() {
        for s in Strategy::ALL {
            for tags in [&[][..], &[3], &[9, 4]] {
                let whole = agenda_key(s, -2, 3, RuleId(5), 8, tags, &[7, 1], &[2, 6]);
                assert_eq!(agenda_group(s, -2, 3, 8, tags, &mut Vec::new())[..], whole.0[..GROUP], "{s:?}");
            }
        }
    }
}
