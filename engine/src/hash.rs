//! Deterministic hashing and the small set/bag containers the network's memories are made of.
//!
//! std's `RandomState` seeds every process differently; the engine never lets a hash map's
//! iteration order reach its outputs, but a fixed hasher also keeps runs reproducible when
//! profiling, and is several times faster on the short integer keys the network hashes.

use std::borrow::Borrow;
use std::collections::HashMap;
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

/// A set with O(1) insert, remove and membership whose iteration order is the insertion order
/// modified by swap-removals: a function of the operation history only, so deterministic.
#[derive(Clone, Debug)]
pub struct IndexedSet<T: Hash + Eq + Clone> {
    items: Vec<T>,
    pos: FxMap<T, usize>,
}

impl<T: Hash + Eq + Clone> Default for IndexedSet<T> {
    fn default() -> Self {
        IndexedSet { items: Vec::new(), pos: FxMap::default() }
    }
}

impl<T: Hash + Eq + Clone> IndexedSet<T> {
    /// Returns false (and changes nothing) when the item is already there.
    pub fn insert(&mut self, item: T) -> bool {
        if self.pos.contains_key(&item) {
            return false;
        }
        self.pos.insert(item.clone(), self.items.len());
        self.items.push(item);
        true
    }
    /// Looks the item up by a borrowed form (a token by its fact slice): removal needs no
    /// owned copy of the item.
    pub fn remove<Q: ?Sized + Hash + Eq>(&mut self, item: &Q) -> bool
    where
        T: Borrow<Q>,
    {
        let Some(i) = self.pos.remove(item) else { return false };
        self.items.swap_remove(i);
        if i < self.items.len() {
            self.pos.insert(self.items[i].clone(), i);
        }
        true
    }
    pub fn len(&self) -> usize {
        self.items.len()
    }
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    pub fn as_slice(&self) -> &[T] {
        &self.items
    }
    pub fn clear(&mut self) {
        self.items.clear();
        self.pos.clear();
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
    pos: Option<FxMap<T, usize>>,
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
            self.pos = Some(pos);
        }
        self.items.push(item);
    }
    pub fn remove<Q: ?Sized + Hash + Eq>(&mut self, item: &Q) -> bool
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
        self.items.swap_remove(i);
        if let (Some(pos), Some(moved)) = (&mut self.pos, self.items.get(i)) {
            pos.insert(moved.clone(), i);
        }
        true
    }
    pub fn as_slice(&self) -> &[T] {
        &self.items
    }
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    pub fn len(&self) -> usize {
        self.items.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bag_removes_below_and_above_the_map_threshold() {
        let mut bag = Bag::default();
        for i in 0..40u32 {
            bag.push(i);
        }
        for i in (0..40u32).step_by(3) {
            assert!(bag.remove(&i));
            assert!(!bag.remove(&i));
        }
        let mut rest: Vec<u32> = bag.as_slice().to_vec();
        rest.sort();
        assert_eq!(rest, (0..40).filter(|i| i % 3 != 0).collect::<Vec<_>>());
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
        assert_eq!(set.len(), 8);
        for x in set.as_slice().to_vec() {
            assert!(set.remove(&x));
        }
        assert!(set.is_empty());
    }
}
