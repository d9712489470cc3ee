//! A plain-data picture of the built network, for tools to draw (`prodc` renders it as DOT):
//! alpha memories and beta nodes with readable labels, and the edges that carry facts and
//! tokens. Deterministic: nodes in creation order (alpha memories first), edges sorted.

use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeKind {
    /// The top of the beta network: holds the empty token.
    Root,
    /// An alpha memory: the facts of one template that pass its constant and intra-fact tests.
    Alpha,
    /// A positive pattern joined to the tokens above it.
    Join,
    /// A `not` of one pattern.
    Not,
    /// An `exists` of one pattern.
    Exists,
    /// A `not` or `exists` of several conditions (its subnetwork hangs off the same parent).
    Ncc,
    /// A `test(expr)` condition.
    Test,
    /// An empty `not {}`: never passes a token.
    Never,
    /// A rule's activations.
    Terminal,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NodeDescription {
    /// The node's position in [`NetworkDescription::nodes`].
    pub id: u32,
    pub kind: NodeKind,
    /// Template and tests (alpha), template and join keys (join, not, exists), rule (terminal).
    pub label: String,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct NetworkDescription {
    pub nodes: Vec<NodeDescription>,
    /// (from, to) by node id: alpha memory -> the nodes it right-activates, parent -> child,
    /// an NCC subnetwork's bottom -> the NCC node. Sorted.
    pub edges: Vec<(u32, u32)>,
}
