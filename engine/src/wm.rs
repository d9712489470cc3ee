//! Working memory: the fact store (Set + Handle, generational ids), time tags, the duplicate
//! index and the bookkeeping of truth maintenance.

use std::collections::hash_map::Entry as MapEntry;
use std::hash::{Hash, Hasher};

use prodc_ir::{SlotId, TemplateId, Value};

use smallvec::SmallVec;

use crate::hash::{FxHasher, FxMap};

/// A stable handle to a fact. A retracted fact's slot is reused with a new generation, so a
/// stale `FactId` never names a different fact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FactId {
    index: u32,
    generation: u32,
}

impl FactId {
    /// The slot index (stable while the fact lives; reused after it is retracted).
    pub fn index(self) -> u32 {
        self.index
    }
    pub fn generation(self) -> u32 {
        self.generation
    }
    /// The id as one number (for `Value::Fact`), and back.
    pub fn to_bits(self) -> u64 {
        (self.index as u64) << 32 | self.generation as u64
    }
    pub fn from_bits(bits: u64) -> FactId {
        FactId { index: (bits >> 32) as u32, generation: bits as u32 }
    }
}

/// A fact of the working memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Fact {
    pub template: TemplateId,
    pub slots: Vec<Value>,
    /// The values of the template's views (parts of multifield slots), derived from `slots`.
    pub views: Vec<Value>,
    /// When the fact was last asserted or modified: the `f-N` of traces. Unique among live facts
    /// and increasing with time.
    pub time_tag: u64,
}

impl Fact {
    /// A slot's value, or a view's (`SlotId`s past the slots address the views).
    #[inline]
    pub fn slot(&self, slot: SlotId) -> Option<&Value> {
        let i = slot.index();
        match self.slots.get(i) {
            Some(v) => Some(v),
            None => self.views.get(i - self.slots.len()),
        }
    }
}

#[derive(Debug)]
pub(crate) struct Entry {
    pub fact: Fact,
    /// Asserted by a plain `insert` (or from outside the engine): never retracted by truth
    /// maintenance.
    pub unconditional: bool,
    /// How many live activations support the fact through `insert logical`.
    pub support: u32,
    /// The content hash it is filed under for the duplicate check (kept: leaving that index
    /// costs no hashing); 0 while its template's facts are not hashed.
    content: u64,
    /// For a split (a fact of a split template, `Template::segments`): the fact it splits and
    /// its place among that fact's splits. Splits are in no listing and have their fact's tag.
    split_of: Option<(FactId, u32)>,
    /// The splits of this fact, made and dropped with it.
    pub splits: Vec<FactId>,
}

#[derive(Debug, Default)]
struct Slot {
    generation: u32,
    entry: Option<Entry>,
}

/// Facts in time-tag order. Tags only grow, so a new or modified fact is appended; a removed one
/// leaves a hole, skipped by readers and compacted away once holes are half the log. Cheaper
/// than a B-tree on the modify path (one append, one binary search), same order.
#[derive(Debug, Default)]
struct TagLog {
    entries: Vec<(u64, Option<FactId>)>,
    /// Index of the first live entry (or `entries.len()`).
    head: usize,
    live: usize,
}

/// Logs shorter than this are never compacted: a rescan costs nothing there.
const TAG_LOG_MIN_COMPACT: usize = 32;

impl TagLog {
    fn push(&mut self, tag: u64, id: FactId) {
        debug_assert!(self.entries.last().is_none_or(|&(last, _)| last < tag), "tags only grow");
        self.entries.push((tag, Some(id)));
        self.live += 1;
    }

    fn remove(&mut self, tag: u64) {
        let Ok(i) = self.entries.binary_search_by_key(&tag, |e| e.0) else { return };
        if self.entries[i].1.take().is_none() {
            return;
        }
        self.live -= 1;
        while self.entries.get(self.head).is_some_and(|e| e.1.is_none()) {
            self.head += 1;
        }
        if self.entries.len() >= TAG_LOG_MIN_COMPACT && self.live * 2 < self.entries.len() {
            self.entries.retain(|e| e.1.is_some());
            self.head = 0;
        }
    }

    /// `remove(old)` then `push(new, id)`. A fact modified again and again is the newest, last
    /// in the log: its entry is overwritten (no search, no hole).
    fn retag(&mut self, old: u64, new: u64, id: FactId) {
        match self.entries.last_mut() {
            Some(last) if *last == (old, Some(id)) => last.0 = new,
            _ => {
                self.remove(old);
                self.push(new, id);
            }
        }
    }

    fn first(&self) -> Option<FactId> {
        self.entries.get(self.head).and_then(|e| e.1)
    }

    fn iter(&self) -> impl Iterator<Item = FactId> + '_ {
        self.entries[self.head..].iter().filter_map(|e| e.1)
    }

    /// The live fact logged under `key`.
    fn get(&self, key: u64) -> Option<FactId> {
        let i = self.entries.binary_search_by_key(&key, |e| e.0).ok()?;
        self.entries[i].1
    }

    /// The oldest live fact logged under a key above `key`, with its key.
    fn after(&self, key: u64) -> Option<(u64, FactId)> {
        let start = self.entries.partition_point(|e| e.0 <= key).max(self.head);
        self.entries[start..].iter().find_map(|&(k, id)| id.map(|id| (k, id)))
    }

    fn len(&self) -> usize {
        self.live
    }

    fn clear(&mut self) {
        self.entries.clear();
        self.head = 0;
        self.live = 0;
    }
}

#[derive(Debug, Default)]
pub(crate) struct FactStore {
    slots: Vec<Slot>,
    free: Vec<u32>,
    by_tag: TagLog,
    /// Per template (by index), its facts by time tag: `rewrite` needs "the fact of this
    /// template".
    by_template: Vec<TagLog>,
    /// Content hash -> facts with that hash: the duplicate check. Collisions are rare: one id
    /// inline, no allocation per fact. Only the facts of templates in `hashed`.
    by_content: FxMap<u64, SmallVec<[FactId; 1]>>,
    /// Per template (by index): whether its facts are in `by_content`. A template's facts are
    /// hashed from when it first has two live facts (until `clear`): before, the duplicate
    /// check compares with the one fact directly, and modifying it (a `rewrite`d sensor or
    /// phase fact) costs no hashing and no map update.
    hashed: Vec<bool>,
    last_tag: u64,
    /// Whether a split was ever added: until then no fact has an ordinal to look up.
    any_splits: bool,
    /// How many fact-set queries are running (`begin_query`): while any is, `left` keeps, for
    /// each key that leaves a template's log, the key that followed it then. CLIPS's retracted
    /// fact keeps its pointer to the next fact of its template, and a query standing on it
    /// goes on from there: a fact a query modifies is not met again as the newest, unless
    /// something the query has still to reach came after it.
    queries: u32,
    left: FxMap<(u32, u64), Option<u64>>,
}

/// A split's place in its template's log: its fact's tag, then its ordinal (up to 2^16 splits
/// of a fact are told apart; more share the last place).
fn split_key(tag: u64, ordinal: u32) -> u64 {
    tag << 16 | u64::from(ordinal.min(0xFFFF))
}

/// The ordinal of a split in a `tie_tag`.
pub(crate) fn split_ordinal(tie_tag: u64) -> u64 {
    tie_tag & 0xFFFF
}

/// What a fact is filed under for the duplicate check. Callers compute it once per change and
/// hand it to both the check and the store.
pub(crate) fn content_hash(template: TemplateId, slots: &[Value]) -> u64 {
    let mut h = FxHasher::default();
    template.hash(&mut h);
    slots.hash(&mut h);
    h.finish()
}

impl FactStore {
    /// The key to hand `find_duplicate`, `add` and `update` for a fact of `template` with
    /// these slots: its `content_hash` if the template's facts are hashed, else `None`.
    pub fn content_key(&self, template: TemplateId, slots: &[Value]) -> Option<u64> {
        self.is_hashed(template).then(|| content_hash(template, slots))
    }

    fn is_hashed(&self, template: TemplateId) -> bool {
        self.hashed.get(template.index()).copied().unwrap_or(false)
    }

    pub fn get(&self, id: FactId) -> Option<&Entry> {
        let slot = self.slots.get(id.index as usize)?;
        if slot.generation != id.generation {
            return None;
        }
        slot.entry.as_ref()
    }

    pub fn get_mut(&mut self, id: FactId) -> Option<&mut Entry> {
        let slot = self.slots.get_mut(id.index as usize)?;
        if slot.generation != id.generation {
            return None;
        }
        slot.entry.as_mut()
    }

    /// The fact's values; the network only asks for live facts.
    pub fn fact(&self, id: FactId) -> Option<&Fact> {
        self.get(id).map(|e| &e.fact)
    }

    pub fn tag(&self, id: FactId) -> u64 {
        self.fact(id).map_or(0, |f| f.time_tag)
    }

    /// The first live fact with these contents (`key` is their `content_key`), unless that is
    /// `except` (a modified fact is not its own duplicate).
    pub fn find_duplicate(
        &self,
        template: TemplateId,
        slots: &[Value],
        key: Option<u64>,
        except: Option<FactId>,
    ) -> Option<FactId> {
        let same = |&id: &FactId| self.fact(id).is_some_and(|f| f.template == template && f.slots == slots);
        let first = match key {
            Some(hash) => self.by_content.get(&hash)?.iter().copied().find(same),
            // Not hashed: the template has at most one live fact, not compared if `except`.
            None => {
                self.by_template.get(template.index())?.first().filter(|&id| Some(id) != except && same(&id))
            }
        };
        first.filter(|&id| Some(id) != except)
    }

    pub fn next_tag(&mut self) -> u64 {
        self.last_tag += 1;
        self.last_tag
    }

    pub fn last_tag(&self) -> u64 {
        self.last_tag
    }

    /// Makes the next tag follow `last` at the earliest: tags stay increasing, with a gap.
    pub fn skip_tags_to(&mut self, last: u64) {
        self.last_tag = self.last_tag.max(last);
    }

    pub fn add(
        &mut self,
        template: TemplateId,
        slots: Vec<Value>,
        views: Vec<Value>,
        unconditional: bool,
        key: Option<u64>,
    ) -> FactId {
        let time_tag = self.next_tag();
        let id = self.free_id();
        let index = id.index;
        debug_assert_eq!(key, self.content_key(template, &slots));
        if let Some(hash) = key {
            self.by_content.entry(hash).or_default().push(id);
        }
        self.by_tag.push(time_tag, id);
        self.template_facts(template).push(time_tag, id);
        self.slots[index as usize].entry = Some(Entry {
            fact: Fact { template, slots, views, time_tag },
            unconditional,
            support: 0,
            content: key.unwrap_or(0),
            split_of: None,
            splits: Vec::new(),
        });
        if key.is_none() && self.template_facts(template).len() > 1 {
            self.start_hashing(template);
        }
        id
    }

    /// The id the next fact gets: a free slot's, or a new slot's.
    fn free_id(&mut self) -> FactId {
        let index = match self.free.pop() {
            Some(i) => i,
            None => {
                self.slots.push(Slot::default());
                (self.slots.len() - 1) as u32
            }
        };
        FactId { index, generation: self.slots[index as usize].generation }
    }

    /// Adds split number `ordinal` of live fact `owner`, a fact of split template `template`
    /// with the owner's slots, its views for this split, and the owner's tag. It is filed only
    /// under its template (for rules added later), and recorded in the owner's `splits`.
    pub fn add_split(
        &mut self,
        template: TemplateId,
        owner: FactId,
        ordinal: u32,
        slots: Vec<Value>,
        views: Vec<Value>,
    ) -> FactId {
        let time_tag = self.tag(owner);
        let id = self.free_id();
        let index = id.index;
        self.template_facts(template).push(split_key(time_tag, ordinal), id);
        self.slots[index as usize].entry = Some(Entry {
            fact: Fact { template, slots, views, time_tag },
            unconditional: true,
            support: 0,
            content: 0,
            split_of: Some((owner, ordinal)),
            splits: Vec::new(),
        });
        self.any_splits = true;
        if let Some(e) = self.get_mut(owner) {
            e.splits.push(id);
        }
        id
    }

    /// The fact a split splits; any other fact is its own.
    pub fn owner(&self, id: FactId) -> FactId {
        match self.get(id).and_then(|e| e.split_of) {
            Some((owner, _)) => owner,
            None => id,
        }
    }

    /// The time tag `tag` of fact `id`, with, for a split, its place among its fact's splits:
    /// what orders partial matches as CLIPS makes them (the splits of one fact in turn). Its
    /// ordinal is in the low 16 bits (`split_ordinal`).
    pub fn tie_tag(&self, id: FactId, tag: u64) -> u64 {
        let ordinal = match self.any_splits {
            true => self.get(id).and_then(|e| e.split_of).map_or(0, |s| s.1),
            false => 0,
        };
        split_key(tag, ordinal)
    }

    /// Files every fact of `template` in the duplicate index (it now has two live facts).
    fn start_hashing(&mut self, template: TemplateId) {
        let i = template.index();
        if self.hashed.len() <= i {
            self.hashed.resize(i + 1, false);
        }
        self.hashed[i] = true;
        let ids: Vec<FactId> = self.of_template(template).collect();
        for id in ids {
            let Some(e) = self.get_mut(id) else { continue };
            let hash = content_hash(template, &e.fact.slots);
            e.content = hash;
            self.by_content.entry(hash).or_default().push(id);
        }
    }

    fn template_facts(&mut self, template: TemplateId) -> &mut TagLog {
        let i = template.index();
        if self.by_template.len() <= i {
            self.by_template.resize_with(i + 1, TagLog::default);
        }
        &mut self.by_template[i]
    }

    /// Notes that `key` leaves `template`'s log, while queries run (see `left`).
    fn note_leaving(&mut self, template: TemplateId, key: u64) {
        if self.queries > 0 {
            let next = self.by_template.get(template.index()).and_then(|log| log.after(key)).map(|(k, _)| k);
            self.left.insert((template.0, key), next);
        }
    }

    /// A fact-set query starts: until it ends, facts leaving are noted (see `left`).
    pub fn begin_query(&mut self) {
        self.queries += 1;
    }

    pub fn end_query(&mut self) {
        self.queries = self.queries.saturating_sub(1);
        if self.queries == 0 {
            self.left.clear();
        }
    }

    fn unindex(&mut self, id: FactId) {
        let Some(entry) = self.get(id) else { return };
        let (template, tag, hash) = (entry.fact.template, entry.fact.time_tag, entry.content);
        if let Some((_, ordinal)) = entry.split_of {
            self.note_leaving(template, split_key(tag, ordinal));
            if let Some(m) = self.by_template.get_mut(template.index()) {
                m.remove(split_key(tag, ordinal));
            }
            return;
        }
        if self.is_hashed(template)
            && let MapEntry::Occupied(mut ids) = self.by_content.entry(hash)
        {
            ids.get_mut().retain(|x| *x != id);
            if ids.get().is_empty() {
                ids.remove();
            }
        }
        self.by_tag.remove(tag);
        self.note_leaving(template, tag);
        if let Some(m) = self.by_template.get_mut(template.index()) {
            m.remove(tag);
        }
    }

    /// Replaces the slots of a live fact (`key` is their `content_key`) and gives it a new
    /// time tag. Returns the old slots: the caller's buffer for the next change.
    pub fn update(
        &mut self,
        id: FactId,
        mut slots: Vec<Value>,
        views: Vec<Value>,
        key: Option<u64>,
    ) -> Vec<Value> {
        // Leaving and re-entering the indices in one pass: the entry is looked up once, and
        // contents that hash the same keep their place in the duplicate index.
        let Some(e) = self.slots.get_mut(id.index as usize).filter(|s| s.generation == id.generation) else {
            return slots;
        };
        let Some(e) = e.entry.as_mut() else { return slots };
        debug_assert_eq!(key.is_some(), self.hashed.get(e.fact.template.index()).copied().unwrap_or(false));
        debug_assert!(key.is_none_or(|k| k == content_hash(e.fact.template, &slots)));
        let content = key.unwrap_or(0);
        self.last_tag += 1;
        let tag = self.last_tag;
        let (template, old_tag, old_content) = (e.fact.template, e.fact.time_tag, e.content);
        std::mem::swap(&mut e.fact.slots, &mut slots);
        e.fact.views = views;
        e.fact.time_tag = tag;
        e.content = content;
        if key.is_some() && old_content != content {
            if let MapEntry::Occupied(mut ids) = self.by_content.entry(old_content) {
                ids.get_mut().retain(|x| *x != id);
                if ids.get().is_empty() {
                    ids.remove();
                }
            }
            self.by_content.entry(content).or_default().push(id);
        }
        self.by_tag.retag(old_tag, tag, id);
        self.note_leaving(template, old_tag);
        self.template_facts(template).retag(old_tag, tag, id);
        slots
    }

    pub fn remove(&mut self, id: FactId) -> Option<Entry> {
        self.get(id)?;
        self.unindex(id);
        let slot = &mut self.slots[id.index as usize];
        let entry = slot.entry.take();
        slot.generation = slot.generation.wrapping_add(1);
        self.free.push(id.index);
        entry
    }

    pub fn oldest_of(&self, template: TemplateId) -> Option<FactId> {
        self.by_template.get(template.index())?.first()
    }

    pub fn of_template(&self, template: TemplateId) -> impl Iterator<Item = FactId> + '_ {
        self.by_template.get(template.index()).into_iter().flat_map(TagLog::iter)
    }

    /// The live fact of `template` that follows the one logged under `key` (a time tag; 0 for
    /// the oldest of all), with its key: a cursor over the template's facts that reaches facts
    /// asserted while it moves. From a fact that left while a query ran, the one that followed
    /// it then (or, if that left too, the one that followed that; see `left`).
    pub fn template_fact_after(&self, template: TemplateId, mut key: u64) -> Option<(u64, FactId)> {
        let log = self.by_template.get(template.index())?;
        while let Some(&next) = self.left.get(&(template.0, key)) {
            key = next?;
            if let Some(id) = log.get(key) {
                return Some((key, id));
            }
        }
        log.after(key)
    }

    /// The live fact with time tag `tag` (CLIPS's fact `f-(tag - 1)`).
    pub fn with_tag(&self, tag: u64) -> Option<FactId> {
        self.by_tag.get(tag)
    }

    pub fn iter(&self) -> impl Iterator<Item = (FactId, &Fact)> {
        self.by_tag.iter().filter_map(move |id| self.fact(id).map(|f| (id, f)))
    }

    pub fn len(&self) -> usize {
        self.by_tag.len()
    }

    /// Empties the store; ids handed out before stay invalid (generations keep counting), and
    /// time tags start again from 1, as after a CLIPS `(reset)`.
    pub fn clear(&mut self) {
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if slot.entry.take().is_some() {
                slot.generation = slot.generation.wrapping_add(1);
                self.free.push(i as u32);
            }
        }
        self.by_tag.clear();
        self.by_template.iter_mut().for_each(TagLog::clear);
        self.by_content.clear();
        self.hashed.clear();
        self.last_tag = 0;
        // Keys start again: no key that left stands for one to come.
        self.left.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(index: u32) -> FactId {
        FactId { index, generation: 0 }
    }

    /// Holes are skipped, the head follows the oldest live entry, compaction keeps the order.
    #[test]
    fn tag_log_keeps_tag_order_through_removals_and_compaction() {
        let mut log = TagLog::default();
        for t in 1..=100u64 {
            log.push(t, id(t as u32));
        }
        for t in (1..=100u64).filter(|t| t % 3 != 0) {
            log.remove(t);
        }
        log.remove(7); // already gone: nothing changes
        assert_eq!(log.len(), 33);
        assert!(log.entries.len() < 100, "compacted");
        assert_eq!(log.first(), Some(id(3)));
        let expected: Vec<FactId> = (1..=100).filter(|t| t % 3 == 0).map(id).collect();
        assert_eq!(log.iter().collect::<Vec<_>>(), expected);
        log.push(101, id(101));
        log.remove(3);
        assert_eq!(log.first(), Some(id(6)));
        assert_eq!(log.iter().last(), Some(id(101)));
        log.retag(101, 102, id(101));
        assert_eq!(log.entries.last(), Some(&(102, Some(id(101)))), "the newest: overwritten");
        log.retag(6, 103, id(6));
        assert_eq!(log.first(), Some(id(9)));
        assert_eq!(log.iter().last(), Some(id(6)));
        log.clear();
        assert_eq!((log.len(), log.first()), (0, None));
    }
}
