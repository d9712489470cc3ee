//! `prodc batch FILE.bat` and `prodc run FILE.clp`: a CLIPS 6.30 shell over the CLIPS front end
//! and the engine. It keeps the environment's constructs, lowers them into one program when a
//! command needs it, and prints what CLIPS prints (`-f2` batch mode: no echo of commands, no
//! return values): `printout` to `t`, listings, watch output, statistics, `Defining` lines on
//! `load`.
//!
//! Fact indices are CLIPS's: `f-0` is `initial-fact`, asserted first, so an index is the
//! engine's time tag minus one (a modify makes a new index, as in CLIPS 6.30).

use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use prodc_compiler::clips::ast::{Atom, Call, Form, FormKind, Sexpr};
use prodc_compiler::clips::{self, ClipsInfo, FileKind};
use prodc_engine::{
    EngineError, Host, MatchFailure, Session, StopReason, Strategy, TOP_LEVEL, TraceEvent, Watch,
};
use prodc_ir::eval::{Effect, EvalError};
use prodc_ir::funcs::write_value;
use prodc_ir::{ModuleId, Program, RuleId, Span, Symbols, TemplateId, Value};

use crate::clips_io;
use crate::diagnostics::{self, Sources};

/// What `(watch ...)` turns on.
#[derive(Clone, Copy, Debug)]
struct Watching {
    facts: bool,
    rules: bool,
    activations: bool,
    statistics: bool,
    compilations: bool,
    focus: bool,
    globals: bool,
}

/// The lowered environment and its session.
struct Built {
    session: Session,
    program: Arc<Program>,
    info: ClipsInfo,
    /// By rule: its salience and the shape of its activations (`ClipsInfo::shapes`).
    rules: Vec<(i32, Vec<bool>)>,
}

pub struct Shell {
    sources: Sources,
    forms: Vec<Form>,
    implied: Vec<String>,
    built: Option<Built>,
    /// The session a `(clear)` dropped, until the next one is built: what CLIPS keeps across a
    /// clear comes from it (`Session::take_settings_from`).
    cleared: Option<Session>,
    dirty: bool,
    watch: Watching,
    strategy: Strategy,
    /// Standard output so far (the caller prints it).
    pub out: String,
    /// Diagnostics and run-time errors, for standard error.
    pub err: String,
    pub failed: bool,
    exited: bool,
    /// Where relative paths in `load` and `load-facts` start.
    dir: PathBuf,
    /// Write the output to stdout as it comes (after each command, and during long runs),
    /// instead of keeping it in `out`.
    pub stream: bool,
    gensym_and_symbols: Symbols,
    /// Diagnostics already shown: the environment is lowered again when it grows.
    reported: HashSet<String>,
    /// CLIPS's current module: where top-level commands look (`(agenda)`, `(facts)`), changed
    /// by `defmodule`, `focus`, `set-current-module`, `reset` and `run`.
    current_module: String,
    /// The files `open` named, for every session built.
    routers: clips_io::Shared,
}

/// Where rule firings send their effects: `printout` to its router (`clips_io::route`).
/// During a run, it also samples `watch statistics` and writes long output out as it grows.
struct Output<'a> {
    out: &'a mut String,
    symbols: &'a Symbols,
    routers: &'a clips_io::Shared,
    stats: Option<&'a mut Statistics>,
    /// Whether output is written to stdout as it comes (`Shell::stream`).
    stream: bool,
}

impl<'a> Output<'a> {
    fn new(out: &'a mut String, symbols: &'a Symbols, routers: &'a clips_io::Shared) -> Output<'a> {
        Output { out, symbols, routers, stats: None, stream: false }
    }
}

impl Host for Output<'_> {
    fn effect(&mut self, effect: Effect) -> Result<(), String> {
        if let Effect::Write { router, parts } = effect {
            clips_io::route(self.out, self.routers, &router, &parts, self.symbols);
        }
        Ok(())
    }

    fn fired(&mut self, session: &Session) {
        if let Some(stats) = self.stats.as_deref_mut() {
            stats.sample(session);
        }
        if self.stream && self.out.len() > 1 << 16 {
            write_out(self.out);
        }
    }
}

/// What `(watch statistics)` reports of a run: CLIPS 6.30 samples the fact and activation
/// counts before the run and after each firing, and prints each mean rounded over those
/// `fired + 1` samples.
#[derive(Default)]
struct Statistics {
    sum_facts: usize,
    max_facts: usize,
    sum_acts: usize,
    max_acts: usize,
}

impl Statistics {
    fn sample(&mut self, session: &Session) {
        let (f, a) = (session.fact_count(), session.agenda_len());
        self.sum_facts += f;
        self.max_facts = self.max_facts.max(f);
        self.sum_acts += a;
        self.max_acts = self.max_acts.max(a);
    }
}

/// Writes `out` to stdout and empties it.
fn write_out(out: &mut String) {
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    let _ = stdout.write_all(out.as_bytes());
    let _ = stdout.flush();
    out.clear();
}

/// What CLIPS prints for an evaluation error (`[PRODC] ...` for one it has no message of).
fn clips_message(error: &EvalError) -> String {
    match error {
        EvalError::DivisionByZero(f) => format!("[PRNTUTIL7] Attempt to divide by zero in {f} function."),
        EvalError::Domain(f) => format!("[EMATHFUN1] Domain error for {f} function."),
        EvalError::ArgumentOverflow(f) => format!("[EMATHFUN2] Argument overflow for {f} function."),
        EvalError::Singularity(f) => format!("[EMATHFUN3] Singularity at asymptote in {f} function."),
        EvalError::FormatFlag(c) => {
            format!("[IOFUN3] Invalid format flag \"%{c}\" specified in format function.")
        }
        EvalError::Argument { func, position, expected } => {
            format!(
                "[ARGACCES5] Function {} expected argument #{position} to be of type {expected}",
                func.name()
            )
        }
        // The shell's own host functions (`clips_io`) fail with CLIPS's messages.
        EvalError::Host(message) if message.starts_with('[') => message.clone(),
        error => format!("[PRODC] {error}"),
    }
}

/// With watch output on, effects are printed from the trace, in order with the rest.
struct Silent;

impl Host for Silent {
    fn effect(&mut self, _: Effect) -> Result<(), String> {
        Ok(())
    }
}

impl Shell {
    pub fn new(dir: PathBuf) -> Shell {
        Shell {
            sources: Sources::default(),
            forms: Vec::new(),
            implied: Vec::new(),
            built: None,
            cleared: None,
            dirty: true,
            watch: Watching {
                facts: false,
                rules: false,
                activations: false,
                statistics: false,
                compilations: true,
                focus: false,
                globals: false,
            },
            strategy: Strategy::Depth,
            out: String::new(),
            err: String::new(),
            failed: false,
            exited: false,
            dir,
            stream: false,
            gensym_and_symbols: Symbols::default(),
            reported: HashSet::new(),
            current_module: "MAIN".into(),
            routers: Default::default(),
        }
    }

    /// With `stream`, hands the output so far to stdout.
    fn flush_out(&mut self) {
        if self.stream && !self.out.is_empty() {
            write_out(&mut self.out);
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() { p.to_path_buf() } else { self.dir.join(p) }
    }

    /// Reads and parses a file, reporting its diagnostics; `None` if it cannot be read.
    fn parse_file(&mut self, path: &Path, kind: FileKind) -> Option<Vec<Form>> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) => {
                self.error(format!("cannot read {}: {e}", path.display()));
                return None;
            }
        };
        let file = self.sources.add(path.display().to_string(), text);
        let parsed = clips::parse(file, self.sources.text(file), kind);
        for d in &parsed.diagnostics {
            self.report(&diagnostics::human(&self.sources, d));
            self.failed |= d.is_error();
        }
        Some(parsed.forms)
    }

    /// A file a command cannot open (`file` as the command names it): CLIPS's message on
    /// standard output, the reason on standard error.
    fn unopenable(&mut self, function: &str, file: &str, reason: &str) {
        let _ = writeln!(self.out, "[ARGACCES2] Function {function} was unable to open file {file}.");
        self.error(format!("`({function})` cannot open {file}: {reason}"));
    }

    fn error(&mut self, message: impl std::fmt::Display) {
        self.report(&format!("error: {message}\n"));
        self.failed = true;
    }

    /// Standard error's text. Streaming, it goes out at once, after the output so far, so that
    /// a diagnostic shows beside what the batch printed before it.
    fn report(&mut self, text: &str) {
        if self.stream {
            use std::io::Write as _;
            self.flush_out();
            let _ = std::io::stderr().lock().write_all(text.as_bytes());
        } else {
            self.err.push_str(text);
        }
    }

    /// Executes a batch file: constructs are defined, commands run, until `(exit)`.
    pub fn batch(&mut self, path: &Path) {
        let Some(forms) = self.parse_file(path, FileKind::Batch) else { return };
        for form in forms {
            if self.exited {
                break;
            }
            match &form.kind {
                FormKind::Command(call) => {
                    let call = call.clone();
                    self.command(&call);
                    self.flush_out();
                }
                FormKind::Unsupported { .. } => {}
                _ => self.define(form),
            }
        }
    }

    /// `(load FILE)`, `(reset)`, `(run)`: what `prodc run FILE.clp` does.
    pub fn run_program(&mut self, path: &Path, watch_rules: bool) {
        self.watch.compilations = false;
        self.watch.rules = watch_rules;
        self.load(path);
        if !self.failed {
            self.reset();
            self.run(None);
        }
    }

    /// The Rete network of a program's constructs (`prodc graph FILE.clp`): loaded, not run.
    pub fn network_of(&mut self, path: &Path) -> Option<prodc_engine::NetworkDescription> {
        self.watch.compilations = false;
        self.load(path);
        if self.failed || !self.ensure_built() {
            return None;
        }
        self.built.as_ref().map(|b| b.session.network_description())
    }

    fn define(&mut self, form: Form) {
        // A construct named in a module (`A::name`, `(defglobal A ...)`) makes it the current
        // module, as a defmodule does.
        match clips::module_named(&form) {
            Some(m) => self.current_module = m.to_string(),
            // An unqualified construct goes into the current module, which a command may have
            // changed since the last construct that named one: the constructs say so.
            None => {
                let implied = self.forms.iter().rev().find_map(clips::module_named).unwrap_or("MAIN");
                if implied != self.current_module {
                    // Empty, so that no error of the construct is inside it (`ensure_built`).
                    let span = prodc_ir::Span { end: form.span.start, ..form.span };
                    let name = |text: &str| prodc_compiler::clips::ast::Name { text: text.into(), span };
                    let module = Sexpr::Atom(Atom::Symbol(self.current_module.clone()), span);
                    let call = Call { function: name("set-current-module"), args: vec![module], span };
                    self.forms.push(Form { kind: FormKind::Command(call), span });
                }
            }
        }
        let rule = matches!(form.kind, FormKind::Defrule(_));
        self.forms.push(form);
        self.dirty = true;
        if rule && self.watch.activations {
            self.show_new_activations();
        }
    }

    /// With `watch activations`, CLIPS shows a new rule's activations as it is defined, oldest
    /// facts first: the activations on the rebuilt agenda that the old one did not have.
    fn show_new_activations(&mut self) {
        let mut old: Vec<(String, Vec<u64>)> = match &self.built {
            Some(b) => b.session.agenda().into_iter().map(|a| (a.name, a.tags)).collect(),
            None => Vec::new(),
        };
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        let mut new: Vec<prodc_engine::Activation> = b
            .session
            .agenda()
            .into_iter()
            .filter(|a| match old.iter().position(|(name, tags)| *name == a.name && *tags == a.tags) {
                Some(i) => {
                    old.swap_remove(i);
                    false
                }
                None => true,
            })
            .collect();
        new.sort_by(|x, y| x.tags.cmp(&y.tags));
        for a in new {
            self.out.push_str(&activation_line(&b.rules, true, &a.name, a.rule, &a.tags));
        }
    }

    fn load(&mut self, path: &Path) {
        let Some(forms) = self.parse_file(path, FileKind::Program) else { return };
        // What was defined before, by kind, module and name: CLIPS warns of a redefinition
        // when it shows what it defines.
        let mut before = match !self.watch.compilations || self.forms.is_empty() || !self.ensure_built() {
            true => Vec::new(),
            false => self.defined_now(),
        };
        if !self.watch.compilations {
            // CLIPS shows a mark per construct as it loads them, then ends the line.
            for form in &forms {
                match &form.kind {
                    FormKind::Defmodule { .. } => self.out.push('+'),
                    FormKind::Deftemplate(_) => self.out.push('%'),
                    FormKind::Deffacts { .. } => self.out.push('$'),
                    FormKind::Defglobal { globals, .. } => self.out.extend(globals.iter().map(|_| ':')),
                    FormKind::Deffunction { .. } => self.out.push('!'),
                    FormKind::Defrule(_) => self.out.push('*'),
                    FormKind::Unsupported { .. } | FormKind::Command(_) => {}
                }
            }
            self.out.push('\n');
        }
        let Some(file) = forms.first().map(|f| f.span.file) else { return };
        let (mut shown, mut in_file) = (HashSet::new(), HashSet::new());
        for form in forms {
            if matches!(form.kind, FormKind::Command(_) | FormKind::Unsupported { .. }) {
                continue;
            }
            // A construct the file defines again: CLIPS has shown the first one (as the
            // network had it then) before the second replaces it.
            if let Some((kind, name)) = clips::redefinable(&form)
                && !in_file.insert((kind, name.to_string()))
                && self.watch.compilations
                && self.ensure_built()
            {
                self.show_defined(file, &before, &mut shown);
                before = self.defined_now();
            }
            self.define(form);
        }
        if self.watch.compilations && self.ensure_built() {
            self.show_defined(file, &before, &mut shown);
        }
    }

    /// With `watch compilations`, what the constructs of `file` defined, each one once (`shown`
    /// holds those shown already, with their forms' spans): `Defining ...`, or CLIPS's warning
    /// for one that was defined `before`.
    fn show_defined(
        &mut self,
        file: u32,
        before: &[(&'static str, ModuleId, String)],
        shown: &mut HashSet<(&'static str, String, prodc_ir::Span)>,
    ) {
        let defined = self.built.as_ref().map_or(&[][..], |b| &b.info.defined[..]);
        for clips::Defined { kind, name, joins, module, span } in defined {
            if span.file != file || !shown.insert((*kind, name.clone(), *span)) {
                continue;
            }
            let joins = if joins.is_empty() { String::new() } else { format!(" {joins}") };
            if *kind == "defmodule" && name == "MAIN" {
                // MAIN exists from the start: CLIPS redefines it.
                self.out.push_str("\n[CSTRCPSR1] WARNING: Redefining defmodule: MAIN\n");
            } else if before.iter().any(|(k, m, n)| k == kind && m == module && n == name) {
                let _ = write!(self.out, "\n[CSTRCPSR1] WARNING: Redefining {kind}: {name}{joins}\n");
            } else {
                let _ = writeln!(self.out, "Defining {kind}: {name}{joins}");
            }
        }
    }

    /// What the built session defines, by kind, module and name.
    fn defined_now(&self) -> Vec<(&'static str, ModuleId, String)> {
        let defined = self.built.as_ref().map_or(&[][..], |b| &b.info.defined[..]);
        defined.iter().map(|d| (d.kind, d.module, d.name.clone())).collect()
    }

    /// Lowers the environment into a new session if a construct changed; facts carry over.
    fn ensure_built(&mut self) -> bool {
        if !self.dirty && self.built.is_some() {
            return true;
        }
        let symbols = match &self.built {
            Some(b) => b.program.symbols.clone(),
            None => self.gensym_and_symbols.clone(),
        };
        let globals = self.current_globals();
        // The ordered relations of the facts keep their templates, though no construct may name
        // them any more (an undefined rule's): their facts stay, as in CLIPS.
        if let Some(b) = &self.built {
            for (_, f) in b.session.facts() {
                if b.info.ordered.get(f.template.index()) == Some(&true) {
                    let qualified = qualified_template(&b.program, &b.info, f.template);
                    if !self.implied.contains(&qualified) {
                        self.implied.push(qualified);
                    }
                }
            }
        }
        // A rule the engine cannot build is not defined either: built again without it.
        let (lowered, program, mut session) = loop {
            let mut lowered = loop {
                let forms: Vec<&Form> = self.forms.iter().collect();
                let lowered = clips::lower(&forms, &self.implied, symbols.clone(), &globals);
                for d in &lowered.diagnostics {
                    self.failed |= d.is_error();
                    let text = diagnostics::human(&self.sources, d);
                    if self.reported.insert(text.clone()) {
                        self.report(&text);
                    }
                }
                // As in CLIPS, a construct with an error is not defined: lower again without it
                // (what used it may now be in error in turn).
                let errors: Vec<Span> =
                    lowered.diagnostics.iter().filter(|d| d.is_error()).map(|d| d.span()).collect();
                let inside = |f: &Form, e: &Span| {
                    f.span.file == e.file && f.span.start <= e.start && e.end <= f.span.end
                };
                let before = self.forms.len();
                self.forms.retain(|f| !errors.iter().any(|e| inside(f, e)));
                if self.forms.len() == before {
                    break lowered;
                }
            };
            // A rule defined before keeps the salience it was given then.
            if let Some(b) = &self.built {
                for rule in &mut lowered.program.rules {
                    let old =
                        b.program.rules.iter().find(|old| old.name == rule.name && old.span == rule.span);
                    if let Some(old) = old {
                        rule.salience = old.salience;
                    }
                }
            }
            let program = Arc::new(std::mem::take(&mut lowered.program));
            match Session::new(program.clone()) {
                Ok(s) => break (lowered, program, s),
                Err(EngineError::Build { rule, message }) if self.drop_defrule(&rule) => {
                    self.error(format!("rule `{rule}` is not defined: {message}"));
                }
                Err(e) => {
                    self.error(e);
                    return false;
                }
            }
        };
        session.set_strategy(self.strategy);
        session.set_modify_makes_new_fact(true);
        clips_io::register(&mut session, &program, &self.routers);
        self.routers.borrow_mut().direct = self.stream && lowered.info.reads_input;
        if let Some(b) = &self.built {
            session.take_state_from(&b.session);
        } else if let Some(old) = self.cleared.take() {
            session.take_settings_from(&old);
        }
        // The facts of the old session, with their indices (at the start: `initial-fact`).
        match &self.built {
            Some(b) => {
                // A fact keeps its template's name and module.
                let new_templates: HashMap<String, TemplateId> = (0..program.templates.len())
                    .map(|i| TemplateId(i as u32))
                    .map(|t| (qualified_template(&program, &lowered.info, t), t))
                    .collect();
                session.carry_facts_from(&b.session, |f| {
                    new_templates.get(&qualified_template(&b.program, &b.info, f.template)).copied()
                });
                // Refraction survives: a match of an unchanged rule that is not on the old
                // agenda has fired.
                let pending: std::collections::HashSet<(String, Vec<u64>)> =
                    b.session.agenda().into_iter().map(|a| (a.name, a.tags)).collect();
                // A rule is the one defined before if its definition is the same form: lowered
                // again, its IR may differ (template ids move as relations are added).
                let defined_before = |rule: RuleId| {
                    let new = &program.rules[rule.index()];
                    let old =
                        b.program.rules.iter().position(|old| old.name == new.name && old.span == new.span);
                    old.map(|i| RuleId(i as u32))
                };
                let unchanged = |rule: RuleId| defined_before(rule).is_some();
                session.refract_where(|rule, tags| {
                    unchanged(rule)
                        && !pending.contains(&(program.rules[rule.index()].name.clone(), tags.to_vec()))
                });
                // The activations that wait keep the order their changes gave them; the new
                // rules' come after them, as CLIPS makes them when the rule is defined.
                session.keep_agenda_order_of(&b.session, defined_before);
                // CLIPS makes only the new rules' activations (each drawing a random number).
                let made = session.agenda().iter().filter(|a| !unchanged(a.rule)).count();
                session.continue_random_from(&b.session, made);
            }
            None => {
                // The rules were defined one by one: so were their activations.
                session.order_as_defined();
                if let Some(t) = program.template_by_name(clips::INITIAL_FACT) {
                    let _ = session.insert(t, Vec::new());
                }
            }
        }
        let rules =
            program.rules.iter().zip(&lowered.info.shapes).map(|(r, s)| (r.salience, s.clone())).collect();
        self.built = Some(Built { session, program, info: lowered.info, rules });
        self.dirty = false;
        true
    }

    /// The running environment's globals by name, with their values.
    fn current_globals(&self) -> HashMap<String, Value> {
        let Some(b) = &self.built else { return HashMap::new() };
        let globals = b.program.globals.iter().enumerate();
        globals
            .filter_map(|(i, g)| Some((g.name.clone(), b.session.global(prodc_ir::GlobalId(i as u32))?)))
            .collect()
    }

    /// Takes the defrule named `rule` out of the constructs; whether there was one.
    fn drop_defrule(&mut self, rule: &str) -> bool {
        let before = self.forms.len();
        self.forms.retain(
            |f| !matches!(&f.kind, FormKind::Defrule(r) if short_name(&r.name.text) == short_name(rule)),
        );
        self.forms.len() < before
    }

    fn command(&mut self, call: &Call) {
        let name = call.function.text.as_str();
        let arg_text = |i: usize| match call.args.get(i) {
            Some(Sexpr::Atom(Atom::Str(s) | Atom::Symbol(s), _)) => Some(s.clone()),
            _ => None,
        };
        match name {
            "exit" => self.exited = true,
            "clear" => {
                self.forms.clear();
                self.implied.clear();
                self.cleared = self.built.take().map(|b| b.session).or(self.cleared.take());
                self.dirty = true;
                // The new environment's reset, as CLIPS's clear does one: its focus stack (MAIN
                // taken off and focused again) and its `initial-fact` (the old facts go
                // unwatched).
                if self.watch.focus {
                    self.out.push_str("<== Focus MAIN\n==> Focus MAIN\n");
                }
                if self.watch.facts {
                    let _ = writeln!(self.out, "==> {:<7} ({})", index(1), clips::INITIAL_FACT);
                }
            }
            "load" | "load*" | "batch" | "batch*" | "load-facts" => match arg_text(0) {
                Some(file) if !self.path(&file).is_file() => self.unopenable(name, &file, "no such file"),
                Some(file) if name == "load-facts" => self.load_facts(&self.path(&file)),
                Some(file) => {
                    let path = self.path(&file);
                    if name.starts_with("batch") {
                        let dir = std::mem::replace(
                            &mut self.dir,
                            path.parent().map(Path::to_path_buf).unwrap_or_default(),
                        );
                        self.batch(&path);
                        self.dir = dir;
                    } else {
                        let compilations = self.watch.compilations;
                        self.watch.compilations &= name == "load";
                        self.load(&path);
                        self.watch.compilations = compilations;
                    }
                }
                None => self.error(format!("`({name})` needs a file name")),
            },

            "save-facts" => match arg_text(0) {
                Some(file) => {
                    let templates: Vec<String> = (2..call.args.len()).filter_map(arg_text).collect();
                    self.save_facts(&file, &templates)
                }
                None => self.error("`(save-facts)` needs a file name"),
            },
            "undefrule" => match arg_text(0) {
                Some(rule) => self.undefine("defrule", &rule),
                None => self.error("`(undefrule)` needs a rule name"),
            },
            "undeffacts" => match arg_text(0) {
                Some(name) => self.undefine("deffacts", &name),
                None => self.error("`(undeffacts)` needs a deffacts name"),
            },
            "undeftemplate" => match arg_text(0) {
                Some(name) => self.undeftemplate(&name),
                None => self.error("`(undeftemplate)` needs a deftemplate name"),
            },
            "reset" => self.reset(),
            "run" => {
                let limit = match call.args.first() {
                    None => None,
                    Some(Sexpr::Atom(Atom::Int(n), _)) if *n < 0 => None,
                    Some(Sexpr::Atom(Atom::Int(n), _)) => Some(*n as u64),
                    Some(_) => return self.error("`(run)` takes a number of rules"),
                };
                self.run(limit);
            }
            "facts" => {
                // `(facts [MODULE | *] [start [end [max]]])`: the module's visible facts, every
                // fact with `*`, the current module's without either.
                if !self.ensure_built() {
                    return;
                }
                let scope = match call.args.first() {
                    Some(a) if is_star(a) => Some(None),
                    Some(Sexpr::Atom(Atom::Symbol(m), _)) => {
                        self.built.as_ref().and_then(|b| b.program.module_by_name(m)).map(Some)
                    }
                    _ => None,
                };
                let numbers: Vec<i64> = call
                    .args
                    .iter()
                    .filter_map(|a| match a {
                        Sexpr::Atom(Atom::Int(n), _) => Some(*n),
                        _ => None,
                    })
                    .collect();
                self.list_facts(scope.unwrap_or(Some(self.current_module_id())), &numbers);
            }
            "retract"
                if call.args.iter().all(|a| matches!(a, Sexpr::Atom(Atom::Int(_), _)) || is_star(a)) =>
            {
                self.retract_indices(&call.args);
            }
            "agenda" => self.list_agenda(arg_text(0).as_deref()),
            // `(ppfact N [t [ignore-defaults]])`, to standard output.
            "ppfact"
                if matches!(call.args.first(), Some(Sexpr::Atom(Atom::Int(_), _)))
                    && call
                        .args
                        .get(1)
                        .is_none_or(|a| matches!(a, Sexpr::Atom(Atom::Symbol(t), _) if t == "t")) =>
            {
                let Some(Sexpr::Atom(Atom::Int(n), _)) = call.args.first() else { return };
                let ignore_defaults =
                    matches!(call.args.get(2), Some(Sexpr::Atom(Atom::Symbol(s), _)) if s != "FALSE");
                self.pp_fact(*n, ignore_defaults);
            }
            "list-focus-stack" => self.list_focus_stack(),
            "list-defmodules" => self.list_defmodules(),
            "rules" | "list-defrules" => self.list_constructs("defrule", arg_text(0).as_deref()),
            "list-deffunctions" => self.list_constructs("deffunction", arg_text(0).as_deref()),
            "list-deffacts" => self.list_constructs("deffacts", arg_text(0).as_deref()),
            "list-deftemplates" => self.list_constructs("deftemplate", arg_text(0).as_deref()),
            "list-defglobals" => self.list_constructs("defglobal", arg_text(0).as_deref()),
            "show-defglobals" => self.show_defglobals(arg_text(0).as_deref()),
            "refresh" => match arg_text(0) {
                Some(rule) => self.refresh(&rule),
                None => self.error("`(refresh)` needs a rule name"),
            },
            "focus" => {
                self.top_level(call);
                // CLIPS: the module focused (the first named, on top) becomes the current one.
                if let Some(m) = arg_text(0)
                    && self.module(&m).is_some()
                {
                    self.current_module = m;
                }
            }
            "set-current-module" => match arg_text(0) {
                Some(m) if self.module(&m).is_some() => self.current_module = m,
                Some(m) => self.error(format!("no module `{m}` is defined")),
                None => self.error("`(set-current-module)` needs a module name"),
            },
            "watch" | "unwatch" => {
                let on = name == "watch";
                for a in &call.args {
                    let Sexpr::Atom(Atom::Symbol(item), _) = a else { continue };
                    let w = &mut self.watch;
                    match item.as_str() {
                        "facts" => w.facts = on,
                        "rules" => w.rules = on,
                        "activations" => w.activations = on,
                        "statistics" => w.statistics = on,
                        "compilations" => w.compilations = on,
                        "focus" => w.focus = on,
                        "globals" => w.globals = on,
                        "all" => {
                            *w = Watching {
                                facts: on,
                                rules: on,
                                activations: on,
                                statistics: on,
                                compilations: on,
                                focus: on,
                                globals: on,
                            }
                        }
                        _ => {}
                    }
                }
            }
            "set-strategy" => match arg_text(0).as_deref().and_then(Strategy::from_name) {
                Some(strategy) => {
                    self.strategy = strategy;
                    if let Some(b) = &mut self.built {
                        b.session.set_strategy(self.strategy);
                    }
                }
                None => {
                    let name = arg_text(0).unwrap_or_default();
                    if name != "random" {
                        self.out.push_str("[ARGACCES5] Function set-strategy expected argument #1 to be of type symbol with value depth, breadth, lex, mea, complexity, simplicity, or random\n");
                    }
                    self.error(format!(
                        "strategy {name} is not supported (depth, breadth, lex, mea, simplicity, complexity are)"
                    ))
                }
            },
            "assert" => {
                if !self.ensure_built() {
                    return;
                }
                for f in &call.args {
                    let Sexpr::Call(fact) = f else { continue };
                    if self.is_constant_fact(fact) {
                        self.assert_constant(fact);
                    } else {
                        // Expressions, or a slot's dynamic default: evaluated as any command.
                        let one =
                            Call { function: call.function.clone(), args: vec![f.clone()], span: call.span };
                        self.top_level(&one);
                    }
                }
            }
            _ => self.top_level(call),
        }
    }

    /// The current module, and the template it sees by `name` (CLIPS's view of the top level).
    fn seen_template(&self, name: &str) -> (ModuleId, Option<TemplateId>) {
        let Some(b) = self.built.as_ref() else { return (ModuleId::MAIN, None) };
        let module = b.program.module_by_name(&self.current_module).unwrap_or(ModuleId::MAIN);
        (module, b.info.template_named(&b.program, module, name))
    }

    /// Whether `fact` is made of constants only, with no slot defaulting dynamically.
    fn is_constant_fact(&self, fact: &Call) -> bool {
        let atom = |e: &Sexpr| matches!(e, Sexpr::Atom(a, _) if !matches!(a, Atom::Variable(_) | Atom::MultiVariable(_) | Atom::Global(_)));
        let b = self.built.as_ref();
        let template = self.seen_template(&fact.function.text).1;
        match (b, template) {
            // A deftemplate's fact: `(slot constant...)` each.
            (Some(b), Some(t)) if !b.info.ordered[t.index()] => {
                !b.info.dynamic_defaults.contains_key(&t)
                    && fact.args.iter().all(|a| matches!(a, Sexpr::Call(slot) if slot.args.iter().all(atom)))
            }
            _ => fact.args.iter().all(atom),
        }
    }

    /// Asserts a constant fact from a command or a facts file; a relation no construct named
    /// gets its implied template (the environment is lowered again).
    fn assert_constant(&mut self, fact: &Call) {
        if self.seen_template(&fact.function.text).1.is_none() {
            self.implied.push(format!("{}::{}", self.current_module, fact.function.text));
            self.dirty = true;
            if !self.ensure_built() {
                return;
            }
        }
        let module = self.seen_template(&fact.function.text).0;
        let b = self.built.as_mut().expect("built");
        match clips::fact_values(&b.program, &b.info, module, fact) {
            Ok((template, slots)) => {
                b.session.set_watch(watch_of(self.watch));
                match b.session.insert(template, slots) {
                    Err(e @ EngineError::Matching { .. }) => self.run_error(e),
                    Err(e) => self.error(e),
                    Ok(_) => {}
                }
                self.flush_trace();
            }
            Err(d) => {
                if let Some(text) = &d.clips {
                    self.out.push_str(text);
                }
                self.report(&diagnostics::human(&self.sources, &d));
                self.failed = true;
            }
        }
    }

    fn load_facts(&mut self, path: &Path) {
        let Some(forms) = self.parse_file(path, FileKind::Batch) else { return };
        if !self.ensure_built() {
            return;
        }
        for form in forms {
            if let FormKind::Command(call) = &form.kind {
                self.assert_constant(call);
            }
        }
    }

    /// `(save-facts FILE [local | visible [TEMPLATE...]])`: the facts, one per line as `(facts)`
    /// shows them (without their indices), of the templates named if any are. The facts are
    /// the working memory's, whichever the scope: modules see every template here.
    fn save_facts(&mut self, file: &str, templates: &[String]) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        let mut text = String::new();
        for (_, f) in b.session.facts() {
            let name = short_name(&b.program.template(f.template).name);
            if templates.is_empty() || templates.iter().any(|t| short_name(t) == name) {
                let slots: Vec<Value> = f.slots.iter().map(escaped_strings).collect();
                text.push_str(&show_fact(&b.program, &b.info, f.template, &slots));
                text.push('\n');
            }
        }
        if let Err(e) = std::fs::write(self.path(file), text) {
            self.unopenable("save-facts", file, &e.to_string());
        }
    }

    /// `(undefrule NAME)` and `(undeffacts NAME)` (or `*`): the construct's definition goes
    /// (the environment is built again without it: facts and refraction carry over; a
    /// deffacts' facts stay until the next reset).
    fn undefine(&mut self, kind: &str, name: &str) {
        let named = |f: &Form| {
            let defined = match &f.kind {
                FormKind::Defrule(r) if kind == "defrule" => &r.name.text,
                FormKind::Deffacts { name, .. } if kind == "deffacts" => &name.text,
                _ => return false,
            };
            name == "*" || short_name(defined) == short_name(name)
        };
        if !self.forms.iter().any(named) {
            if name != "*" {
                let _ = writeln!(self.out, "[PRNTUTIL1] Unable to find {kind} {name}.");
            }
            return;
        }
        self.forms.retain(|f| !named(f));
        self.dirty = true;
    }

    /// `(undeftemplate NAME)`: the deftemplate goes, unless a fact, a rule or a deffacts uses it
    /// (CLIPS's `[PRNTUTIL4]`).
    fn undeftemplate(&mut self, name: &str) {
        let named = |f: &Form| matches!(&f.kind, FormKind::Deftemplate(t) if short_name(&t.name.text) == short_name(name));
        let Some(at) = self.forms.iter().position(named) else {
            let _ = writeln!(self.out, "[PRNTUTIL1] Unable to find deftemplate {name}.");
            return;
        };
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        let template = self.seen_template(short_name(name)).1;
        let has_facts = b.session.facts().any(|(_, f)| Some(f.template) == template);
        // A rule or deffacts uses it when the environment does not lower without it.
        let form = self.forms.remove(at);
        let forms: Vec<&Form> = self.forms.iter().collect();
        let symbols = b.program.symbols.clone();
        let lowered = clips::lower(&forms, &self.implied, symbols, &self.current_globals());
        if has_facts || lowered.diagnostics.iter().any(|d| d.is_error()) {
            self.forms.insert(at, form);
            let _ = writeln!(self.out, "[PRNTUTIL4] Unable to delete deftemplate {name}.");
            return;
        }
        self.dirty = true;
    }

    /// Any other call at the top level (`printout`, `bind`, a deffunction, a loop): lowered as
    /// the body of a function of its own and run outside the rules.
    fn top_level(&mut self, call: &Call) {
        if !self.ensure_built() {
            return;
        }
        // In the current module: its view of templates, and `(get-current-module)`.
        let text = format!("{}::<top-level>", self.current_module);
        let name = prodc_compiler::clips::ast::Name { text, span: call.span };
        let wrapper = Form {
            kind: FormKind::Deffunction { name, params: Vec::new(), body: vec![Sexpr::Call(call.clone())] },
            span: call.span,
        };
        let symbols = self.built.as_ref().expect("built").program.symbols.clone();
        let mut forms: Vec<&Form> = self.forms.iter().collect();
        forms.push(&wrapper);
        let lowered = clips::lower(&forms, &self.implied, symbols, &self.current_globals());
        let errors: Vec<_> = lowered.diagnostics.iter().filter(|d| d.is_error()).collect();
        if !errors.is_empty() {
            // CLIPS stops reading the command at its first error, and prints that one. A
            // variable no command bound is an error of evaluation there.
            let first = errors[0];
            if let Some(text) = &first.clips {
                self.out.push_str(text);
            } else if first.code == "P0709" {
                let span = first.span();
                let text = self.sources.text(prodc_ir::FileId(span.file));
                let var = text.get(span.start as usize..span.end as usize).unwrap_or("?");
                if var.starts_with("?*") {
                    let _ = writeln!(
                        self.out,
                        "\n[GLOBLPSR1] \nGlobal variable {var} was referenced, but is not defined."
                    );
                } else {
                    let _ = writeln!(
                        self.out,
                        "[EVALUATN1] Variable {} is unbound",
                        var.trim_start_matches(['$', '?'])
                    );
                }
            }
            for d in errors {
                self.report(&diagnostics::human(&self.sources, d));
            }
            self.failed = true;
            return;
        }
        let b = self.built.as_mut().expect("built");
        if lowered.program.templates.len() != b.program.templates.len() {
            // It names a relation no construct did: lower the environment with it and retry.
            for t in b.program.templates.len()..lowered.program.templates.len() {
                let t = TemplateId(t as u32);
                self.implied.push(qualified_template(&lowered.program, &lowered.info, t));
            }
            self.dirty = true;
            if self.ensure_built() {
                self.top_level(call);
            }
            return;
        }
        // Symbols the command named, into the session's table (same order: same ids).
        for i in b.program.symbols.len()..lowered.program.symbols.len() {
            b.program.symbols.intern(lowered.program.symbols.name(prodc_ir::Symbol(i as u32)));
        }
        let body = lowered.program.procedures.last().expect("the wrapper");
        b.session.set_watch(watch_of(self.watch));
        let symbols = b.program.clone();
        let result = if any_watch(self.watch) {
            b.session.exec_actions(&body.body, &body.vars, &mut Silent)
        } else {
            b.session.exec_actions(
                &body.body,
                &body.vars,
                &mut Output::new(&mut self.out, &symbols.symbols, &self.routers),
            )
        };
        self.flush_trace();
        if let Err(e) = result {
            self.run_error(e);
        }
    }

    /// A run-time error, on standard output as CLIPS prints it: what went wrong, then which
    /// rule's actions stopped.
    fn run_error(&mut self, mut e: EngineError) {
        // `(exit)` in a rule or a deffunction: CLIPS ends there, printing nothing more.
        if let EngineError::Exit { .. } = e {
            self.exited = true;
            return;
        }
        // The deffunctions the error left, outermost first (CLIPS names them innermost first).
        let mut procedures = Vec::new();
        while let EngineError::InProcedure { procedure, error } = e {
            procedures.push(procedure);
            e = *error;
        }
        // CLIPS's `modify` of an ordered fact by slot names does nothing, and says nothing.
        if let EngineError::NoSuchSlot { template, .. } = &e
            && let Some(b) = &self.built
            && let Some(t) = b.program.templates.iter().position(|t| t.name == *template)
            && b.info.ordered.get(t) == Some(&true)
        {
            return;
        }
        let (rule, what) = match &e {
            EngineError::Eval { rule, error } => (Some(rule), clips_message(error)),
            // CLIPS names the join (in the rule that made it) or the pattern where the
            // expression failed, then what was running.
            EngineError::Matching { failures, during } => {
                let mut text = String::new();
                for (i, MatchFailure { rule, join_of_pattern, error }) in failures.iter().enumerate() {
                    if i > 0 {
                        text.push('\n');
                    }
                    text.push_str(&clips_message(error));
                    if let Some(pattern) = join_of_pattern {
                        let _ = write!(
                            text,
                            "\n\n[DRIVE1] This error occurred in the join network\n   Problem resides \
                             in associated join\n      Of pattern #{pattern} in rule {}\n",
                            short_name(rule)
                        );
                    }
                }
                (Some(during), text)
            }
            EngineError::Action { rule, message } => (Some(rule), format!("[PRODC] {message}")),
            EngineError::NoSuchSlot { rule, template, slot } => (
                Some(rule),
                format!(
                    "\n[TMPLTDEF1] Invalid slot {slot} not defined in corresponding deftemplate {}.",
                    short_name(template)
                ),
            ),
            EngineError::NoFactIndex { rule, index } => {
                (Some(rule), format!("[PRNTUTIL1] Unable to find fact f-{index}."))
            }
            _ => (None, format!("[PRODC] {e}")),
        };
        let _ = writeln!(self.out, "{what}");
        for p in procedures.iter().rev() {
            let _ = writeln!(
                self.out,
                "[PRCCODE4] Execution halted during the actions of deffunction {}.",
                short_name(p)
            );
        }
        if let Some(rule) = rule.filter(|r| *r != TOP_LEVEL) {
            self.out.push_str(&halted_in(rule));
        }
        self.failed = true;
    }

    /// `(reset)`: every fact retracted (with watch output, as `Session::reset` gives it), then
    /// `initial-fact` and the deffacts asserted, globals reset.
    fn reset(&mut self) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_mut().expect("built");
        b.session.set_watch(watch_of(self.watch));
        let reset = match any_watch(self.watch) {
            true => b.session.reset_with(&mut Silent),
            false => b.session.reset_with(&mut Output::new(&mut self.out, &b.program.symbols, &self.routers)),
        };
        if let Err(e) = reset {
            self.run_error(e);
        }
        self.current_module = "MAIN".into();
        self.flush_trace();
    }

    /// `(refresh RULE)`: the rule's fired matches go back on the agenda.
    fn refresh(&mut self, rule: &str) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_mut().expect("built");
        let ids: Vec<_> = (0..b.program.rules.len() as u32)
            .map(prodc_ir::RuleId)
            .filter(|r| {
                let name = &b.program.rules[r.index()].name;
                name == rule || short_name(name) == rule
            })
            .collect();
        if ids.is_empty() {
            return self.error(format!("no rule `{rule}` is defined"));
        }
        b.session.set_watch(watch_of(self.watch));
        for id in ids {
            if let Err(e) = b.session.refresh(id) {
                return self.run_error(e);
            }
        }
        self.flush_trace();
    }

    /// A module of the built environment, by name.
    fn module(&mut self, name: &str) -> Option<ModuleId> {
        if !self.ensure_built() {
            return None;
        }
        self.built.as_ref().and_then(|b| b.program.module_by_name(name))
    }

    fn current_module_id(&self) -> ModuleId {
        self.built.as_ref().and_then(|b| b.program.module_by_name(&self.current_module)).unwrap_or_default()
    }

    fn run(&mut self, limit: Option<u64>) {
        if !self.ensure_built() {
            return;
        }
        let watch = self.watch;
        let mut stats = Statistics::default();
        // Where the current module ends up if the run empties the focus stack: the bottom one.
        let bottom = {
            let b = self.built.as_mut().expect("built");
            b.session.set_watch(watch_of(watch));
            let stack = b.session.focus_stack();
            b.program.module_name(stack.last().copied().unwrap_or_default()).to_string()
        };
        if watch.statistics {
            stats.sample(&self.built.as_ref().expect("built").session);
        }
        // The trace of a watch is printed firing by firing, and a program that reads input has
        // what it printed go out before each firing: one firing at a time. Else the session
        // runs on its own.
        let fired = match any_watch(watch) || self.routers.borrow().direct {
            true => self.run_by_firing(limit, &mut stats),
            false => self.run_through(limit, &mut stats),
        };
        // After `(exit)`, CLIPS prints nothing more, not even the statistics.
        let Some(fired) = fired else { return };
        // CLIPS 6.30 counts the limit down as rules fire and then compares what is left of it
        // with the rules fired: it says so when the run fired half its limit (or 0 of 0).
        if limit.is_some_and(|l| l == 2 * fired) {
            self.out.push_str("rule firing limit reached\n");
        }
        let b = self.built.as_ref().expect("built");
        self.current_module = match b.session.focus_stack().first() {
            Some(&top) => b.program.module_name(top).to_string(),
            None => bottom,
        };
        if watch.statistics {
            let mean = |sum: usize| (sum as f64 / (fired + 1) as f64 + 0.5) as u64;
            let _ = writeln!(self.out, "{fired} rules fired");
            let Statistics { sum_facts, max_facts, sum_acts, max_acts } = stats;
            let _ = writeln!(self.out, "{} mean number of facts ({max_facts} maximum).", mean(sum_facts));
            let _ = writeln!(self.out, "1 mean number of instances (1 maximum).");
            let _ = writeln!(self.out, "{} mean number of activations ({max_acts} maximum).", mean(sum_acts));
        }
    }

    /// `run`'s firings in one `Session::run`; how many fired (`None` after `(exit)`).
    fn run_through(&mut self, limit: Option<u64>, stats: &mut Statistics) -> Option<u64> {
        let b = self.built.as_mut().expect("built");
        let start = b.session.fired();
        let mut host = Output {
            out: &mut self.out,
            symbols: &b.program.symbols,
            routers: &self.routers,
            stats: self.watch.statistics.then_some(stats),
            stream: self.stream,
        };
        match b.session.run(limit, &mut host) {
            Ok(outcome) => Some(outcome.fired),
            Err(e) => {
                // The firing that failed is not counted.
                let fired = (b.session.fired() - start).saturating_sub(1);
                self.run_error(e);
                (!self.exited).then_some(fired)
            }
        }
    }

    /// `run`'s firings one at a time, the trace printed after each; how many fired (`None`
    /// after `(exit)`).
    fn run_by_firing(&mut self, limit: Option<u64>, stats: &mut Statistics) -> Option<u64> {
        let watch = self.watch;
        let (mut fired, mut cycle) = (0, 0);
        loop {
            if limit.is_some_and(|l| fired >= l) {
                break;
            }
            if self.routers.borrow().direct {
                // The firing's output goes straight out: what the shell printed before it first.
                self.flush_out();
            }
            let b = self.built.as_mut().expect("built");
            let outcome = if any_watch(watch) {
                b.session.run(Some(1), &mut Silent)
            } else {
                b.session.run(Some(1), &mut Output::new(&mut self.out, &b.program.symbols, &self.routers))
            };
            let outcome = match outcome {
                Ok(o) => o,
                Err(e) => {
                    self.flush_trace();
                    self.run_error(e);
                    if self.exited {
                        return None;
                    }
                    break;
                }
            };
            if outcome.fired == 0 {
                // What the last step did to the focus stack (MAIN focused and left empty).
                if any_watch(watch) {
                    self.flush_trace_from(cycle);
                }
                break;
            }
            fired += 1;
            if watch.statistics {
                stats.sample(&self.built.as_ref().expect("built").session);
            }
            if any_watch(watch) {
                cycle = self.flush_trace_from(cycle);
            }
            if outcome.reason == StopReason::Halt {
                // CLIPS tells of a halt when it watches rules.
                if let Some(rule) = outcome.last.filter(|_| watch.rules) {
                    let name = self.built.as_ref().map(|b| b.program.rules[rule.index()].name.clone());
                    self.out.push_str(&halted_in(&name.unwrap_or_default()));
                }
                break;
            }
            // One CLIPS run ends when the focus stack runs empty (the next step would focus
            // MAIN again).
            if self.built.as_ref().expect("built").session.focus_is_empty() {
                break;
            }
            if self.out.len() > 1 << 16 {
                self.flush_out();
            }
        }
        Some(fired)
    }

    fn flush_trace(&mut self) {
        self.flush_trace_from(0);
    }

    /// Prints the session's trace CLIPS's way; returns the last FIRE number printed.
    fn flush_trace_from(&mut self, mut cycle: u64) -> u64 {
        let Some(b) = self.built.as_mut() else { return cycle };
        let events = b.session.take_trace();
        let w = self.watch;
        let program = &b.program;
        let out = &mut self.out;
        let activation = |out: &mut String, added: bool, rule: &str, id: RuleId, tags: &[u64]| {
            out.push_str(&activation_line(&b.rules, added, rule, id, tags));
        };
        let fact_line = |out: &mut String, arrow: &str, tag: u64, template: TemplateId, slots: &[Value]| {
            let _ =
                writeln!(out, "{arrow} {:<7} {}", index(tag), show_fact(program, &b.info, template, slots));
        };
        let mut i = 0;
        while i < events.len() {
            match &events[i] {
                TraceEvent::Global { name, value, old } if w.globals => {
                    let (mut new, mut was) = (String::new(), String::new());
                    write_value(&mut new, value, &program.symbols, true);
                    write_value(&mut was, old, &program.symbols, true);
                    let _ = writeln!(out, ":== ?*{name}* ==> {new} <== {was}");
                }
                TraceEvent::Focus { module, pushed, other } if w.focus => {
                    let (arrow, word) = if *pushed { ("==>", "from") } else { ("<==", "to") };
                    let other = other.as_ref().map_or(String::new(), |o| format!(" {word} {o}"));
                    let _ = writeln!(out, "{arrow} Focus {module}{other}");
                }
                TraceEvent::Fire { rule, rule_id, facts, .. } if w.rules => {
                    cycle += 1;
                    let tags: Vec<u64> = facts.iter().map(|f| f.tag).collect();
                    let shape = b.rules.get(rule_id.index()).map(|r| r.1.clone()).unwrap_or_default();
                    let _ = writeln!(out, "FIRE {cycle:>4} {}: {}", short_name(rule), basis(&shape, &tags));
                }
                TraceEvent::Assert { fact, .. } if w.facts => {
                    fact_line(out, "==>", fact.tag, fact.template, &fact.slots);
                }
                TraceEvent::Retract { fact, .. } if w.facts => {
                    fact_line(out, "<==", fact.tag, fact.template, &fact.slots);
                }
                TraceEvent::Modify { fact, old_tag, old_slots, retract_activations, .. } => {
                    // CLIPS 6.30 retracts and asserts: the old fact goes (and its activations),
                    // then the new one comes (and its activations).
                    if w.facts {
                        fact_line(out, "<==", *old_tag, fact.template, old_slots);
                    }
                    for _ in 0..*retract_activations {
                        match events.get(i + 1) {
                            Some(TraceEvent::Deactivate { rule, rule_id, tags, .. }) if w.activations => {
                                activation(out, false, rule, *rule_id, tags)
                            }
                            Some(TraceEvent::Activate { rule, rule_id, tags, .. }) if w.activations => {
                                activation(out, true, rule, *rule_id, tags)
                            }
                            _ => {}
                        }
                        i += 1;
                    }
                    if w.facts {
                        fact_line(out, "==>", fact.tag, fact.template, &fact.slots);
                    }
                }
                TraceEvent::Activate { rule, rule_id, tags, .. } if w.activations => {
                    activation(out, true, rule, *rule_id, tags)
                }
                TraceEvent::Deactivate { rule, rule_id, tags, .. } if w.activations => {
                    activation(out, false, rule, *rule_id, tags)
                }
                TraceEvent::Effect { effect: Effect::Write { router, parts } } => {
                    clips_io::route(out, &self.routers, router, parts, &program.symbols);
                }
                _ => {}
            }
            i += 1;
        }
        cycle
    }

    /// `(retract 3 5)` and `(retract *)` at the top level: facts by index.
    fn retract_indices(&mut self, args: &[Sexpr]) {
        if !self.ensure_built() {
            return;
        }
        self.built.as_mut().expect("built").session.set_watch(watch_of(self.watch));
        // In the order given: each fact goes, or CLIPS says it finds none.
        for a in args {
            let b = self.built.as_mut().expect("built");
            let ids: Vec<_> = match a {
                a if is_star(a) => b.session.facts().map(|(id, _)| id).collect(),
                Sexpr::Atom(Atom::Int(n), _) => {
                    let tag = u64::try_from(*n).ok().map(|n| n + 1);
                    let id = b.session.facts().find(|(_, f)| Some(f.time_tag) == tag).map(|(id, _)| id);
                    if id.is_none() {
                        let _ = writeln!(self.out, "[PRNTUTIL1] Unable to find fact f-{n}.");
                    }
                    id.into_iter().collect()
                }
                _ => Vec::new(),
            };
            let b = self.built.as_mut().expect("built");
            for id in ids {
                let _ = b.session.retract(id);
            }
            self.flush_trace();
        }
    }

    fn pp_fact(&mut self, n: i64, ignore_defaults: bool) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        let tag = u64::try_from(n).ok().map(|n| n + 1);
        match b.session.facts().find(|(_, f)| Some(f.time_tag) == tag) {
            Some((_, f)) => {
                let text = pretty_fact(&b.program, &b.info, f.template, &f.slots, ignore_defaults);
                let _ = writeln!(self.out, "{text}");
            }
            None => {
                let _ = writeln!(self.out, "[PRNTUTIL1] Unable to find fact f-{n}.");
            }
        }
    }

    /// `(facts)`, `(facts START)`, `(facts START END)`, `(facts START END MAX)`.
    /// The facts visible in `module` (every fact with `None`), `numbers` as `(facts)` takes them.
    fn list_facts(&mut self, module: Option<ModuleId>, numbers: &[i64]) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        let start = numbers.first().copied().unwrap_or(0).max(0) as u64;
        let end = numbers.get(1).copied().filter(|&e| e >= 0).map_or(u64::MAX, |e| e as u64);
        let max = numbers.get(2).copied().filter(|&m| m >= 0).map_or(usize::MAX, |m| m as usize);
        let mut n = 0;
        for (_, f) in b.session.facts() {
            let i = f.time_tag.saturating_sub(1);
            let visible = module.is_none_or(|m| b.info.visible(&b.program, m, f.template));
            if i < start || i > end || n >= max || !visible {
                continue;
            }
            let _ = writeln!(
                self.out,
                "{:<7} {}",
                index(f.time_tag),
                show_fact(&b.program, &b.info, f.template, &f.slots)
            );
            n += 1;
        }
        match n {
            0 => {}
            1 => self.out.push_str("For a total of 1 fact.\n"),
            n => {
                let _ = writeln!(self.out, "For a total of {n} facts.");
            }
        }
    }

    /// `(agenda)` of the current module, `(agenda M)` of module M, `(agenda *)` of every
    /// module (each under its name, indented).
    fn list_agenda(&mut self, module: Option<&str>) {
        self.list_by_module(module, Some(("activation", "activations")), |b, m| {
            let agenda = b.session.agenda();
            let in_module = |a: &&prodc_engine::Activation| {
                b.program.rules.get(a.rule.index()).map(|r| r.module) == Some(m)
            };
            agenda
                .iter()
                .filter(in_module)
                .map(|a| {
                    let shape = b.rules.get(a.rule.index()).map(|r| r.1.clone()).unwrap_or_default();
                    format!("{:<6} {}: {}", a.salience, short_name(&a.name), basis(&shape, &a.tags))
                })
                .collect()
        });
    }

    /// `(list-defrules)`, `(list-deffunctions)`, `(list-deffacts)`, `(list-deftemplates)` (and
    /// `(rules)`): the constructs of a kind, by module as `list_agenda` lists.
    fn list_constructs(&mut self, kind: &'static str, module: Option<&str>) {
        let plural = if kind == "deffacts" { kind.to_string() } else { format!("{kind}s") };
        self.list_by_module(module, Some((kind, &plural)), |b, m| {
            let mut names: Vec<String> = Vec::new();
            if kind == "deftemplate" {
                // Implied templates too (an ordered relation is a deftemplate of its own).
                for (i, t) in b.program.templates.iter().enumerate() {
                    let home = b.info.template_modules.get(i).copied().flatten().unwrap_or(ModuleId::MAIN);
                    if t.segments.is_none() && home == m {
                        names.push(t.name.clone());
                    }
                }
                return names;
            }
            if kind == "deffacts" && m == ModuleId::MAIN {
                names.push(clips::INITIAL_FACT.into());
            }
            names.extend(
                b.info.defined.iter().filter(|d| d.kind == kind && d.module == m).map(|d| d.name.clone()),
            );
            names
        });
    }

    /// `(list-focus-stack)`: the focused modules, top first, one per line.
    fn list_defmodules(&mut self) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        for m in &b.program.modules {
            let _ = writeln!(self.out, "{}", m.name);
        }
        let n = b.program.modules.len();
        let _ = writeln!(self.out, "For a total of {n} defmodule{}.", if n == 1 { "" } else { "s" });
    }

    fn list_focus_stack(&mut self) {
        if !self.ensure_built() {
            return;
        }
        let b = self.built.as_ref().expect("built");
        for m in b.session.focus_stack() {
            let _ = writeln!(self.out, "{}", b.program.module_name(m));
        }
    }

    /// `(show-defglobals [MODULE | *])`: each global of the module with its value.
    fn show_defglobals(&mut self, module: Option<&str>) {
        self.list_by_module(module, None, |b, m| {
            let mut shown = std::collections::HashSet::new();
            let globals = b.info.defined.iter().filter(|d| d.kind == "defglobal" && d.module == m);
            globals
                .filter(|d| shown.insert(d.name.clone()))
                .filter_map(|d| {
                    let i = b.program.globals.iter().position(|g| g.name == d.name)?;
                    let value = b.session.global(prodc_ir::GlobalId(i as u32))?;
                    let mut line = format!("?*{}* = ", d.name);
                    write_value(&mut line, &value, &b.program.symbols, true);
                    Some(line)
                })
                .collect()
        });
    }

    /// Lists `items` of the current module (of module M with `M`; of every module, each under
    /// its name, with `*`), then (with `counted`) `For a total of N things.` when there are any.
    fn list_by_module(
        &mut self,
        module: Option<&str>,
        counted: Option<(&str, &str)>,
        items: impl Fn(&Built, ModuleId) -> Vec<String>,
    ) {
        let wanted = match module {
            Some("*") => None,
            Some(m) => match self.module(m) {
                Some(id) => Some(id),
                None => return self.error(format!("no module `{m}` is defined")),
            },
            None => {
                if !self.ensure_built() {
                    return;
                }
                Some(self.current_module_id())
            }
        };
        if !self.ensure_built() {
            return;
        }
        let Some(b) = self.built.as_ref() else { return };
        let mut listed = 0;
        for m in (0..b.program.module_count() as u32).map(ModuleId) {
            if wanted.is_some_and(|w| w != m) {
                continue;
            }
            let indent = if wanted.is_none() {
                let _ = writeln!(self.out, "{}:", b.program.module_name(m));
                "   "
            } else {
                ""
            };
            for item in items(b, m) {
                let _ = writeln!(self.out, "{indent}{item}");
                listed += 1;
            }
        }
        let Some((one, many)) = counted else { return };
        match listed {
            0 => {}
            1 => {
                let _ = writeln!(self.out, "For a total of 1 {one}.");
            }
            n => {
                let _ = writeln!(self.out, "For a total of {n} {many}.");
            }
        }
    }
}

/// CLIPS's line after a rule's actions stopped (an error, or `halt` while rules are watched).
fn halted_in(rule: &str) -> String {
    format!("[PRCCODE4] Execution halted during the actions of defrule {}.\n", short_name(rule))
}

/// A template's name with its module's (`MODULE::name`): an ordered relation is its module's.
fn qualified_template(program: &Program, info: &ClipsInfo, t: TemplateId) -> String {
    let module = info.template_modules.get(t.index()).copied().flatten().unwrap_or(ModuleId::MAIN);
    format!("{}::{}", program.module_name(module), program.template(t).name)
}

/// A rule's name as CLIPS shows it: without its module (`M1::r` is `r`).
fn short_name(rule: &str) -> &str {
    rule.split_once("::").map_or(rule, |(_, name)| name)
}

fn is_star(a: &Sexpr) -> bool {
    matches!(a, Sexpr::Atom(Atom::Symbol(s), _) if s == "*")
}

fn any_watch(w: Watching) -> bool {
    w.facts || w.rules || w.activations || w.focus || w.globals
}

/// The engine traces everything the shell may print once any watch is on (effects included,
/// so that output keeps its order).
fn watch_of(w: Watching) -> Watch {
    let on = any_watch(w);
    Watch { facts: w.facts, rules: on, activations: w.activations, focus: w.focus, globals: w.globals }
}

/// `f-N`: CLIPS's fact index is the engine's time tag minus one (`initial-fact` is f-0).
fn index(tag: u64) -> String {
    format!("f-{}", tag.saturating_sub(1))
}

/// An activation's facts as CLIPS lists them: `f-1,*,f-3` (`*` for a `not` or `exists`).
/// A `watch activations` line: `==> Activation 0      rule: f-1,*`. `rules` as `Built::rules`.
fn activation_line(rules: &[(i32, Vec<bool>)], added: bool, rule: &str, id: RuleId, tags: &[u64]) -> String {
    let (salience, shape) = rules.get(id.index()).cloned().unwrap_or_default();
    let arrow = if added { "==>" } else { "<==" };
    format!("{arrow} Activation {salience:<6} {}: {}\n", short_name(rule), basis(&shape, tags))
}

fn basis(shape: &[bool], tags: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut tags = tags.iter();
    for &is_fact in shape {
        parts.push(if is_fact {
            tags.next().map_or("*".to_string(), |&t| index(t))
        } else {
            "*".to_string()
        });
    }
    for &t in tags {
        parts.push(index(t));
    }
    parts.join(",")
}

/// A fact as CLIPS prints it: `(point 1 2)` or `(person (name Bob) (kids a b))`.
fn show_fact(program: &Program, info: &ClipsInfo, template: TemplateId, slots: &[Value]) -> String {
    let t = program.template(template);
    let mut out = format!("({}", t.name);
    let ordered = info.ordered.get(template.index()).copied().unwrap_or(false);
    for (def, v) in t.slots.iter().zip(slots) {
        out.push(' ');
        if ordered {
            if let Value::Multi(items) = v {
                let mut first = true;
                for item in items.iter() {
                    if !first {
                        out.push(' ');
                    }
                    first = false;
                    write_value(&mut out, item, &program.symbols, true);
                }
                if items.is_empty() {
                    out.pop();
                }
            }
            continue;
        }
        write_slot(&mut out, &def.name, v, program);
    }
    out.push(')');
    out
}

/// A deftemplate fact's slot as `(facts)` shows it: `(name value...)`.
/// `v` with a backslash before each `"` and `\\` of its strings (in a multifield too): as
/// `save-facts` writes them, so that `load-facts` reads them back.
fn escaped_strings(v: &Value) -> Value {
    match v {
        Value::Str(s) if s.contains(['"', '\\']) => {
            Value::Str(s.replace('\\', "\\\\").replace('"', "\\\"").into())
        }
        Value::Multi(items) => Value::Multi(items.iter().map(escaped_strings).collect()),
        v => v.clone(),
    }
}

fn write_slot(out: &mut String, name: &str, v: &Value, program: &Program) {
    out.push('(');
    out.push_str(name);
    match v {
        Value::Multi(items) => {
            for item in items.iter() {
                out.push(' ');
                write_value(out, item, &program.symbols, true);
            }
        }
        v => {
            out.push(' ');
            write_value(out, v, &program.symbols, true);
        }
    }
    out.push(')');
}

/// `(ppfact)`'s text of a fact: a deftemplate fact with a slot per line, indented, as CLIPS's
/// `PrintTemplateFact` lays it out (a space before the first slot printed and after each slot
/// but the template's last, printed or not); the slots holding their static defaults left out
/// with `ignore_defaults`. Any other fact as `(facts)` shows it.
fn pretty_fact(
    program: &Program,
    info: &ClipsInfo,
    template: TemplateId,
    slots: &[Value],
    ignore_defaults: bool,
) -> String {
    let t = program.template(template);
    if info.ordered.get(template.index()).copied().unwrap_or(false) {
        return show_fact(program, info, template, slots);
    }
    let dynamic = info.dynamic_defaults.get(&template);
    let is_dynamic = |i: usize| dynamic.is_some_and(|d| d.iter().any(|(s, _)| s.index() == i));
    let mut out = format!("({}", t.name);
    let mut printed = false;
    for (i, (def, v)) in t.slots.iter().zip(slots).enumerate() {
        if ignore_defaults && !is_dynamic(i) && *v == def.default {
            continue;
        }
        if !printed {
            printed = true;
            out.push(' ');
        }
        out.push_str("\n   ");
        write_slot(&mut out, &def.name, v, program);
        if i + 1 < t.slots.len() {
            out.push(' ');
        }
    }
    out.push(')');
    out
}
