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

use std::borrow::Cow;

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
    let read = match kind {
        FileKind::Program => Cow::Borrowed(source),
        FileKind::Batch => batch_text(source),
    };
    let forms = parse::parse(file, &read, &mut diagnostics);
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

/// What CLIPS 6.30 reads of a batch file: after each top-level item (a command or construct, or
/// a stray token), it drops the rest of the line the item ends on, so `(reset) (run)` on one
/// line only resets. The dropped parts are blanked, the text kept at its length, so that spans
/// still point into the file. A form that starts on a dropped part and goes on to later lines
/// leaves those lines to be read as they come, as in CLIPS.
pub fn batch_text(source: &str) -> Cow<'_, str> {
    let bytes = source.as_bytes();
    let mut blanked: Option<Vec<u8>> = None;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            c if c.is_ascii_whitespace() => i += 1,
            b';' => i = line_end(bytes, i),
            _ => {
                let end = item_end(bytes, i);
                let line = line_end(bytes, end);
                if bytes[end..line].iter().any(|c| !c.is_ascii_whitespace()) {
                    let text = blanked.get_or_insert_with(|| bytes.to_vec());
                    text[end..line].fill(b' ');
                }
                i = line;
            }
        }
    }
    match blanked {
        // Whole lines' ends were replaced by spaces: still UTF-8.
        Some(text) => Cow::Owned(String::from_utf8(text).expect("blanking keeps UTF-8")),
        None => Cow::Borrowed(source),
    }
}

/// The index of the newline that ends the line `at` is on (the text's length on the last).
fn line_end(bytes: &[u8], at: usize) -> usize {
    bytes[at..].iter().position(|&c| c == b'\n').map_or(bytes.len(), |p| at + p)
}

/// The index just past the top-level item starting at `start`: a parenthesized form (strings
/// and comments inside it skipped), a string, a stray `)`, or an atom.
fn item_end(bytes: &[u8], start: usize) -> usize {
    let string_end = |mut i: usize| {
        // `i` is past the opening quote; a backslash escapes the next character.
        while i < bytes.len() {
            match bytes[i] {
                b'\\' => i += 2,
                b'"' => return i + 1,
                _ => i += 1,
            }
        }
        bytes.len()
    };
    match bytes[start] {
        b'(' => {
            let (mut depth, mut i) = (0usize, start);
            while i < bytes.len() {
                match bytes[i] {
                    b'(' => depth += 1,
                    b')' => {
                        depth -= 1;
                        if depth == 0 {
                            return i + 1;
                        }
                    }
                    b'"' => {
                        i = string_end(i + 1);
                        continue;
                    }
                    b';' => {
                        i = line_end(bytes, i);
                        continue;
                    }
                    _ => {}
                }
                i += 1;
            }
            bytes.len()
        }
        b'"' => string_end(start + 1),
        b')' => start + 1,
        _ => {
            let delimiter = |c: &u8| c.is_ascii_whitespace() || b"()\";".contains(c);
            bytes[start..].iter().position(delimiter).map_or(bytes.len(), |p| start + p)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::batch_text;

    #[test]
    fn batch_text_drops_what_follows_an_item_on_its_line() {
        let cases = [
            ("(reset) (run)\n(facts)\n", "(reset)      \n(facts)\n"),
            ("(a \"x) (y\" ;c)\n b) (c)\n(d)", "(a \"x) (y\" ;c)\n b)    \n(d)"),
            ("foo (a)\n\")\" (b)\n) (c)", "foo    \n\")\"    \n)    "),
            ("(a) ; comment\n(b)\n", "(a)          \n(b)\n"),
            ("(a)\n  (b)  \n", "(a)\n  (b)  \n"),
            // The rest of a dropped form is read as it comes: an atom, then a dropped `)`.
            ("(a) (b\n c)\n", "(a)   \n c \n"),
            ("(a \"é\") \"ü\"\n", "(a \"é\")     \n"),
        ];
        for (text, read) in cases {
            assert_eq!(batch_text(text), read, "{text:?}");
        }
    }
}
