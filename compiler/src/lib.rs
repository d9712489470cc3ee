//! `prodc-compiler`: the front end. Parses `.rules` text (grammar in `grammar/rules.pest`),
//! resolves names, checks types, lowers to `prodc-ir`, then validates the program (task state
//! machines, the paper's communication rule, rule overlaps and decision-table gaps).
//!
//! Does no I/O (callers hand it source text and print its diagnostics) and knows nothing of
//! execution. Parsing never panics on any input: every problem is a coded [`Diagnostic`].

pub mod clips;
pub mod diag;
mod front_codes;
mod lower;
mod parse;
mod syntax;
pub mod validate;

pub use diag::{Diagnostic, Label, Severity};
use prodc_ir::{Fact, FileId, Program, SignalId, SignalKind, Symbols, Value};

/// The result of checking one file.
#[derive(Debug)]
pub struct Checked {
    /// The program, when the file has no errors (warnings allowed).
    pub program: Option<Program>,
    /// Every diagnostic, sorted by position.
    pub diagnostics: Vec<Diagnostic>,
}

impl Checked {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Parses, lowers and validates one `.rules` file.
pub fn check(file: FileId, source: &str) -> Checked {
    let mut diagnostics = Vec::new();
    let parsed = parse::parse_items(file, source, &mut diagnostics);
    let program = lower::lower(file, &parsed, &mut diagnostics);
    let program = if diagnostics.iter().any(Diagnostic::is_error) {
        None
    } else {
        diagnostics.extend(validate::validate(&program));
        (!diagnostics.iter().any(Diagnostic::is_error)).then_some(program)
    };
    sort(&mut diagnostics);
    Checked { program, diagnostics }
}

/// Checks a file and returns its program, or every diagnostic if it has errors.
pub fn compile(file: FileId, source: &str) -> Result<Program, Vec<Diagnostic>> {
    let checked = check(file, source);
    checked.program.ok_or(checked.diagnostics)
}

/// Reads a facts file (fact literals of `program`'s templates). Returns the facts and the
/// program's symbol table extended with the symbols the facts introduce.
pub fn parse_facts(
    program: &Program,
    file: FileId,
    source: &str,
) -> Result<(Vec<Fact>, Symbols), Vec<Diagnostic>> {
    let mut diagnostics = Vec::new();
    let parsed = parse::parse_facts(file, source, &mut diagnostics);
    let (facts, symbols) = lower::lower_facts(program, file, &parsed.items, &mut diagnostics);
    if diagnostics.iter().any(Diagnostic::is_error) {
        sort(&mut diagnostics);
        Err(diagnostics)
    } else {
        Ok((facts, symbols))
    }
}

/// A signal written by hand (`Lock { target: vec(0.3, 0.0, 0.1) }`, or `Home` with no fields):
/// what a tool such as `prodc supervise` sends to a task.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalLiteral {
    pub signal: SignalId,
    /// Every field's value, in declaration order; fields not written take their defaults.
    pub args: Vec<Value>,
    /// The program's symbol table, extended with the symbols the literal introduces (a symbol
    /// the program does not have can match nothing in it).
    pub symbols: Symbols,
}

/// Reads one signal literal of `program`'s signals of `kind`; the text must hold nothing else.
pub fn parse_signal(
    program: &Program,
    file: FileId,
    source: &str,
    kind: SignalKind,
) -> Result<SignalLiteral, Vec<Diagnostic>> {
    let mut diagnostics = Vec::new();
    let lowered = parse::parse_signal(file, source, &mut diagnostics)
        .and_then(|node| lower::lower_signal(program, file, node, kind, &mut diagnostics));
    match lowered {
        Some((signal, args, symbols)) if !diagnostics.iter().any(Diagnostic::is_error) => {
            Ok(SignalLiteral { signal, args, symbols })
        }
        _ => {
            sort(&mut diagnostics);
            Err(diagnostics)
        }
    }
}

/// The milliseconds a duration written as the language writes it (`250ms`, `1.5s`, `2min`)
/// stands for; `None` if the text is not one duration or is out of range.
pub fn parse_duration(text: &str) -> Option<u64> {
    if parse::is_duration(text) { lower::duration_ms(text) } else { None }
}

fn sort(diagnostics: &mut [Diagnostic]) {
    diagnostics.sort_by_key(|d| (d.span().file, d.span().start, d.code));
}
