//! Parsing CLIPS text (grammar in `grammar/clips.pest`) into [`Form`]s, one top-level form at a
//! time: a syntax error ends only its form, and parsing resumes at the next line that starts
//! with `(`, where CLIPS programs start their constructs.

use std::cell::RefCell;

use pest::iterators::Pair;
use prodc_ir::{FileId, Span};

use super::ast::*;
use crate::diag::Diagnostic;
use crate::syntax::{self, Words};

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/clips.pest"]
struct ClipsParser;

type Node<'i> = Pair<'i, Rule>;

const WORDS: Words<Rule> =
    Words { words: rule_words, lexical: is_lexical, quiet_tokens: &[";", "\"", "?", "$?"] };

/// Parses every top-level form of `source`, reporting each syntax error (P0701).
pub(crate) fn parse(file: FileId, source: &str, diags: &mut Vec<Diagnostic>) -> Vec<Form> {
    let mut forms = Vec::new();
    let mut pos = skip_trivia(source, 0);
    while pos < source.len() {
        let rest = &source[pos..];
        match syntax::parse_detailed::<ClipsParser, _>(Rule::lone_form, rest) {
            Ok(mut pairs) => {
                let Some(node) =
                    pairs.next().and_then(|top| top.into_inner().find(|p| p.as_rule() == Rule::form))
                else {
                    break;
                };
                let end = pos + node.as_span().end();
                let builder = Builder { file, offset: pos, diags: RefCell::new(Vec::new()) };
                forms.push(builder.form(node));
                diags.extend(builder.diags.into_inner());
                pos = skip_trivia(source, end.max(pos + 1));
            }
            Err(err) => {
                let (at, expected) = syntax::error_position(&err, &WORDS);
                diags.push(syntax_error(file, source, pos + at, &expected));
                pos = skip_trivia(source, resync(source, pos + at));
            }
        }
    }
    forms
}

/// Builds the AST of one form; spans are relative to `offset`.
struct Builder {
    file: FileId,
    offset: usize,
    /// Literals that parse but cannot be represented (P0702).
    diags: RefCell<Vec<Diagnostic>>,
}

impl Builder {
    fn span(&self, node: &Node<'_>) -> Span {
        let s = node.as_span();
        Span::new(self.file, self.offset + s.start(), self.offset + s.end())
    }

    fn name(&self, node: Node<'_>) -> Name {
        Name { text: node.as_str().to_string(), span: self.span(&node) }
    }

    fn form(&self, node: Node<'_>) -> Form {
        let span = self.span(&node);
        let inner = node.into_inner().next().expect("grammar: a form has a body");
        let kind = match inner.as_rule() {
            Rule::deftemplate => FormKind::Deftemplate(self.deftemplate(inner)),
            Rule::deffacts => {
                let mut parts = inner.into_inner().skip(1);
                let name = self.name(parts.next().expect("grammar: deffacts name"));
                let facts = parts.filter(|p| p.as_rule() == Rule::sexpr).map(|p| self.sexpr(p)).collect();
                FormKind::Deffacts { name, facts }
            }
            Rule::defrule => FormKind::Defrule(self.defrule(inner)),
            Rule::defglobal => {
                let mut module = None;
                let mut globals = Vec::new();
                for p in inner.into_inner().skip(1) {
                    match p.as_rule() {
                        Rule::symbol => module = Some(self.name(p)),
                        Rule::global_assign => {
                            let mut parts = p.into_inner();
                            let node = parts.next().expect("grammar: global");
                            let span = self.span(&node);
                            // `?*name*` is the global `name`, as CLIPS names it.
                            let text =
                                node.as_str().trim_start_matches("?*").trim_end_matches('*').to_string();
                            let global = Name { text, span };
                            let value = self.sexpr(parts.next().expect("grammar: global value"));
                            globals.push((global, value));
                        }
                        _ => {}
                    }
                }
                FormKind::Defglobal { module, globals }
            }
            Rule::deffunction => {
                let mut parts = inner.into_inner().skip(1);
                let name = self.name(parts.next().expect("grammar: deffunction name"));
                let mut params = Vec::new();
                let mut body = Vec::new();
                for p in parts {
                    match p.as_rule() {
                        Rule::param => {
                            let v = p.into_inner().next().expect("grammar: a parameter variable");
                            let is_rest = v.as_rule() == Rule::multi_var;
                            let text = v.as_str().trim_start_matches('$').trim_start_matches('?').to_string();
                            let name = Name { text, span: self.span(&v) };
                            params.push(if is_rest { Param::Rest(name) } else { Param::Single(name) });
                        }
                        Rule::sexpr => body.push(self.sexpr(p)),
                        _ => {}
                    }
                }
                FormKind::Deffunction { name, params, body }
            }
            Rule::defmodule => {
                let mut parts = inner.into_inner().skip(1);
                let name = self.name(parts.next().expect("grammar: defmodule name"));
                let specs = parts.filter(|p| p.as_rule() == Rule::sexpr).map(|p| self.sexpr(p)).collect();
                FormKind::Defmodule { name, specs }
            }
            Rule::unsupported => {
                let keyword = self.name(inner.into_inner().next().expect("grammar: the construct keyword"));
                FormKind::Unsupported { keyword }
            }
            Rule::command => FormKind::Command(self.call_parts(span, inner.into_inner())),
            other => unreachable!("grammar: {other:?} is not a form"),
        };
        Form { kind, span }
    }

    fn deftemplate(&self, node: Node<'_>) -> Deftemplate {
        let mut parts = node.into_inner().skip(1);
        let name = self.name(parts.next().expect("grammar: deftemplate name"));
        let slots = parts
            .filter(|p| p.as_rule() == Rule::slot_spec)
            .map(|slot| {
                let span = self.span(&slot);
                let mut parts = slot.into_inner();
                let kind = parts.next().expect("grammar: slot kind").into_inner().next();
                let multi = kind.is_some_and(|k| k.as_rule() == Rule::kw_multislot);
                let name = self.name(parts.next().expect("grammar: slot name"));
                let facets = parts
                    .map(|facet| {
                        let mut parts = facet.into_inner();
                        let name = self.name(parts.next().expect("grammar: facet name"));
                        (name, parts.map(|p| self.sexpr(p)).collect())
                    })
                    .collect();
                SlotSpec { name, multi, facets, span }
            })
            .collect();
        Deftemplate { name, slots }
    }

    fn defrule(&self, node: Node<'_>) -> Defrule {
        let mut parts = node.into_inner().skip(1);
        let name = self.name(parts.next().expect("grammar: defrule name"));
        let mut rule = Defrule { name, salience: None, auto_focus: None, lhs: Vec::new(), rhs: Vec::new() };
        for p in parts {
            match p.as_rule() {
                Rule::declare => {
                    for property in p.into_inner().skip(1) {
                        let inner = property.into_inner().next().expect("grammar: a property");
                        let value = inner.into_inner().nth(1).expect("grammar: a property value");
                        match value.as_rule() {
                            Rule::sexpr => rule.salience = Some(self.sexpr(value)),
                            _ => rule.auto_focus = Some(self.name(value)),
                        }
                    }
                }
                Rule::ce => rule.lhs.push(self.ce(p)),
                Rule::sexpr => rule.rhs.push(self.sexpr(p)),
                _ => {}
            }
        }
        rule
    }

    fn ce(&self, node: Node<'_>) -> Ce {
        let inner = node.into_inner().next().expect("grammar: a conditional element");
        let span = self.span(&inner);
        let rule = inner.as_rule();
        // The keyword, then the nested elements.
        let nested = |b: &Builder, n: Node<'_>| -> Vec<Ce> {
            n.into_inner().filter(|p| p.as_rule() == Rule::ce).map(|p| b.ce(p)).collect()
        };
        match rule {
            Rule::assigned => {
                let mut parts = inner.into_inner();
                let var = parts.next().expect("grammar: the fact-address variable");
                let binding = Name { text: var.as_str()[1..].to_string(), span: self.span(&var) };
                let pattern = self.pattern(parts.next().expect("grammar: the pattern"));
                Ce::Pattern { binding: Some(binding), pattern, span }
            }
            Rule::pattern => Ce::Pattern { binding: None, pattern: self.pattern(inner), span },
            Rule::not_ce => {
                let mut all = nested(self, inner);
                Ce::Not(Box::new(all.remove(0)), span)
            }
            Rule::exists_ce => Ce::Exists(nested(self, inner), span),
            Rule::forall_ce => Ce::Forall(nested(self, inner), span),
            Rule::and_ce => Ce::And(nested(self, inner), span),
            Rule::or_ce => Ce::Or(nested(self, inner), span),
            Rule::logical_ce => Ce::Logical(nested(self, inner), span),
            Rule::test_ce => {
                let call =
                    inner.into_inner().find(|p| p.as_rule() == Rule::call).expect("grammar: test call");
                Ce::Test(Sexpr::Call(self.call(call)), span)
            }
            other => unreachable!("grammar: {other:?} is not a conditional element"),
        }
    }

    fn pattern(&self, node: Node<'_>) -> Pattern {
        let inner = node.into_inner().next().expect("grammar: a pattern");
        let template = inner.as_rule() == Rule::template_pattern;
        let mut parts = inner.into_inner();
        let relation = self.name(parts.next().expect("grammar: the relation"));
        self.check_relation(&relation);
        if template {
            let slots = parts
                .map(|slot| {
                    let mut parts = slot.into_inner();
                    let name = self.name(parts.next().expect("grammar: slot name"));
                    (name, parts.map(|c| self.constraint(c)).collect())
                })
                .collect();
            Pattern::Template { relation, slots }
        } else {
            Pattern::Ordered { relation, fields: parts.map(|c| self.constraint(c)).collect() }
        }
    }

    /// A relation named like a conditional element is a malformed element (`(not)`,
    /// `(test ?x)`): reported as what it is (P0701).
    fn check_relation(&self, relation: &Name) {
        let what = match relation.text.as_str() {
            "not" | "exists" | "and" | "or" | "logical" => "one or more conditional elements",
            "forall" => "two or more conditional elements",
            "test" => "one function call, like `(test (> ?x 1))`",
            _ => return,
        };
        self.diags.borrow_mut().push(
            Diagnostic::error("P0701", format!("`({} ...)` needs {what}", relation.text)).primary(
                relation.span,
                format!("`{}` is a conditional element, not a relation", relation.text),
            ),
        );
    }

    fn constraint(&self, node: Node<'_>) -> Constraint {
        let span = self.span(&node);
        let mut terms = Vec::new();
        let mut connectives = Vec::new();
        for p in node.into_inner() {
            match p.as_rule() {
                Rule::connective => {
                    connectives.push(if p.as_str() == "&" { Connective::And } else { Connective::Or })
                }
                _ => terms.push(self.term(p)),
            }
        }
        Constraint { terms, connectives, span }
    }

    fn term(&self, node: Node<'_>) -> Term {
        let span = self.span(&node);
        let mut negated = false;
        let mut kind = None;
        for p in node.into_inner() {
            kind = Some(match p.as_rule() {
                Rule::negation => {
                    negated = true;
                    continue;
                }
                Rule::predicate => TermKind::Predicate(self.call_of(p)),
                Rule::return_value => TermKind::ReturnValue(self.call_of(p)),
                Rule::multi_wild => TermKind::MultiWildcard,
                Rule::single_wild => TermKind::SingleWildcard,
                Rule::multi_var => TermKind::MultiVariable(p.as_str()[2..].to_string()),
                Rule::variable => TermKind::Variable(p.as_str()[1..].to_string()),
                Rule::constant => TermKind::Constant(self.constant(p)),
                other => unreachable!("grammar: {other:?} is not a term"),
            });
        }
        Term { negated, kind: kind.expect("grammar: a term has a body"), span }
    }

    /// The call inside `:(...)` or `=(...)`.
    fn call_of(&self, node: Node<'_>) -> Sexpr {
        Sexpr::Call(self.call(node.into_inner().next().expect("grammar: a call")))
    }

    fn call(&self, node: Node<'_>) -> Call {
        let span = self.span(&node);
        self.call_parts(span, node.into_inner())
    }

    fn call_parts<'i>(&self, span: Span, parts: impl Iterator<Item = Node<'i>>) -> Call {
        let mut parts = parts.peekable();
        let function = match parts.peek().map(|p| p.as_rule()) {
            // A list (`((?p person))`): no name, an empty one where it would be.
            Some(Rule::sexpr) | None => Name {
                text: String::new(),
                span: Span { start: span.start + 1, end: span.start + 1, ..span },
            },
            _ => self.name(parts.next().expect("grammar: the function name")),
        };
        Call { function, args: parts.map(|p| self.sexpr(p)).collect(), span }
    }

    fn sexpr(&self, node: Node<'_>) -> Sexpr {
        let inner = node.into_inner().next().expect("grammar: an s-expression");
        let span = self.span(&inner);
        let atom = match inner.as_rule() {
            Rule::call => return Sexpr::Call(self.call(inner)),
            Rule::global => Atom::Global(inner.as_str()[2..inner.as_str().len() - 1].to_string()),
            Rule::multi_wild => Atom::MultiWildcard,
            Rule::single_wild => Atom::SingleWildcard,
            Rule::multi_var => Atom::MultiVariable(inner.as_str()[2..].to_string()),
            Rule::variable => Atom::Variable(inner.as_str()[1..].to_string()),
            Rule::constant => self.constant(inner),
            other => unreachable!("grammar: {other:?} is not an s-expression"),
        };
        Sexpr::Atom(atom, span)
    }

    fn constant(&self, node: Node<'_>) -> Atom {
        let inner = node.into_inner().next().expect("grammar: a constant");
        let text = inner.as_str();
        let out_of_range = |what: &str| {
            self.diags.borrow_mut().push(
                Diagnostic::error("P0702", format!("the {what} `{text}` is out of range"))
                    .primary(self.span(&inner), "does not fit in 64 bits"),
            );
        };
        match inner.as_rule() {
            // CLIPS warns (`[SCANNER1] WARNING: Over or underflow of long long integer.`) and
            // takes the nearest integer there is.
            Rule::integer => text.parse().map(Atom::Int).unwrap_or_else(|_| {
                self.diags.borrow_mut().push(
                    Diagnostic::warning("P0702", format!("the integer `{text}` is out of range"))
                        .primary(self.span(&inner), "does not fit in 64 bits: read as the nearest that does"),
                );
                Atom::Int(if text.starts_with('-') { i64::MIN } else { i64::MAX })
            }),
            Rule::float => match text.parse::<f64>() {
                Ok(x) if x.is_finite() => Atom::Float(x),
                _ => {
                    out_of_range("float");
                    Atom::Float(0.0)
                }
            },
            Rule::string => Atom::Str(unescape(&text[1..text.len() - 1])),
            _ => Atom::Symbol(text.to_string()),
        }
    }
}

/// CLIPS strings escape only `\"` and `\\`; any other escaped character stands for itself.
fn unescape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            if let Some(next) = chars.next() {
                out.push(next);
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Skips whitespace and `;` comments.
fn skip_trivia(source: &str, mut pos: usize) -> usize {
    let bytes = source.as_bytes();
    while pos < bytes.len() {
        if bytes[pos].is_ascii_whitespace() || bytes[pos] == 0x0C {
            pos += 1;
        } else if bytes[pos] == b';' {
            pos = source[pos..].find('\n').map_or(source.len(), |n| pos + n);
        } else {
            break;
        }
    }
    pos
}

/// The start of the first line after `pos` that begins with `(`: where the next construct most
/// likely starts.
fn resync(source: &str, pos: usize) -> usize {
    let mut at = pos.min(source.len());
    while let Some(n) = source[at..].find('\n') {
        at += n + 1;
        if source[at..].starts_with('(') {
            return at;
        }
    }
    source.len()
}

fn syntax_error(file: FileId, source: &str, at: usize, expected: &str) -> Diagnostic {
    let at = skip_trivia(source, at).min(source.len());
    let rest = &source[at..];
    let token: String = match rest.chars().next() {
        None => String::new(),
        Some(c) if "()&|~\"".contains(c) => c.to_string(),
        Some(_) => rest.chars().take_while(|c| !c.is_whitespace() && !"()&|~;\"".contains(*c)).collect(),
    };
    let found = if token.is_empty() { "end of file".to_string() } else { format!("`{token}`") };
    let end = (at + token.len().max(1)).min(source.len()).max(at);
    if at >= source.len() && (expected.is_empty() || expected == "something else") {
        // Pest names nothing when a string or a list runs to the end of the file.
        Diagnostic::error("P0701", "unexpected end of file: a construct is not closed")
            .primary(Span::new(file, at, end), "the file ends here")
            .help("look for a missing `)` or an unterminated string (`\"`) above")
    } else {
        let expected = if expected.is_empty() { "something else" } else { expected };
        Diagnostic::error("P0701", format!("expected {expected}, found {found}"))
            .primary(Span::new(file, at, end), format!("expected {expected}"))
    }
}

fn is_lexical(rule: Rule) -> bool {
    use Rule::*;
    matches!(
        rule,
        symbol | variable | multi_var | single_wild | multi_wild | global | integer | float | string | arrow
    ) || rule_words(rule).starts_with('`')
}

fn rule_words(rule: Rule) -> &'static str {
    use Rule::*;
    match rule {
        form | lone_form => "a construct (`(deftemplate ...)`, `(defrule ...)`, ...)",
        symbol => "a symbol",
        variable | param => "a variable (`?x`)",
        multi_var => "a multifield variable (`$?x`)",
        single_wild => "`?`",
        multi_wild => "`$?`",
        global => "a global variable (`?*x*`)",
        integer | float => "a number",
        string | comment => "a string",
        constant => "a constant",
        sexpr | call => "an expression",
        arrow => "`=>`",
        ce | pattern | template_pattern | ordered_pattern => "a conditional element",
        slot_spec => "a slot (`(slot name)` or `(multislot name)`)",
        slot_kind => "`slot` or `multislot`",
        facet => "a facet (`(type ...)`, `(default ...)`, ...)",
        slot_constraint => "a slot constraint (`(slot value)`)",
        constraint | term => "a constraint",
        connective => "`&` or `|`",
        declare => "`(declare ...)`",
        property => "a rule property (`(salience N)` or `(auto-focus TRUE)`)",
        global_assign => "a global assignment (`?*x* = value`)",
        kw_deftemplate => "`deftemplate`",
        kw_deffacts => "`deffacts`",
        kw_defrule => "`defrule`",
        kw_defglobal => "`defglobal`",
        kw_deffunction => "`deffunction`",
        kw_defmodule => "`defmodule`",
        kw_slot => "`slot`",
        kw_multislot => "`multislot`",
        kw_declare => "`declare`",
        kw_salience => "`salience`",
        kw_auto_focus => "`auto-focus`",
        kw_not => "`not`",
        kw_exists => "`exists`",
        kw_forall => "`forall`",
        kw_and => "`and`",
        kw_or => "`or`",
        kw_logical => "`logical`",
        kw_test => "`test`",
        EOI => "end of file",
        _ => "something else",
    }
}
