//! Codes reported by the front end: syntax (P01xx), names (P02xx), types and variables (P03xx).

use crate::diag::CodeInfo;

pub static CODES: &[CodeInfo] = &[];
