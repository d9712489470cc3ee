//! `prodc-compiler`: the front end. Parses `.rules` text (grammar in `grammar/rules.pest`),
//! resolves names, checks types and the paper's communication rule, and lowers to `prodc-ir`.
//!
//! Does no I/O (callers hand it source text and print its diagnostics) and knows nothing of
//! execution.

pub mod diag;
mod front_codes;
pub mod validate;

pub use diag::{Diagnostic, Label, Severity};
