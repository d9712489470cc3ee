//! `matches`: what a rule's part of the network holds, like CLIPS `(matches rule)`.

use std::fmt;

/// The facts one pattern's alpha memory holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PatternMatches {
    pub template: String,
    /// Inside a `not` or `exists`.
    pub nested: bool,
    /// Time tags, ascending.
    pub facts: Vec<u64>,
}

/// Per pattern the matching facts, per top-level condition the partial matches (tokens after
/// it), and the rule's activations on the agenda. All tag lists are sorted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MatchesReport {
    pub rule: String,
    pub patterns: Vec<PatternMatches>,
    pub partial: Vec<Vec<Vec<u64>>>,
    pub activations: Vec<Vec<u64>>,
}

fn token(tags: &[u64]) -> String {
    let parts: Vec<String> = tags.iter().map(|t| format!("f-{t}")).collect();
    format!("[{}]", parts.join(","))
}

fn tokens(list: &[Vec<u64>]) -> String {
    if list.is_empty() {
        "none".to_string()
    } else {
        list.iter().map(|t| token(t)).collect::<Vec<_>>().join(" ")
    }
}

impl fmt::Display for MatchesReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "Matches for rule {}", self.rule)?;
        for (i, p) in self.patterns.iter().enumerate() {
            let facts: Vec<String> = p.facts.iter().map(|t| format!("f-{t}")).collect();
            let facts = if facts.is_empty() { "none".to_string() } else { facts.join(" ") };
            let nested = if p.nested { ", in not/exists" } else { "" };
            writeln!(f, "Pattern {} ({}{nested}): {facts}", i + 1, p.template)?;
        }
        for (i, toks) in self.partial.iter().enumerate() {
            writeln!(f, "Partial matches for CEs 1 - {}: {}", i + 1, tokens(toks))?;
        }
        writeln!(f, "Activations: {}", tokens(&self.activations))
    }
}
