//! The network image: the static structure `add_rule` builds (alpha memories, beta nodes, each
//! rule's place), as plain data, so that a compiled program can be loaded without compiling its
//! rules again. It holds no run-time state: no facts, tokens, memory contents, link state or
//! agenda. Everything that can be derived from the structure (depths, token lengths, child and
//! successor lists, sharing maps, constant dispatch, `reads` masks) is derived again on load
//! rather than stored, so an image cannot carry those inconsistent with the nodes.

use serde::{Deserialize, Serialize};

use prodc_ir::{Expr, Program, RuleId, SlotId, TemplateId, Value, VarId};

use super::{
    AlphaId, AlphaMem, AlphaTest, FxMap, Index, IndexedSet, JoinData, KeyPart, Kind, Loc, Network, Node,
    NodeId, RuleNet, SortedSet, collect_vars, new_memory, pattern_tree, tests_have_effects,
};

/// Bumped whenever the image's shape or meaning changes: an image of another version is
/// refused, not misread.
pub const IMAGE_VERSION: u32 = 4;

/// A built network's static structure (see the module comment).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkImage {
    /// By `AlphaId`; `None` for a memory removed with its last rule.
    alphas: Vec<Option<AlphaImage>>,
    /// By `NodeId`, in creation order (parents before children); node 0 is the root.
    nodes: Vec<Option<NodeImage>>,
    /// By `RuleId`: the rule's place, `None` for rules not in the session.
    rules: Vec<Option<RuleNet>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct IndexImage<S> {
    spec: S,
    refs: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct AlphaImage {
    template: TemplateId,
    tests: Vec<AlphaTest>,
    indices: Vec<IndexImage<Vec<SlotId>>>,
    dispatch: Option<(SlotId, Value)>,
    share_key: String,
    refs: u32,
    rule: RuleId,
    #[serde(default)]
    shape_at: Option<usize>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum KindImage {
    Root,
    Join(JoinData),
    Neg { join: JoinData, exists: bool },
    Ncc { partner: NodeId, partner_index: usize, exists: bool },
    Test { expr: Expr, locs: Vec<Loc> },
    Never,
    Terminal { rule: RuleId, salience: i32 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct NodeImage {
    parent: Option<NodeId>,
    kind: KindImage,
    indices: Vec<IndexImage<Vec<KeyPart>>>,
    share_key: Option<String>,
    refs: u32,
    rule: RuleId,
    /// `Node::tie`: this node or an earlier one.
    tie: NodeId,
}

impl NetworkImage {
    /// The image as bytes: the version, then a postcard encoding.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = IMAGE_VERSION.to_le_bytes().to_vec();
        out.extend(postcard::to_stdvec(self).expect("images serialize"));
        out
    }

    /// Reads [`NetworkImage::to_bytes`]'s output; another version or bytes that do not decode
    /// give an error.
    pub fn from_bytes(bytes: &[u8]) -> Result<NetworkImage, String> {
        let (version, payload) = bytes.split_at_checked(4).ok_or("truncated network image")?;
        let version = u32::from_le_bytes(version.try_into().expect("4 bytes"));
        if version != IMAGE_VERSION {
            return Err(format!("network image version {version}; this prodc reads version {IMAGE_VERSION}"));
        }
        postcard::from_bytes(payload).map_err(|e| format!("network image does not decode: {e}"))
    }
}

fn bad(what: impl std::fmt::Display) -> String {
    format!("malformed network image: {what}")
}

/// Every variable of `e` is one of the `n` located ones.
fn vars_in_range(e: &Expr, n: usize) -> bool {
    let mut vars: Vec<VarId> = Vec::new();
    collect_vars(e, &mut vars);
    vars.iter().all(|v| v.index() < n)
}

impl Network {
    /// The static structure of this network (no run-time state).
    pub fn image(&self, rules: Vec<Option<RuleNet>>) -> NetworkImage {
        let alphas = self
            .alphas
            .iter()
            .map(|a| {
                a.as_ref().map(|m| AlphaImage {
                    template: m.template,
                    tests: m.tests.clone(),
                    indices: m
                        .indices
                        .iter()
                        .map(|i| IndexImage { spec: i.spec.clone(), refs: i.refs })
                        .collect(),
                    dispatch: m.dispatch.clone(),
                    share_key: m.share_key.clone(),
                    refs: m.refs,
                    rule: m.rule,
                    shape_at: m.shape_at,
                })
            })
            .collect();
        let nodes = self
            .nodes
            .iter()
            .map(|n| {
                n.as_ref().map(|n| NodeImage {
                    parent: n.parent,
                    kind: match &n.kind {
                        Kind::Root => KindImage::Root,
                        Kind::Join(j) => KindImage::Join(j.clone()),
                        Kind::Neg { join, exists, .. } => {
                            KindImage::Neg { join: join.clone(), exists: *exists }
                        }
                        Kind::Ncc { partner, partner_index, exists, .. } => KindImage::Ncc {
                            partner: *partner,
                            partner_index: *partner_index,
                            exists: *exists,
                        },
                        Kind::Test { expr, locs } => {
                            KindImage::Test { expr: expr.clone(), locs: locs.clone() }
                        }
                        Kind::Never => KindImage::Never,
                        Kind::Terminal { rule, salience } => {
                            KindImage::Terminal { rule: *rule, salience: *salience }
                        }
                    },
                    indices: n
                        .memory
                        .indices
                        .iter()
                        .map(|i| IndexImage { spec: i.spec.clone(), refs: i.refs })
                        .collect(),
                    share_key: n.share_key.clone(),
                    refs: n.refs,
                    rule: n.rule,
                    tie: n.tie,
                })
            })
            .collect();
        NetworkImage { alphas, nodes, rules }
    }

    /// Builds a network from an image, checking every handle against the image and the
    /// program first: a malformed image is an error, never a panic. Returns the network and
    /// the rules' places. No rule is compiled. The network has no tokens yet: `clear` (once the
    /// globals that tests may read are set) lets the root token flow, as after a reset.
    pub fn from_image(
        image: NetworkImage,
        program: &Program,
    ) -> Result<(Network, Vec<Option<RuleNet>>), String> {
        check(&image, program)?;
        let mut net = Network::new();
        net.nodes.clear();
        for a in &image.alphas {
            net.alphas.push(a.as_ref().map(|a| AlphaMem {
                template: a.template,
                tests: a.tests.clone(),
                effects: tests_have_effects(&a.tests),
                facts: IndexedSet::default(),
                indices: a.indices.iter().map(|i| Index::new(i.spec.clone(), i.refs, true)).collect(),
                successors: Vec::new(),
                linked: SortedSet::default(),
                dispatch: a.dispatch.clone(),
                share_key: a.share_key.clone(),
                refs: a.refs,
                rule: a.rule,
                path: pattern_tree::pattern_path(program.template(a.template), &a.tests, a.shape_at),
                tree: pattern_tree::tree_of(a.template, program.template(a.template)),
                shape_at: a.shape_at,
            }));
        }
        // Dispatch lists in memory order, as `alpha_for` appends them (the order facts visit
        // memories in).
        for i in 0..net.alphas.len() {
            let Some(a) = &net.alphas[i] else { continue };
            let (id, template, dispatch, effects) =
                (AlphaId(i as u32), a.template, a.dispatch.clone(), a.effects);
            net.alpha_share.insert(a.share_key.clone(), id);
            net.dispatch_mut(template).add(dispatch, id, effects);
        }
        // Nodes in creation order: what `new_node` derives (depth, length, child and successor
        // lists) is derived the same way here.
        for (i, n) in image.nodes.into_iter().enumerate() {
            let id = NodeId(i as u32);
            let Some(n) = n else {
                net.nodes.push(None);
                continue;
            };
            let (depth, len) = match n.parent {
                None => (0, 0),
                Some(p) => {
                    let p = net.node(p);
                    let mut depth = p.depth + 1;
                    if let KindImage::Ncc { partner, .. } = &n.kind {
                        depth = depth.max(net.node(*partner).depth + 1);
                    }
                    (depth, p.len + matches!(n.kind, KindImage::Join(_)) as u32)
                }
            };
            let mut memory = new_memory();
            memory.indices = n.indices.into_iter().map(|i| Index::new(i.spec, i.refs, false)).collect();
            let kind = match n.kind {
                KindImage::Root => Kind::Root,
                KindImage::Join(j) => Kind::Join(j),
                KindImage::Neg { join, exists } => Kind::Neg { join, recs: FxMap::default(), exists },
                KindImage::Ncc { partner, partner_index, exists } => {
                    Kind::Ncc { partner, partner_index, recs: FxMap::default(), exists }
                }
                KindImage::Test { expr, locs } => Kind::Test { expr, locs },
                KindImage::Never => Kind::Never,
                KindImage::Terminal { rule, salience } => Kind::Terminal { rule, salience },
            };
            let (alpha, partner) = (kind.alpha(), kind.partner());
            if let Some(key) = &n.share_key {
                net.share.insert(key.clone(), id);
            }
            net.nodes.push(Some(Node {
                parent: n.parent,
                kind,
                depth,
                len,
                memory,
                all_children: Vec::new(),
                children: SortedSet::default(),
                ncc_partners: 0,
                reads: [None; 2],
                pure_below: false,
                share_key: n.share_key,
                refs: n.refs,
                rule: n.rule,
                tie: n.tie,
            }));
            // Linked as by `new_node`; `clear` (by the caller) unlinks the joins (every alpha memory is
            // empty) and lets the root token flow.
            if let Some(p) = n.parent {
                let pn = net.node_mut(p);
                pn.all_children.push(id);
                pn.children.insert(id);
            }
            if let Some(a) = alpha {
                net.alpha_mut(a).successors.push(id);
            }
            if let Some(partner) = partner {
                let pn = net.node_mut(partner);
                pn.all_children.push(id);
                pn.children.insert(id);
                pn.ncc_partners += 1;
            }
        }
        net.refresh_reads();
        for (i, _) in image.rules.iter().enumerate().filter(|(_, r)| r.is_some()) {
            net.note_module(RuleId(i as u32), &program.rules[i]);
        }
        Ok((net, image.rules))
    }
}

/// Checks every handle of the image: ids in range and live, parents before children, index
/// numbers and token positions within their nodes, templates and rules in the program, and
/// reference counts equal to the rules that use each node and memory.
fn check(image: &NetworkImage, program: &Program) -> Result<(), String> {
    if image.rules.len() != program.rules.len() {
        return Err(bad(format!("{} rules, the program has {}", image.rules.len(), program.rules.len())));
    }
    let alpha = |a: AlphaId| image.alphas.get(a.0 as usize).and_then(Option::as_ref);
    for (i, a) in image.alphas.iter().enumerate() {
        let Some(a) = a else { continue };
        if a.template.index() >= program.templates.len() {
            return Err(bad(format!("alpha memory {i}: no template {}", a.template.0)));
        }
        if a.rule.index() >= program.rules.len() {
            return Err(bad(format!("alpha memory {i}: no rule {}", a.rule.0)));
        }
    }
    // Token lengths, worked out as the nodes are checked (parents come first).
    let mut lens: Vec<Option<u32>> = Vec::with_capacity(image.nodes.len());
    for (i, n) in image.nodes.iter().enumerate() {
        let Some(n) = n else {
            if i == 0 {
                return Err(bad("no root node"));
            }
            lens.push(None);
            continue;
        };
        let node_err = |what: &str| Err(bad(format!("node {i}: {what}")));
        if n.tie.0 as usize > i {
            return node_err("its tie is a later node");
        }
        let earlier = |m: NodeId| -> Option<u32> {
            if (m.0 as usize) < i { lens.get(m.0 as usize).copied().flatten() } else { None }
        };
        let parent_len = match (i, n.parent, &n.kind) {
            (0, None, KindImage::Root) => None,
            (0, _, _) => return node_err("node 0 must be the root"),
            (_, Some(p), kind) if !matches!(kind, KindImage::Root) => match earlier(p) {
                Some(len) => Some((p, len)),
                None => return node_err("parent is not an earlier live node"),
            },
            _ => return node_err("a second root, or no parent"),
        };
        let plen = parent_len.map_or(0, |(_, l)| l);
        let len = plen + matches!(n.kind, KindImage::Join(_)) as u32;
        let parent_indices = |p: NodeId| image.nodes[p.0 as usize].as_ref().map_or(0, |n| n.indices.len());
        let locs_ok = |locs: &[Loc], max: u32| locs.iter().all(|l| l.pos <= max);
        match &n.kind {
            KindImage::Root | KindImage::Never => {}
            KindImage::Join(j) | KindImage::Neg { join: j, .. } => {
                let Some(a) = alpha(j.alpha) else { return node_err("no such alpha memory") };
                let (p, _) = parent_len.expect("non-root");
                if j.right_index >= a.indices.len() || j.left_index >= parent_indices(p) {
                    return node_err("index number out of range");
                }
                // Variables are read from the token or (position = its length) the candidate.
                if !locs_ok(&j.locs, plen)
                    || !j.tests.iter().all(|t| t.rhs.exprs().iter().all(|e| vars_in_range(e, j.locs.len())))
                {
                    return node_err("variable location out of range");
                }
                let a_len = a.indices[j.right_index].spec.len();
                let l_len =
                    image.nodes[p.0 as usize].as_ref().map_or(0, |n| n.indices[j.left_index].spec.len());
                if a_len != l_len {
                    return node_err("join keys of different lengths");
                }
            }
            KindImage::Ncc { partner, partner_index, .. } => {
                if earlier(*partner).is_none() || *partner_index >= parent_indices(*partner) {
                    return node_err("no such subnetwork");
                }
                // The owner's token is probed with that index's spec (its prefix positions).
                let spec = image.nodes[partner.0 as usize]
                    .as_ref()
                    .map_or(&[][..], |n| &n.indices[*partner_index].spec);
                if !spec
                    .iter()
                    .all(|k| matches!(*k, KeyPart::Slot(pos, _) | KeyPart::Fact(pos) if pos < plen))
                {
                    return node_err("subnetwork index key position out of range");
                }
            }
            KindImage::Test { expr, locs } => {
                if plen == 0 && !locs.is_empty()
                    || !locs.iter().all(|l| l.pos < plen)
                    || !vars_in_range(expr, locs.len())
                {
                    return node_err("variable location out of range");
                }
            }
            KindImage::Terminal { rule, .. } => {
                if rule.index() >= program.rules.len() {
                    return node_err("no such rule");
                }
            }
        }
        // Keys are read from the node's own tokens.
        for idx in &n.indices {
            let ok = idx.spec.iter().all(|k| match *k {
                KeyPart::Slot(pos, _) | KeyPart::Fact(pos) => pos < len,
            });
            if !ok {
                return node_err("index key position out of range");
            }
        }
        if n.rule.index() >= program.rules.len() {
            return node_err("no such rule");
        }
        lens.push(Some(len));
    }
    let mut node_refs = vec![0u32; image.nodes.len()];
    let mut alpha_refs = vec![0u32; image.alphas.len()];
    if let Some(r) = node_refs.first_mut() {
        *r = 1;
    }
    let live_node = |n: NodeId| lens.get(n.0 as usize).copied().flatten();
    for (r, net) in image.rules.iter().enumerate() {
        let Some(net) = net else { continue };
        let rule_err = |what: &str| Err(bad(format!("rule {r}: {what}")));
        match image.nodes.get(net.terminal.0 as usize).and_then(Option::as_ref).map(|n| &n.kind) {
            Some(KindImage::Terminal { rule, .. }) if rule.index() == r => {}
            _ => return rule_err("its terminal is not its terminal node"),
        }
        let tlen = live_node(net.terminal).unwrap_or(0);
        if net.locs.iter().flatten().any(|l| l.pos >= tlen) || net.locs.len() != program.rules[r].vars.len() {
            return rule_err("variable locations out of range");
        }
        if net.nodes.iter().chain(&net.top_nodes).any(|&n| live_node(n).is_none()) {
            return rule_err("node out of range");
        }
        if net.alphas.iter().chain(net.patterns.iter().map(|(a, _, _)| a)).any(|&a| alpha(a).is_none()) {
            return rule_err("alpha memory out of range");
        }
        for &n in &net.nodes {
            node_refs[n.0 as usize] += 1;
        }
        for &a in &net.alphas {
            alpha_refs[a.0 as usize] += 1;
        }
    }
    // `remove_rule` counts these down: they must be what the rules hold.
    for (i, n) in image.nodes.iter().enumerate() {
        if let Some(n) = n
            && n.refs != node_refs[i]
        {
            return Err(bad(format!("node {i} counts {} users, the rules {}", n.refs, node_refs[i])));
        }
    }
    for (i, a) in image.alphas.iter().enumerate() {
        if let Some(a) = a
            && a.refs != alpha_refs[i]
        {
            return Err(bad(format!(
                "alpha memory {i} counts {} users, the rules {}",
                a.refs, alpha_refs[i]
            )));
        }
    }
    Ok(())
}
