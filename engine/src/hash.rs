//! Deterministic hashing and the small set/bag containers the network's memories are made of.
//!
//! std's `RandomState` seeds every process differently; the engine never lets a hash map's
//! iteration order reach its outputs, but a fixed hasher also keeps runs reproducible when
//! profiling, and is several times faster on the short integer keys the network hashes.

use std::borrow::Borrow;
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use smallvec::SmallVec;

/// The Fx hash (as in rustc): one multiply-rotate per word.
#[derive(Default, Clone, Copy)]
pub struct FxHasher {
    hash: u64,
}

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    #[inline]
    fn add(&mut self, word: u64) {
        self.hash = (self.hash.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut w = [0u8; 8];
            w[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(w));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.add(i as u64);
    }
    fn write_u16(&mut self, i: u16) {
        self.add(i as u64);
    }
    fn write_u32(&mut self, i: u32) {
        self.add(i as u64);
    }
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    fn finish(&self) -> u64 {
        self.hash
    }
}

pub type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// The Fx hash of one value.
pub fn fx_hash<Q: ?Sized + Hash>(q: &Q) -> u64 {
    let mut h = FxHasher::default();
    q.hash(&mut h);
    h.finish()
}

/// A set with O(1) insert, remove and membership whose iteration order is the insertion order
/// modified by swap-removals: a function of the operation history only, so deterministic.
///
/// Each item is hashed once per insert or remove: positions are filed under the item's hash
/// (kept beside the item), so the item moved by a swap-remove is re-filed without hashing it
/// again, and the map never holds a second copy of an item (a token's reference count is not
/// touched by the index).
#[derive(Clone, Debug)]
pub struct IndexedSet<T: Hash + Eq> {
    items: Vec<T>,
    hashes: Vec<u64>,
    /// Item hash -> positions of the items with that hash (one, unless hashes collide).
    pos: FxMap<u64, SmallVec<[u32; 1]>>,
}

impl<T: Hash + Eq> Default for IndexedSet<T> {
    fn default() -> Self {
        IndexedSet { items: Vec::new(), hashes: Vec::new(), pos: FxMap::default() }
    }
}

impl<T: Hash + Eq> IndexedSet<T> {
    /// Returns false (and changes nothing) when the item is already there.
    pub fn insert(&mut self, item: T) -> bool {
        let h = fx_hash(&item);
        let positions = self.pos.entry(h).or_default();
        if positions.iter().any(|&i| self.items[i as usize] == item) {
            return false;
        }
        positions.push(self.items.len() as u32);
        self.items.push(item);
        self.hashes.push(h);
        true
    }
    /// Looks the item up by a borrowed form (a token by its fact slice): removal needs no
    /// owned copy of the item. The last item takes its place (O(1)).
    pub fn remove<Q: ?Sized + Hash + Eq>(&mut self, item: &Q) -> bool
    where
        T: Borrow<Q>,
    {
        self.remove_with(item, false)
    }

    /// `remove`, keeping the others in insertion order: the items after it move up one place
    /// (O(n), with their positions re-filed). For a memory whose order is observable (see
    /// `Network::keeps_order`).
    pub fn remove_ordered<Q: ?Sized + Hash + Eq>(&mut self, item: &Q) -> bool
    where
        T: Borrow<Q>,
    {
        self.remove_with(item, true)
    }

    fn remove_with<Q: ?Sized + Hash + Eq>(&mut self, item: &Q, keep_order: bool) -> bool
    where
        T: Borrow<Q>,
    {
        let h = fx_hash(item);
        let Entry::Occupied(mut entry) = self.pos.entry(h) else { return false };
        let positions = entry.get_mut();
        let Some(k) = positions.iter().position(|&i| self.items[i as usize].borrow() == item) else {
            return false;
        };
        let i = positions.swap_remove(k) as usize;
        if positions.is_empty() {
            entry.remove();
        }
        if keep_order {
            self.items.remove(i);
            self.hashes.remove(i);
            for (at, &moved) in self.hashes.iter().enumerate().skip(i) {
                refile(&mut self.pos, moved, at as u32 + 1, at as u32);
            }
        } else {
            self.items.swap_remove(i);
            self.hashes.swap_remove(i);
            if let Some(&moved) = self.hashes.get(i) {
                refile(&mut self.pos, moved, self.items.len() as u32, i as u32);
            }
        }
        true
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    pub fn as_slice(&self) -> &[T] {
        &self.items
    }
    pub fn clear(&mut self) {
        self.items.clear();
        self.hashes.clear();
        self.pos.clear();
    }
}

/// Files the item with hash `hash` that was at position `from` of an [`IndexedSet`] under
/// position `to`.
fn refile(pos: &mut FxMap<u64, SmallVec<[u32; 1]>>, hash: u64, from: u32, to: u32) {
    if let Some(p) = pos.get_mut(&hash).and_then(|ps| ps.iter_mut().find(|p| **p == from)) {
        *p = to;
    }
}

/// Above this many items a [`Bag`] keeps a position map; below it a linear scan is cheaper.
const BAG_MAP_THRESHOLD: usize = 16;

/// An unordered collection of distinct items (the caller guarantees distinctness) used for
/// hash-index buckets: most buckets hold a few items and stay a plain `Vec`; big ones (a join
/// without equality keys puts every item in one bucket) get a position map so removal stays O(1).
#[derive(Clone, Debug)]
pub struct Bag<T: Hash + Eq + Clone> {
    /// Inline up to two items: most join buckets hold one or two, and a bucket is dropped when
    /// it empties, so a heap buffer here would be an allocation per token and index.
    items: SmallVec<[T; 2]>,
    /// Boxed: most buckets never get one, and an index holds a bucket per distinct key (a
    /// 3-way join's middle memory, one per token), so its size is paid per key.
    pos: Option<Box<FxMap<T, usize>>>,
}

impl<T: Hash + Eq + Clone> Default for Bag<T> {
    fn default() -> Self {
        Bag { items: SmallVec::new(), pos: None }
    }
}

impl<T: Hash + Eq + Clone> Bag<T> {
    pub fn push(&mut self, item: T) {
        if let Some(pos) = &mut self.pos {
            pos.insert(item.clone(), self.items.len());
        } else if self.items.len() >= BAG_MAP_THRESHOLD {
            let mut pos: FxMap<T, usize> = self.items.iter().cloned().zip(0..).collect();
            pos.insert(item.clone(), self.items.len());
            self.pos = Some(Box::new(pos));
        }
        self.items.push(item);
    }
    /// Removes `item`; the last item takes its place (`keep_order` false, O(1)), or the items
    /// after it move up one place (`keep_order`, O(n)).
    pub fn remove<Q: ?Sized + Hash + Eq>(&mut self, item: &Q, keep_order: bool) -> bool
    where
        T: Borrow<Q>,
    {
        let i = match &mut self.pos {
            Some(pos) => match pos.remove(item) {
                Some(i) => i,
                None => return false,
            },
            None => match self.items.iter().position(|x| x.borrow() == item) {
                Some(i) => i,
                None => return false,
            },
        };
        if keep_order {
            self.items.remove(i);
            if let Some(pos) = &mut self.pos {
                for (at, moved) in self.items.iter().enumerate().skip(i) {
                    pos.insert(moved.clone(), at);
                }
            }
        } else {
            self.items.swap_remove(i);
            if let (Some(pos), Some(moved)) = (&mut self.pos, self.items.get(i)) {
                pos.insert(moved.clone(), i);
            }
        }
        true
    }
    pub fn as_slice(&self) -> &[T] {
        &self.items
    }
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// A hash index whose buckets live in a vector: a lookup gives a bucket's id, and a reader that
/// holds the id reads the bucket in place, with no second lookup and no copy. Keys are found by
/// a hash and an equality test the caller computes in place, and no key is stored: a bucket is
/// never empty, and its first item stands for its key (the caller's test reads the key from
/// that item, as it reads the probe's from a token or a fact). So making a bucket builds and
/// clones nothing. An emptied bucket leaves the index and its slot is reused (keeping its
/// buffer).
///
/// The table holds bucket ids alone (a `hashbrown::HashTable`, hashed by the key hash kept in
/// the slot): buckets whose keys' hashes collide are told apart by the caller's test, so the
/// table needs no list per hash (a 3-way join's middle memory has a bucket per token). The table
/// is only ever probed, never iterated: its order reaches nothing.
#[derive(Clone, Debug)]
pub struct Buckets<T: Hash + Eq + Clone> {
    by_hash: hashbrown::HashTable<u32>,
    /// A bucket's items (empty while the slot is free) beside its key's hash: the table's
    /// rehash reads it, and an emptied bucket leaves by its id.
    slots: Vec<(Bag<T>, u64)>,
    free: Vec<u32>,
}

impl<T: Hash + Eq + Clone> Default for Buckets<T> {
    fn default() -> Self {
        Buckets { by_hash: hashbrown::HashTable::new(), slots: Vec::new(), free: Vec::new() }
    }
}

/// Whether slot `id` holds the bucket of the key with hash `hash` (its first item satisfies
/// `is_key`).
fn holds<T: Hash + Eq + Clone>(
    slots: &[(Bag<T>, u64)],
    id: u32,
    hash: u64,
    is_key: impl Fn(&T) -> bool,
) -> bool {
    let (bag, h) = &slots[id as usize];
    *h == hash && bag.as_slice().first().is_some_and(is_key)
}

impl<T: Hash + Eq + Clone> Buckets<T> {
    /// The id of the bucket whose key has hash `hash` and whose first item satisfies `is_key`.
    pub fn find(&self, hash: u64, is_key: impl Fn(&T) -> bool) -> Option<u32> {
        self.by_hash.find(hash, |&id| holds(&self.slots, id, hash, &is_key)).copied()
    }
    /// Returns the id of the bucket the item went into (it keeps that id while it has items).
    /// One probe: the table's entry for the key is found (or its place to insert) once.
    pub fn insert(&mut self, hash: u64, is_key: impl Fn(&T) -> bool, item: T) -> u32 {
        let slots = &mut self.slots;
        let entry =
            self.by_hash.entry(hash, |&id| holds(slots, id, hash, &is_key), |&id| slots[id as usize].1);
        let id = match entry {
            hashbrown::hash_table::Entry::Occupied(e) => *e.get(),
            hashbrown::hash_table::Entry::Vacant(e) => {
                let id = match self.free.pop() {
                    Some(id) => {
                        slots[id as usize].1 = hash;
                        id
                    }
                    None => {
                        slots.push((Bag::default(), hash));
                        (slots.len() - 1) as u32
                    }
                };
                e.insert(id);
                id
            }
        };
        slots[id as usize].0.push(item);
        id
    }
    /// One probe, as `insert`; an emptied bucket leaves through the same entry. With
    /// `keep_order`, the bucket's other items stay in insertion order (see [`Bag::remove`]).
    pub fn remove<Q: ?Sized + Hash + Eq>(
        &mut self,
        hash: u64,
        is_key: impl Fn(&T) -> bool,
        item: &Q,
        keep_order: bool,
    ) where
        T: Borrow<Q>,
    {
        let slots = &mut self.slots;
        let Ok(entry) = self.by_hash.find_entry(hash, |&id| holds(slots, id, hash, &is_key)) else { return };
        let id = *entry.get();
        let bag = &mut slots[id as usize].0;
        bag.remove(item, keep_order);
        if bag.is_empty() {
            entry.remove();
            self.free.push(id);
        }
    }
    pub fn bucket(&self, id: u32) -> &[T] {
        self.slots.get(id as usize).map_or(&[], |(bag, _)| bag.as_slice())
    }
    /// Removes an item from the bucket `insert` put it in, by that id: no key is hashed or
    /// compared (the stored hash finds the table's entry if the bucket empties).
    pub fn remove_from<Q: ?Sized + Hash + Eq>(&mut self, id: u32, item: &Q)
    where
        T: Borrow<Q>,
    {
        let Some((bag, hash)) = self.slots.get_mut(id as usize) else { return };
        if !bag.remove(item, false) || !bag.is_empty() {
            return;
        }
        self.free.push(id);
        if let Ok(entry) = self.by_hash.find_entry(*hash, |&x| x == id) {
            entry.remove();
        }
    }
    pub fn is_empty(&self) -> bool {
        self.by_hash.is_empty()
    }
    pub fn clear(&mut self) {
        self.by_hash.clear();
        self.slots.clear();
        self.free.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bag_removes_below_and_above_the_map_threshold() {
        for keep_order in [false, true] {
            let mut bag = Bag::default();
            for i in 0..40u32 {
                bag.push(i);
            }
            for i in (0..40u32).step_by(3) {
                assert!(bag.remove(&i, keep_order));
                assert!(!bag.remove(&i, keep_order));
            }
            let mut rest: Vec<u32> = bag.as_slice().to_vec();
            if !keep_order {
                rest.sort();
            }
            assert_eq!(rest, (0..40).filter(|i| i % 3 != 0).collect::<Vec<_>>());
            // The position map still finds every item.
            for i in rest {
                assert!(bag.remove(&i, keep_order));
            }
            assert!(bag.is_empty());
        }
    }

    /// Every item hashes alike: positions under one hash must still be told apart by equality,
    /// and re-filed correctly when a swap-remove moves an item.
    #[derive(Clone, Debug, PartialEq, Eq)]
    struct Colliding(u32);

    impl Hash for Colliding {
        fn hash<H: Hasher>(&self, state: &mut H) {
            state.write_u8(0);
        }
    }

    #[test]
    fn indexed_set_tells_colliding_items_apart() {
        let mut set = IndexedSet::default();
        for i in 0..6 {
            assert!(set.insert(Colliding(i)));
        }
        assert!(!set.insert(Colliding(2)));
        assert!(set.remove(&Colliding(0)) && !set.remove(&Colliding(0)));
        assert!(set.remove(&Colliding(3)));
        let mut rest: Vec<u32> = set.as_slice().iter().map(|c| c.0).collect();
        rest.sort();
        assert_eq!(rest, [1, 2, 4, 5]);
        for c in set.as_slice().to_vec() {
            assert!(set.remove(&c), "{c:?} still findable after the moves");
        }
        assert!(set.is_empty());
    }

    #[test]
    fn buckets_reuse_emptied_slots_and_tell_colliding_keys_apart() {
        // An item's key is its value / 10; keys 1 and 2 share hash 7: the equality test on the
        // representative item tells them apart.
        let key = |k: u32| move |x: &u32| *x / 10 == k;
        let mut b: Buckets<u32> = Buckets::default();
        b.insert(7, key(1), 10);
        b.insert(7, key(2), 20);
        b.insert(7, key(1), 11);
        let one = b.find(7, key(1)).expect("bucket 1");
        assert_eq!(b.bucket(one), [10, 11]);
        assert_eq!(b.bucket(b.find(7, key(2)).expect("bucket 2")), [20]);
        b.remove(7, key(2), &20, false);
        assert_eq!(b.find(7, key(2)), None);
        b.insert(9, key(3), 30);
        assert_eq!(b.find(7, key(1)), Some(one), "other buckets keep their ids");
        assert_eq!(b.bucket(b.find(9, key(3)).expect("bucket 3")), [30]);
        b.remove(7, key(1), &10, false);
        assert_eq!(b.find(7, key(1)), Some(one), "the next item stands for the key");
        b.remove(7, key(1), &11, false);
        b.remove(9, key(3), &30, false);
        assert!(b.is_empty());
        // By id: the same bucket, and an emptied one leaves the hash map.
        let one = b.insert(7, key(1), 10);
        assert_eq!(b.insert(7, key(1), 11), one);
        let two = b.insert(7, key(2), 20);
        b.remove_from(one, &10);
        assert_eq!(b.bucket(one), [11]);
        b.remove_from(two, &20);
        assert_eq!(b.find(7, key(2)), None);
        assert_eq!(b.find(7, key(1)), Some(one));
        b.remove_from(one, &11);
        b.remove_from(one, &11);
        assert!(b.is_empty());
    }

    #[test]
    fn indexed_set_removes_in_order() {
        let mut set = IndexedSet::default();
        for i in 0..10 {
            assert!(set.insert(Colliding(i % 3 + 10 * (i / 3))));
        }
        for i in [0, 4, 9] {
            assert!(set.remove_ordered(&set.as_slice()[i.min(set.as_slice().len() - 1)].clone()));
        }
        let kept: Vec<u32> = set.as_slice().iter().map(|c| c.0).collect();
        assert_eq!(kept, [1, 2, 10, 11, 20, 21, 22]);
        assert!(set.insert(Colliding(0)));
        for c in set.as_slice().to_vec() {
            assert!(set.remove_ordered(&c), "{c:?} still findable after the moves");
        }
        assert!(set.is_empty());
    }

    #[test]
    fn indexed_set_keeps_positions_consistent() {
        let mut set = IndexedSet::default();
        for i in 0..10u32 {
            assert!(set.insert(i));
        }
        assert!(!set.insert(3));
        assert!(set.remove(&0));
        assert!(set.remove(&5));
        assert!(!set.insert(9) && set.insert(5) && set.remove(&5));
        assert_eq!(set.as_slice().len(), 8);
        for x in set.as_slice().to_vec() {
            assert!(set.remove(&x));
        }
        assert!(set.is_empty());
    }
}
