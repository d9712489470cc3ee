//! The CLIPS front end: CLIPS 6 programs (`.clp`) and batch files (`.bat`), parsed with their
//! own grammar (`grammar/clips.pest`) and checked with the same kind of coded diagnostics as
//! `.rules` files (P07xx). Lowering into the shared IR, engine and agenda comes next (issue 6);
//! this module now reads the whole CLIPS subset prodc targets and says what it cannot run.
//!
//! Like the rest of the compiler it does no I/O and knows nothing of execution.

pub mod ast;
mod codes;
pub mod lower;
mod parse;
mod specificity;

pub use codes::CODES;
pub use lower::{
    ClipsInfo, Defined, IMPLIED_SLOT, INITIAL_FACT, IO_FUNCTIONS, Lowered, fact_values, lower, module_named,
    redefinable,
};

use prodc_ir::FileId;

use crate::diag::Diagnostic;
use ast::{Form, FormKind};

/// A CLIPS file, parsed: its forms and every diagnostic, sorted by position.
#[derive(Debug)]
pub struct Parsed {
    pub forms: Vec<Form>,
    pub diagnostics: Vec<Diagnostic>,
}

/// What a file holds: a program is constructs only (as CLIPS's `load` wants), a batch file may
/// also hold commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Program,
    Batch,
}

/// Parses a CLIPS file and reports syntax errors (P0701, P0702), commands in a program file
/// (P0703) and constructs prodc does not run (P0704).
pub fn parse(file: FileId, source: &str, kind: FileKind) -> Parsed {
    let mut diagnostics = Vec::new();
    let forms = parse::parse(file, source, &mut diagnostics);
    for form in &forms {
        match &form.kind {
            FormKind::Unsupported { keyword } => diagnostics.push(
                Diagnostic::error("P0704", format!("`{}` is not supported", keyword.text))
                    .primary(keyword.span, unsupported_why(&keyword.text))
                    .help("prodc runs CLIPS's rule language: templates, facts, rules, functions, globals, modules"),
            ),
            FormKind::Command(call) if kind == FileKind::Program => diagnostics.push(
                Diagnostic::error("P0703", format!("`({})` is a command, not a construct", call.function.text))
                    .primary(call.function.span, "a program file holds constructs only")
                    .help("commands such as `(reset)` and `(run)` go in a batch file: `prodc batch FILE.bat`"),
            ),
            _ => {}
        }
    }
    diagnostics.sort_by_key(|d| (d.span().file, d.span().start, d.code));
    Parsed { forms, diagnostics }
}

/// Parses a CLIPS file and lowers its constructs: every diagnostic `prodc check` reports,
/// sorted by position (syntax, unsupported constructs, and what lowering finds: unbound
/// variables, unknown slots and functions, features not supported yet).
pub fn check(file: FileId, source: &str, kind: FileKind) -> Vec<Diagnostic> {
    let parsed = parse(file, source, kind);
    let mut diagnostics = parsed.diagnostics;
    if !diagnostics.iter().any(Diagnostic::is_error) {
        let forms: Vec<&Form> = parsed.forms.iter().collect();
        diagnostics.extend(lower(&forms, &[], prodc_ir::Symbols::default(), &Default::default()).diagnostics);
    }
    diagnostics.sort_by_key(|d| (d.span().file, d.span().start, d.code));
    diagnostics
}

fn unsupported_why(keyword: &str) -> &'static str {
    match keyword {
        "defgeneric" | "defmethod" => "generic functions are not supported",
        _ => "COOL (the CLIPS Object-Oriented Language) is not supported",
    }
}
