//! `prodc`: the command-line tool over the compiler, engine, runtime and simulator.
//!
//! Exit codes (as ripgrep): 0 success (warnings allowed), 1 errors in the input, 2 usage or I/O
//! errors. All I/O of the project's libraries happens here.

mod clips_io;
mod clips_run;
mod diagnostics;
mod graph;
mod mission_run;
mod rules_run;
mod supervise;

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
    /// Check .rules files (and CLIPS .clp / .bat files) and report diagnostics.
    Check {
        /// The files to check; each is one program.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// `human` (rustc-style) or `json` (one object per line).
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
    /// Print a program as Graphviz DOT: the Rete network of its rules (the default), a task's
    /// state machine, or the task hierarchy.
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
    /// Compile a program into a file the runtime loads without the source.
    Compile {
        file: PathBuf,
        /// Where to write it.
        #[arg(short, long)]
        output: PathBuf,
        /// `binary` (the versioned container) or `json` (the same content, readable).
        #[arg(long, value_enum, default_value_t = Emit::Binary)]
        emit: Emit,
    },
    /// Run a program: with tasks, the whole system against the simulated robot, ending with a
    /// report; with `--facts` (or without tasks), its rules alone, printing the firing trace.
    Run {
        /// A `.rules` source or a file written by `prodc compile`.
        file: PathBuf,
        /// The scene's seed: 0 is the standard scene; others randomize the block's start
        /// (±5 cm), mass (0.05-0.2 kg) and friction (0.6-1.2).
        #[arg(long, default_value_t = 0, conflicts_with = "seeds")]
        seed: u64,
        /// A batch of seeds, `A..B` (B excluded): reports each run and the success rate.
        #[arg(long, value_parser = mission_run::parse_seeds)]
        seeds: Option<std::ops::Range<u64>>,
        /// A disturbance: `drop` knocks the block out of the gripper while it is carried.
        #[arg(long, value_enum)]
        disturb: Option<mission_run::DisturbName>,
        /// Slide the block across the table at this steady velocity, `X,Y,Z` in m/s.
        #[arg(long, value_parser = mission_run::parse_velocity, allow_hyphen_values = true)]
        block_velocity: Option<[f64; 3]>,
        /// Simulated seconds before the run is given up.
        #[arg(long, default_value_t = 20.0)]
        time_limit: f64,
        /// Write the run's JSON-lines trace here.
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Write pictures of the run into this folder: trajectories, and a timeline of task
        /// states and rule firings.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// A file of facts in the language's syntax (`template { slot: value }` ...), or, for a
        /// `.fct` file, in CLIPS's (`(template (slot value) ...)`).
        #[arg(long)]
        facts: Option<PathBuf>,
        /// Print only what the rules print and the number fired (no trace).
        #[arg(long)]
        quiet: bool,
        /// Also trace these, as CLIPS's `watch` does: facts, rules, activations.
        #[arg(long, value_enum, value_delimiter = ',')]
        watch: Vec<rules_run::WatchItem>,
        /// Show the partial matches of this rule after the run ("why did it not fire?").
        #[arg(long)]
        matches: Option<String>,
        /// Conflict-resolution strategy.
        #[arg(long, value_enum, default_value_t = rules_run::StrategyName::Depth)]
        strategy: rules_run::StrategyName,
        /// Stop after this many firings.
        #[arg(long)]
        limit: Option<u64>,
    },
    /// Execute a CLIPS batch file, printing what CLIPS 6.30 prints (`clips -f2 FILE`).
    Batch { file: PathBuf },
    /// The Supervisor's console: start the system (against the simulated robot) and query,
    /// send data to, terminate and start tasks, advancing simulated time by command.
    /// Commands come from `--script` or standard input; `help` lists them.
    Supervise {
        /// A `.rules` source or a file written by `prodc compile`.
        file: PathBuf,
        /// The scene's seed, as for `prodc run`.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Read the commands from this file instead of standard input.
        #[arg(long)]
        script: Option<PathBuf>,
        /// Write the session's JSON-lines trace here at the end.
        #[arg(long)]
        trace: Option<PathBuf>,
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
enum Emit {
    Binary,
    Json,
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
        Command::Compile { file, output, emit } => compile(&file, &output, emit),
        Command::Run {
            file,
            seed,
            seeds,
            disturb,
            block_velocity,
            time_limit,
            trace,
            plot,
            facts,
            quiet,
            watch,
            matches,
            strategy,
            limit,
        } => {
            let options = RunOptions { quiet, watch, matches, strategy, limit };
            let mission = mission_run::MissionRun {
                seeds: seeds.unwrap_or(seed..seed + 1),
                disturb,
                block_velocity,
                time_limit_s: time_limit,
                trace: trace.as_deref(),
                plot_dir: plot.as_deref(),
            };
            run(&file, facts.as_deref(), &options, &mission)
        }
        Command::Batch { file } => clips_batch(&file),
        Command::Supervise { file, seed, script, trace } => {
            supervise(&file, seed, script.as_ref(), trace.as_ref())
        }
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
        let diagnostics = match clips_kind(path) {
            Some(kind) => prodc_compiler::clips::check(file, sources.text(file), kind),
            None => prodc_compiler::check(file, sources.text(file)).diagnostics,
        };
        for d in &diagnostics {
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

/// Whether `path` is a CLIPS file, by its extension: a program (`.clp`) or a batch file (`.bat`).
fn clips_kind(path: &std::path::Path) -> Option<prodc_compiler::clips::FileKind> {
    use prodc_compiler::clips::FileKind;
    match path.extension()?.to_str()? {
        "clp" => Some(FileKind::Program),
        "bat" => Some(FileKind::Batch),
        _ => None,
    }
}

/// Reads a program: a compiled file (recognized by its header) or a source, which is checked;
/// on errors prints them and fails with `Failure::Input`.
fn load(path: &PathBuf) -> Result<prodc_ir::Program, Failure> {
    load_into(path, &mut Sources::default()).map(|(program, _)| program)
}

/// The Rete networks of a compiled program, decoded: the whole program's session and, by task,
/// each conscious task's.
#[derive(Default)]
struct Networks {
    program: Option<prodc_engine::NetworkImage>,
    tasks: Vec<Option<prodc_engine::NetworkImage>>,
}

/// [`load`], keeping the source in `sources` (so that files read later get other ids), and a
/// compiled file's networks (none for a source).
fn load_into(path: &PathBuf, sources: &mut Sources) -> Result<(prodc_ir::Program, Networks), Failure> {
    let bytes =
        std::fs::read(path).map_err(|e| Failure::Usage(format!("cannot read {}: {e}", path.display())))?;
    if bytes.starts_with(&prodc_ir::compiled::MAGIC) {
        // No source text: the program's spans have nothing to point at, but keep its file id.
        sources.add(path.display().to_string(), String::new());
        let fail = |e: String| {
            eprintln!("error: {}: {e}", path.display());
            Failure::Input
        };
        let compiled = prodc_ir::compiled::decode(&bytes).map_err(|e| fail(e.to_string()))?;
        let image = |b: &[u8]| match b {
            [] => Ok(None),
            b => prodc_engine::NetworkImage::from_bytes(b).map(Some),
        };
        let networks = Networks {
            program: image(&compiled.network).map_err(fail)?,
            tasks: compiled.task_networks.iter().map(|b| image(b)).collect::<Result<_, _>>().map_err(fail)?,
        };
        return Ok((compiled.program, networks));
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| Failure::Usage(format!("{} is not UTF-8 text", path.display())))?;
    let file = sources.add(path.display().to_string(), text);
    let checked = prodc_compiler::check(file, sources.text(file));
    for d in checked.diagnostics.iter().filter(|d| d.is_error()) {
        eprint!("{}", diagnostics::human(sources, d));
    }
    checked.program.map(|p| (p, Networks::default())).ok_or(Failure::Input)
}

/// `prodc compile`: the checked program and the Rete networks built from it (the whole
/// program's session, and each conscious task's), so that loading compiles no rule.
fn compile(path: &PathBuf, output: &PathBuf, emit: Emit) -> Result<(), Failure> {
    use prodc_engine::Session;
    let program = std::sync::Arc::new(load(path)?);
    let fail = |e: prodc_engine::EngineError| {
        eprintln!("error: {}: {e}", path.display());
        Failure::Input
    };
    let network = Session::new(program.clone()).map_err(fail)?.network_image();
    let mut tasks = Vec::new();
    for (i, task) in program.tasks.iter().enumerate() {
        tasks.push(match task.level {
            prodc_ir::Level::Conscious => Some(
                Session::for_task(program.clone(), prodc_ir::TaskId(i as u32)).map_err(fail)?.network_image(),
            ),
            _ => None,
        });
    }
    let bytes = match emit {
        Emit::Binary => prodc_ir::compiled::encode(&prodc_ir::compiled::Compiled {
            program: (*program).clone(),
            network: network.to_bytes(),
            task_networks: tasks.iter().map(|t| t.as_ref().map_or_else(Vec::new, |t| t.to_bytes())).collect(),
        }),
        Emit::Json => {
            // The images decoded, readable: what the binary form holds as engine bytes.
            let compiled = serde_json::json!({
                "program": &*program,
                "network": network,
                "task_networks": tasks,
            });
            let mut text = serde_json::to_string_pretty(&compiled).expect("programs serialize");
            text.push('\n');
            text.into_bytes()
        }
    };
    std::fs::write(output, bytes)
        .map_err(|e| Failure::Usage(format!("cannot write {}: {e}", output.display())))
}

struct RunOptions {
    quiet: bool,
    watch: Vec<rules_run::WatchItem>,
    matches: Option<String>,
    strategy: rules_run::StrategyName,
    limit: Option<u64>,
}

/// `prodc run`: the mission for a program with tasks, its rules alone otherwise or on `--facts`.
fn run(
    path: &PathBuf,
    facts: Option<&std::path::Path>,
    options: &RunOptions,
    mission: &mission_run::MissionRun<'_>,
) -> Result<(), Failure> {
    if path.extension().is_some_and(|e| e == "clp") {
        return clips_program(path, options.watch.contains(&rules_run::WatchItem::Rules));
    }
    let mut sources = Sources::default();
    let (program, networks) = load_into(path, &mut sources)?;
    if facts.is_some() || program.tasks.is_empty() {
        return run_rules(program, networks.program, sources, facts, options);
    }
    match mission_run::run(program, networks.tasks, mission) {
        Ok((text, all_succeeded)) => {
            print!("{text}");
            if all_succeeded { Ok(()) } else { Err(Failure::Input) }
        }
        Err(message) => {
            eprintln!("error: {message}");
            Err(Failure::Input)
        }
    }
}

/// The shell's output goes out as it is; any error makes the exit status 1.
fn clips_finish(shell: clips_run::Shell) -> Result<(), Failure> {
    print!("{}", shell.out);
    eprint!("{}", shell.err);
    let failed = shell.failed;
    // The process ends now, and the system takes its memory back at once: dropping the session
    // (every fact, token and index of the run, one by one) cost 3% of waltz's run. Nothing in
    // it holds a file or an unflushed writer.
    std::mem::forget(shell);
    if failed { Err(Failure::Input) } else { Ok(()) }
}

/// `prodc batch FILE.bat`: paths inside are relative to the working directory, as in CLIPS.
fn clips_batch(path: &std::path::Path) -> Result<(), Failure> {
    let mut shell = clips_run::Shell::new(PathBuf::new());
    shell.stream = true;
    shell.batch(path);
    clips_finish(shell)
}

/// `prodc run FILE.clp`: load, reset, run.
fn clips_program(path: &std::path::Path, watch_rules: bool) -> Result<(), Failure> {
    let mut shell = clips_run::Shell::new(PathBuf::new());
    shell.stream = true;
    shell.run_program(path, watch_rules);
    clips_finish(shell)
}

fn run_rules(
    mut program: prodc_ir::Program,
    network: Option<prodc_engine::NetworkImage>,
    mut sources: Sources,
    facts: Option<&std::path::Path>,
    options: &RunOptions,
) -> Result<(), Failure> {
    let mut extra = Vec::new();
    if let Some(facts_path) = facts {
        let text = read(&facts_path.to_path_buf())?;
        if facts_path.extension().is_some_and(|e| e == "fct") {
            extra = prodc_engine::clips_facts::read_facts(&text, &mut program).map_err(|e| {
                eprintln!("error: {}: {e}", facts_path.display());
                Failure::Input
            })?;
        }
        let file = sources.add(facts_path.display().to_string(), text);
        match prodc_compiler::parse_facts(&program, file, sources.text(file)) {
            _ if !extra.is_empty() => {}
            Ok((facts, symbols)) => {
                program.symbols = symbols;
                extra = facts.into_iter().map(|f| (f.template, f.slots)).collect();
            }
            Err(diags) => {
                for d in &diags {
                    eprint!("{}", diagnostics::human(&sources, d));
                }
                return Err(Failure::Input);
            }
        }
    }
    let job = rules_run::RulesRun {
        program,
        facts: extra,
        watch: &options.watch,
        quiet: options.quiet,
        strategy: options.strategy,
        limit: options.limit,
        matches: options.matches.as_deref(),
        network,
    };
    match rules_run::run(job) {
        Ok(text) => {
            print!("{text}");
            Ok(())
        }
        Err(message) => {
            eprintln!("error: {message}");
            Err(Failure::Input)
        }
    }
}

/// `prodc supervise`: exit 0 if every command succeeded, 1 if one failed (each error is shown
/// where it happened in the transcript).
fn supervise(
    path: &PathBuf,
    seed: u64,
    script: Option<&PathBuf>,
    trace: Option<&PathBuf>,
) -> Result<(), Failure> {
    use std::io::IsTerminal as _;
    let (program, networks) = load_into(path, &mut Sources::default())?;
    let mut console = supervise::Console::start(program, networks.tasks, seed).map_err(|message| {
        eprintln!("error: {message}");
        Failure::Input
    })?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let io = |e: std::io::Error| Failure::Usage(format!("cannot read or write the session: {e}"));
    let all_ok = match script {
        Some(p) => {
            let file = std::fs::File::open(p)
                .map_err(|e| Failure::Usage(format!("cannot read {}: {e}", p.display())))?;
            supervise::session(&mut console, std::io::BufReader::new(file), true, &mut out).map_err(io)?
        }
        None => {
            let stdin = std::io::stdin();
            let echo = !stdin.is_terminal();
            if !echo {
                print!("{}", supervise::HELP);
            }
            supervise::session(&mut console, stdin.lock(), echo, &mut out).map_err(io)?
        }
    };
    if let Some(p) = trace {
        std::fs::write(p, console.runtime().trace_jsonl())
            .map_err(|e| Failure::Usage(format!("cannot write {}: {e}", p.display())))?;
    }
    if all_ok { Ok(()) } else { Err(Failure::Input) }
}

fn graph(
    path: &PathBuf,
    task: Option<&str>,
    hierarchy: bool,
    svg: Option<&std::path::Path>,
) -> Result<(), Failure> {
    if clips_kind(path).is_some() {
        return clips_graph(path, task.is_some() || hierarchy, svg);
    }
    let (program, networks) = load_into(path, &mut Sources::default())?;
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
        None => {
            let program = std::sync::Arc::new(program);
            let session = match networks.program {
                Some(image) => prodc_engine::Session::from_image(program, image),
                None => prodc_engine::Session::new(program),
            }
            .map_err(|e| {
                eprintln!("error: {}: {e}", path.display());
                Failure::Input
            })?;
            graph::rete_dot(&session.network_description())
        }
    };
    print!("{text}");
    if let Some(out) = svg {
        render_svg(&text, out)?;
    }
    Ok(())
}

/// `prodc graph FILE.clp`: the Rete network of a CLIPS program's rules.
fn clips_graph(path: &std::path::Path, tasks: bool, svg: Option<&std::path::Path>) -> Result<(), Failure> {
    let refuse = |why: &str| {
        Err(Failure::Usage(format!(
            "{}: {why}; `prodc graph FILE.clp` draws a CLIPS program's Rete network",
            path.display()
        )))
    };
    if tasks {
        return refuse("a CLIPS program has no tasks");
    }
    if clips_kind(path) != Some(prodc_compiler::clips::FileKind::Program) {
        return refuse("a batch file runs commands");
    }
    let mut shell = clips_run::Shell::new(PathBuf::new());
    let network = shell.network_of(path);
    eprint!("{}", shell.err);
    let text = graph::rete_dot(&network.ok_or(Failure::Input)?);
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
