//! Lowering CLIPS constructs into the IR: templates (with an implied template per ordered
//! relation, and `initial-fact`), deffacts, rules, deffunctions and defglobals.
//!
//! CLIPS is dynamically typed: single-field slots are `Type::Any`, multislots and `$?x`
//! variables `Type::Multi`. A pattern on a multifield addresses its parts through the
//! template's views (`Part::Nth`, `Part::Range`, `Part::Length`), so element constraints and
//! joins are alpha tests and hashed joins like any slot's. Connectives with `|` and `:`
//! predicates are the pattern's `Constraint::Test`s (a test of the fact alone when they read
//! only its fields, else of its join), except those with effects, which become tests after
//! the pattern (inside the same `not`/`exists` group).
//! Right-hand sides are CLIPS expressions: calls with effects (`assert`, deffunctions, `bind`
//! ...) become actions, and when one is an argument it is hoisted into a temporary first, so
//! that IR expressions stay free of effects.

use std::collections::HashMap;
use std::sync::Arc;

use prodc_ir::eval::{self, Env, EvalError};
use prodc_ir::{
    Action, CmpOp, Condition, Constraint as IrConstraint, Expr, Fact, FactQuery, FactSetKind, FnId, Func,
    Global, GlobalId, HostFn, Module, ModuleId, Part, Pattern as IrPattern, ProcId, Procedure, Program, Rule,
    Segments, SlotDef, SlotId, SlotView, Span, Symbols, Template, TemplateId, Type, Value, VarDef, VarId,
    funcs,
};

use super::ast::*;
use crate::diag::Diagnostic;

/// The name of the one slot of an ordered (implied) template.
pub const IMPLIED_SLOT: &str = "implied";
pub const INITIAL_FACT: &str = "initial-fact";

/// CLIPS's I/O functions, with the fewest and most arguments each takes. They are calls of host
/// functions of the program (`Expr::Call`), declared in every program in this order: the runner
/// serves them (files, standard input), the engine only passes the calls on.
/// - `(open FILE NAME [MODE])`: opens a file as the logical name NAME (`"r"`, `"w"`, `"a"`).
/// - `(close [NAME])`: closes it (every file, without NAME).
/// - `(read [NAME])` and `(readline [NAME])`: a token or a line; `EOF` at the end.
/// - `(remove FILE)` and `(rename FILE NEW)`: `TRUE` when done.
pub const IO_FUNCTIONS: [(&str, (usize, Option<usize>)); 6] = [
    ("open", (2, Some(3))),
    ("close", (0, Some(1))),
    ("read", (0, Some(1))),
    ("readline", (0, Some(1))),
    ("remove", (1, Some(1))),
    ("rename", (2, Some(2))),
];

/// What the CLIPS runner needs besides the program.
#[derive(Clone, Debug)]
pub struct ClipsInfo {
    /// By template: true for ordered (implied) relations, shown as `(name v1 v2)`.
    pub ordered: Vec<bool>,
    /// By rule: the top-level conditional elements that show in activations, in order: a fact
    /// (`true`) or a `*` for a `not`/`exists` (`false`). Tests show nothing.
    pub shapes: Vec<Vec<bool>>,
    /// Every construct, in definition order: what `(load)` prints a line of, and the
    /// `list-def...` commands list.
    pub defined: Vec<Defined>,
    pub initial_fact: TemplateId,
    /// By module (as `Program::modules`): what it exports and imports.
    pub modules: Vec<ModuleScope>,
    /// By template: the module of its deftemplate; `None` for ordered relations and
    /// `initial-fact`, which every module sees.
    pub template_modules: Vec<Option<ModuleId>>,
    /// `(default-dynamic ...)` slots by template: their expressions, lowered into each assert
    /// that does not give the slot (so a fact of such a template is never a constant).
    pub dynamic_defaults: HashMap<TemplateId, Vec<(SlotId, Vec<Sexpr>)>>,
    /// Whether the program calls `read` or `readline`: it may wait for input.
    pub reads_input: bool,
    /// By deftemplate, by slot: what CLIPS checks of the literal values an assert gives.
    constraints: HashMap<TemplateId, Vec<SlotConstraints>>,
}

/// A construct as defined.
#[derive(Clone, Debug)]
pub struct Defined {
    /// `deftemplate`, `defrule`, ...
    pub kind: &'static str,
    pub name: String,
    /// For a rule, CLIPS's `+j`/`=j` join notation (what `(load)` shows).
    pub joins: String,
    pub module: ModuleId,
    /// The form that defined it.
    pub span: Span,
}

/// A module's `export` and `import` specifications, for deftemplates (the constructs whose
/// visibility shows: in patterns, `assert` and `(facts)`).
#[derive(Clone, Debug, Default)]
pub struct ModuleScope {
    pub exports: Vec<Names>,
    pub imports: Vec<(ModuleId, Names)>,
}

/// The deftemplates an `export` or `import` names.
#[derive(Clone, Debug, PartialEq)]
pub enum Names {
    All,
    These(Vec<String>),
}

impl Names {
    fn covers(&self, name: &str) -> bool {
        match self {
            Names::All => true,
            Names::These(names) => names.iter().any(|n| n == name),
        }
    }
}

impl ClipsInfo {
    /// Whether module `m` sees template `t`: its own, or imported from a module exporting it.
    pub fn visible(&self, program: &Program, m: ModuleId, t: TemplateId) -> bool {
        let Some(Some(home)) = self.template_modules.get(t.index()).copied() else { return true };
        if home == m {
            return true;
        }
        let name = &program.template(t).name;
        let exported = |from: ModuleId| {
            self.modules.get(from.index()).is_some_and(|s| s.exports.iter().any(|n| n.covers(name)))
        };
        self.modules.get(m.index()).is_some_and(|scope| {
            scope.imports.iter().any(|(from, names)| *from == home && names.covers(name) && exported(home))
        })
    }
}

impl ClipsInfo {
    /// The template named `name` that module `from` sees: its own, else one it imports.
    pub fn template_named(&self, program: &Program, from: ModuleId, name: &str) -> Option<TemplateId> {
        self.own_template(program, from, name).or_else(|| {
            let mut named = (0..program.templates.len() as u32).map(TemplateId);
            named.find(|&t| program.template(t).name == name && self.visible(program, from, t))
        })
    }

    /// The template named `name` that module `module` defines (or made for an ordered relation).
    fn own_template(&self, program: &Program, module: ModuleId, name: &str) -> Option<TemplateId> {
        let mut named = (0..program.templates.len() as u32).map(TemplateId);
        named.find(|&t| {
            program.template(t).name == name && self.template_modules.get(t.index()) == Some(&Some(module))
        })
    }
}

impl Default for ClipsInfo {
    fn default() -> ClipsInfo {
        ClipsInfo {
            ordered: Vec::new(),
            shapes: Vec::new(),
            defined: Vec::new(),
            initial_fact: TemplateId(0),
            modules: Vec::new(),
            template_modules: Vec::new(),
            dynamic_defaults: HashMap::new(),
            reads_input: false,
            constraints: HashMap::new(),
        }
    }
}

/// A lowered CLIPS environment.
#[derive(Debug)]
pub struct Lowered {
    pub program: Program,
    pub info: ClipsInfo,
    pub diagnostics: Vec<Diagnostic>,
}

/// Lowers every construct of `forms` (commands are skipped), in order. `implied` names ordered
/// relations known only from facts asserted at run time, as `MODULE::name`, so that they get a
/// template in their module.
/// `symbols` is the table to extend: a running session's, so that its symbols keep their ids.
/// `current_globals`: the running environment's values of globals, by name (see
/// `Lowerer::current_globals`).
pub fn lower(
    forms: &[&Form],
    implied: &[String],
    symbols: Symbols,
    current_globals: &HashMap<String, Value>,
) -> Lowered {
    let mut l = Lowerer { current_globals: current_globals.clone(), ..Lowerer::default() };
    l.program.symbols = symbols;
    l.program.symbols.intern("nil");
    l.program.modules.push(Module { name: "MAIN".into(), span: Span::default() });
    l.info.modules.push(ModuleScope::default());
    // The same ids in every program lowered: a top-level command's calls are run in the
    // session of the environment's program.
    for (name, _) in IO_FUNCTIONS {
        let (name, params, span) = (name.to_string(), Vec::new(), Span::default());
        l.program.functions.push(HostFn { name, doc: None, params, ret: Some(Type::Any), span });
    }
    let initial = l.implied_template(INITIAL_FACT, ModuleId::MAIN, Span::default());
    l.program.templates[initial.index()].slots.clear();
    l.info.initial_fact = initial;
    // Like a deftemplate of MAIN: other modules see it when MAIN exports it.
    l.info.template_modules = vec![Some(ModuleId::MAIN)];
    l.program.facts.push(Fact::constant(initial, Vec::new(), Span::default()));
    // Modules and templates first (a rule may name a template defined after it); each
    // construct belongs to the module of the last defmodule before it, unless qualified.
    for form in forms {
        l.enter_module_of(form);
        match &form.kind {
            FormKind::Defmodule { name, specs } => l.defmodule(name, specs),
            FormKind::Deftemplate(t) => l.deftemplate(t),
            _ => {}
        }
    }
    l.current = ModuleId::MAIN;
    // A function defined twice (declared with an empty body, say, for mutual recursion) is
    // never inlined: calls lowered before the second definition must reach it.
    let mut seen = std::collections::HashSet::new();
    for form in forms {
        if let FormKind::Deffunction { name, .. } = &form.kind {
            let short = name.text.rsplit("::").next().unwrap_or(&name.text);
            if !seen.insert(short.to_string()) {
                l.redefined.insert(short.to_string());
            }
        }
    }
    // The relations of facts and commands, each in its module (`MODULE::name`).
    for qualified in implied {
        let (module, name) = qualified.split_once("::").unwrap_or(("MAIN", qualified));
        let module = l.program.module_by_name(module).unwrap_or(ModuleId::MAIN);
        if l.info.own_template(&l.program, module, name).is_none() {
            l.implied_template(name, module, Span::default());
        }
    }
    let mut main_seen = false;
    let superseded = superseded(forms);
    for (i, form) in forms.iter().enumerate() {
        l.enter_module_of(form);
        if superseded.contains(&i) {
            continue;
        }
        let span = form.span;
        match &form.kind {
            FormKind::Deftemplate(t) => {
                let (module, name) = l.qualified(&t.name);
                l.info.defined.push(Defined { kind: "deftemplate", name, joins: String::new(), module, span })
            }
            FormKind::Deffacts { name, facts } => {
                let (module, short) = l.qualified(name);
                for f in facts {
                    if let Some(fact) = l.constant_fact(f) {
                        l.program.facts.push(fact);
                        l.fact_modules.push(module);
                    }
                }
                l.info.defined.push(Defined {
                    kind: "deffacts",
                    name: short,
                    joins: String::new(),
                    module,
                    span,
                });
            }
            FormKind::Defglobal { globals, .. } => {
                for (name, init) in globals {
                    l.defglobal(name, init);
                    let (name, module) = (name.text.clone(), l.current);
                    l.info.defined.push(Defined {
                        kind: "defglobal",
                        name,
                        joins: String::new(),
                        module,
                        span,
                    });
                }
            }
            FormKind::Deffunction { name, params, body } => {
                let (module, short) = l.qualified(name);
                l.deffunction(&Name { text: short.clone(), span: name.span }, params, body);
                l.info.defined.push(Defined {
                    kind: "deffunction",
                    name: short,
                    joins: String::new(),
                    module,
                    span,
                });
            }
            FormKind::Defrule(r) => {
                let (module, short) = l.qualified(&r.name);
                let joins = l.defrule(r, module, &short);
                l.info.defined.push(Defined { kind: "defrule", name: short, joins, module, span });
            }
            FormKind::Defmodule { name, .. } => {
                // MAIN is defined once more (CLIPS warns that it redefines it), later ones are
                // errors (P0706).
                let first_main = name.text == "MAIN" && !std::mem::replace(&mut main_seen, true);
                if name.text != "MAIN" || first_main {
                    let (name, module) = (name.text.clone(), l.current);
                    l.info.defined.push(Defined {
                        kind: "defmodule",
                        name,
                        joins: String::new(),
                        module,
                        span,
                    });
                }
            }
            FormKind::Unsupported { .. } | FormKind::Command(_) => {}
        }
    }
    let Lowerer { mut program, mut info, mut diagnostics, fact_modules, .. } = l;
    // A reset asserts the deffacts module by module, in the order the modules were defined
    // (each module's in their order), after `initial-fact`.
    let mut deffacts: Vec<(ModuleId, Fact)> =
        fact_modules.into_iter().zip(program.facts.drain(1..)).collect();
    deffacts.sort_by_key(|(module, _)| *module);
    program.facts.extend(deffacts.into_iter().map(|(_, f)| f));
    // A rule split at `or` is lowered once per alternative: report each problem once.
    let mut seen = std::collections::HashSet::new();
    diagnostics.retain(|d| seen.insert((d.code, d.span().start, d.span().end, d.message.clone())));
    info.ordered.resize(program.templates.len(), false);
    info.template_modules.resize(program.templates.len(), None);
    Lowered { program, info, diagnostics }
}

#[derive(Default)]
struct Lowerer {
    /// The module of each deffacts fact (`program.facts` after `initial-fact`).
    fact_modules: Vec<ModuleId>,
    /// The globals' values in the running environment, by name: what CLIPS reads where it
    /// evaluates at definition (salience, slot defaults).
    current_globals: HashMap<String, Value>,
    program: Program,
    info: ClipsInfo,
    diagnostics: Vec<Diagnostic>,
    procs: HashMap<String, ProcId>,
    /// Deffunctions that are one expression of their parameters: inlined where patterns call
    /// them (a call there cannot run actions).
    inline: HashMap<ProcId, Expr>,
    /// How deep in action bodies (a rule's actions, a deffunction's, a command's) the lowering
    /// is: there a deffunction is called, not inlined, so that an error halts it by name
    /// (`[PRCCODE4] ... deffunction f.`), as in CLIPS; but see `inline_in_bodies`.
    in_body: u32,
    /// Calls inlined in bodies too: in a rule's actions (for speed), and while a deffunction is
    /// lowered to tell whether it may be inlined.
    inline_in_bodies: bool,
    /// Deffunctions defined more than once (by short name): not inlined.
    redefined: std::collections::HashSet<String>,
    globals: HashMap<String, GlobalId>,
    /// Join keys of the rules defined so far, for CLIPS's `=j` (shared) notation.
    joins: std::collections::HashSet<String>,
    /// While a rule's joins are keyed: patterns seen and where each variable was bound.
    key_patterns: u32,
    key_locations: HashMap<VarId, String>,
    /// The module constructs go into (and whose view of templates names resolve in).
    current: ModuleId,
    /// `(defmodule MAIN ...)` was seen: MAIN may be given its specifications once.
    main_defined: bool,
}

/// A slot's facets that CLIPS checks of a literal value given to the slot, and of an assert
/// that gives none (static constraint checking, on by default in CLIPS; the values that
/// expressions compute are not checked, as in CLIPS without dynamic constraint checking).
#[derive(Clone, Debug, Default)]
pub(crate) struct SlotConstraints {
    /// `(default ?NONE)`: an assert must give the slot.
    required: bool,
    /// `(type ...)`: the CLIPS type names allowed (empty: any).
    types: Vec<String>,
    /// `(allowed-values ...)`, `(allowed-symbols ...)`, ...: the facet and its values.
    allowed: Vec<(String, Vec<Value>)>,
    /// `(range low high)`: each bound, `None` for `?VARIABLE`, with its text.
    range: Option<[(Option<f64>, String); 2]>,
    /// `(cardinality least most)` of a multislot: how many values it may hold (`None`: any
    /// number, `?VARIABLE`).
    cardinality: Option<(usize, Option<usize>)>,
}

/// Which facet a literal breaks (`SlotConstraints::refuses`).
enum Refusal {
    Types,
    Values,
    /// The range's bounds, as written.
    Range(String, String),
}

impl SlotConstraints {
    /// Why literal `v` may not be the slot's value (the facet it breaks), if it may not.
    fn refuses(&self, v: &Value) -> Option<Refusal> {
        let kinds: &[&str] = match v {
            Value::Symbol(_) => &["SYMBOL", "LEXEME"],
            Value::Str(_) => &["STRING", "LEXEME"],
            Value::Int(_) => &["INTEGER", "NUMBER"],
            Value::Float(_) => &["FLOAT", "NUMBER"],
            _ => return None,
        };
        if !self.types.is_empty() && !self.types.iter().any(|t| kinds.contains(&t.as_str())) {
            return Some(Refusal::Types);
        }
        for (facet, values) in &self.allowed {
            let restricts = match facet.as_str() {
                "allowed-values" => true,
                "allowed-symbols" => matches!(v, Value::Symbol(_)),
                "allowed-strings" => matches!(v, Value::Str(_)),
                "allowed-lexemes" => matches!(v, Value::Symbol(_) | Value::Str(_)),
                "allowed-integers" => matches!(v, Value::Int(_)),
                "allowed-floats" => matches!(v, Value::Float(_)),
                "allowed-numbers" => matches!(v, Value::Int(_) | Value::Float(_)),
                _ => false,
            };
            if restricts && !values.contains(v) {
                return Some(Refusal::Values);
            }
        }
        if let (Some([(low, low_text), (high, high_text)]), Some(x)) = (&self.range, v.as_f64())
            && (low.is_some_and(|l| x < l) || high.is_some_and(|h| x > h))
        {
            return Some(Refusal::Range(low_text.clone(), high_text.clone()));
        }
        None
    }
}

/// The variables of the rule or procedure being lowered.
#[derive(Clone, Default)]
struct Vars {
    defs: Vec<VarDef>,
    by_name: HashMap<String, VarId>,
    /// Variables bound at this point of the left-hand side (or assigned on the right).
    bound: Vec<bool>,
    hidden: u32,
    /// Fact variables: the template of the pattern that binds each.
    fact_templates: HashMap<VarId, TemplateId>,
    /// The variables of the fact-set queries being lowered, with their templates (`?p:slot`
    /// reads a slot of one).
    members: HashMap<VarId, Vec<TemplateId>>,
}

impl Vars {
    /// A new variable of `name` that hides any earlier one (a loop's variable, local to the
    /// loop), bound; returns it with the hidden one, for `unhide`.
    fn hide(&mut self, name: &str, span: Span) -> (VarId, Option<VarId>) {
        let earlier = self.by_name.remove(name);
        let v = self.id(name, Some(Type::Any), span);
        self.bound[v.index()] = true;
        (v, earlier)
    }

    /// Gives `name` back to the variable `hide` hid (none: the name is free again).
    fn unhide(&mut self, name: &str, earlier: Option<VarId>) {
        match earlier {
            Some(v) => self.by_name.insert(name.to_string(), v),
            None => self.by_name.remove(name),
        };
    }

    fn id(&mut self, name: &str, ty: Option<Type>, span: Span) -> VarId {
        if let Some(&v) = self.by_name.get(name) {
            return v;
        }
        let v = VarId(self.defs.len() as u32);
        self.defs.push(VarDef { name: name.to_string(), ty, span });
        self.by_name.insert(name.to_string(), v);
        self.bound.push(false);
        v
    }

    /// A variable no CLIPS program can name (CLIPS variables cannot contain `<`).
    fn hidden(&mut self, ty: Option<Type>, span: Span) -> VarId {
        self.hidden += 1;
        let name = format!("<t{}>", self.hidden);
        self.id(&name, ty, span)
    }

    /// Forgets the variables from the `n`th on (a lowering attempt given up).
    fn truncate(&mut self, n: usize) {
        self.defs.truncate(n);
        self.bound.truncate(n);
        self.by_name.retain(|_, v| v.index() < n);
        self.fact_templates.retain(|v, _| v.index() < n);
    }

    fn is_bound(&self, v: VarId) -> bool {
        self.bound[v.index()]
    }
}

/// Constant folding for the parts of constructs CLIPS evaluates at definition (defaults,
/// salience, deffacts, global initial values).
/// With values of globals (`Lowerer::current_globals`), a global has its value there if it has
/// one; else its initial value.
struct ConstEnv<'a>(&'a Program, Option<&'a HashMap<String, Value>>);

impl Env for ConstEnv<'_> {
    fn var(&self, _: VarId) -> Result<Value, EvalError> {
        Err(EvalError::Unavailable("variables"))
    }
    fn symbols(&self) -> Result<&Symbols, EvalError> {
        Ok(&self.0.symbols)
    }
    /// A global defined earlier, at its current value or its initial one.
    fn global(&self, global: GlobalId) -> Result<Value, EvalError> {
        let g = self.0.globals.get(global.index()).ok_or(EvalError::Unavailable("undefined globals"))?;
        match self.1.and_then(|current| current.get(&g.name)) {
            Some(v) => Ok(v.clone()),
            None => eval::eval(&g.init, self),
        }
    }
}

impl Lowerer {
    /// Makes the module a construct names (`(deffacts A::f ...)`, `(defglobal A ...)`, a
    /// defmodule) the current one, as CLIPS does: constructs after it without a module are
    /// that module's.
    fn enter_module_of(&mut self, form: &Form) {
        if let Some(id) = module_named(form).and_then(|m| self.program.module_by_name(m)) {
            self.current = id;
        }
    }

    fn error(&mut self, code: &'static str, span: Span, message: impl Into<String>, label: &str) {
        self.diagnostics.push(Diagnostic::error(code, message).primary(span, label.to_string()));
    }

    /// `error`, with what CLIPS prints for it (`Diagnostic::clips`).
    fn error_clips_says(
        &mut self,
        code: &'static str,
        span: Span,
        message: String,
        label: &str,
        clips: String,
    ) {
        self.diagnostics
            .push(Diagnostic::error(code, message).primary(span, label.to_string()).clips_says(clips));
    }

    /// An ordered relation's template, in `module` (CLIPS makes one in the module that first
    /// names a relation it sees no template of).
    fn implied_template(&mut self, name: &str, module: ModuleId, span: Span) -> TemplateId {
        // A relation's name is a symbol of the environment too (`gensym*` skips it).
        self.program.symbols.intern(name);
        let id = TemplateId(self.program.templates.len() as u32);
        let slot = SlotDef {
            name: IMPLIED_SLOT.into(),
            ty: Type::Multi,
            default: Value::Multi(Arc::from([])),
            span,
        };
        self.program.templates.push(Template::new(name, vec![slot], span));
        self.info.ordered.resize(id.index() + 1, false);
        self.info.ordered[id.index()] = true;
        self.info.template_modules.resize(id.index() + 1, None);
        self.info.template_modules[id.index()] = Some(module);
        id
    }

    /// The template a pattern or fact names, visible from the current module (reported when
    /// not); an unknown relation gets its implied template.
    fn template_of(&mut self, relation: &Name) -> TemplateId {
        // `initial-fact` stands in for the patterns of a rule without any, anywhere.
        if relation.text == INITIAL_FACT {
            return self.info.initial_fact;
        }
        if let Some(t) = self.info.template_named(&self.program, self.current, &relation.text) {
            return t;
        }
        let deftemplate = (self.program.templates.iter().enumerate())
            .find(|(i, t)| t.name == relation.text && self.info.ordered.get(*i) == Some(&false));
        if let Some((i, _)) = deftemplate {
            let home = self.info.template_modules[i].unwrap_or_default();
            let message = format!(
                "deftemplate `{}` belongs to module {}, which module {} does not import it from",
                relation.text,
                self.program.module_name(home),
                self.program.module_name(self.current)
            );
            self.error("P0712", relation.span, message, "not visible here");
            return TemplateId(i as u32);
        }
        self.implied_template(&relation.text, self.current, relation.span)
    }

    fn deftemplate(&mut self, t: &Deftemplate) {
        let (module, short) = self.qualified(&t.name);
        if self.info.own_template(&self.program, module, &short).is_some() {
            self.error(
                "P0706",
                t.name.span,
                format!("template `{}` is defined twice", t.name.text),
                "defined again here",
            );
            return;
        }
        let mut dynamic = Vec::new();
        let mut checks = vec![SlotConstraints::default(); t.slots.len()];
        let slots = (t.slots.iter().zip(&mut checks).enumerate())
            .map(|(i, (s, c))| self.slot_def(s, i, &mut dynamic, c))
            .collect();
        let id = TemplateId(self.program.templates.len() as u32);
        if !dynamic.is_empty() {
            self.info.dynamic_defaults.insert(id, dynamic);
        }
        self.info.constraints.insert(id, checks);
        self.program.templates.push(Template::new(short.as_str(), slots, t.name.span));
        self.info.ordered.resize(id.index() + 1, false);
        self.info.template_modules.resize(id.index() + 1, None);
        self.info.template_modules[id.index()] = Some(module);
    }

    /// `(defmodule NAME (export ...) (import MODULE ...))`: a new module becomes the current
    /// one (`MAIN` exists from the start; defining it again gives it its specifications).
    fn defmodule(&mut self, name: &Name, specs: &[Sexpr]) {
        let id = match self.program.module_by_name(&name.text) {
            Some(ModuleId::MAIN) if !std::mem::replace(&mut self.main_defined, true) => ModuleId::MAIN,
            Some(_) => {
                let message = format!("module `{}` is defined twice", name.text);
                return self.error("P0706", name.span, message, "defined again here");
            }
            None => {
                let id = ModuleId(self.program.modules.len() as u32);
                self.program.modules.push(Module { name: name.text.clone(), span: name.span });
                self.info.modules.push(ModuleScope::default());
                id
            }
        };
        self.current = id;
        for spec in specs {
            let Sexpr::Call(call) = spec else {
                continue; // a comment string
            };
            let words: Vec<&str> = call
                .args
                .iter()
                .filter_map(|a| match a {
                    Sexpr::Atom(Atom::Symbol(s), _) => Some(s.as_str()),
                    Sexpr::Atom(Atom::Variable(s), _) if s == "ALL" => Some("?ALL"),
                    Sexpr::Atom(Atom::Variable(s), _) if s == "NONE" => Some("?NONE"),
                    _ => None,
                })
                .collect();
            match call.function.text.as_str() {
                "export" => {
                    let names = templates_named(&words);
                    self.info.modules[id.index()].exports.push(names);
                }
                "import" => {
                    let Some((from, rest)) = words.split_first() else {
                        return self.error("P0710", call.span, "`import` needs a module name", "here");
                    };
                    let Some(from_id) = self.program.module_by_name(from) else {
                        let message = format!("no module `{from}` is defined before this import");
                        return self.error("P0712", call.span, message, "here");
                    };
                    let names = templates_named(rest);
                    self.info.modules[id.index()].imports.push((from_id, names));
                }
                other => {
                    let message = format!("`{other}`: a module specification is `export` or `import`");
                    self.error("P0710", call.span, message, "here");
                }
            }
        }
    }

    /// A construct's module and its name without the module: `M::name`, or `name` in the
    /// current module. An undefined module is reported (the construct goes to the current one).
    fn qualified(&mut self, name: &Name) -> (ModuleId, String) {
        match name.text.split_once("::") {
            Some((module, short)) => match self.program.module_by_name(module) {
                Some(m) => (m, short.to_string()),
                None => {
                    let message = format!("no module `{module}` is defined");
                    self.error("P0712", name.span, message, "in this name");
                    (self.current, short.to_string())
                }
            },
            None => (self.current, name.text.clone()),
        }
    }

    /// A slot's default, as CLIPS derives it: `(default v)`, else a value of the first type the
    /// slot takes, of symbol, string, integer and float: the first of that type its allowed
    /// values list, else (a number) the low end of its range, else the type's zero (`nil`, `""`,
    /// `0`, `0.0`). A multislot's is that value as many times as its least cardinality.
    /// A `(default-dynamic e)` is kept in `dynamic` (its slot's index) to be evaluated at each
    /// assert; the derived default stands in the template.
    fn slot_def(
        &mut self,
        s: &SlotSpec,
        index: usize,
        dynamic: &mut Vec<(SlotId, Vec<Sexpr>)>,
        checks: &mut SlotConstraints,
    ) -> SlotDef {
        let mut default = None;
        let mut least = 0;
        for (facet, values) in &s.facets {
            match facet.text.as_str() {
                "default" | "default-dynamic" => {
                    // `?DERIVE` and `?NONE` (a slot an assert must give) leave the default to
                    // be derived from the other facets.
                    if let [Sexpr::Atom(Atom::Variable(w), _)] = values.as_slice()
                        && (w == "DERIVE" || w == "NONE")
                    {
                        checks.required |= w == "NONE";
                        continue;
                    }
                    if facet.text == "default-dynamic" {
                        dynamic.push((SlotId(index as u32), values.clone()));
                        continue;
                    }
                    let vals: Vec<Value> = values.iter().filter_map(|v| self.constant(v)).collect();
                    default = Some(if s.multi {
                        Value::Multi(vals.into())
                    } else {
                        vals.into_iter().next().unwrap_or_else(|| self.nil())
                    });
                }
                "allowed-values" | "allowed-symbols" | "allowed-strings" | "allowed-numbers"
                | "allowed-integers" | "allowed-floats" | "allowed-lexemes" => {
                    let listed = values.iter().filter_map(|v| self.constant(v)).collect();
                    checks.allowed.push((facet.text.clone(), listed));
                }
                "cardinality" => {
                    if let Some(Sexpr::Atom(Atom::Int(n), _)) = values.first() {
                        least = (*n).max(0) as usize;
                    }
                    let most = match values.get(1) {
                        Some(Sexpr::Atom(Atom::Int(n), _)) => Some((*n).max(0) as usize),
                        _ => None,
                    };
                    checks.cardinality = Some((least, most));
                }
                "range" => {
                    let bound = |v: Option<&Sexpr>| match v {
                        Some(Sexpr::Atom(Atom::Int(i), _)) => (Some(*i as f64), i.to_string()),
                        Some(Sexpr::Atom(Atom::Float(f), _)) => (Some(*f), funcs::format_float(*f)),
                        _ => (None, "?VARIABLE".to_string()),
                    };
                    checks.range = Some([bound(values.first()), bound(values.get(1))]);
                }
                "type" => {
                    checks.types = values
                        .iter()
                        .filter_map(|v| match v {
                            Sexpr::Atom(Atom::Symbol(t), _) => Some(t.clone()),
                            _ => None,
                        })
                        .collect();
                }
                _ => {}
            }
        }
        let default = default.unwrap_or_else(|| {
            let one = self.derived_default(checks);
            match s.multi {
                true => Value::Multi(std::iter::repeat_n(one, least).collect()),
                false => one,
            }
        });
        SlotDef {
            name: s.name.text.clone(),
            ty: if s.multi { Type::Multi } else { Type::Any },
            default,
            span: s.span,
        }
    }

    /// The value CLIPS derives for a slot without a default (see `slot_def`).
    fn derived_default(&self, checks: &SlotConstraints) -> Value {
        let takes = |t: &str| {
            checks.types.is_empty()
                || checks.types.iter().any(|x| {
                    x == t
                        || x == "?VARIABLE"
                        || (x == "LEXEME" && matches!(t, "SYMBOL" | "STRING"))
                        || (x == "NUMBER" && matches!(t, "INTEGER" | "FLOAT"))
                })
        };
        let Some(ty) = ["SYMBOL", "STRING", "INTEGER", "FLOAT"].into_iter().find(|t| takes(t)) else {
            return self.nil();
        };
        let of_type = |v: &Value| match ty {
            "SYMBOL" => matches!(v, Value::Symbol(_)),
            "STRING" => matches!(v, Value::Str(_)),
            "INTEGER" => matches!(v, Value::Int(_)),
            _ => matches!(v, Value::Float(_)),
        };
        let listed = checks.allowed.iter().flat_map(|(_, values)| values).find(|v| of_type(v));
        if let Some(v) = listed {
            return v.clone();
        }
        let low = checks.range.as_ref().and_then(|[(low, _), _]| *low);
        match (ty, low) {
            ("INTEGER", Some(x)) => Value::Int(x as i64),
            ("FLOAT", Some(x)) => Value::Float(x),
            ("INTEGER", None) => Value::Int(0),
            ("FLOAT", None) => Value::Float(0.0),
            ("STRING", _) => Value::Str(Arc::from("")),
            _ => self.nil(),
        }
    }

    fn nil(&self) -> Value {
        Value::Symbol(self.program.symbols.intern("nil"))
    }

    /// A value CLIPS computes at definition: a literal, or a call of functions on literals.
    fn constant(&mut self, e: &Sexpr) -> Option<Value> {
        let mut vars = Vars::default();
        let mut pre = Vec::new();
        let expr = self.value(e, &mut vars, &mut pre)?;
        if !pre.is_empty() || !vars.defs.is_empty() {
            self.error(
                "P0707",
                e.span(),
                "this must be a constant",
                "variables and effects are not allowed here",
            );
            return None;
        }
        match eval::eval(&expr, &ConstEnv(&self.program, Some(&self.current_globals))) {
            Ok(v) => Some(v),
            Err(err) => {
                self.error(
                    "P0707",
                    e.span(),
                    format!("cannot evaluate this: {err}"),
                    "evaluated at definition",
                );
                None
            }
        }
    }

    fn constant_fact(&mut self, f: &Sexpr) -> Option<Fact> {
        let mut vars = Vars::default();
        let mut pre = Vec::new();
        let (template, slots) = self.fact_exprs(f, &mut vars, &mut pre)?;
        let mut values: Vec<Value> =
            self.program.template(template).slots.iter().map(|s| s.default.clone()).collect();
        let mut dynamic = Vec::new();
        for (slot, e) in slots {
            // At a reset, which gives the globals their initial values first.
            match eval::eval(&e, &ConstEnv(&self.program, None)) {
                Ok(v) => values[slot.index()] = v,
                // What needs the session (`gensym*`, `random`) is worked out at each `reset`,
                // as CLIPS evaluates a deffacts' expressions.
                Err(EvalError::Unavailable(_)) => dynamic.push((slot, e)),
                Err(err) => {
                    self.error("P0707", f.span(), format!("cannot evaluate this fact: {err}"), "in deffacts");
                    return None;
                }
            }
        }
        let (pre, vars) = match pre.is_empty() {
            true => (Vec::new(), Vec::new()),
            false => (pre, vars.defs),
        };
        Some(Fact { template, slots: values, dynamic, pre, vars, span: f.span() })
    }

    fn defglobal(&mut self, name: &Name, init: &Sexpr) {
        let mut vars = Vars::default();
        let mut pre = Vec::new();
        let Some(init) = self.value(init, &mut vars, &mut pre) else { return };
        if !pre.is_empty() || !vars.defs.is_empty() {
            self.error(
                "P0707",
                name.span,
                "a global's initial value must not call deffunctions or bind variables",
                "here",
            );
            return;
        }
        match self.globals.get(&name.text) {
            Some(&g) => self.program.globals[g.index()].init = init,
            None => {
                self.globals.insert(name.text.clone(), GlobalId(self.program.globals.len() as u32));
                self.program.globals.push(Global { name: name.text.clone(), init, span: name.span });
            }
        }
    }

    fn deffunction(&mut self, name: &Name, params: &[Param], body: &[Sexpr]) {
        let id = match self.procs.get(&name.text) {
            Some(&p) => p,
            None => {
                let id = ProcId(self.program.procedures.len() as u32);
                self.procs.insert(name.text.clone(), id);
                self.program.procedures.push(Procedure {
                    name: name.text.clone(),
                    params: 0,
                    rest: None,
                    vars: Vec::new(),
                    body: Vec::new(),
                    span: name.span,
                });
                id
            }
        };
        let mut vars = Vars::default();
        let mut rest = None;
        let mut count = 0;
        for p in params {
            match p {
                Param::Single(n) => {
                    let v = vars.id(&n.text, Some(Type::Any), n.span);
                    vars.bound[v.index()] = true;
                    count += 1;
                }
                Param::Rest(n) => {
                    let v = vars.id(&n.text, Some(Type::Multi), n.span);
                    vars.bound[v.index()] = true;
                    rest = Some(v);
                }
            }
        }
        // Set before the body is lowered, so that a recursive call checks its arity.
        self.program.procedures[id.index()].params = count;
        self.program.procedures[id.index()].rest = rest;
        let params_only = vars.clone();
        // Lowered with the calls in it inlined, to tell whether it is one expression of its
        // parameters, then (if it called any) again as its calls will run it, calling them.
        let mut actions = Vec::new();
        let (inlining, reported) =
            (std::mem::replace(&mut self.inline_in_bodies, true), self.diagnostics.len());
        self.body(body, &mut vars, &mut actions, Some(Tail::Return));
        self.inline_in_bodies = inlining;
        let (mut called_vars, mut called) = (params_only, Vec::new());
        let inlined_any = self.diagnostics.len() == reported && {
            let kept = self.diagnostics.len();
            self.body(body, &mut called_vars, &mut called, Some(Tail::Return));
            self.diagnostics.truncate(kept);
            called != actions
        };
        // A function that only computes a value is inlined where patterns call it.
        match actions.as_slice() {
            [Action::Return(Some(e))]
                if rest.is_none()
                    && vars.defs.len() == count as usize
                    && !self.redefined.contains(&name.text) =>
            {
                self.inline.insert(id, e.clone());
            }
            _ => {
                self.inline.remove(&id);
            }
        }
        let p = &mut self.program.procedures[id.index()];
        (p.vars, p.body) = match inlined_any {
            true => (called_vars.defs, called),
            false => (vars.defs, actions),
        };
    }

    // ------------------------------------------------------------------ rules

    /// Lowers a rule (one IR rule per alternative of its `or`s); returns its join notation.
    fn defrule(&mut self, r: &Defrule, module: ModuleId, short: &str) -> String {
        let salience = match &r.salience {
            None => 0,
            Some(e) => match self.constant(e) {
                Some(Value::Int(i)) if (-10000..=10000).contains(&i) => i as i32,
                Some(_) => {
                    self.error("P0707", e.span(), "salience must be an integer from -10000 to 10000", "here");
                    0
                }
                None => 0,
            },
        };
        let alternatives = expand_or(&r.lhs);
        let logical = r.lhs.iter().any(|c| matches!(c, Ce::Logical(..)));
        let auto_focus = match &r.auto_focus {
            None => false,
            Some(n) if n.text == "TRUE" => true,
            Some(n) if n.text == "FALSE" => false,
            Some(n) => {
                self.error("P0707", n.span, "auto-focus is TRUE or FALSE", "here");
                false
            }
        };
        let mut notation = String::new();
        for (i, lhs) in alternatives.iter().enumerate() {
            if i > 0 {
                notation.push('\n');
            }
            let mut vars = Vars::default();
            let mut conditions = Vec::new();
            let mut shape = Vec::new();
            let specificity = super::specificity::specificity(lhs);
            let mut ok = true;
            let mut logical_conditions = 0;
            for ce in lhs {
                shape_of(ce, &mut shape);
                ok &= self.ce(ce, &mut vars, &mut conditions);
                if matches!(ce, Ce::Logical(..)) {
                    logical_conditions = conditions.len() as u32;
                }
            }
            // A rule without patterns matches once, from the root (CLIPS 6.30 has no
            // `initial-fact` pattern for it): its activation shows `*`.
            if shape.is_empty() {
                shape.push(false);
            }
            notation.push_str(&self.join_notation(&conditions));
            let mut actions = Vec::new();
            // A rule's actions inline the calls (the rules pay no call), at the cost of the
            // `[PRCCODE4]` line naming the deffunction when one of them fails.
            let inlining = std::mem::replace(&mut self.inline_in_bodies, true);
            self.body(&r.rhs, &mut vars, &mut actions, None);
            self.inline_in_bodies = inlining;
            if logical {
                make_logical(&mut actions);
            }
            if !ok {
                continue;
            }
            // Rules of other modules are named `M::r` in the IR (names are unique there); the
            // shell shows them as CLIPS does, without the module.
            let name = match module {
                ModuleId::MAIN => short.to_string(),
                m => format!("{}::{short}", self.program.module_name(m)),
            };
            self.program.rules.push(Rule {
                name,
                doc: None,
                salience,
                task: None,
                table: None,
                vars: vars.defs,
                conditions,
                actions,
                span: r.name.span,
                module,
                auto_focus,
                logical_conditions,
                specificity,
            });
            self.info.shapes.push(shape);
        }
        notation
    }

    /// CLIPS 6.30's `+j`/`=j` for a rule: a join per pattern, `not` or `exists` (tests ride on
    /// the join before them), the joins inside a group of several patterns and one for the
    /// group, and a last one for the terminal. A join is shared (`=j`) when an earlier rule has
    /// one with the same path from the top. The environment's first rule without conditions
    /// also makes the join all such rules start from, shown as a `+j`; later ones show none.
    fn join_notation(&mut self, conditions: &[Condition]) -> String {
        self.key_patterns = 0;
        self.key_locations.clear();
        let mut out = String::new();
        if conditions.is_empty() && self.joins.insert("/no-conditions".to_string()) {
            out.push_str("+j");
        }
        self.joins_of(conditions, String::new(), &mut out);
        out.push_str("+j");
        out
    }

    fn joins_of(&mut self, conditions: &[Condition], mut parent: String, out: &mut String) -> String {
        let mut i = 0;
        while i < conditions.len() {
            let c = &conditions[i];
            let mut tests = String::new();
            while let Some(Condition::Test(e, _)) = conditions.get(i + 1) {
                tests.push_str(&format!("&{}", self.located(e)));
                i += 1;
            }
            let key = match c {
                Condition::Pattern(p) => format!("{parent}/{}{tests}", self.pattern_key(p)),
                Condition::Not(group, _) | Condition::Exists(group, _) => {
                    let kind = if matches!(c, Condition::Not(..)) { "not" } else { "exists" };
                    match group.as_slice() {
                        [Condition::Pattern(p), rest @ ..]
                            if rest.iter().all(|r| matches!(r, Condition::Test(..))) =>
                        {
                            let inner: Vec<String> = rest
                                .iter()
                                .map(|r| match r {
                                    Condition::Test(e, _) => self.located(e),
                                    _ => String::new(),
                                })
                                .collect();
                            format!("{parent}/{kind}:{}{}{tests}", self.pattern_key(p), inner.join("&"))
                        }
                        _ => {
                            let inner = self.joins_of(group, parent.clone(), out);
                            format!("{parent}/{kind}-group:{inner}{tests}")
                        }
                    }
                }
                Condition::Test(e, _) => format!("{parent}/test:{}", self.located(e)),
            };
            out.push_str(if self.joins.contains(&key) { "=j" } else { "+j" });
            self.joins.insert(key.clone());
            parent = key;
            i += 1;
        }
        parent
    }

    /// A pattern as join sharing compares it: the template and its tests, with variables named
    /// by where they were bound (CLIPS's joins test positions, not names). Records the pattern's
    /// bindings.
    fn pattern_key(&mut self, p: &IrPattern) -> String {
        self.key_patterns += 1;
        let pos = self.key_patterns;
        let mut tests = Vec::new();
        for c in &p.constraints {
            match c {
                IrConstraint::Bind { slot, var, .. } => {
                    self.key_locations.insert(*var, format!("p{pos}s{}", slot.0));
                }
                IrConstraint::Compare { slot, op, rhs, .. } => {
                    tests.push(format!("{}{}{}", slot.0, op.symbol(), self.located(rhs)))
                }
                IrConstraint::Test { expr, .. } => tests.push(format!(":{}", self.located(expr))),
            }
        }
        // A pattern node of its own (unlike a deftemplate's `(p)`): its joins are new.
        if p.own_alpha {
            return format!("{}[]#{}", p.template.0, self.joins.len());
        }
        format!("{}[{}]", p.template.0, tests.join(","))
    }

    fn located<T: std::fmt::Debug>(&self, e: &T) -> String {
        let mut text = format!("{e:?}");
        for (var, loc) in &self.key_locations {
            text = text.replace(&format!("Var(VarId({}))", var.0), loc);
        }
        text
    }

    /// Lowers one conditional element into `out`; false if it had errors.
    fn ce(&mut self, ce: &Ce, vars: &mut Vars, out: &mut Vec<Condition>) -> bool {
        match ce {
            Ce::Pattern { binding, pattern, span } => {
                self.pattern(binding.as_ref(), pattern, *span, vars, out)
            }
            Ce::And(items, _) | Ce::Logical(items, _) => items.iter().all(|c| self.ce(c, vars, out)),
            Ce::Not(inner, span) => {
                let mut group = Vec::new();
                let saved = vars.bound.clone();
                let ok = self.ce(inner, vars, &mut group);
                restore(vars, saved);
                out.push(Condition::Not(group, *span));
                ok
            }
            Ce::Exists(items, span) => {
                let mut group = Vec::new();
                let saved = vars.bound.clone();
                let ok = items.iter().all(|c| self.ce(c, vars, &mut group));
                restore(vars, saved);
                out.push(Condition::Exists(group, *span));
                ok
            }
            Ce::Forall(items, span) => {
                // (forall A B...) is (not (and A (not (and B...)))).
                let saved = vars.bound.clone();
                let mut group = Vec::new();
                let mut ok = self.ce(&items[0], vars, &mut group);
                let mut inner = Vec::new();
                let saved_inner = vars.bound.clone();
                for c in &items[1..] {
                    ok &= self.ce(c, vars, &mut inner);
                }
                restore(vars, saved_inner);
                group.push(Condition::Not(inner, *span));
                restore(vars, saved);
                out.push(Condition::Not(group, *span));
                ok
            }
            Ce::Or(_, span) => {
                self.error("P0705", *span, "`or` here is not supported yet", "here");
                false
            }
            Ce::Test(e, span) => {
                let mut pre = Vec::new();
                let Some(expr) = self.value(e, vars, &mut pre) else { return false };
                if !pre.is_empty() {
                    self.error(
                        "P0705",
                        *span,
                        format!("a test that {} is not supported yet", what_needs_actions(&pre)),
                        "here",
                    );
                    return false;
                }
                out.push(Condition::Test(truth(expr), *span));
                true
            }
        }
    }

    fn pattern(
        &mut self,
        binding: Option<&Name>,
        pattern: &Pattern,
        span: Span,
        vars: &mut Vars,
        out: &mut Vec<Condition>,
    ) -> bool {
        let (relation, template) = match pattern {
            Pattern::Template { relation, .. } | Pattern::Ordered { relation, .. } => {
                (relation, self.template_of(relation))
            }
        };
        let fact_var = binding.map(|b| {
            let v = vars.id(&b.text, None, b.span);
            vars.bound[v.index()] = true;
            vars.fact_templates.insert(v, template);
            v
        });
        // A slot with two multifield elements or more matches a fact in several ways: the
        // pattern is on the splits of the template's facts, which have the same slots.
        let parent = template;
        let template = self.split_template(parent, pattern);
        let mut p = PatternOut { constraints: Vec::new(), tests: Vec::new() };
        let mut ok = true;
        match pattern {
            Pattern::Template { slots, .. } if !self.info.ordered[parent.index()] => {
                for (name, constraints) in slots {
                    let t = self.program.template(template);
                    let Some(slot) = t.slot_by_name(&name.text) else {
                        let message = format!("template `{}` has no slot `{}`", relation.text, name.text);
                        self.error("P0708", name.span, message, "no such slot");
                        ok = false;
                        continue;
                    };
                    if t.slots[slot.index()].ty == Type::Multi {
                        ok &= self.sequence(template, slot, constraints, vars, &mut p);
                    } else if let [c] = constraints.as_slice() {
                        ok &= self.field(template, slot, c, vars, &mut p);
                    } else {
                        self.error(
                            "P0708",
                            name.span,
                            format!("slot `{}` holds one value", name.text),
                            "a single-field slot",
                        );
                        ok = false;
                    }
                }
            }
            Pattern::Template { slots, .. } => {
                // `(point (x 1))` on an ordered relation: CLIPS reads it as fields.
                let _ = slots;
                self.error(
                    "P0708",
                    relation.span,
                    format!("`{}` has no slots: it is an ordered fact", relation.text),
                    "ordered",
                );
                ok = false;
            }
            Pattern::Ordered { fields, .. } if self.program.template(template).slots.is_empty() => {
                if !fields.is_empty() {
                    self.error("P0708", relation.span, format!("`{}` has no fields", relation.text), "here");
                    ok = false;
                }
            }
            Pattern::Ordered { fields, .. } => {
                if self.info.ordered[parent.index()] {
                    ok &= self.sequence(template, SlotId(0), fields, vars, &mut p);
                } else if !fields.is_empty() {
                    let message = format!(
                        "`{}` is a deftemplate: name its slots, like `({} (slot value))`",
                        relation.text, relation.text
                    );
                    self.error("P0708", relation.span, message, "slots expected");
                    ok = false;
                }
            }
        }
        // CLIPS never shares the pattern node of an ordered pattern without tests (but a split
        // template's patterns cut the multifield: they are shared), nor what hangs below it.
        let split = self.program.templates[template.index()].segments.is_some();
        let untested = p.constraints.iter().all(|c| matches!(c, IrConstraint::Bind { .. }));
        let own_alpha = self.info.ordered[template.index()] && !split && untested;
        out.push(Condition::Pattern(IrPattern {
            template,
            fact_var,
            constraints: p.constraints,
            span,
            own_alpha,
        }));
        out.extend(p.tests);
        ok
    }

    /// The template a pattern on `template` matches: `template` itself, or the split template
    /// (`Template::segments`) of the slots where the pattern has two multifield elements or
    /// more, made once per set of cuts.
    fn split_template(&mut self, template: TemplateId, pattern: &Pattern) -> TemplateId {
        let t = self.program.template(template);
        let cut = |fields: &[Constraint]| {
            let multi: Vec<bool> = fields.iter().map(is_multi).collect();
            (multi.iter().filter(|m| **m).count() > 1).then_some(multi)
        };
        let slots: Vec<(SlotId, Vec<bool>)> = match pattern {
            Pattern::Ordered { fields, .. } if self.info.ordered[template.index()] => {
                cut(fields).map(|c| (SlotId(0), c)).into_iter().collect()
            }
            Pattern::Ordered { .. } => Vec::new(),
            Pattern::Template { slots, .. } => slots
                .iter()
                .filter_map(|(name, fields)| {
                    let slot = t.slot_by_name(&name.text)?;
                    (t.slots[slot.index()].ty == Type::Multi).then_some(())?;
                    cut(fields).map(|c| (slot, c))
                })
                .collect(),
        };
        if slots.is_empty() {
            return template;
        }
        let segments = Segments { of: template, slots };
        if let Some(i) = self.program.templates.iter().position(|t| t.segments.as_ref() == Some(&segments)) {
            return TemplateId(i as u32);
        }
        let id = TemplateId(self.program.templates.len() as u32);
        let t = self.program.template(template);
        // Not a name any construct can use: a split template is not found by name.
        let name = format!("{} (split {})", t.name, id.0);
        let split = Template { segments: Some(segments), ..Template::new(name, t.slots.clone(), t.span) };
        self.program.templates.push(split);
        self.info.ordered.push(self.info.ordered[template.index()]);
        self.info.template_modules.resize(id.index(), None);
        self.info.template_modules.push(self.info.template_modules.get(template.index()).copied().flatten());
        id
    }

    /// Constraints on the fields of a multifield slot.
    fn sequence(
        &mut self,
        template: TemplateId,
        slot: SlotId,
        fields: &[Constraint],
        vars: &mut Vars,
        p: &mut PatternOut,
    ) -> bool {
        let cut = self
            .program
            .template(template)
            .segments
            .as_ref()
            .is_some_and(|s| s.slots.iter().any(|c| c.0 == slot));
        if cut {
            // The splits bind each element: no length to check.
            let mut ok = true;
            for (i, c) in fields.iter().enumerate() {
                if is_multi(c) && only_wildcard(c) {
                    continue;
                }
                let addr = self.view(template, slot, Part::Element { index: i as u32, multi: is_multi(c) });
                ok &= self.field(template, addr, c, vars, p);
            }
            return ok;
        }
        let multi: Vec<usize> =
            fields.iter().enumerate().filter(|(_, c)| is_multi(c)).map(|(i, _)| i).collect();
        let n = fields.len() as u32;
        let span = fields.first().map_or(Span::default(), |c| c.span);
        let length = self.view(template, slot, Part::Length);
        match multi.as_slice() {
            [] => p.constraints.push(IrConstraint::Compare {
                slot: length,
                op: CmpOp::Eq,
                rhs: Expr::Const(Value::Int(n as i64)),
                span,
            }),
            [_] => {
                if n > 1 {
                    p.constraints.push(IrConstraint::Compare {
                        slot: length,
                        op: CmpOp::Ge,
                        rhs: Expr::Const(Value::Int(n as i64 - 1)),
                        span,
                    });
                }
            }
            // Cut by `split_template`, above.
            _ => return false,
        }
        let mut ok = true;
        let k = multi.first().copied();
        for (i, c) in fields.iter().enumerate() {
            let i32_ = i as u32;
            let part = match k {
                Some(k) if i == k => Part::Range { from: i32_, to_end: n - 1 - i32_ },
                Some(k) if i > k => Part::NthFromEnd(n - 1 - i32_),
                _ => Part::Nth(i32_),
            };
            if matches!(part, Part::Range { .. }) && only_wildcard(c) {
                continue;
            }
            let addr = self.view(template, slot, part);
            ok &= self.field(template, addr, c, vars, p);
        }
        ok
    }

    /// The slot id of a view of a multifield slot (added to the template once).
    fn view(&mut self, template: TemplateId, slot: SlotId, part: Part) -> SlotId {
        let t = &mut self.program.templates[template.index()];
        let view = SlotView { slot, part };
        let i = match t.views.iter().position(|v| *v == view) {
            Some(i) => i,
            None => {
                t.views.push(view);
                t.views.len() - 1
            }
        };
        SlotId((t.slots.len() + i) as u32)
    }

    /// One field's constraint: terms joined by `&` and `|` (`|` binding looser).
    fn field(
        &mut self,
        template: TemplateId,
        slot: SlotId,
        c: &Constraint,
        vars: &mut Vars,
        p: &mut PatternOut,
    ) -> bool {
        let ty = self.program.template(template).slot_type(slot);
        let ty = if ty == Some(Type::Multi) { Type::Multi } else { Type::Any };
        // Split into alternatives of conjunctions.
        let mut alternatives: Vec<Vec<&Term>> = vec![Vec::new()];
        for (i, term) in c.terms.iter().enumerate() {
            if i > 0 && c.connectives[i - 1] == Connective::Or {
                alternatives.push(Vec::new());
            }
            alternatives.last_mut().expect("one at least").push(term);
        }
        // A leading variable binds the whole field (`?x&red|blue`).
        let mut field_var = None;
        if let Some(first) = alternatives[0].first()
            && !first.negated
            && let TermKind::Variable(name) | TermKind::MultiVariable(name) = &first.kind
            && (alternatives.len() == 1 || alternatives[0].len() > 1)
        {
            let v = vars.id(name, Some(ty), first.span);
            if vars.is_bound(v) {
                if alternatives.len() == 1 {
                    // An ordinary join or intra-pattern equality; handled with the rest below.
                } else {
                    p.constraints.push(IrConstraint::Compare {
                        slot,
                        op: CmpOp::Eq,
                        rhs: Expr::Var(v),
                        span: first.span,
                    });
                    field_var = Some(v);
                    alternatives[0].remove(0);
                }
            } else {
                p.constraints.push(IrConstraint::Bind { slot, var: v, span: first.span });
                vars.bound[v.index()] = true;
                field_var = Some(v);
                alternatives[0].remove(0);
            }
        }
        if alternatives.len() == 1 {
            let mut ok = true;
            for term in alternatives[0].clone() {
                ok &= self.term(slot, ty, term, vars, p, &mut field_var);
            }
            return ok;
        }
        // A disjunction: a test on the field's value, bound to a variable.
        let v = match field_var {
            Some(v) => v,
            None => {
                let v = vars.hidden(Some(ty), c.span);
                p.constraints.push(IrConstraint::Bind { slot, var: v, span: c.span });
                vars.bound[v.index()] = true;
                v
            }
        };
        let mut any = Vec::new();
        for alt in &alternatives {
            let mut all = Vec::new();
            for term in alt {
                match self.term_test(v, term, vars) {
                    Some(e) => all.push(e),
                    None => return false,
                }
            }
            any.push(Expr::Fn(Func::And, all));
        }
        p.test(truth(Expr::Fn(Func::Or, any)), c.span);
        true
    }

    /// One term of a conjunction on `slot`.
    fn term(
        &mut self,
        slot: SlotId,
        ty: Type,
        term: &Term,
        vars: &mut Vars,
        p: &mut PatternOut,
        field_var: &mut Option<VarId>,
    ) -> bool {
        let op = if term.negated { CmpOp::Ne } else { CmpOp::Eq };
        let span = term.span;
        match &term.kind {
            TermKind::SingleWildcard | TermKind::MultiWildcard => {
                if term.negated {
                    self.error("P0701", span, "a wildcard cannot be negated", "here");
                    return false;
                }
            }
            TermKind::Constant(a) => {
                let value = self.atom_value(a);
                p.constraints.push(IrConstraint::Compare { slot, op, rhs: Expr::Const(value), span });
            }
            TermKind::Variable(name) | TermKind::MultiVariable(name) => {
                let v = vars.id(name, Some(ty), span);
                if vars.is_bound(v) {
                    p.constraints.push(IrConstraint::Compare { slot, op, rhs: Expr::Var(v), span });
                } else if term.negated {
                    self.error(
                        "P0709",
                        span,
                        format!("`?{name}` is negated before it is bound"),
                        "not bound yet",
                    );
                    return false;
                } else {
                    p.constraints.push(IrConstraint::Bind { slot, var: v, span });
                    vars.bound[v.index()] = true;
                    field_var.get_or_insert(v);
                }
            }
            TermKind::ReturnValue(e) => {
                let mut pre = Vec::new();
                let Some(rhs) = self.value(e, vars, &mut pre) else { return false };
                if !pre.is_empty() {
                    self.error(
                        "P0705",
                        span,
                        format!("a constraint that {} is not supported yet", what_needs_actions(&pre)),
                        "here",
                    );
                    return false;
                }
                p.constraints.push(IrConstraint::Compare { slot, op, rhs, span });
            }
            TermKind::Predicate(_) => {
                let v = match field_var {
                    Some(v) => *v,
                    None => {
                        let v = vars.hidden(Some(ty), span);
                        p.constraints.push(IrConstraint::Bind { slot, var: v, span });
                        vars.bound[v.index()] = true;
                        *field_var = Some(v);
                        v
                    }
                };
                let Some(test) = self.term_test(v, term, vars) else { return false };
                // `?x&:(< ?x ?y)`: a comparison of the field with something else is a test of
                // the pattern's own join (or an alpha test), not a test after it.
                match field_comparison(&test, v) {
                    Some((op, rhs)) => p.constraints.push(IrConstraint::Compare { slot, op, rhs, span }),
                    None => p.test(truth(test), span),
                }
            }
        }
        true
    }

    /// A term as a CLIPS boolean expression over the field's variable `v`.
    fn term_test(&mut self, v: VarId, term: &Term, vars: &mut Vars) -> Option<Expr> {
        let field = Expr::Var(v);
        let test = match &term.kind {
            TermKind::SingleWildcard | TermKind::MultiWildcard => {
                Expr::Const(Value::Symbol(self.program.symbols.truth(true)))
            }
            TermKind::Constant(a) => Expr::Fn(Func::Eq, vec![field, Expr::Const(self.atom_value(a))]),
            TermKind::Variable(name) | TermKind::MultiVariable(name) => {
                let Some(&w) = vars.by_name.get(name).filter(|&&w| vars.is_bound(w)) else {
                    self.error(
                        "P0709",
                        term.span,
                        format!("`?{name}` is used in `|` before it is bound"),
                        "bind it earlier",
                    );
                    return None;
                };
                Expr::Fn(Func::Eq, vec![field, Expr::Var(w)])
            }
            TermKind::Predicate(e) | TermKind::ReturnValue(e) => {
                let mut pre = Vec::new();
                let inner = self.value(e, vars, &mut pre)?;
                if !pre.is_empty() {
                    self.error(
                        "P0705",
                        term.span,
                        format!("a constraint that {} is not supported yet", what_needs_actions(&pre)),
                        "here",
                    );
                    return None;
                }
                if matches!(term.kind, TermKind::Predicate(_)) {
                    inner
                } else {
                    Expr::Fn(Func::Eq, vec![field, inner])
                }
            }
        };
        Some(if term.negated { Expr::Fn(Func::Not, vec![test]) } else { test })
    }

    fn atom_value(&mut self, a: &Atom) -> Value {
        match a {
            Atom::Int(i) => Value::Int(*i),
            Atom::Float(f) => Value::Float(*f),
            Atom::Str(s) => Value::Str(Arc::from(s.as_str())),
            Atom::Symbol(s) => Value::Symbol(self.program.symbols.intern(s)),
            _ => self.nil(),
        }
    }

    // ------------------------------------------------------------ right-hand sides

    /// Lowers a body; with `tail`, the last expression's value is returned (deffunctions).
    fn body(&mut self, body: &[Sexpr], vars: &mut Vars, out: &mut Vec<Action>, tail: Option<Tail>) {
        if let (Some(t), true) = (tail, body.is_empty()) {
            // An empty body (a function's, a branch not given) has the value FALSE in CLIPS.
            return tail_value(self.false_value(), out, t);
        }
        self.in_body += 1;
        for (i, e) in body.iter().enumerate() {
            if let (Some(t), true) = (tail, i + 1 == body.len()) {
                self.tail(e, vars, out, t);
            } else {
                self.action(e, vars, out);
            }
        }
        self.in_body -= 1;
    }

    /// The last expression of a body whose value is wanted: returned from a deffunction, or
    /// assigned (an `if` used as a value).
    fn tail(&mut self, e: &Sexpr, vars: &mut Vars, out: &mut Vec<Action>, tail: Tail) {
        if let Sexpr::Call(call) = e {
            match call.function.text.as_str() {
                "if" if self.pure_if(call, vars).is_none() => {
                    return self.if_action(call, vars, out, Some(tail));
                }
                "switch" => return self.switch(call, vars, out, Some(tail)),
                "progn" => return self.body(&call.args, vars, out, Some(tail)),
                // Loops give FALSE.
                "while" | "loop-for-count" => {
                    self.action(e, vars, out);
                    return tail_value(self.false_value(), out, tail);
                }
                "progn$" | "foreach" => return self.foreach(call, vars, out, Some(tail)),
                "printout" | "return" | "halt" | "exit" | "reset" | "retract" | "break" => {
                    return self.action(e, vars, out);
                }
                _ => {}
            }
        }
        let mut pre = Vec::new();
        if let Some(v) = self.value(e, vars, &mut pre) {
            out.extend(pre);
            tail_value(v, out, tail);
        }
    }

    fn false_value(&self) -> Expr {
        Expr::Const(Value::Symbol(self.program.symbols.truth(false)))
    }

    /// One expression evaluated for its effect.
    fn action(&mut self, e: &Sexpr, vars: &mut Vars, out: &mut Vec<Action>) {
        let Sexpr::Call(call) = e else {
            return; // a bare constant or variable does nothing
        };
        let args = &call.args;
        let span = call.span;
        match call.function.text.as_str() {
            "assert" => {
                for f in args {
                    let mut pre = Vec::new();
                    if let Some((template, slots)) = self.fact_exprs(f, vars, &mut pre) {
                        out.extend(pre);
                        out.push(Action::Insert { template, slots, logical: false, result: None });
                    }
                }
            }
            "retract" => {
                for a in args {
                    if let Some(v) = self.fact_var(a, vars, out) {
                        out.push(Action::Retract { fact: v });
                    }
                }
            }
            "modify" | "duplicate" => {
                self.modify(call, vars, out, None);
            }
            "printout" => {
                let Some(router) = args.first() else {
                    return self.error("P0710", span, "`printout` needs a logical name, like `t`", "here");
                };
                let router = match router {
                    Sexpr::Atom(Atom::Symbol(s), _) => {
                        Expr::Const(Value::Symbol(self.program.symbols.intern(s)))
                    }
                    Sexpr::Atom(Atom::Str(s), _) => Expr::Const(Value::Str(Arc::from(s.as_str()))),
                    // A logical name computed when it runs (`(printout ?*output* ...)`).
                    other => {
                        let mut pre = Vec::new();
                        let Some(router) = self.value(other, vars, &mut pre) else { return };
                        out.extend(pre);
                        router
                    }
                };
                // CLIPS prints each argument as it evaluates it: a part whose evaluation has
                // effects (a deffunction that prints) comes after the parts before it.
                let mut parts = Vec::new();
                for a in &args[1..] {
                    let mut pre = Vec::new();
                    let part = match a {
                        Sexpr::Atom(Atom::Symbol(s), _) if s == "crlf" => {
                            Expr::Const(Value::Str(Arc::from("\n")))
                        }
                        Sexpr::Atom(Atom::Symbol(s), _) if s == "tab" => {
                            Expr::Const(Value::Str(Arc::from("\t")))
                        }
                        Sexpr::Atom(Atom::Symbol(s), _) if s == "vtab" => {
                            Expr::Const(Value::Str(Arc::from("\x0B")))
                        }
                        Sexpr::Atom(Atom::Symbol(s), _) if s == "ff" => {
                            Expr::Const(Value::Str(Arc::from("\x0C")))
                        }
                        a => match self.value(a, vars, &mut pre) {
                            Some(e) => e,
                            None => return,
                        },
                    };
                    if !pre.is_empty() && !parts.is_empty() {
                        out.push(Action::Write { router: router.clone(), parts: std::mem::take(&mut parts) });
                    }
                    out.extend(pre);
                    parts.push(part);
                }
                out.push(Action::Write { router, parts });
            }
            "bind" => {
                let mut pre = Vec::new();
                if let Some(a) = self.bind(call, vars, &mut pre) {
                    out.extend(pre);
                    out.push(a);
                }
            }
            "if" => self.if_action(call, vars, out, None),
            "switch" => self.switch(call, vars, out, None),
            "while" => {
                let Some(cond) = args.first() else {
                    return self.error("P0710", span, "`while` needs a condition", "here");
                };
                let mut pre = Vec::new();
                let Some(cond) = self.value(cond, vars, &mut pre) else { return };
                let body = strip_keyword(&args[1..], "do");
                let mut actions = Vec::new();
                self.body(body, vars, &mut actions, None);
                out.push(Action::While { pre, cond: truth(cond), body: actions });
            }
            "loop-for-count" => self.loop_for_count(call, vars, out),
            "progn$" | "foreach" => self.foreach(call, vars, out, None),
            "progn" => self.body(args, vars, out, None),
            "return" => {
                let mut pre = Vec::new();
                let value = match args.first() {
                    Some(a) => match self.value(a, vars, &mut pre) {
                        Some(v) => Some(v),
                        None => return,
                    },
                    None => None,
                };
                out.extend(pre);
                out.push(Action::Return(value));
            }
            "break" => out.push(Action::Break),
            "halt" => out.push(Action::Halt),
            "exit" => out.push(Action::Exit),
            "reset" => out.push(Action::Reset),
            "set-current-module" => self.error(
                "P0705",
                span,
                "`set-current-module` inside a rule or function is not supported yet",
                "use it at the top level",
            ),
            _ => {
                // A function called for its effect (a deffunction) or for nothing.
                let mut pre = Vec::new();
                if let Some(value) = self.value(e, vars, &mut pre) {
                    out.extend(pre);
                    if !matches!(value, Expr::Var(_) | Expr::Const(_)) {
                        let t = vars.hidden(Some(Type::Any), span);
                        out.push(Action::Bind { var: t, value });
                    }
                }
            }
        }
    }

    fn bind(&mut self, call: &Call, vars: &mut Vars, pre: &mut Vec<Action>) -> Option<Action> {
        let args = &call.args;
        let value = match args.len() {
            0 => {
                self.error("P0710", call.span, "`bind` needs a variable", "here");
                return None;
            }
            1 => Expr::Const(Value::Symbol(self.program.symbols.truth(false))),
            2 => self.value(&args[1], vars, pre)?,
            // (bind ?x a b c) binds a multifield.
            _ => {
                let items = args[1..].iter().map(|a| self.value(a, vars, pre)).collect::<Option<Vec<_>>>()?;
                Expr::Fn(Func::Create, items)
            }
        };
        match &args[0] {
            Sexpr::Atom(Atom::Variable(name) | Atom::MultiVariable(name), span) => {
                let v = vars.id(name, Some(Type::Any), *span);
                vars.bound[v.index()] = true;
                // `(bind ?f (assert ...))`: ?f names a fact of that template.
                if let Expr::Var(t) = &value
                    && let Some(&template) = vars.fact_templates.get(t)
                {
                    vars.fact_templates.insert(v, template);
                }
                Some(Action::Bind { var: v, value })
            }
            Sexpr::Atom(Atom::Global(name), span) => {
                let global = self.global(name, *span)?;
                // `(bind ?*x*)` with no value gives the global its initial value again.
                let value = match args.len() {
                    1 => self.program.globals[global.index()].init.clone(),
                    _ => value,
                };
                Some(Action::SetGlobal { global, value })
            }
            other => {
                self.error("P0710", other.span(), "`bind` assigns a variable", "not a variable");
                None
            }
        }
    }

    /// `(modify ?f (slot e) ...)` / `(duplicate ...)`, into `out`, its value into `result`;
    /// returns the fact's template, if known.
    fn modify(
        &mut self,
        call: &Call,
        vars: &mut Vars,
        out: &mut Vec<Action>,
        result: Option<VarId>,
    ) -> Option<Option<TemplateId>> {
        let mut pre = Vec::new();
        let fact = call.args.first().and_then(|a| self.fact_var(a, vars, &mut pre))?;
        let (template, slots) = self.slot_changes(fact, &call.args[1..], vars, &mut pre)?;
        // Not known from a pattern or an `assert`: the slots are numbered in the first
        // deftemplate that has them all, found by name in the fact's own when it runs.
        let known = vars.fact_templates.get(&fact) == Some(&template);
        let of = (!known).then_some(template);
        out.extend(pre);
        out.push(if call.function.text == "modify" {
            Action::Modify { fact, slots, of, result }
        } else {
            Action::Duplicate { fact, slots, of, result }
        });
        Some(known.then_some(template))
    }

    fn if_action(&mut self, call: &Call, vars: &mut Vars, out: &mut Vec<Action>, tail: Option<Tail>) {
        let args = &call.args;
        let Some(cond) = args.first() else {
            return self.error("P0710", call.span, "`if` needs a condition", "here");
        };
        let mut pre = Vec::new();
        let Some(cond) = self.value(cond, vars, &mut pre) else { return };
        let rest = strip_keyword(&args[1..], "then");
        let split = rest.iter().position(|a| matches!(a, Sexpr::Atom(Atom::Symbol(s), _) if s == "else"));
        let (then_part, else_part) = match split {
            Some(i) => (&rest[..i], &rest[i + 1..]),
            None => (rest, &[][..]),
        };
        let mut then = Vec::new();
        self.body(then_part, vars, &mut then, tail);
        let mut otherwise = Vec::new();
        self.body(else_part, vars, &mut otherwise, tail);
        out.extend(pre);
        out.push(Action::If { cond: truth(cond), then, otherwise });
    }

    /// `(switch e (case v then a...)... [(default d...)])`: `e` evaluated once, then the cases'
    /// values in order until one is `eq` to it; a chain of `if`s on a hidden variable.
    fn switch(&mut self, call: &Call, vars: &mut Vars, out: &mut Vec<Action>, tail: Option<Tail>) {
        let Some(subject) = call.args.first() else {
            return self.error("P0710", call.span, "`switch` needs an expression to test", "here");
        };
        let mut pre = Vec::new();
        let Some(subject) = self.value(subject, vars, &mut pre) else { return };
        let t = vars.hidden(Some(Type::Any), call.span);
        vars.bound[t.index()] = true;
        out.extend(pre);
        out.push(Action::Bind { var: t, value: subject });
        // The cases, then the default, each with its actions; built from the last one up.
        let mut cases = Vec::new();
        let mut default: Option<&[Sexpr]> = None;
        for arg in &call.args[1..] {
            let clause = match arg {
                Sexpr::Call(c) if c.function.text == "case" && default.is_none() => c,
                Sexpr::Call(c) if c.function.text == "default" && default.is_none() => {
                    default = Some(&c.args);
                    continue;
                }
                other => {
                    let what = if default.is_some() {
                        "nothing may follow `(default ...)`"
                    } else {
                        "expected `(case VALUE then ...)` or `(default ...)`"
                    };
                    return self.error("P0710", other.span(), what, "here");
                }
            };
            let Some(value) = clause.args.first() else {
                return self.error("P0710", clause.span, "`case` needs a value", "here");
            };
            let body = strip_keyword(&clause.args[1..], "then");
            if clause.args.get(1).is_none_or(|a| !matches!(a, Sexpr::Atom(Atom::Symbol(s), _) if s == "then"))
            {
                return self.error("P0710", clause.span, "expected `then` after the case's value", "here");
            }
            cases.push((value, body));
        }
        let mut otherwise = Vec::new();
        self.body(default.unwrap_or(&[]), vars, &mut otherwise, tail);
        let mut lowered = Vec::new();
        for (value, body) in &cases {
            let mut pre = Vec::new();
            let Some(v) = self.value(value, vars, &mut pre) else { return };
            let mut then = Vec::new();
            self.body(body, vars, &mut then, tail);
            lowered.push((pre, v, then));
        }
        for (pre, v, then) in lowered.into_iter().rev() {
            let cond = truth(Expr::Fn(Func::Eq, vec![Expr::Var(t), v]));
            let mut chain = pre;
            chain.push(Action::If { cond, then, otherwise });
            otherwise = chain;
        }
        out.extend(otherwise);
    }

    /// `(if c then a else b)` with one expression per branch and no effects anywhere: an
    /// expression (`Func::If`), so that it may be inlined and used in patterns. Reports nothing:
    /// `None` sends the caller to the general form, which reports.
    fn pure_if(&mut self, call: &Call, vars: &mut Vars) -> Option<Expr> {
        let args = &call.args;
        let rest = strip_keyword(args.get(1..)?, "then");
        let (a, b) = match rest {
            [a] => (a, None),
            [a, Sexpr::Atom(Atom::Symbol(e), _), b] if e == "else" => (a, Some(b)),
            _ => return None,
        };
        let (diags, bound) = (self.diagnostics.len(), vars.bound.clone());
        let n_vars = vars.defs.len();
        let mut pre = Vec::new();
        let parts = [Some(&args[0]), Some(a), b].map(|p| p.map(|p| self.value(p, vars, &mut pre)));
        let pure = pre.is_empty() && vars.defs.len() == n_vars && self.diagnostics.len() == diags;
        self.diagnostics.truncate(diags);
        if !pure {
            vars.truncate(n_vars);
            vars.bound = bound;
            return None;
        }
        let [Some(Some(c)), Some(Some(a)), b] = parts else { return None };
        let b = match b {
            Some(Some(b)) => b,
            Some(None) => return None,
            None => Expr::Const(Value::Symbol(self.program.symbols.truth(false))),
        };
        Some(Expr::Fn(Func::If, vec![c, a, b]))
    }

    /// `(loop-for-count N ...)`, `(loop-for-count (?i N) ...)`, `(loop-for-count (?i a b) ...)`:
    /// the bounds are evaluated once.
    fn loop_for_count(&mut self, call: &Call, vars: &mut Vars, out: &mut Vec<Action>) {
        let args = &call.args;
        let Some(spec) = args.first() else {
            return self.error("P0710", call.span, "`loop-for-count` needs a count", "here");
        };
        let mut pre = Vec::new();
        // The loop's variable is its own: it hides any of the same name in the body.
        let mut named = None;
        let (var, from, to) = match spec {
            Sexpr::Call(c) if c.args.is_empty() || c.function.text.starts_with('?') => {
                // `(?i 1 10)` parses as a call whose "function" is the variable.
                let name = c.function.text.trim_start_matches('?').to_string();
                let (from, to) = match c.args.as_slice() {
                    [to] => (Expr::Const(Value::Int(1)), self.value(to, vars, &mut pre)),
                    [from, to] => (
                        self.value(from, vars, &mut pre).unwrap_or(Expr::Const(Value::Int(1))),
                        self.value(to, vars, &mut pre),
                    ),
                    _ => (Expr::Const(Value::Int(1)), None),
                };
                let Some(to) = to else {
                    return self.error(
                        "P0710",
                        c.span,
                        "expected `(?var end)` or `(?var start end)`",
                        "here",
                    );
                };
                let (v, earlier) = vars.hide(&name, c.function.span);
                named = Some((name, earlier));
                (v, from, to)
            }
            other => {
                let Some(to) = self.value(other, vars, &mut pre) else { return };
                (vars.hidden(Some(Type::Any), call.span), Expr::Const(Value::Int(1)), to)
            }
        };
        let end = vars.hidden(Some(Type::Any), call.span);
        vars.bound[var.index()] = true;
        vars.bound[end.index()] = true;
        out.extend(pre);
        out.push(Action::Bind { var, value: from });
        out.push(Action::Bind { var: end, value: to });
        let mut body = Vec::new();
        self.body(strip_keyword(&args[1..], "do"), vars, &mut body, None);
        if let Some((name, earlier)) = named {
            vars.unhide(&name, earlier);
        }
        body.push(Action::Bind {
            var,
            value: Expr::Fn(Func::Add, vec![Expr::Var(var), Expr::Const(Value::Int(1))]),
        });
        let cond = truth(Expr::Fn(Func::Le, vec![Expr::Var(var), Expr::Var(end)]));
        out.push(Action::While { pre: Vec::new(), cond, body });
    }

    /// `(progn$ (?x list) ...)` and `(foreach ?x list ...)`; `?x-index` is the position.
    /// `progn$` / `foreach`; with `tail`, its value is the last expression's in the last turn
    /// (FALSE when there is none), kept in a hidden variable.
    fn foreach(&mut self, call: &Call, vars: &mut Vars, out: &mut Vec<Action>, tail: Option<Tail>) {
        let args = &call.args;
        let mut pre = Vec::new();
        let (name, list, body) = match (call.function.text.as_str(), args.first()) {
            ("progn$", Some(Sexpr::Call(c))) if c.function.text.starts_with('?') && c.args.len() == 1 => {
                (c.function.text.trim_start_matches('?').to_string(), &c.args[0], &args[1..])
            }
            ("foreach", Some(Sexpr::Atom(Atom::Variable(n), _))) if args.len() >= 2 => {
                (n.clone(), &args[1], &args[2..])
            }
            _ => {
                return self.error(
                    "P0710",
                    call.span,
                    format!("expected `({} (?var list) ...)`", call.function.text),
                    "here",
                );
            }
        };
        let Some(list) = self.value(list, vars, &mut pre) else { return };
        // The loop's variables are its own: they hide any of the same names in the body.
        let index_name = format!("{name}-index");
        let (var, earlier) = vars.hide(&name, call.span);
        let (index, earlier_index) = vars.hide(&index_name, call.span);
        let last = tail.map(|_| vars.hidden(Some(Type::Any), call.span));
        let mut actions = Vec::new();
        self.body(strip_keyword(body, "do"), vars, &mut actions, last.map(Tail::Assign));
        vars.unhide(&index_name, earlier_index);
        vars.unhide(&name, earlier);
        out.extend(pre);
        if let Some(last) = last {
            vars.bound[last.index()] = true;
            out.push(Action::Bind { var: last, value: self.false_value() });
        }
        out.push(Action::ForEach { var, index: Some(index), list, body: actions });
        if let (Some(last), Some(tail)) = (last, tail) {
            tail_value(Expr::Var(last), out, tail);
        }
    }

    /// A fact-set query, `(KIND ((?var template...) ...) query action...)`, into `pre`; its
    /// value is a temporary's. Its variables are its own: they hide any of the same name
    /// while the query and its actions are lowered.
    fn fact_set(
        &mut self,
        kind: FactSetKind,
        call: &Call,
        vars: &mut Vars,
        pre: &mut Vec<Action>,
    ) -> Option<Expr> {
        let usage = format!(
            "expected `({} ((?var template...) ...) query{})`",
            call.function.text,
            if kind.has_body() { " action..." } else { "" }
        );
        let spec = match (call.args.first(), call.args.len()) {
            (Some(Sexpr::Call(spec)), n)
                if spec.function.text.is_empty() && (n == 2 || kind.has_body() && n > 2) =>
            {
                spec
            }
            _ => {
                self.error("P0710", call.span, usage, "here");
                return None;
            }
        };
        let mut members = Vec::new();
        let mut hidden_names = Vec::new();
        let mut ok = !spec.args.is_empty();
        for m in &spec.args {
            let member = match m {
                Sexpr::Call(m) if m.function.text.len() > 1 && !m.args.is_empty() => {
                    m.function.text.strip_prefix('?').map(|name| (name, m))
                }
                _ => None,
            };
            let Some((name, m)) = member else {
                ok = false;
                continue;
            };
            let mut templates = Vec::new();
            for t in &m.args {
                match t {
                    Sexpr::Atom(Atom::Symbol(t), span) => {
                        match self.info.template_named(&self.program, self.current, t) {
                            Some(id) => templates.push(id),
                            None => {
                                self.error_clips_says(
                                    "P0708",
                                    *span,
                                    format!("no deftemplate `{t}`"),
                                    "not defined before the query",
                                    format!("[PRNTUTIL1] Unable to find deftemplate {t}.\n"),
                                );
                                return None;
                            }
                        }
                    }
                    _ => ok = false,
                }
            }
            hidden_names.push((name.to_string(), vars.by_name.remove(name)));
            let v = vars.id(name, Some(Type::Any), m.function.span);
            vars.bound[v.index()] = true;
            if let [t] = templates[..] {
                vars.fact_templates.insert(v, t);
            }
            vars.members.insert(v, templates.clone());
            members.push((v, templates));
        }
        if !ok {
            self.error("P0710", spec.span, usage, "each member is `(?var template...)`");
            return None;
        }
        let mut query_pre = Vec::new();
        let query = self.value(&call.args[1], vars, &mut query_pre);
        let result = vars.hidden(Some(Type::Any), call.span);
        vars.bound[result.index()] = true;
        let mut body = Vec::new();
        if kind.has_body() {
            self.body(&call.args[2..], vars, &mut body, Some(Tail::Assign(result)));
        }
        for (name, earlier) in hidden_names.into_iter().rev() {
            match earlier {
                Some(v) => vars.by_name.insert(name, v),
                None => vars.by_name.remove(&name),
            };
        }
        pre.push(Action::FactSet { kind, members, pre: query_pre, query: truth(query?), body, result });
        Some(Expr::Var(result))
    }

    /// `(sort f items...)` and `(funcall f args...)`, where `f` names a function or a
    /// deffunction: a `funcall` is a call of `f`; a sort compares by a call of `f` on two
    /// temporaries (`Action::Sort`).
    fn call_by_name(&mut self, call: &Call, vars: &mut Vars, pre: &mut Vec<Action>) -> Option<Expr> {
        let what = call.function.text.as_str();
        let Some(Sexpr::Atom(Atom::Symbol(f), f_span)) = call.args.first() else {
            let message = format!(
                "`{what}` needs the name of a function (a name computed when it runs is not supported yet)"
            );
            self.error("P0705", call.span, message, "here");
            return None;
        };
        let named = |args: Vec<Sexpr>| Call {
            function: Name { text: f.clone(), span: *f_span },
            args,
            span: call.span,
        };
        if what == "funcall" {
            return self.call_value(&named(call.args[1..].to_vec()), vars, pre);
        }
        let items = Expr::Fn(Func::Create, self.args(&call.args[1..], vars, pre)?);
        let [a, b] = [(); 2].map(|_| {
            let v = vars.hidden(Some(Type::Any), call.span);
            vars.bound[v.index()] = true;
            v
        });
        let var = |v: VarId| Sexpr::Atom(Atom::Variable(vars.defs[v.index()].name.clone()), call.span);
        let compare = named(vec![var(a), var(b)]);
        let mut compare_pre = Vec::new();
        let swap = self.call_value(&compare, vars, &mut compare_pre)?;
        let result = vars.hidden(Some(Type::Any), call.span);
        vars.bound[result.index()] = true;
        pre.push(Action::Sort { items, a, b, pre: compare_pre, swap: truth(swap), result });
        Some(Expr::Var(result))
    }

    /// `?p:slot` in a fact-set query: the slot of the fact that member `?p` names, read where
    /// the working memory is.
    fn member_slot(
        &mut self,
        name: &str,
        span: Span,
        vars: &mut Vars,
        pre: &mut Vec<Action>,
    ) -> Option<Expr> {
        let (member, slot) = name.split_once(':').expect("checked by the caller");
        let Some(templates) = vars.by_name.get(member).and_then(|v| vars.members.get(v)) else {
            self.error(
                "P0709",
                span,
                format!("`?{name}` is not bound"),
                "`?var:slot` reads a fact-set query's member",
            );
            return None;
        };
        let missing =
            templates.iter().find(|t| self.program.templates[t.index()].slot_by_name(slot).is_none());
        if let Some(t) = missing {
            let message =
                format!("deftemplate `{}` has no slot `{slot}`", self.program.templates[t.index()].name);
            self.error("P0708", span, message, "not a slot of the member's template");
            return None;
        }
        let fact = Expr::Var(vars.by_name[member]);
        let t = vars.hidden(Some(Type::Any), span);
        vars.bound[t.index()] = true;
        let slot = Expr::Const(Value::Symbol(self.program.symbols.intern(slot)));
        pre.push(Action::FactQuery { query: FactQuery::MemberSlot, args: vec![fact, slot], result: t });
        Some(Expr::Var(t))
    }

    /// The variable that names the fact of a `retract`, `modify` or `duplicate`: a fact
    /// variable, or a temporary (assigned in `pre`) holding what an expression gives, a fact
    /// address or a fact index (`(modify 3 ...)`).
    fn fact_var(&mut self, a: &Sexpr, vars: &mut Vars, pre: &mut Vec<Action>) -> Option<VarId> {
        match a {
            Sexpr::Atom(Atom::Variable(name), span) => match vars.by_name.get(name) {
                // Bound by `?f <- (pattern)` or holding a fact address (checked when it runs).
                Some(&v) if vars.is_bound(v) => Some(v),
                _ => {
                    self.error(
                        "P0709",
                        *span,
                        format!("`?{name}` is not bound to a fact"),
                        "bind it with `?f <- (pattern)`",
                    );
                    None
                }
            },
            Sexpr::Atom(Atom::Symbol(star), span) if star == "*" => {
                self.error(
                    "P0705",
                    *span,
                    "`*` (every fact) in a rule or a deffunction is not supported yet",
                    "here",
                );
                None
            }
            other => {
                let value = self.value(other, vars, pre)?;
                let v = vars.hidden(Some(Type::Any), other.span());
                vars.bound[v.index()] = true;
                pre.push(Action::Bind { var: v, value });
                Some(v)
            }
        }
    }

    /// `(slot value...)` changes of `modify` / `duplicate`, on the fact bound to `fact`.
    fn slot_changes(
        &mut self,
        fact: VarId,
        changes: &[Sexpr],
        vars: &mut Vars,
        pre: &mut Vec<Action>,
    ) -> Option<(TemplateId, Vec<(SlotId, Expr)>)> {
        // A fact address from elsewhere (a fact index, a deffunction's parameter, a global):
        // the first deftemplate with every slot named (`Action::Modify::of`).
        let named = |t: &Template| {
            changes.iter().all(|c| matches!(c, Sexpr::Call(c) if t.slot_by_name(&c.function.text).is_some()))
        };
        let first = || {
            (0..self.program.templates.len())
                .filter(|&i| !self.info.ordered[i] && self.program.templates[i].segments.is_none())
                .find(|&i| named(&self.program.templates[i]))
                .map(|i| TemplateId(i as u32))
        };
        let Some(template) = vars.fact_templates.get(&fact).copied().or_else(first) else {
            let span = changes.first().map_or(Span::default(), Sexpr::span);
            let message = "`modify` of a fact address not bound by a pattern or an `assert`, with slots \
                           no deftemplate has all of, is not supported yet";
            self.error("P0705", span, message, "its template is not known here");
            return None;
        };
        let mut out = Vec::new();
        for c in changes {
            let Sexpr::Call(change) = c else {
                self.error("P0710", c.span(), "expected `(slot value)`", "here");
                return None;
            };
            out.push(self.slot_value(template, change, vars, pre)?);
        }
        Some((template, out))
    }

    fn slot_value(
        &mut self,
        template: TemplateId,
        change: &Call,
        vars: &mut Vars,
        pre: &mut Vec<Action>,
    ) -> Option<(SlotId, Expr)> {
        let t = self.program.template(template);
        let Some(slot) = t.slot_by_name(&change.function.text) else {
            let message = format!("template `{}` has no slot `{}`", t.name, change.function.text);
            self.error("P0708", change.function.span, message, "no such slot");
            return None;
        };
        let multi = t.slots[slot.index()].ty == Type::Multi;
        let items =
            written_values(&change.args).map(|a| self.value(a, vars, pre)).collect::<Option<Vec<_>>>()?;

        let value = if multi {
            Expr::Fn(Func::Create, items)
        } else {
            match <[Expr; 1]>::try_from(items) {
                Ok([e]) => e,
                Err(_) => {
                    self.error(
                        "P0708",
                        change.span,
                        format!("slot `{}` holds one value", change.function.text),
                        "a single-field slot",
                    );
                    return None;
                }
            }
        };
        Some((slot, value))
    }

    /// A fact as in `assert` and `deffacts`: the template and the slot expressions.
    fn fact_exprs(
        &mut self,
        f: &Sexpr,
        vars: &mut Vars,
        pre: &mut Vec<Action>,
    ) -> Option<(TemplateId, Vec<(SlotId, Expr)>)> {
        let Sexpr::Call(call) = f else {
            self.error("P0710", f.span(), "expected a fact, like `(point 1 2)`", "here");
            return None;
        };
        let template = self.template_of(&call.function);
        if self.info.ordered[template.index()] {
            let items =
                written_values(&call.args).map(|a| self.value(a, vars, pre)).collect::<Option<Vec<_>>>()?;
            return Some((template, vec![(SlotId(0), Expr::Fn(Func::Create, items))]));
        }
        let mut slots = Vec::new();
        for a in &call.args {
            let Sexpr::Call(change) = a else {
                self.error(
                    "P0710",
                    a.span(),
                    format!("`{}` is a deftemplate: expected `(slot value)`", call.function.text),
                    "here",
                );
                return None;
            };
            let given = self.slot_value(template, change, vars, pre)?;
            if let Some(refused) = refused_literal(&self.info, &self.program, template, given.0, change) {
                self.diagnostics.push(refused);
                return None;
            }
            slots.push(given);
        }
        let given: Vec<SlotId> = slots.iter().map(|(s, _)| *s).collect();
        if let Some(missing) = missing_required(&self.info, &self.program, template, &given, call) {
            self.diagnostics.push(missing);
            return None;
        }
        let dynamic = self.info.dynamic_defaults.get(&template).cloned().unwrap_or_default();
        for (slot, exprs) in dynamic {
            if slots.iter().any(|(s, _)| *s == slot) {
                continue;
            }
            let multi = self.program.template(template).slots[slot.index()].ty == Type::Multi;
            let mut items = exprs.iter().map(|e| self.value(e, vars, pre)).collect::<Option<Vec<_>>>()?;
            let value = match items.len() {
                1 if !multi => items.remove(0),
                0 if !multi => Expr::Const(self.nil()),
                _ => Expr::Fn(Func::Create, items),
            };
            slots.push((slot, value));
        }
        Some((template, slots))
    }

    /// A global by name, reported (P0709) when no defglobal defines it.
    fn global(&mut self, name: &str, span: Span) -> Option<GlobalId> {
        let found = self.globals.get(name).copied();
        if found.is_none() {
            self.error(
                "P0709",
                span,
                format!("global `?*{name}*` is not defined"),
                "no defglobal defines it",
            );
        }
        found
    }

    /// An expression's value; calls with effects go into `pre`, their values into temporaries.
    fn value(&mut self, e: &Sexpr, vars: &mut Vars, pre: &mut Vec<Action>) -> Option<Expr> {
        match e {
            Sexpr::Atom(Atom::Variable(name), span)
                if name.contains(':') && !vars.by_name.contains_key(name) =>
            {
                self.member_slot(name, *span, vars, pre)
            }
            Sexpr::Atom(Atom::Variable(name) | Atom::MultiVariable(name), span) => {
                match vars.by_name.get(name) {
                    Some(&v) if vars.is_bound(v) => Some(Expr::Var(v)),
                    _ => {
                        self.error("P0709", *span, format!("`?{name}` is not bound"), "unbound variable");
                        None
                    }
                }
            }
            Sexpr::Atom(Atom::Global(name), span) => self.global(name, *span).map(Expr::Global),
            Sexpr::Atom(Atom::SingleWildcard | Atom::MultiWildcard, span) => {
                self.error("P0710", *span, "a wildcard is not a value", "here");
                None
            }
            Sexpr::Atom(a, _) => Some(Expr::Const(self.atom_value(a))),
            Sexpr::Call(call) => self.call_value(call, vars, pre),
        }
    }

    /// Reports a call of a function of CLIPS's with a number of arguments outside `(min, max)`
    /// (`max` `None`: no upper bound), as CLIPS does.
    fn check_arity(&mut self, call: &Call, (min, max): (usize, Option<usize>)) -> Option<()> {
        let n = call.args.len();
        if n >= min && max.is_none_or(|m| n <= m) {
            return Some(());
        }
        let expected = match max {
            Some(m) if m == min => format!("exactly {m}"),
            Some(m) if n > m => format!("no more than {m}"),
            _ => format!("at least {min}"),
        };
        let name = &call.function.text;
        let message = format!("`{name}` takes {expected} argument(s), {n} given");
        let clips = format!("[ARGACCES4] Function {name} expected {expected} argument(s)\n");
        self.error_clips_says("P0710", call.span, message, "wrong number of arguments", clips);
        None
    }

    /// Reports a literal argument of a function of CLIPS's that is not of the kind the function
    /// takes there (`(+ a 1)`), as CLIPS does when it reads the call.
    fn check_literal_args(&mut self, f: Func, call: &Call) -> Option<()> {
        for (i, a) in call.args.iter().enumerate() {
            let Sexpr::Atom(atom, span) = a else { continue };
            let Some(value) = atom_constant(atom, &self.program.symbols) else { continue };
            if let Some(expected) = funcs::literal_refusal(f, i, &value) {
                let name = &call.function.text;
                let message = format!("argument #{} of `{name}` must be of type {expected}", i + 1);
                let clips = format!(
                    "[ARGACCES5] Function {name} expected argument #{} to be of type {expected}\n",
                    i + 1
                );
                self.error_clips_says("P0710", *span, message, "not of that type", clips);
                return None;
            }
        }
        Some(())
    }

    fn call_value(&mut self, call: &Call, vars: &mut Vars, pre: &mut Vec<Action>) -> Option<Expr> {
        if let Some(call) = clips5_call(call) {
            return self.call_value(&call, vars, pre);
        }
        let name = call.function.text.as_str();
        // `(f a (expand$ ?m))`: how many arguments there are is known only when it runs.
        let spread = call.args.iter().any(|a| matches!(a, Sexpr::Call(c) if c.function.text == "expand$"));
        if let Some(&proc) = self.procs.get(name) {
            let args = self.args(&call.args, vars, pre)?;
            if let Some(body) =
                self.inline.get(&proc).cloned().filter(|_| self.in_body == 0 || self.inline_in_bodies)
                && args.len() == self.program.procedures[proc.index()].params as usize
                && !spread
            {
                // An argument with an effect (`(random)`) is evaluated once, before the body
                // and in argument order, as a call evaluates it: into a variable of its own.
                let args = args
                    .into_iter()
                    .map(|a| match a.has_effects() {
                        true => {
                            let t = vars.hidden(Some(Type::Any), call.span);
                            vars.bound[t.index()] = true;
                            pre.push(Action::Bind { var: t, value: a });
                            Expr::Var(t)
                        }
                        false => a,
                    })
                    .collect::<Vec<_>>();
                return Some(substitute(&body, &args));
            }
            let p = &self.program.procedures[proc.index()];
            let (n, rest) = (p.params as usize, p.rest.is_some());
            if !spread && (args.len() < n || (!rest && args.len() > n)) {
                let expected = format!("{}{n} argument(s)", if rest { "at least " } else { "exactly " });
                let message = format!("`{name}` takes {expected}, {} given", args.len());
                let clips = format!("[ARGACCES4] Function {name} expected {expected}\n");
                self.error_clips_says("P0710", call.span, message, "here", clips);
                return None;
            }
            let t = vars.hidden(Some(Type::Any), call.span);
            vars.bound[t.index()] = true;
            pre.push(Action::CallProc { proc, args, result: Some(t) });
            return Some(Expr::Var(t));
        }
        if let Some(&(_, kind)) = FactSetKind::ALL.iter().find(|k| k.0 == name) {
            return self.fact_set(kind, call, vars, pre);
        }
        if name == "sort" || name == "funcall" {
            return self.call_by_name(call, vars, pre);
        }
        if let Some(&(_, query, n)) = FactQuery::ALL.iter().find(|q| q.0 == name) {
            // Read in the firing, where the working memory is.
            if call.args.len() != n {
                self.error("P0710", call.span, format!("`{name}` takes {n} argument(s)"), "here");
                return None;
            }
            let args = self.args(&call.args, vars, pre)?;
            let t = vars.hidden(Some(Type::Any), call.span);
            vars.bound[t.index()] = true;
            pre.push(Action::FactQuery { query, args, result: t });
            return Some(Expr::Var(t));
        }
        if name == "if"
            && let Some(e) = self.pure_if(call, vars)
        {
            return Some(e);
        }
        if name == "if" || name == "switch" || name == "progn" {
            let t = vars.hidden(Some(Type::Any), call.span);
            vars.bound[t.index()] = true;
            pre.push(Action::Bind {
                var: t,
                value: Expr::Const(Value::Symbol(self.program.symbols.truth(false))),
            });
            let tail = Some(Tail::Assign(t));
            match name {
                "if" => self.if_action(call, vars, pre, tail),
                "switch" => self.switch(call, vars, pre, tail),
                _ => self.body(&call.args, vars, pre, tail),
            }
            return Some(Expr::Var(t));
        }
        if name == "format" {
            self.check_arity(call, (2, None))?;
            // `(format ROUTER control args...)`: the text is its value; a logical name other
            // than `nil` prints it too.
            let router = match call.args.first() {
                Some(Sexpr::Atom(Atom::Symbol(s) | Atom::Str(s), _)) if call.args.len() >= 2 => s.clone(),
                _ => {
                    let message = "expected `(format ROUTER \"control\" args...)`";
                    self.error("P0710", call.span, message, "here");
                    return None;
                }
            };
            let mut parts = Vec::new();
            for a in &call.args[1..] {
                parts.push(self.value(a, vars, pre)?);
            }
            let text = Expr::Fn(Func::Format, parts);
            if router == "nil" {
                return Some(text);
            }
            let t = vars.hidden(Some(Type::Any), call.span);
            vars.bound[t.index()] = true;
            pre.push(Action::Bind { var: t, value: text });
            let router = Expr::Const(Value::Symbol(self.program.symbols.intern(&router)));
            pre.push(Action::Write { router, parts: vec![Expr::Var(t)] });
            return Some(Expr::Var(t));
        }
        if name == "assert" {
            // Its value is the fact's address (FALSE for a duplicate).
            let [fact] = call.args.as_slice() else {
                let message = "the value of an `assert` of several facts is not supported yet";
                self.error("P0705", call.span, message, "here");
                return None;
            };
            let (template, slots) = self.fact_exprs(fact, vars, pre)?;
            let t = vars.hidden(Some(Type::Any), call.span);
            vars.bound[t.index()] = true;
            vars.fact_templates.insert(t, template);
            pre.push(Action::Insert { template, slots, logical: false, result: Some(t) });
            return Some(Expr::Var(t));
        }
        if name == "modify" || name == "duplicate" {
            // Its value is the (new) fact's address, of the same template.
            let t = vars.hidden(Some(Type::Any), call.span);
            vars.bound[t.index()] = true;
            if let Some(template) = self.modify(call, vars, pre, Some(t))? {
                vars.fact_templates.insert(t, template);
            }
            return Some(Expr::Var(t));
        }
        if name == "bind" {
            let action = self.bind(call, vars, pre)?;
            let target = match &action {
                Action::Bind { var, .. } => Expr::Var(*var),
                Action::SetGlobal { global, .. } => Expr::Global(*global),
                _ => unreachable!("bind lowers to a binding"),
            };
            pre.push(action);
            return Some(target);
        }
        if name == "and" || name == "or" {
            self.check_arity(call, Func::And.arity())?;
            return self.and_or(name == "and", &call.args, vars, pre);
        }
        if name == "get-current-module" {
            // The module of the construct being lowered: a rule's own, as CLIPS sets it while
            // the rule fires, or the shell's current module for a top-level command.
            let module = self.program.module_name(self.current).to_string();
            return Some(Expr::Const(Value::Symbol(self.program.symbols.intern(&module))));
        }
        if name == "focus" {
            let mut modules = Vec::new();
            for a in &call.args {
                let Sexpr::Atom(Atom::Symbol(m), span) = a else {
                    self.error("P0710", a.span(), "`focus` takes module names", "not a module name");
                    return None;
                };
                let Some(id) = self.program.module_by_name(m) else {
                    self.error("P0712", *span, format!("no module `{m}` is defined"), "here");
                    return None;
                };
                modules.push(Expr::Const(Value::Int(id.0 as i64)));
            }
            if modules.is_empty() {
                self.error("P0710", call.span, "`focus` needs at least one module", "here");
                return None;
            }
            return Some(Expr::Fn(Func::Focus, modules));
        }
        if let Some(at) = IO_FUNCTIONS.iter().position(|(n, _)| *n == name) {
            self.check_arity(call, IO_FUNCTIONS[at].1)?;
            self.info.reads_input |= name.starts_with("read");
            let args = self.args(&call.args, vars, pre)?;
            return Some(Expr::Call(FnId(at as u32), args));
        }
        if let Some(f) = Func::by_name(name) {
            let args = self.args(&call.args, vars, pre)?;
            if spread {
                let place = Func::ALL.iter().position(|&(_, g)| g == f).expect("by_name found it");
                let mut spread_args = vec![Expr::Const(Value::Int(place as i64))];
                spread_args.extend(args);
                return Some(Expr::Fn(Func::Spread, spread_args));
            }
            self.check_arity(call, f.arity())?;
            self.check_literal_args(f, call)?;
            return Some(Expr::Fn(f, args));
        }
        let known_action = [
            "assert",
            "retract",
            "printout",
            "if",
            "switch",
            "while",
            "loop-for-count",
            "progn$",
            "foreach",
            "progn",
            "return",
            "break",
            "halt",
            "exit",
            "reset",
        ];
        // Commands of CLIPS's top level that the batch shell runs, and not an action can.
        let shell_command = [
            "facts",
            "agenda",
            "watch",
            "unwatch",
            "run",
            "clear",
            "load",
            "load-facts",
            "set-strategy",
            "rules",
            "list-defrules",
            "list-deftemplates",
            "list-deffacts",
            "list-deffunctions",
            "list-defglobals",
            "list-focus-stack",
            "list-defmodules",
            "refresh",
            "batch",
        ];
        if shell_command.contains(&name) {
            self.error(
                "P0705",
                call.span,
                format!("`({name})` inside a rule or a deffunction is not supported yet"),
                "a command of the top level of a batch file",
            );
        } else if known_action.contains(&name) {
            self.error(
                "P0705",
                call.span,
                format!("the value of `({name} ...)` is not supported yet"),
                "use it as an action",
            );
        } else {
            self.error_clips_says(
                "P0711",
                call.function.span,
                format!("unknown function `{name}`"),
                "not a CLIPS function prodc knows, nor a deffunction defined before",
                format!("\n[EXPRNPSR3] Missing function declaration for {name}.\n"),
            );
        }
        None
    }

    /// `and` / `or`: an expression while no argument has effects; otherwise nested `if`s, so
    /// that the arguments after the deciding one are not evaluated (their effects not done).
    fn and_or(
        &mut self,
        is_and: bool,
        args: &[Sexpr],
        vars: &mut Vars,
        pre: &mut Vec<Action>,
    ) -> Option<Expr> {
        let func = if is_and { Func::And } else { Func::Or };
        let mut lowered = Vec::new();
        for a in args {
            let mut own = Vec::new();
            let e = self.value(a, vars, &mut own)?;
            lowered.push((own, e));
        }
        if lowered.iter().all(|(own, _)| own.is_empty()) {
            return Some(Expr::Fn(func, lowered.into_iter().map(|(_, e)| e).collect()));
        }
        let symbols = &self.program.symbols;
        let (decided, undecided) =
            (Value::Symbol(symbols.truth(!is_and)), Value::Symbol(symbols.truth(is_and)));
        let t = vars.hidden(Some(Type::Any), args.first().map_or(Span::default(), Sexpr::span));
        vars.bound[t.index()] = true;
        // From the last argument back: each test either decides (`and`: FALSE) or goes on.
        let mut rest = vec![Action::Bind { var: t, value: Expr::Const(undecided) }];
        for (own, e) in lowered.into_iter().rev() {
            let stop = vec![Action::Bind { var: t, value: Expr::Const(decided.clone()) }];
            let cond = truth(e);
            let (then, otherwise) = if is_and { (rest, stop) } else { (stop, rest) };
            let mut step = own;
            step.push(Action::If { cond, then, otherwise });
            rest = step;
        }
        pre.extend(rest);
        Some(Expr::Var(t))
    }

    /// Arguments left to right: once one has effects, the earlier ones are evaluated into
    /// temporaries first, so that CLIPS's order of evaluation holds.
    fn args(&mut self, args: &[Sexpr], vars: &mut Vars, pre: &mut Vec<Action>) -> Option<Vec<Expr>> {
        let mut out = Vec::new();
        for a in args {
            let before = pre.len();
            let e = self.value(a, vars, pre)?;
            if pre.len() > before {
                let mut hoisted = Vec::new();
                for earlier in out.iter_mut() {
                    if !matches!(earlier, Expr::Const(_)) {
                        let t = vars.hidden(Some(Type::Any), a.span());
                        vars.bound[t.index()] = true;
                        hoisted
                            .push(Action::Bind { var: t, value: std::mem::replace(earlier, Expr::Var(t)) });
                    }
                }
                pre.splice(before..before, hoisted);
            }
            out.push(e);
        }
        Some(out)
    }
}

/// Where the value of a body's last expression goes.
#[derive(Clone, Copy)]
enum Tail {
    Return,
    Assign(VarId),
}

struct PatternOut {
    constraints: Vec<IrConstraint>,
    /// Tests that follow the pattern (disjunctions, predicates that read other patterns).
    tests: Vec<Condition>,
}

impl PatternOut {
    /// A field's test (a `:` predicate, a `|` disjunction): a constraint of the pattern, as
    /// CLIPS makes it. Over this pattern's own fields (and globals) it is an alpha test, tried
    /// in order with the pattern's other alpha tests (`?x&:(numberp ?x)&:(> ?x 4)` never
    /// compares a symbol with 4); reading earlier patterns' variables, a test of the pattern's
    /// join (so that a `not` of one such pattern stays one `not` node). With effects it runs
    /// after the pattern's join instead, where a `test` CE would.
    fn test(&mut self, expr: Expr, span: Span) {
        if expr.has_effects() {
            self.tests.push(Condition::Test(expr, span));
        } else {
            self.constraints.push(IrConstraint::Test { expr, span });
        }
    }
}

/// The deftemplates an `export` / `import` specification names (after the module of an
/// import): `?ALL`, `deftemplate ?ALL`, `deftemplate a b`; other construct kinds name none.
fn templates_named(words: &[&str]) -> Names {
    match words {
        ["?ALL"] | ["deftemplate", "?ALL"] => Names::All,
        ["deftemplate", names @ ..] => {
            Names::These(names.iter().filter(|n| !n.starts_with('?')).map(|n| n.to_string()).collect())
        }
        _ => Names::These(Vec::new()),
    }
}

/// `(< ?field e)`, `(> e ?field)`, `(eq ?field e)`...: the comparison of the field with an
/// expression that does not read the field, as (op, e) with the field on the left. Numeric `=`
/// and `<>` stay tests (slot equality is by identity).
fn field_comparison(test: &Expr, field: VarId) -> Option<(CmpOp, Expr)> {
    let Expr::Fn(f, args) = test else { return None };
    let [a, b] = args.as_slice() else { return None };
    let (op, flipped) = match f {
        Func::Lt => (CmpOp::Lt, CmpOp::Gt),
        Func::Le => (CmpOp::Le, CmpOp::Ge),
        Func::Gt => (CmpOp::Gt, CmpOp::Lt),
        Func::Ge => (CmpOp::Ge, CmpOp::Le),
        Func::Eq => (CmpOp::Eq, CmpOp::Eq),
        Func::Neq => (CmpOp::Ne, CmpOp::Ne),
        _ => return None,
    };
    let reads_field = |e: &Expr| format!("{e:?}").contains(&format!("Var(VarId({}))", field.0));
    match (a, b) {
        (Expr::Var(v), other) if *v == field && !reads_field(other) => Some((op, other.clone())),
        (other, Expr::Var(v)) if *v == field && !reads_field(other) => Some((flipped, other.clone())),
        _ => None,
    }
}

/// The module a construct names, which CLIPS makes the current one: a defmodule's, a
/// qualified construct's (`(deffacts A::f ...)`), a defglobal's (`(defglobal A ...)`).
pub fn module_named(form: &Form) -> Option<&str> {
    match &form.kind {
        FormKind::Defmodule { name, .. } => Some(name.text.as_str()),
        FormKind::Deftemplate(Deftemplate { name, .. })
        | FormKind::Deffacts { name, .. }
        | FormKind::Deffunction { name, .. }
        | FormKind::Defrule(Defrule { name, .. }) => name.text.split_once("::").map(|(m, _)| m),
        FormKind::Defglobal { module, .. } => module.as_ref().map(|m| m.text.as_str()),
        // The shell's note that the current module changed between constructs (CLIPS's
        // `set-current-module`, `focus`, a run's end).
        FormKind::Command(call) if call.function.text == "set-current-module" => match call.args.first() {
            Some(Sexpr::Atom(Atom::Symbol(m), _)) => Some(m.as_str()),
            _ => None,
        },
        FormKind::Unsupported { .. } | FormKind::Command(_) => None,
    }
}

/// An inlined function's body with its parameters (variables 0, 1, ...) replaced by the
/// arguments.
fn substitute(body: &Expr, args: &[Expr]) -> Expr {
    let sub = |e: &Expr| Box::new(substitute(e, args));
    match body {
        Expr::Var(v) => args.get(v.index()).cloned().unwrap_or_else(|| body.clone()),
        Expr::Const(_) | Expr::TaskVar(_) | Expr::Data(_) | Expr::Global(_) => body.clone(),
        Expr::Component(e, i) => Expr::Component(sub(e), *i),
        Expr::Unary(op, e) => Expr::Unary(*op, sub(e)),
        Expr::Binary(op, a, b) => Expr::Binary(*op, sub(a), sub(b)),
        Expr::Builtin(f, xs) => Expr::Builtin(*f, xs.iter().map(|x| substitute(x, args)).collect()),
        Expr::Call(f, xs) => Expr::Call(*f, xs.iter().map(|x| substitute(x, args)).collect()),
        Expr::Fn(f, xs) => Expr::Fn(*f, xs.iter().map(|x| substitute(x, args)).collect()),
    }
}

/// What a body's last value becomes: the function's result, or the variable's value.
/// What makes a condition's expression need actions run first (`pre`, not empty), for a
/// message: conditions are matched, and take no actions.
fn what_needs_actions(pre: &[Action]) -> &'static str {
    match pre.iter().any(|a| matches!(a, Action::FactSet { .. } | Action::FactQuery { .. })) {
        true => "queries the facts",
        false => "calls a deffunction",
    }
}

fn tail_value(v: Expr, out: &mut Vec<Action>, tail: Tail) {
    out.push(match tail {
        Tail::Return => Action::Return(Some(v)),
        Tail::Assign(var) => Action::Bind { var, value: v },
    });
}

fn truth(e: Expr) -> Expr {
    Expr::Fn(Func::Truth, vec![e])
}

fn restore(vars: &mut Vars, saved: Vec<bool>) {
    let n = vars.bound.len();
    vars.bound = saved;
    vars.bound.resize(n, false);
}

fn is_multi(c: &Constraint) -> bool {
    c.terms.iter().any(|t| matches!(t.kind, TermKind::MultiVariable(_) | TermKind::MultiWildcard))
}

fn only_wildcard(c: &Constraint) -> bool {
    matches!(c.terms.as_slice(), [Term { negated: false, kind: TermKind::MultiWildcard, .. }])
}

fn strip_keyword<'a>(args: &'a [Sexpr], keyword: &str) -> &'a [Sexpr] {
    match args.first() {
        Some(Sexpr::Atom(Atom::Symbol(s), _)) if s == keyword => &args[1..],
        _ => args,
    }
}

/// Every `assert` of a rule with `logical` elements is supported by its activation.
fn make_logical(actions: &mut [Action]) {
    for a in actions {
        match a {
            Action::Insert { logical, .. } => *logical = true,
            Action::If { then, otherwise, .. } => {
                make_logical(then);
                make_logical(otherwise);
            }
            Action::While { pre, body, .. } => {
                make_logical(pre);
                make_logical(body);
            }
            Action::ForEach { body, .. } => make_logical(body),
            Action::FactSet { pre, body, .. } => {
                make_logical(pre);
                make_logical(body);
            }
            Action::Sort { pre, .. } => make_logical(pre),
            _ => {}
        }
    }
}

/// The kind and (unqualified) name of a construct that a later one of the same kind and name
/// replaces: a defrule's or a deffacts'.
pub fn redefinable(form: &Form) -> Option<(&'static str, &str)> {
    let (kind, name) = match &form.kind {
        FormKind::Defrule(r) => ("defrule", r.name.text.as_str()),
        FormKind::Deffacts { name, .. } => ("deffacts", name.text.as_str()),
        _ => return None,
    };
    Some((kind, name.rsplit("::").next().unwrap_or(name)))
}

/// The forms a later form of the same kind and name (in the same module) redefines: as in
/// CLIPS, a defrule or deffacts defined again replaces the one before.
fn superseded(forms: &[&Form]) -> std::collections::HashSet<usize> {
    let mut current = "MAIN";
    let mut last: HashMap<(&str, &str, &str), usize> = HashMap::new();
    let mut earlier = std::collections::HashSet::new();
    for (i, form) in forms.iter().enumerate() {
        if let Some(m) = module_named(form) {
            current = m;
        }
        let Some((kind, short)) = redefinable(form) else { continue };
        if let Some(before) = last.insert((kind, current, short), i) {
            earlier.insert(before);
        }
    }
    earlier
}

/// What a top-level conditional element shows in an activation (`ClipsInfo::shapes`): a fact
/// for a pattern, `*` for a `not` / `exists` / `forall`, and one `*` for the tests a rule
/// starts with (CLIPS 6.30 joins them from the root); other tests show nothing.
fn shape_of(ce: &Ce, shape: &mut Vec<bool>) {
    match ce {
        Ce::Pattern { .. } => shape.push(true),
        Ce::Not(..) | Ce::Exists(..) | Ce::Forall(..) => shape.push(false),
        Ce::And(items, _) | Ce::Logical(items, _) => items.iter().for_each(|c| shape_of(c, shape)),
        Ce::Test(..) if shape.is_empty() => shape.push(false),
        Ce::Test(..) | Ce::Or(..) => {}
    }
}

/// The alternatives of a left-hand side with `or`s: CLIPS makes one rule of each.
fn expand_or(ces: &[Ce]) -> Vec<Vec<Ce>> {
    let mut alts: Vec<Vec<Ce>> = vec![Vec::new()];
    for ce in ces {
        let options: Vec<Vec<Ce>> = match ce {
            Ce::Or(items, _) => {
                let mut all = Vec::new();
                for item in items {
                    all.extend(expand_or(std::slice::from_ref(item)));
                }
                all
            }
            Ce::And(items, _) => expand_or(items),
            // (not (or A B)) is (not A) (not B): one alternative.
            Ce::Not(inner, span) if contains_or(inner) => {
                let each = expand_or(std::slice::from_ref(&**inner));
                vec![each.into_iter().map(|alt| Ce::Not(Box::new(Ce::And(alt, *span)), *span)).collect()]
            }
            // (exists (or A B)) is (not (and (not A) (not B))).
            Ce::Exists(items, span) if items.iter().any(contains_or) => {
                let each = expand_or(items);
                let none =
                    each.into_iter().map(|alt| Ce::Not(Box::new(Ce::And(alt, *span)), *span)).collect();
                vec![vec![Ce::Not(Box::new(Ce::And(none, *span)), *span)]]
            }
            // (forall A B...) is (not (and A (not (and B...)))).
            Ce::Forall(items, span) if items.iter().any(contains_or) => {
                let rest = Ce::Not(Box::new(Ce::And(items[1..].to_vec(), *span)), *span);
                let not = Ce::Not(Box::new(Ce::And(vec![items[0].clone(), rest], *span)), *span);
                expand_or(std::slice::from_ref(&not))
            }
            // A rule per alternative, each with its part logical.
            Ce::Logical(items, span) if items.iter().any(contains_or) => {
                expand_or(items).into_iter().map(|alt| vec![Ce::Logical(alt, *span)]).collect()
            }
            other => vec![vec![other.clone()]],
        };
        let mut next = Vec::new();
        for a in &alts {
            for o in &options {
                let mut v = a.clone();
                v.extend(o.iter().cloned());
                next.push(v);
            }
        }
        alts = next;
    }
    alts
}

fn contains_or(ce: &Ce) -> bool {
    match ce {
        Ce::Or(..) => true,
        Ce::Not(inner, _) => contains_or(inner),
        Ce::And(items, _) | Ce::Exists(items, _) | Ce::Forall(items, _) | Ce::Logical(items, _) => {
            items.iter().any(contains_or)
        }
        _ => false,
    }
}

/// The values of a constant fact, `(relation a b)` or `(template (slot v) ...)`, as `assert` at
/// the top level and `load-facts` read it. Symbols are interned into the program's table.
/// An assert's literal value that the slot's facets refuse (`SlotConstraints`), reported as
/// CLIPS reports it when it reads the assert.
/// A call of one of CLIPS 5's multifield functions, which CLIPS 6.30 still takes, as a call of
/// the CLIPS 6 function, whose arguments come in another order: `(mv-subseq 2 3 ?m)` is
/// `(subseq$ ?m 2 3)`, `(mv-delete 2 ?m)` is `(delete$ ?m 2 2)`, `(mv-replace 2 ?m x)` is
/// `(replace$ ?m 2 2 x)`.
fn clips5_call(call: &Call) -> Option<Call> {
    let (name, order): (&str, &[usize]) = match (call.function.text.as_str(), call.args.len()) {
        ("mv-subseq", 3) => ("subseq$", &[2, 0, 1]),
        ("mv-delete", 2) => ("delete$", &[1, 0, 0]),
        ("mv-replace", 3) => ("replace$", &[1, 0, 0, 2]),
        _ => return None,
    };
    // The index is given twice to `delete$` and `replace$`: a call there (which may have an
    // effect) would run twice, so such a call is not rewritten (and is an unknown function).
    if order.len() > call.args.len() && matches!(call.args[0], Sexpr::Call(_)) {
        return None;
    }
    Some(Call {
        function: Name { text: name.to_string(), span: call.function.span },
        args: order.iter().map(|&i| call.args[i].clone()).collect(),
        span: call.span,
    })
}

/// A fact's values as written in `assert`, `deffacts`, `modify` and `duplicate`, where CLIPS
/// also takes a computed value written as a return-value constraint, `(x =(+ ?n 1))`: the
/// `=` is left out.
fn written_values(args: &[Sexpr]) -> impl Iterator<Item = &Sexpr> {
    let marks_call = |i: usize| {
        matches!(&args[i], Sexpr::Atom(Atom::Symbol(s), _) if s == "=")
            && matches!(args.get(i + 1), Some(Sexpr::Call(_)))
    };
    args.iter().enumerate().filter(move |&(i, _)| !marks_call(i)).map(|(_, a)| a)
}

fn refused_literal(
    info: &ClipsInfo,
    program: &Program,
    template: TemplateId,
    slot: SlotId,
    change: &Call,
) -> Option<Diagnostic> {
    let checks = info.constraints.get(&template)?.get(slot.index())?;
    let name = &change.function.text;
    let refused_value = written_values(&change.args).find_map(|a| match a {
        Sexpr::Atom(atom, span) => {
            checks.refuses(&atom_constant(atom, &program.symbols)?).map(|r| (*span, r))
        }
        Sexpr::Call(_) => None,
    });
    let Some((span, refusal)) = refused_value else {
        // Literal values only: how many a variable or a call gives is known when it runs.
        let (least, most) = checks.cardinality?;
        let n = written_values(&change.args).count();
        let literal = written_values(&change.args).all(|a| {
            matches!(a, Sexpr::Atom(Atom::Int(_) | Atom::Float(_) | Atom::Symbol(_) | Atom::Str(_), _))
        });
        if !literal || (least <= n && most.is_none_or(|m| n <= m)) {
            return None;
        }
        let why = format!("satisfy the cardinality restrictions for slot {name}");
        let clips =
            format!("\n[CSTRNCHK1] Literal slot values found in the assert command\ndoes not {why}.\n");
        let message = format!(
            "{n} values for multislot `{name}` of `{}`, which its cardinality does not allow",
            program.template(template).name
        );
        return Some(
            Diagnostic::error("P0708", message)
                .primary(change.span, format!("does not {why}"))
                .clips_says(clips),
        );
    };
    let why = match refusal {
        Refusal::Types => format!("match the allowed types for slot {name}"),
        Refusal::Values => format!("match the allowed values for slot {name}"),
        Refusal::Range(low, high) => format!("fall in the allowed range {low} to {high} for slot {name}"),
    };
    let message = format!(
        "a value of slot `{name}` of `{}` that its facets do not allow",
        program.template(template).name
    );
    let clips = format!("\n[CSTRNCHK1] A literal slot value found in the assert command\ndoes not {why}.\n");
    Some(Diagnostic::error("P0708", message).primary(span, format!("does not {why}")).clips_says(clips))
}

/// The first slot with `(default ?NONE)` that an assert of `template` giving `given` leaves
/// out, reported as CLIPS reports it.
fn missing_required(
    info: &ClipsInfo,
    program: &Program,
    template: TemplateId,
    given: &[SlotId],
    call: &Call,
) -> Option<Diagnostic> {
    let checks = info.constraints.get(&template)?;
    let slot = (0..checks.len()).find(|&i| checks[i].required && !given.contains(&SlotId(i as u32)))?;
    let t = program.template(template);
    let name = &t.slots[slot].name;
    let message = format!("slot `{name}` of `{}` needs a value: its default is `?NONE`", t.name);
    let clips =
        format!("\n[TMPLTRHS1] Slot {name} requires a value because of its (default ?NONE) attribute.\n");
    Some(Diagnostic::error("P0708", message).primary(call.span, "the slot is not given").clips_says(clips))
}

/// A literal's value (`None` for a variable or a wildcard).
fn atom_constant(atom: &Atom, symbols: &Symbols) -> Option<Value> {
    Some(match atom {
        Atom::Int(i) => Value::Int(*i),
        Atom::Float(f) => Value::Float(*f),
        Atom::Str(s) => Value::Str(Arc::from(s.as_str())),
        Atom::Symbol(s) => Value::Symbol(symbols.intern(s)),
        _ => return None,
    })
}

/// The values of a constant fact (an `(assert ...)` command's, a facts file's), defaults
/// filled in, of the template module `from` sees; an error, with what CLIPS prints for it, when
/// it is not one.
pub fn fact_values(
    program: &Program,
    info: &ClipsInfo,
    from: ModuleId,
    call: &Call,
) -> Result<(TemplateId, Vec<Value>), Box<Diagnostic>> {
    let name = call.function.text.as_str();
    let template = info.template_named(program, from, name);
    let (template, values) = fact_values_unchecked(program, template, call).map_err(|message| {
        Box::new(Diagnostic::error("P0708", message).primary(call.span, "in this fact"))
    })?;
    let slots = || {
        call.args.iter().filter_map(|a| match a {
            Sexpr::Call(change) => Some(change),
            Sexpr::Atom(..) => None,
        })
    };
    // Every slot is the template's: `fact_values_unchecked` refuses the others.
    let t = program.template(template);
    let given: Vec<SlotId> = slots().filter_map(|c| t.slot_by_name(&c.function.text)).collect();
    let refused = slots().zip(&given).find_map(|(c, &s)| refused_literal(info, program, template, s, c));
    match refused.or_else(|| missing_required(info, program, template, &given, call)) {
        Some(d) => Err(Box::new(d)),
        None => Ok((template, values)),
    }
}

fn fact_values_unchecked(
    program: &Program,
    template: Option<TemplateId>,
    call: &Call,
) -> Result<(TemplateId, Vec<Value>), String> {
    let name = call.function.text.as_str();
    let template = template.ok_or_else(|| format!("no template or relation `{name}`"))?;
    let t = program.template(template);
    let atom = |e: &Sexpr| {
        match e {
            Sexpr::Atom(a, _) => atom_constant(a, &program.symbols),
            Sexpr::Call(_) => None,
        }
        .ok_or_else(|| format!("only constants are allowed in a fact here (in `{name}`)"))
    };
    let ordered = matches!(t.slots.as_slice(), [s] if s.name == IMPLIED_SLOT && s.ty == Type::Multi);
    if ordered || t.slots.is_empty() {
        let items = call.args.iter().map(atom).collect::<Result<Vec<_>, _>>()?;
        if t.slots.is_empty() {
            return if items.is_empty() {
                Ok((template, Vec::new()))
            } else {
                Err(format!("`{name}` has no fields"))
            };
        }
        return Ok((template, vec![Value::Multi(items.into())]));
    }
    let mut values: Vec<Value> = t.slots.iter().map(|s| s.default.clone()).collect();
    for a in &call.args {
        let Sexpr::Call(change) = a else {
            return Err(format!("`{name}` is a deftemplate: expected `(slot value)`"));
        };
        let slot = t
            .slot_by_name(&change.function.text)
            .ok_or_else(|| format!("template `{name}` has no slot `{}`", change.function.text))?;
        let items = change.args.iter().map(atom).collect::<Result<Vec<_>, _>>()?;
        values[slot.index()] = if t.slots[slot.index()].ty == Type::Multi {
            Value::Multi(items.into())
        } else {
            match <[Value; 1]>::try_from(items) {
                Ok([v]) => v,
                Err(_) => return Err(format!("slot `{}` holds one value", change.function.text)),
            }
        };
    }
    Ok((template, values))
}
