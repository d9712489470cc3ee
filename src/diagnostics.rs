//! Rendering diagnostics: rustc-style text (through codespan-reporting) and JSON lines.

use codespan_reporting::diagnostic::{
    Diagnostic as Report, Label as ReportLabel, LabelStyle, Severity as ReportSeverity,
};
use codespan_reporting::files::{Files as _, SimpleFiles};
use codespan_reporting::term;
use prodc_compiler::{Diagnostic, Severity};
use prodc_ir::FileId;
use serde::Serialize;

/// The source files of one run, numbered as the compiler's `FileId`s.
#[derive(Default)]
pub struct Sources {
    files: SimpleFiles<String, String>,
    count: u32,
}

impl Sources {
    pub fn add(&mut self, name: String, text: String) -> FileId {
        self.files.add(name, text);
        self.count += 1;
        FileId(self.count - 1)
    }

    pub fn text(&self, file: FileId) -> &str {
        self.files.get(file.index()).map(|f| f.source().as_str()).unwrap_or("")
    }

    pub fn name(&self, file: FileId) -> &str {
        self.files.get(file.index()).map(|f| f.name().as_str()).unwrap_or("")
    }

    /// 1-based line and column of a byte offset.
    fn line_col(&self, file: u32, byte: u32) -> (usize, usize) {
        match self.files.location(file as usize, byte as usize) {
            Ok(loc) => (loc.line_number, loc.column_number),
            Err(_) => (1, 1),
        }
    }
}

/// The rustc-style rendering of one diagnostic.
pub fn human(sources: &Sources, diag: &Diagnostic) -> String {
    let severity = match diag.severity {
        Severity::Error => ReportSeverity::Error,
        Severity::Warning => ReportSeverity::Warning,
    };
    // Labels into a file whose text is not at hand (a compiled program) are left out.
    let labels = diag
        .labels
        .iter()
        .filter(|l| l.span.end as usize <= sources.text(FileId(l.span.file)).len())
        .map(|l| {
            let style = if l.primary { LabelStyle::Primary } else { LabelStyle::Secondary };
            ReportLabel::new(style, l.span.file as usize, l.span.range()).with_message(l.message.clone())
        })
        .collect();
    let mut notes: Vec<String> = diag.notes.iter().map(|n| format!("note: {n}")).collect();
    if let Some(help) = &diag.help {
        notes.push(format!("help: {help}"));
    }
    let report = Report::new(severity)
        .with_code(diag.code)
        .with_message(diag.message.clone())
        .with_labels(labels)
        .with_notes(notes);
    let config = term::Config::default();
    term::emit_into_string(&config, &sources.files, &report)
        .unwrap_or_else(|e| format!("{}: {e}\n", diag.message))
}

#[derive(Serialize)]
struct JsonSpan {
    start: u32,
    end: u32,
    line: usize,
    column: usize,
    end_line: usize,
    end_column: usize,
}

#[derive(Serialize)]
struct JsonLabel {
    #[serde(flatten)]
    span: JsonSpan,
    message: String,
    primary: bool,
}

#[derive(Serialize)]
struct JsonDiagnostic<'a> {
    code: &'a str,
    severity: Severity,
    message: &'a str,
    file: &'a str,
    span: JsonSpan,
    labels: Vec<JsonLabel>,
    help: Option<&'a str>,
    notes: &'a [String],
}

/// One diagnostic as one line of JSON.
pub fn json(sources: &Sources, diag: &Diagnostic) -> String {
    let span_of = |s: prodc_ir::Span| {
        let (line, column) = sources.line_col(s.file, s.start);
        let (end_line, end_column) = sources.line_col(s.file, s.end);
        JsonSpan { start: s.start, end: s.end, line, column, end_line, end_column }
    };
    let primary = diag.span();
    let out = JsonDiagnostic {
        code: diag.code,
        severity: diag.severity,
        message: &diag.message,
        file: sources.name(FileId(primary.file)),
        span: span_of(primary),
        labels: diag
            .labels
            .iter()
            .map(|l| JsonLabel { span: span_of(l.span), message: l.message.clone(), primary: l.primary })
            .collect(),
        help: diag.help.as_deref(),
        notes: &diag.notes,
    };
    serde_json::to_string(&out).expect("diagnostics serialize")
}
