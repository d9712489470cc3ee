//! `prodc`: the command-line tool over the compiler, engine, runtime and simulator.
//!
//! Exit codes (as ripgrep): 0 success (warnings allowed), 1 errors in the input, 2 usage or I/O
//! errors. All I/O of the project's libraries happens here.

mod diagnostics;
mod graph;

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use diagnostics::Sources;

#[derive(Parser)]
#[command(name = "prodc", version, about = "Production rules and task state machines for robot behaviour")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check .rules files and report diagnostics.
    Check {
        /// The files to check; each is one program.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// `human` (rustc-style) or `json` (one object per line).
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
    /// Print a program as Graphviz DOT: a task's state machine, or the task hierarchy.
    Graph {
        file: PathBuf,
        /// The task whose state machine to draw.
        #[arg(long, conflicts_with = "hierarchy")]
        task: Option<String>,
        /// Draw the task hierarchy: parents, children, events between peers, messages.
        #[arg(long)]
        hierarchy: bool,
        /// Also render the graph to this SVG file with Graphviz's `dot`.
        #[arg(long)]
        svg: Option<PathBuf>,
    },
    /// Print a JSON-lines trace (from `prodc run --trace`) readably.
    Trace {
        file: PathBuf,
        /// Keep only what concerns this task (as sender, receiver or subject).
        #[arg(long)]
        task: Option<String>,
    },
    /// Print the long explanation of a diagnostic code, like `P0301`.
    Explain { code: String },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    Human,
    Json,
}

/// What ended a command that did not succeed.
enum Failure {
    /// Errors in the input, already reported.
    Input,
    /// A usage or I/O error, with its message.
    Usage(String),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { files, format } => check(&files, format),
        Command::Explain { code } => explain(&code),
        Command::Trace { file, task } => {
            read(&file).map(|text| print!("{}", prodc_runtime::render_trace(&text, task.as_deref())))
        }
        Command::Graph { file, task, hierarchy, svg } => {
            graph(&file, task.as_deref(), hierarchy, svg.as_deref())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input) => ExitCode::from(1),
        Err(Failure::Usage(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}

fn read(path: &PathBuf) -> Result<String, Failure> {
    std::fs::read_to_string(path).map_err(|e| Failure::Usage(format!("cannot read {}: {e}", path.display())))
}

fn check(files: &[PathBuf], format: Format) -> Result<(), Failure> {
    let mut sources = Sources::default();
    let mut errors = 0;
    let mut warnings = 0;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for path in files {
        let text = read(path)?;
        let file = sources.add(path.display().to_string(), text);
        let checked = prodc_compiler::check(file, sources.text(file));
        for d in &checked.diagnostics {
            if d.is_error() {
                errors += 1;
            } else {
                warnings += 1;
            }
            let rendered = match format {
                Format::Human => diagnostics::human(&sources, d),
                Format::Json => diagnostics::json(&sources, d) + "\n",
            };
            out.write_all(rendered.as_bytes()).map_err(|e| Failure::Usage(format!("cannot write: {e}")))?;
        }
    }
    if format == Format::Human {
        let summary = match (errors, warnings) {
            (0, 0) => format!("checked {} file(s): no problems", files.len()),
            (e, w) => format!("checked {} file(s): {e} error(s), {w} warning(s)", files.len()),
        };
        eprintln!("{summary}");
    }
    if errors > 0 { Err(Failure::Input) } else { Ok(()) }
}

/// Reads and checks one program; on errors prints them and fails with `Failure::Input`.
fn load(path: &PathBuf) -> Result<prodc_ir::Program, Failure> {
    let mut sources = Sources::default();
    let file = sources.add(path.display().to_string(), read(path)?);
    let checked = prodc_compiler::check(file, sources.text(file));
    for d in checked.diagnostics.iter().filter(|d| d.is_error()) {
        eprint!("{}", diagnostics::human(&sources, d));
    }
    checked.program.ok_or(Failure::Input)
}

fn graph(
    path: &PathBuf,
    task: Option<&str>,
    hierarchy: bool,
    svg: Option<&std::path::Path>,
) -> Result<(), Failure> {
    let program = load(path)?;
    let text = match task {
        Some(name) => {
            let id = program.task_by_name(name).ok_or_else(|| {
                let known: Vec<&str> = program.tasks.iter().map(|t| t.name.as_str()).collect();
                Failure::Usage(format!(
                    "no task `{name}` in {}; its tasks are: {}",
                    path.display(),
                    known.join(", ")
                ))
            })?;
            graph::task_dot(&program, id)
        }
        None if hierarchy => graph::hierarchy_dot(&program),
        None => return Err(Failure::Usage("say which graph: `--task NAME` or `--hierarchy`".into())),
    };
    print!("{text}");
    if let Some(out) = svg {
        render_svg(&text, out)?;
    }
    Ok(())
}

/// Renders DOT text to SVG with Graphviz, when it is installed.
fn render_svg(dot: &str, out: &std::path::Path) -> Result<(), Failure> {
    use std::process::{Command, Stdio};
    let mut child =
        Command::new("dot").args(["-Tsvg", "-o"]).arg(out).stdin(Stdio::piped()).spawn().map_err(|e| {
            Failure::Usage(format!("cannot run Graphviz `dot` (is graphviz installed?): {e}"))
        })?;
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(dot.as_bytes())
        .map_err(|e| Failure::Usage(format!("cannot feed `dot`: {e}")))?;
    let status = child.wait().map_err(|e| Failure::Usage(format!("`dot` failed: {e}")))?;
    if status.success() { Ok(()) } else { Err(Failure::Usage(format!("`dot` exited with {status}"))) }
}

fn explain(code: &str) -> Result<(), Failure> {
    match prodc_compiler::diag::explain(code) {
        Some(info) => {
            println!("{}: {}\n\n{}", info.code, info.title, info.explanation);
            Ok(())
        }
        None => Err(Failure::Usage(format!("no diagnostic code `{code}`; codes look like P0301"))),
    }
}
