//! Parsing: source text to pest parse trees, one item at a time, with recovery.
//!
//! A syntax error ends only the item it is in: the parser skips to the next line that starts
//! (unindented) with an item keyword or a doc comment and carries on, so one mistake does not
//! hide the next.

use pest::Parser as _;
use pest::error::Error as PestError;
use pest::iterators::Pair;
use prodc_ir::{FileId, Span};

use crate::diag::Diagnostic;
use crate::syntax::{self, Words};

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/rules.pest"]
pub(crate) struct RulesParser;

/// A parse tree node; its spans are relative to `Parsed::offset`.
pub(crate) type Node<'i> = Pair<'i, Rule>;

/// An item that parsed, with the byte offset of the text it was parsed from.
pub(crate) struct ParsedItem<'i> {
    pub node: Node<'i>,
    pub offset: usize,
}

/// The items of a file that parsed, and the names of those that did not: uses of those names
/// are not reported again as unknown.
pub(crate) struct Parsed<'i> {
    pub items: Vec<ParsedItem<'i>>,
    pub broken_names: Vec<String>,
}

const ITEM_KEYWORDS: [&str; 10] =
    ["enum", "template", "extern", "event", "ack", "message", "facts", "rule", "table", "task"];

/// Parses a `.rules` file into its items, reporting every syntax error it can find.
pub(crate) fn parse_items<'i>(file: FileId, source: &'i str, diags: &mut Vec<Diagnostic>) -> Parsed<'i> {
    parse_sequence(file, source, Rule::lone_item, diags)
}

/// Parses a facts file (fact literals, one after another).
pub(crate) fn parse_facts<'i>(file: FileId, source: &'i str, diags: &mut Vec<Diagnostic>) -> Parsed<'i> {
    parse_sequence(file, source, Rule::lone_fact, diags)
}

fn parse_sequence<'i>(file: FileId, source: &'i str, rule: Rule, diags: &mut Vec<Diagnostic>) -> Parsed<'i> {
    let mut items = Vec::new();
    let mut broken_names = Vec::new();
    let mut pos = skip_trivia(source, 0);
    while pos < source.len() {
        let rest = &source[pos..];
        match syntax::parse_detailed::<RulesParser, _>(rule, rest) {
            Ok(mut pairs) => {
                let Some(node) =
                    pairs.next().and_then(|top| top.into_inner().find(|p| p.as_rule() != Rule::EOI))
                else {
                    break;
                };
                let end = pos + node.as_span().end();
                items.push(ParsedItem { node, offset: pos });
                // An item always consumes at least its keyword; guard against a zero-width match.
                pos = skip_trivia(source, end.max(next_char(source, pos)));
            }
            Err(err) => {
                let (at, expected) = error_position(&err);
                let at = pos + at;
                diags.push(syntax_error(file, source, at, &expected));
                broken_names.extend(item_name(rest));
                pos = skip_trivia(source, resync(source, at.max(next_char(source, pos))));
            }
        }
    }
    Parsed { items, broken_names }
}

/// Parses one signal literal, `Name` or `Name { field: value, ... }`, which must be the whole
/// text.
pub(crate) fn parse_signal<'i>(
    file: FileId,
    source: &'i str,
    diags: &mut Vec<Diagnostic>,
) -> Option<Node<'i>> {
    match syntax::parse_detailed::<RulesParser, _>(Rule::lone_signal, source) {
        Ok(mut pairs) => {
            pairs.next().and_then(|top| top.into_inner().find(|p| p.as_rule() == Rule::signal_literal))
        }
        Err(err) => {
            let (at, expected) = error_position(&err);
            diags.push(syntax_error(file, source, at, &expected));
            None
        }
    }
}

/// Whether `text` is exactly one duration literal (`250ms`, `1.5s`, `2min`).
pub(crate) fn is_duration(text: &str) -> bool {
    RulesParser::parse(Rule::duration, text).is_ok_and(|mut p| p.next().is_some_and(|d| d.as_str() == text))
}

/// The byte offset of the character after the one at `pos`.
fn next_char(source: &str, pos: usize) -> usize {
    pos + source[pos..].chars().next().map_or(1, char::len_utf8)
}

/// The name an item declares: the word after its keyword (`task LOOK` -> `LOOK`).
fn item_name(text: &str) -> Option<String> {
    let mut rest = text;
    while rest.starts_with("///") {
        rest = rest.find('\n').map_or("", |n| rest[n + 1..].trim_start());
    }
    let mut words = rest.split(|c: char| !(c.is_alphanumeric() || c == '_')).filter(|w| !w.is_empty());
    match words.next()? {
        "extern" => words.nth(1),
        _ => words.next(),
    }
    .map(str::to_string)
}

/// Skips whitespace and `//` comments (not `///` docs, which belong to the next item).
fn skip_trivia(source: &str, mut pos: usize) -> usize {
    let bytes = source.as_bytes();
    while pos < bytes.len() {
        if bytes[pos].is_ascii_whitespace() {
            pos += 1;
        } else if source[pos..].starts_with("//") && !source[pos..].starts_with("///") {
            pos = source[pos..].find('\n').map_or(source.len(), |n| pos + n);
        } else {
            break;
        }
    }
    pos
}

/// The start of the first line after `pos` that begins, unindented, with an item keyword or a
/// doc comment: where the next item most likely starts.
fn resync(source: &str, pos: usize) -> usize {
    let mut line_start = match source[pos.min(source.len())..].find('\n') {
        Some(n) => pos + n + 1,
        None => return source.len(),
    };
    while line_start < source.len() {
        let line = &source[line_start..];
        let starts_item = line.starts_with("///")
            || ITEM_KEYWORDS.iter().any(|kw| {
                line.strip_prefix(kw)
                    .is_some_and(|after| !after.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
            });
        if starts_item {
            return line_start;
        }
        line_start = match line.find('\n') {
            Some(n) => line_start + n + 1,
            None => return source.len(),
        };
    }
    source.len()
}

/// How syntax errors of `.rules` files name what was expected.
const WORDS: Words<Rule> =
    Words { words: rule_words, lexical: is_lexical, quiet_tokens: &["//", "///", "\"", "?"] };

fn error_position(err: &PestError<Rule>) -> (usize, String) {
    syntax::error_position(err, &WORDS)
}

/// Rules that stand for one token: an attempt inside them is an attempt at them.
fn is_lexical(rule: Rule) -> bool {
    use Rule::*;
    matches!(rule, ident | name | variable | int | float | boolean | duration | string | salience | doc)
        || rule_words(rule).starts_with('`')
}

fn syntax_error(file: FileId, source: &str, at: usize, expected: &str) -> Diagnostic {
    // Lookaheads can leave the furthest position on the space before the offending token, or,
    // for a keyword used as a name, just after the keyword.
    let mut at = skip_trivia(source, at);
    if expected.contains("a name") {
        let before = source[..at].trim_end();
        let word_start = before.rfind(|c: char| !(c.is_alphanumeric() || c == '_')).map_or(0, |i| i + 1);
        if RESERVED.contains(&&before[word_start..]) {
            at = word_start;
        }
    }
    let found = describe_found(source, at);
    let word = source[at..]
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .map(char::len_utf8)
        .sum::<usize>();
    let first = source[at..].chars().next().map_or(0, char::len_utf8);
    let end = (at + word.max(first)).min(source.len());
    let expected = if expected.is_empty() { "something else" } else { expected };
    let mut diag = Diagnostic::error("P0101", format!("expected {expected}, found {found}"))
        .primary(Span::new(file, at, end), format!("expected {expected}"));
    if let Some(help) = syntax_help(source, at, expected) {
        diag = diag.help(help);
    }
    diag
}

fn describe_found(source: &str, at: usize) -> String {
    let rest = &source[at..];
    match rest.chars().next() {
        None => "end of file".to_string(),
        Some(c) if c.is_alphanumeric() || c == '_' || c == '?' => {
            let word: String =
                rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '?').collect();
            format!("`{word}`")
        }
        Some(c) => format!("`{c}`"),
    }
}

/// The words `ident` refuses (the grammar's `reserved`).
const RESERVED: [&str; 19] = [
    "enum", "template", "extern", "event", "ack", "message", "facts", "rule", "table", "task", "when",
    "then", "not", "exists", "test", "true", "false", "self", "data",
];

fn syntax_help(source: &str, at: usize, expected: &str) -> Option<String> {
    let rest = &source[at..];
    let word: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
    if expected.contains("a name") && RESERVED.contains(&word.as_str()) {
        return Some(format!("`{word}` is a keyword and cannot be used as a name"));
    }
    let before = source[..at].trim_end();
    if !before.is_empty() && before.ends_with(|c: char| c.is_alphanumeric() || c == ')' || c == '}') {
        let line_before = before.rsplit('\n').next().unwrap_or("");
        if line_before.trim_start().starts_with(|c: char| c.is_alphabetic()) && source[..at].ends_with('\n') {
            return Some("is a `;` missing at the end of the previous line?".to_string());
        }
    }
    None
}

fn rule_words(rule: Rule) -> &'static str {
    use Rule::*;
    match rule {
        item | lone_item => {
            "an item (`enum`, `template`, `extern fn`, `event`, `ack`, `message`, `facts`, `rule`, `table` or `task`)"
        }
        doc => "a doc comment",
        ident | symbol_ref => "a name",
        name | type_ref => "a name",
        variable => "a variable (`?name`)",
        int | salience => "an integer",
        float => "a number",
        boolean => "`true` or `false`",
        string | string_inner => "a string",
        duration => "a duration (like `250ms` or `2s`)",
        expr => "an expression",
        condition | pattern_ce => "a condition (a pattern, `not`, `exists` or `test`)",
        action => {
            "an action (`insert`, `modify`, `retract`, `rewrite`, `send`, `ack`, `post`, `call`, `print`, `set` or `halt`)"
        }
        task_member => {
            "a task member (`level`, `parent`, `children`, `var`, `register`, `on`, `state`, `rule`, ...)"
        }
        state_member => "`entry` or a transition (`on`, `after`, `done`)",
        transition => "a transition",
        trigger | event_t => "an event name, `ack`, `message`, `timeout` or `failed`",
        constraint => "a slot constraint (like `slot: value`)",
        constraint_op => "`:` or a comparison",
        slot_def => "a slot (`name: type`)",
        slot_init => "a slot value (`name: value`)",
        variant => "an enum variant",
        param => "a parameter",
        level => "`conscious`, `unconscious` or `control`",
        state_kind => "`state` or `primitive`",
        fact => "a fact (`template { slot: value }`)",
        component => "`.`",
        op_or => "`||`",
        op_and => "`&&`",
        op_eq => "`==`",
        op_ne => "`!=`",
        op_le => "`<=`",
        op_ge => "`>=`",
        op_lt => "`<`",
        op_gt => "`>`",
        op_add => "`+`",
        op_sub | op_neg => "`-`",
        op_mul => "`*`",
        op_div => "`/`",
        op_rem => "`%`",
        op_not => "`!`",
        EOI => "end of file",
        kw_enum => "`enum`",
        kw_template => "`template`",
        kw_extern => "`extern`",
        kw_fn => "`fn`",
        kw_event => "`event`",
        kw_ack => "`ack`",
        kw_message => "`message`",
        kw_timeout => "`timeout`",
        kw_facts => "`facts`",
        kw_rule => "`rule`",
        kw_salience => "`salience`",
        kw_when => "`when`",
        kw_then => "`then`",
        kw_table => "`table`",
        kw_not => "`not`",
        kw_exists => "`exists`",
        kw_test => "`test`",
        kw_insert => "`insert`",
        kw_logical => "`logical`",
        kw_modify => "`modify`",
        kw_retract => "`retract`",
        kw_rewrite => "`rewrite`",
        kw_send => "`send`",
        kw_to => "`to`",
        kw_post => "`post`",
        kw_call => "`call`",
        kw_print => "`print`",
        kw_set => "`set`",
        kw_self => "`self`",
        kw_data => "`data`",
        kw_halt => "`halt`",
        kw_task => "`task`",
        kw_level => "`level`",
        kw_conscious => "`conscious`",
        kw_unconscious => "`unconscious`",
        kw_control => "`control`",
        kw_parent => "`parent`",
        kw_children => "`children`",
        kw_accepts => "`accepts`",
        kw_posts => "`posts`",
        kw_register => "`register`",
        kw_restart => "`restart`",
        kw_never => "`never`",
        kw_binding => "`binding`",
        kw_var => "`var`",
        kw_initial => "`initial`",
        kw_on => "`on`",
        kw_state => "`state`",
        kw_primitive => "`primitive`",
        kw_entry => "`entry`",
        kw_if => "`if`",
        kw_after => "`after`",
        kw_done => "`done`",
        kw_failed => "`failed`",
        _ => "something else",
    }
}
