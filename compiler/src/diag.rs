//! Diagnostics: what the front end and the validator report, with codes, spans and help.
//!
//! Rendering (rustc-style text, JSON lines) belongs to the binary; this module only holds the
//! data and the registry of codes with their long explanations (`prodc explain CODE`).

use prodc_ir::Span;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

/// A span with a message. The first label of a diagnostic is its primary one.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Label {
    pub span: Span,
    pub message: String,
    pub primary: bool,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagnostic {
    /// `P` and four digits; see [`CODES`].
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    pub labels: Vec<Label>,
    /// A fix, when one is known.
    pub help: Option<String>,
    /// Extra facts (witness facts of an overlap, uncovered combinations, ...).
    pub notes: Vec<String>,
    /// Of a CLIPS program: what CLIPS 6.30 prints on its standard output for the same error,
    /// for a shell that prints what CLIPS prints (`prodc batch`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clips: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(code, Severity::Error, message)
    }

    pub fn warning(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(code, Severity::Warning, message)
    }

    fn new(code: &'static str, severity: Severity, message: impl Into<String>) -> Diagnostic {
        debug_assert!(explain(code).is_some(), "diagnostic code {code} is not registered");
        Diagnostic {
            code,
            severity,
            message: message.into(),
            labels: Vec::new(),
            help: None,
            notes: Vec::new(),
            clips: None,
        }
    }

    /// Records what CLIPS prints for this error (see `clips`).
    pub fn clips_says(mut self, text: impl Into<String>) -> Diagnostic {
        self.clips = Some(text.into());
        self
    }

    /// Adds the primary label (call it first).
    pub fn primary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label { span, message: message.into(), primary: true });
        self
    }

    pub fn secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label { span, message: message.into(), primary: false });
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    pub fn note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// The primary span (the whole-file start when there is no label).
    pub fn span(&self) -> Span {
        self.labels.first().map(|l| l.span).unwrap_or_default()
    }
}

/// A registered diagnostic code.
#[derive(Clone, Copy, Debug)]
pub struct CodeInfo {
    pub code: &'static str,
    /// One line: what the code means.
    pub title: &'static str,
    /// The long explanation, with an example and the fix.
    pub explanation: &'static str,
}

/// Every code, in order. Ranges: P01xx syntax, P02xx names, P03xx types and variables,
/// P04xx task state machines, P05xx the communication rule and the hierarchy, P06xx rule
/// analysis, P07xx the CLIPS front end.
pub fn codes() -> impl Iterator<Item = &'static CodeInfo> {
    crate::front_codes::CODES.iter().chain(crate::validate::CODES.iter()).chain(crate::clips::CODES.iter())
}

/// The registered code `code`, if any.
pub fn explain(code: &str) -> Option<&'static CodeInfo> {
    codes().find(|c| c.code.eq_ignore_ascii_case(code))
}

/// The candidate closest to `name`, when one is close enough to be a likely typo.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(&name.to_lowercase(), &c.to_lowercase()), c))
        .filter(|(score, _)| *score > 0.8)
        // Ties go to the alphabetically first name, whatever order the candidates came in.
        .max_by(|a, b| a.0.total_cmp(&b.0).then_with(|| b.1.cmp(a.1)))
        .map(|(_, c)| c)
}
