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
//! the split first, then by their place in the walk (`AlphaRank`). The cut's last field is a node
//! of its own (`shape end`), so that join keys there leave the cut's first nodes shared.
//!
//! CLIPS hashes the comparisons of a field with constants (`selector` nodes): `(x 3)` and
//! `(x 30)` are children of one selector node, at the place of the first of them; here each such
//! node has a `select` node above it. An ordered fact's fields (a multislot of exact length) are
//! nodes of their own, as CLIPS's are, the last one marked.

use prodc_ir::{CmpOp, Constraint, Part, Template, TemplateId, Value};

use super::{AlphaId, AlphaRhs, AlphaTest, FxMap, Network, NodeId};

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
///
/// A multislot of exact length (`(emp 30)`, `(items a ?)`) has a node per field, as CLIPS has,
/// the last one marked so (the length is checked there): `(emp ?)` and `(emp ?x ?)` do not
/// share their first field's node. A node that compares a field with one constant hangs from
/// the field's *selector* node, which the nodes of other constants for that field share (CLIPS
/// hashes them): the selector sits where the first of them was made.
pub(super) fn pattern_path(template: &Template, tests: &[AlphaTest], shape_at: Option<usize>) -> Vec<String> {
    // The tests by slot, in order, each group with where it starts among `tests`.
    let mut groups: Vec<(usize, usize, Vec<&AlphaTest>)> = Vec::new();
    for (i, t) in tests.iter().enumerate() {
        let slot = base_slot(template, t.slot.index());
        match groups.last_mut() {
            Some((s, _, group)) if *s == slot && shape_at != Some(i) => group.push(t),
            _ => groups.push((slot, i, vec![t])),
        }
    }
    let mut path = Vec::new();
    for (slot, at, group) in groups {
        if shape_at == Some(at) {
            path.push(shape_name(template));
        }
        match fields(template, &group) {
            Some(fields) => {
                let n = fields.len();
                for (i, field) in fields.into_iter().enumerate() {
                    let last = if i + 1 == n { " last" } else { "" };
                    if let [t] = field.as_slice()
                        && is_constant_test(t)
                    {
                        path.push(format!("select {slot} field {i}{last}"));
                    }
                    path.push(format!("slot {slot} field {i}{last}: {}", test_names(&field)));
                }
            }
            None => {
                if let [t] = group.as_slice()
                    && is_constant_test(t)
                {
                    path.push(format!("select {slot} {:?}", t.slot));
                }
                path.push(format!("slot {slot}: {}", test_names(&group)));
            }
        }
    }
    if shape_at.is_some_and(|at| at >= tests.len()) {
        path.push(shape_name(template));
    }
    // The cut's last field is the pattern's last node, which a join's keys make its own: the
    // cut's first fields are shared with any pattern of the same cut.
    if path.last().is_some_and(|n| n.starts_with("shape ")) {
        path.push("shape end".to_string());
    }
    path
}

/// A multislot's tests as the tests of each of its fields, when they are an exact length and
/// tests of fields from the start; `None` for any other group.
fn fields<'t>(template: &Template, group: &[&'t AlphaTest]) -> Option<Vec<Vec<&'t AlphaTest>>> {
    let part =
        |t: &AlphaTest| template.views.get(t.slot.index().wrapping_sub(template.slots.len())).map(|v| v.part);
    let length = group.iter().find_map(|t| match (part(t), t.op, &t.rhs) {
        (Some(Part::Length), CmpOp::Eq, AlphaRhs::Const(Value::Int(n))) if *n > 0 => Some(*n as usize),
        _ => None,
    })?;
    let mut fields = vec![Vec::new(); length];
    for t in group {
        match part(t) {
            Some(Part::Length) if matches!(t.op, CmpOp::Eq) => {}
            Some(Part::Nth(i)) if (i as usize) < length => fields[i as usize].push(*t),
            _ => return None,
        }
    }
    Some(fields)
}

/// A comparison of a field with a constant, which CLIPS hashes.
fn is_constant_test(t: &AlphaTest) -> bool {
    t.op == CmpOp::Eq && matches!(t.rhs, AlphaRhs::Const(_))
}

fn test_names(tests: &[&AlphaTest]) -> String {
    let names: Vec<String> =
        tests.iter().map(|t| format!("{:?} {:?} {:?} {}", t.slot, t.op, t.rhs, t.exact)).collect();
    names.join("; ")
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
