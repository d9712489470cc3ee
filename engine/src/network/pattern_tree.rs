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

use prodc_ir::{Template, TemplateId};

use super::{AlphaId, AlphaTest, FxMap, Network, NodeId};

/// A CLIPS alpha node: an alpha memory read through one of its indices.
type AlphaNode = (AlphaId, usize);

/// The names of an alpha memory's pattern nodes: its tests grouped by the slot they read (a
/// slot's view counts as its slot), in the tests' order.
pub(super) fn pattern_path(template: &Template, tests: &[AlphaTest]) -> Vec<String> {
    let base = |t: &AlphaTest| {
        let i = t.slot.index();
        template.views.get(i.wrapping_sub(template.slots.len())).map_or(i, |v| v.slot.index())
    };
    let mut path: Vec<String> = Vec::new();
    let mut last = None;
    for t in tests {
        let slot = base(t);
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
    path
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
            self.alpha_ranks.extend(visits.into_iter().zip(times));
        }
        self.alpha_ranks_ready = true;
    }

    /// The rank of the CLIPS alpha node that join (or `not` / `exists`) `n` reads: the higher,
    /// the earlier a fact reaches it (see the module comment). Other nodes rank by their id.
    pub(super) fn alpha_rank(&self, n: NodeId) -> u32 {
        let Some(j) = self.join_data(n) else { return n.0 };
        debug_assert!(self.alpha_ranks_ready, "rank_alpha_nodes runs before ranks are read");
        self.alpha_ranks.get(&(j.alpha, j.right_index)).copied().unwrap_or(n.0)
    }
}
