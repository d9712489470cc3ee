//! `prodc supervise FILE`: the Supervisor's console. It starts the whole system as `prodc run`
//! does (Supervisor, TMDB, nodes, TOP, children; the simulated robot behind the control tasks)
//! and then takes commands, one per line, from a script or the terminal: look at the TMDB,
//! query a task, send it data, terminate it, start it again, and advance simulated time.
//!
//! Time moves only when told to (`run 2s`), so a session is as deterministic as `prodc run`:
//! the same program, seed and commands give the same transcript.

use std::fmt::Write as _;
use std::io::BufRead;
use std::sync::Arc;

use prodc_ir::{FileId, Program, SignalKind};
use prodc_runtime::{Runtime, TraceKind, concerns, render_entry};
use prodc_sim::bind::SharedRig;
use prodc_sim::mission::{MissionOptions, start_system};

pub const HELP: &str = "\
commands (one per line; `#` starts a comment):
  tasks                           the TMDB: every task's level, parent, node, state, status
  query TASK                      one task's TMDB row and its variables
  send TASK EVENT {field: value}  the Supervisor sends an event; its ack is shown when it comes
  terminate TASK                  cancel a task and its subtree
  start TASK                      start a stopped task again, with its subtree
  run DURATION                    advance simulated time (250ms, 2s, 1min) and show what happened
  trace [TASK]                    the whole trace so far, or what concerns TASK
  time                            the simulated time
  help                            this list
  quit                            end the session (end of input does too)
";

/// The running system and what the console has already shown of it.
pub struct Console {
    rt: Runtime,
    rig: SharedRig,
    /// Trace entries up to here have been summarized by `run`.
    shown: usize,
    /// Supervisor acks up to here have been shown.
    acks_shown: usize,
}

impl Console {
    /// Starts the system on the scene of `seed`, as `prodc run` does; `task_networks` are a
    /// compiled program's task sessions' images (empty: built from the rules).
    pub fn start(
        program: Program,
        task_networks: Vec<Option<prodc_engine::NetworkImage>>,
        seed: u64,
    ) -> Result<Console, String> {
        let options =
            MissionOptions { seed, task_networks: Arc::new(task_networks), ..MissionOptions::default() };
        let (rt, rig) = start_system(Arc::new(program), &options).map_err(|e| e.to_string())?;
        Ok(Console { rt, rig, shown: 0, acks_shown: 0 })
    }

    pub fn runtime(&self) -> &Runtime {
        &self.rt
    }

    /// Runs one command line; returns what to print, or the error the command met.
    pub fn execute(&mut self, line: &str) -> Result<String, String> {
        let line = line.split_once('#').map_or(line, |(code, _)| code).trim();
        let (word, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let rest = rest.trim();
        match word {
            "" => Ok(String::new()),
            "help" => Ok(HELP.to_string()),
            "tasks" => Ok(self.rt.tmdb().render()),
            "time" => Ok(format!("t = {}\n", seconds(self.rt.now_us()))),
            "query" => self.query(one_name(word, rest)?),
            "send" => self.send(rest),
            "terminate" => {
                self.rt.terminate(one_name(word, rest)?).map_err(|e| e.to_string())?;
                Ok(self.news())
            }
            "start" => {
                let name = one_name(word, rest)?;
                self.rt.start_task(name).map_err(|e| e.to_string())?;
                Ok(self.news())
            }
            "run" => {
                let ms = prodc_compiler::parse_duration(rest).ok_or_else(|| {
                    format!("`run` takes a duration, like `run 500ms` or `run 2s`; got `{rest}`")
                })?;
                let until = self.rt.now_us().saturating_add(ms.saturating_mul(1000));
                self.rt.run_until(until).map_err(|e| e.to_string())?;
                Ok(self.news())
            }
            "trace" if rest.is_empty() => Ok(self.trace(None)),
            "trace" => {
                let name = one_name(word, rest)?;
                if self.rt.query(name).is_none() {
                    return Err(self.unknown_task(name));
                }
                Ok(self.trace(Some(name)))
            }
            other => Err(format!("unknown command `{other}`; `help` lists the commands")),
        }
    }

    fn query(&self, name: &str) -> Result<String, String> {
        let record = self.rt.query(name).ok_or_else(|| self.unknown_task(name))?;
        let program = self.rt.program();
        let mut out = String::new();
        let _ = writeln!(out, "task      {}", record.name);
        let _ = writeln!(out, "level     {}", record.level);
        let _ = writeln!(out, "parent    {}", record.parent.as_deref().unwrap_or("-"));
        let _ = writeln!(
            out,
            "children  {}",
            if record.children.is_empty() { "-".into() } else { record.children.join(", ") }
        );
        let _ = writeln!(out, "node      {}", record.node);
        let _ = writeln!(out, "state     {}", record.state.as_deref().unwrap_or("-"));
        let _ = writeln!(out, "status    {:?}", record.status);
        let _ = writeln!(out, "activity  {}", seconds(record.last_activity_us));
        let _ = writeln!(out, "restarts  {}", record.restarts);
        if let Some(why) = &record.failure {
            let _ = writeln!(out, "failure   {why}");
        }
        let task = program.task(program.task_by_name(name).expect("the TMDB names program tasks"));
        for var in &task.vars {
            if let Some(value) = self.rt.task_var(name, &var.name) {
                let _ = writeln!(out, "self.{} = {}", var.name, value.display(&**program));
            }
        }
        Ok(out)
    }

    /// `send TASK EVENT {field: value, ...}`.
    fn send(&mut self, rest: &str) -> Result<String, String> {
        let usage = "`send` takes a task and an event: `send LOOK Lock { target: vec(0.3, 0.0, 0.1) }`";
        let (to, literal) = rest.split_once(char::is_whitespace).ok_or(usage)?;
        if self.rt.query(to).is_none() {
            return Err(self.unknown_task(to));
        }
        let program = Arc::clone(self.rt.program());
        let parsed = prodc_compiler::parse_signal(&program, FileId(0), literal.trim(), SignalKind::Event)
            .map_err(|diags| {
                diags.iter().map(|d| format!("[{}] {}", d.code, d.message)).collect::<Vec<_>>().join("; ")
            })?;
        if parsed.symbols.len() > program.symbols.len() {
            return Err("the event names a symbol the program never uses: no task could match it".into());
        }
        let event = program.signal(parsed.signal).name.clone();
        let id = self.rt.send(to, &event, parsed.args).map_err(|e| e.to_string())?;
        Ok(format!("sent {event} to {to} as request #{id}\n{}", self.news()))
    }

    /// What happened since the last look: the entries a supervisor watches (state changes,
    /// status changes, failures, refusals, rule firings, acks to the Supervisor).
    fn news(&mut self) -> String {
        let program = Arc::clone(self.rt.program());
        let mut out = String::new();
        let entries = &self.rt.trace()[self.shown..];
        let mut quiet = 0;
        for entry in entries {
            let watched = matches!(
                entry.what,
                TraceKind::State { .. }
                    | TraceKind::Running
                    | TraceKind::Failed { .. }
                    | TraceKind::ChildFailed { .. }
                    | TraceKind::Restart { .. }
                    | TraceKind::Cancelled
                    | TraceKind::Terminated
                    | TraceKind::Refused { .. }
                    | TraceKind::Fired { .. }
                    | TraceKind::Timeout { .. }
                    | TraceKind::Print { .. }
            );
            if watched {
                out.push_str(&render_entry(entry));
                out.push('\n');
            } else {
                quiet += 1;
            }
        }
        self.shown = self.rt.trace().len();
        for ack in &self.rt.supervisor_acks()[self.acks_shown..] {
            let args: Vec<String> = ack.args.iter().map(|v| v.display(&*program).to_string()).collect();
            let _ = writeln!(
                out,
                "ack {} from {} for request #{}{}",
                program.signal(ack.signal).name,
                program.task(ack.from).name,
                ack.request,
                if args.is_empty() { String::new() } else { format!(" ({})", args.join(", ")) }
            );
        }
        self.acks_shown = self.rt.supervisor_acks().len();
        let block = self.rig.borrow().scene().block_state().position;
        let _ = writeln!(
            out,
            "t = {}: {quiet} more trace entries (events, acks, messages: `trace`); block at ({:.3}, {:.3}, {:.3})",
            seconds(self.rt.now_us()),
            block[0],
            block[1],
            block[2]
        );
        out
    }

    fn trace(&self, task: Option<&str>) -> String {
        let entries = self.rt.trace().iter().filter(|e| task.is_none_or(|t| concerns(e, t)));
        entries.map(|e| render_entry(e) + "\n").collect()
    }

    fn unknown_task(&self, name: &str) -> String {
        let names = self.rt.tmdb().records().iter().map(|r| r.name.as_str());
        match prodc_compiler::diag::did_you_mean(name, names) {
            Some(close) => format!("no task `{name}`; did you mean `{close}`?"),
            None => format!("no task `{name}`; `tasks` lists them"),
        }
    }
}

fn one_name<'a>(command: &str, rest: &'a str) -> Result<&'a str, String> {
    match rest.split_whitespace().collect::<Vec<_>>()[..] {
        [name] => Ok(name),
        _ => Err(format!("`{command}` takes one task name, like `{command} LOOK`")),
    }
}

fn seconds(us: u64) -> String {
    format!("{}.{:03} s", us / 1_000_000, (us / 1000) % 1000)
}

/// Runs a session over `input`; echoes each command after a prompt when `echo` (a script or a
/// pipe, so the transcript reads as a dialogue). Returns whether every command succeeded.
pub fn session(
    console: &mut Console,
    input: impl BufRead,
    echo: bool,
    out: &mut dyn std::io::Write,
) -> std::io::Result<bool> {
    let mut all_ok = true;
    if !echo {
        write!(out, "prodc> ")?;
        out.flush()?;
    }
    for line in input.lines() {
        let line = line?;
        if echo {
            writeln!(out, "prodc> {line}")?;
        }
        let trimmed = line.trim();
        if trimmed == "quit" || trimmed == "exit" {
            break;
        }
        match console.execute(&line) {
            Ok(text) => write!(out, "{text}")?,
            Err(message) => {
                all_ok = false;
                writeln!(out, "error: {message}")?;
            }
        }
        if !echo {
            write!(out, "prodc> ")?;
            out.flush()?;
        }
    }
    Ok(all_ok)
}
