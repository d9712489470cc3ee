//! `prodc-compiler`: the front end. Parses `.rules` text (grammar in `grammar/rules.pest`),
//! resolves names, checks types, lowers to `prodc-ir`, then validates the program (task state
//! machines, the paper's communication rule, rule overlaps and decision-table gaps).
//!
//! Does no I/O (callers hand it source text and print its diagnostics) and knows nothing of
//! execution. Parsing never panics on any input: every problem is a coded [`Diagnostic`].

pub mod diag;
mod front_codes;
mod lower;
mod parse;
pub mod validate;

pub use diag::{Diagnostic, Label, Severity};
use prodc_ir::{Fact, FileId, Program, Symbols};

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

fn sort(diagnostics: &mut [Diagnostic]) {
    diagnostics.sort_by_key(|d| (d.span().file, d.span().start, d.code));
}
