//! The validator: checks on a lowered [`Program`] that need whole-program knowledge — task
//! state machines (P04xx), the paper's communication rule and the hierarchy (P05xx), and rule
//! analysis over enum and bool slots (P06xx). Like naga's validator, it runs on the IR, after
//! name resolution and type checking have succeeded.

use prodc_ir::Program;

use crate::diag::{CodeInfo, Diagnostic};

/// Codes reported by the validator.
pub static CODES: &[CodeInfo] = &[];

/// Every diagnostic the validator finds in `program`, in source order.
pub fn validate(_program: &Program) -> Vec<Diagnostic> {
    Vec::new()
}
