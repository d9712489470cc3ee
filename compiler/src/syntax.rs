//! What the two grammars' parsers share: turning a pest error into where the parse failed and
//! what was expected there, in the words users know.

use pest::RuleType;
use pest::error::{Error as PestError, ErrorVariant, InputLocation};
use pest::iterators::Pairs;

/// Parses `text` by `rule` of parser `P`: first without pest's error detail (which records
/// every rule attempted at every step, most of a parse's cost), and only for text that does not
/// parse again with it, so that the error says what was expected (literal tokens such as `;`
/// or `->` are reported only by detailed attempts).
pub(crate) fn parse_detailed<P: pest::Parser<R>, R: RuleType>(
    rule: R,
    text: &str,
) -> Result<Pairs<'_, R>, Box<PestError<R>>> {
    pest::set_error_detail(false);
    P::parse(rule, text).or_else(|_| {
        pest::set_error_detail(true);
        P::parse(rule, text).map_err(Box::new)
    })
}

/// How a grammar names its rules in messages.
pub(crate) struct Words<R> {
    /// A rule in words ("a name", "`(`"); "something else" for rules not worth naming.
    pub words: fn(R) -> &'static str,
    /// Rules that stand for one token: an attempt inside them is an attempt at them.
    pub lexical: fn(R) -> bool,
    /// Tokens that open comments and literals: they say less than the rule they open.
    pub quiet_tokens: &'static [&'static str],
}

/// Where a parse failed (relative to the parsed text) and what was expected there.
pub(crate) fn error_position<R: RuleType>(err: &PestError<R>, words: &Words<R>) -> (usize, String) {
    match expected_from_attempts(err, words) {
        Some(found) => found,
        None => {
            let at = match err.location {
                InputLocation::Pos(p) => p,
                InputLocation::Span((s, _)) => s,
            };
            (at, expected_from_variant(&err.variant, words))
        }
    }
}

fn expected_from_variant<R: RuleType>(variant: &ErrorVariant<R>, words: &Words<R>) -> String {
    match variant {
        ErrorVariant::ParsingError { positives, .. } => {
            join_words(positives.iter().map(|r| (words.words)(*r).to_string()).collect())
        }
        ErrorVariant::CustomError { message } => message.clone(),
    }
}

/// What the parser expected at its furthest position, and that position: the rules it was in,
/// in words, and the punctuation it tried.
fn expected_from_attempts<R: RuleType>(err: &PestError<R>, words: &Words<R>) -> Option<(usize, String)> {
    let attempts = err.parse_attempts()?;
    let mut found: Vec<String> = Vec::new();
    for stack in attempts.call_stacks() {
        let rule = stack.deepest.get_rule().copied().or(stack.parent.filter(|p| (words.lexical)(*p)));
        if let Some(r) = rule {
            found.push((words.words)(r).to_string());
        }
    }
    for token in attempts.expected_tokens() {
        // Literal tokens display as themselves; ranges and built-ins hold letters.
        let text = token.to_string();
        let punctuation = !text.trim().is_empty() && !text.chars().any(|c| c.is_alphanumeric() || c == '_');
        if punctuation && !words.quiet_tokens.contains(&text.as_str()) {
            found.push(format!("`{text}`"));
        }
    }
    found.retain(|w| w != "something else");
    if found.iter().any(|w| w == "an expression") {
        found.retain(|w| !["`!`", "`(`", "`-`"].contains(&w.as_str()));
    }
    Some((attempts.max_position, join_words(found)))
}

/// Expected things, in the words users know, joined with commas and "or".
pub(crate) fn join_words(mut words: Vec<String>) -> String {
    words.sort_unstable();
    words.dedup();
    // Operators are many and say little one by one.
    let ops = words.iter().filter(|w| OPERATORS.contains(&w.as_str())).count();
    if ops > 2 {
        words.retain(|w| !OPERATORS.contains(&w.as_str()));
        words.push("an operator".to_string());
    }
    match words.as_slice() {
        [] => "something else".to_string(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

const OPERATORS: [&str; 13] =
    ["`||`", "`&&`", "`==`", "`!=`", "`<=`", "`>=`", "`<`", "`>`", "`+`", "`-`", "`*`", "`/`", "`%`"];
