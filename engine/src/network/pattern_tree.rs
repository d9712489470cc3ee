//! The order in which CLIPS 6.30 visits a fact's alpha nodes: what ties among the activations
//! of one change follow (`Network::alpha_rank`, read by `Network::creation_key`).
//!
//! CLIPS's pattern network is a discrimination tree per deftemplate (factbld.c). A pattern adds
//! one node per slot it restricts, in order, sharing the nodes of earlier patterns that test the
//! same; a slot it leaves unrestricted has no node (`RemoveUnneededSlots`: `(items $?rest)` adds
//! none). The pattern's last node is its *stop node*, the alpha node that its joins read, and it
//! carries the alpha memory's hash (the pattern's join keys): a last node with keys is shared
//! only by patterns with the same keys, an intermediate node (no keys) by any pattern with the
//! same tests. A new node goes first among its siblings; a pattern with no test at all gets a
//! top-level node of its own. A fact walks the tree depth first: at a node whose test holds, the
//! node's own alpha memory (if it is a stop node) first, then its children.
//!
//! Here a pattern's nodes are its alpha memory's tests grouped by the slot they read (a view of a
//! multislot reads its slot), and a CLIPS alpha node is an alpha memory with one right-hand index
//! (`(AlphaId, index)`), made when the first join reading it was.
//!
//! A pattern that matches a multislot in several ways (`$?b ?x $?a`: a split template,
//! `Template::segments`) has CLIPS's nodes of the multislot's fields where the pattern names the
//! slot; here they are one *shape* node, named by the split template. CLIPS's fact walks the
//! subtree below such a node once per way the fact splits: the alpha nodes below it take the
//! splits in turn, each split all of them. So the subtree is a *block*: its alpha nodes rank by
//! the split first, then by their place in the walk (`AlphaRank`).

use prodc_ir::{Constraint, Template, TemplateId};

use super::{AlphaId, AlphaTest, FxMap, Network, NodeId};

/// A CLIPS alpha node: an alpha memory read through one of its indices.
type AlphaNode = (AlphaId, usize);

/// Where a fact reaches a CLIPS alpha node (the higher, the earlier): `block`, the rank of the
/// first alpha node of its shape's subtree (its own rank outside one), then the split, then
/// `own`, its own rank.
#[derive(Clone, Copy, Debug)]
pub(super) struct AlphaRank {
    pub block: u32,
    pub own: u32,
}

/// The base slot a slot or view reads (a view's multislot).
fn base_slot(template: &Template, slot: usize) -> usize {
    template.views.get(slot.wrapping_sub(template.slots.len())).map_or(slot, |v| v.slot.index())
}

/// Whether constraint `c` names a slot that `template` (a split template) cuts.
pub(super) fn reads_cut_slot(template: &Template, c: &Constraint) -> bool {
    let (Constraint::Bind { slot, .. } | Constraint::Compare { slot, .. }) = c else { return false };
    let Some(segments) = &template.segments else { return false };
    let base = base_slot(template, slot.index());
    segments.slots.iter().any(|(s, _)| s.index() == base)
}

/// The names of an alpha memory's pattern nodes: its tests grouped by the slot they read (a
/// slot's view counts as its slot), in the tests' order, with a split template's shape node
/// before test `shape_at`.
pub(super) fn pattern_path(template: &Template, tests: &[AlphaTest], shape_at: Option<usize>) -> Vec<String> {
    let mut path: Vec<String> = Vec::new();
    let mut last = None;
    for (i, t) in tests.iter().enumerate() {
        if shape_at == Some(i) {
            path.push(shape_name(template));
            last = None;
        }
        let slot = base_slot(template, t.slot.index());
        let text = format!("{:?} {:?} {:?} {}", t.slot, t.op, t.rhs, t.exact);
        match path.last_mut() {
            Some(group) if last == Some(slot) => {
                group.push_str("; ");
                group.push_str(&text);
            }
            _ => path.push(format!("slot {slot}: {text}")),
        }
        last = Some(slot);
    }
    if shape_at.is_some_and(|at| at >= tests.len()) {
        path.push(shape_name(template));
    }
    path
}

/// A shape node's name: its cut, which only patterns of the same split template share.
fn shape_name(template: &Template) -> String {
    format!("shape {:?}", template.segments)
}

/// The template whose pattern tree an alpha memory of `template` is in: a split template's
/// (`Template::segments`) is the template it splits, as CLIPS has one tree for both.
pub(super) fn tree_of(id: TemplateId, template: &Template) -> TemplateId {
    template.segments.as_ref().map_or(id, |s| s.of)
}

#[derive(Default)]
struct TreeNode {
    name: String,
    /// The oldest alpha node below (or at) this node: when CLIPS made the node.
    made: u32,
    children: Vec<usize>,
    /// The alpha nodes this node is the stop node of (one, but for a memory that hashes alike
    /// through two indices), with when each was made.
    stops: Vec<(u32, AlphaNode)>,
}

impl Network {
    /// The rank of every CLIPS alpha node in its template's tree walk (the first visited has
    /// the highest), into `alpha_ranks`.
    pub(super) fn rank_alpha_nodes(&mut self) {
        // By tree: the alpha nodes, each with when it was made and its path of node names.
        let mut trees: FxMap<TemplateId, Vec<(u32, AlphaNode, Vec<String>)>> = FxMap::default();
        for (i, mem) in self.alphas.iter().enumerate() {
            let Some(mem) = mem else { continue };
            let a = AlphaId(i as u32);
            let mut made: FxMap<usize, u32> = FxMap::default();
            for &s in &mem.successors {
                if let Some(j) = self.join_data(s) {
                    let at = made.entry(j.right_index).or_insert(s.0);
                    *at = (*at).min(s.0);
                }
            }
            for (r, made) in made {
                let keys = &mem.indices[r].spec;
                let mut path = mem.path.clone();
                match path.last_mut() {
                    // A stop node with keys is its own; without, it is shared with any node
                    // that tests the same.
                    Some(last) if !keys.is_empty() => last.push_str(&format!(" #{keys:?}")),
                    Some(_) => {}
                    None => path.push(format!("no tests #{a:?} #{r}")),
                }
                trees.entry(mem.tree).or_default().push((made, (a, r), path));
            }
        }
        self.alpha_ranks.clear();
        // Each tree on its own: the ranks it gives depend on its alpha nodes alone.
        for alphas in trees.values() {
            // Node 0 is the root: never compared, so its `made` is not kept.
            let mut nodes = vec![TreeNode::default()];
            // By alpha node: the shape node it is below, if any.
            let mut shapes: FxMap<AlphaNode, usize> = FxMap::default();
            for (made, alpha, path) in alphas {
                let mut at = 0;
                for name in path {
                    let child = nodes[at].children.iter().copied().find(|&c| nodes[c].name == *name);
                    at = match child {
                        Some(c) => c,
                        None => {
                            nodes.push(TreeNode { name: name.clone(), made: *made, ..TreeNode::default() });
                            let c = nodes.len() - 1;
                            nodes[at].children.push(c);
                            c
                        }
                    };
                    nodes[at].made = nodes[at].made.min(*made);
                    if name.starts_with("shape ") {
                        shapes.entry(*alpha).or_insert(at);
                    }
                }
                nodes[at].stops.push((*made, *alpha));
            }
            // Depth first: a node's own alpha nodes, then its children; the newest first. The
            // tree's alpha nodes take, in that order, the times they were made, latest first: a
            // tree without prefixes keeps the order of those times (newest first), and ranks of
            // different trees compare as those times do.
            let mut visits = Vec::new();
            let mut stack = vec![0];
            while let Some(n) = stack.pop() {
                let mut stops = std::mem::take(&mut nodes[n].stops);
                stops.sort_by_key(|&(made, _)| std::cmp::Reverse(made));
                visits.extend(stops.into_iter().map(|(_, alpha)| alpha));
                let mut children = std::mem::take(&mut nodes[n].children);
                // Pushed oldest first: the newest is popped first.
                children.sort_by_key(|&c| nodes[c].made);
                stack.extend(children);
            }
            let mut times: Vec<u32> = alphas.iter().map(|&(made, ..)| made).collect();
            times.sort_by_key(|&made| std::cmp::Reverse(made));
            // A block's rank is its first alpha node's: the highest, as the walk meets the
            // block's alpha nodes one after another.
            let mut blocks: FxMap<usize, u32> = FxMap::default();
            for (alpha, &own) in visits.iter().zip(&times) {
                if let Some(&shape) = shapes.get(alpha) {
                    blocks.entry(shape).or_insert(own);
                }
            }
            for (alpha, own) in visits.into_iter().zip(times) {
                let block = shapes.get(&alpha).map_or(own, |shape| blocks[shape]);
                self.alpha_ranks.insert(alpha, AlphaRank { block, own });
            }
        }
        self.alpha_ranks_ready = true;
    }

    /// The rank of the CLIPS alpha node that join (or `not` / `exists`) `n` reads: the higher,
    /// the earlier a fact reaches it (see the module comment). Other nodes rank by their id.
    pub(super) fn alpha_rank(&self, n: NodeId) -> AlphaRank {
        let unranked = AlphaRank { block: n.0, own: n.0 };
        let Some(j) = self.join_data(n) else { return unranked };
        debug_assert!(self.alpha_ranks_ready, "rank_alpha_nodes runs before ranks are read");
        self.alpha_ranks.get(&(j.alpha, j.right_index)).copied().unwrap_or(unranked)
    }
}
