//! Test support: a small builder for IR programs, written by hand while the parser is not
//! ready (the lead may port these programs to `.rules` files), the Miss Manners program and a
//! naive matcher for the differential test.
//!
//! Shared by several test crates and the benchmarks, each using a part of it.
#![allow(dead_code)]

pub mod decision;
pub mod manners;
pub mod naive;

use std::sync::Arc;

/// An example's one optional argument (a size or a count), or `default`; a bad one ends the
/// process with a usage line (`name [N]: why`) and exit status 2.
pub fn size_arg<T: std::str::FromStr>(name: &str, default: T) -> T
where
    T::Err: std::fmt::Display,
{
    match std::env::args().nth(1).map(|a| a.parse::<T>()) {
        None => default,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("{name} [N]: {e}");
            std::process::exit(2);
        }
    }
}

use prodc_ir::{
    Action, BinOp, CmpOp, Condition, Constraint, Expr, FieldDef, HostFn, Pattern, Program, Rule, RuleId,
    SlotDef, Span, TemplateId, Type, Value, VarDef, VarId,
};

/// An expression written with variable names, resolved when a rule is built.
#[derive(Clone, Debug)]
pub enum E {
    Var(&'static str),
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(&'static str),
    Sym(&'static str),
    Bin(BinOp, Box<E>, Box<E>),
    Call(&'static str, Vec<E>),
}

pub fn v(name: &'static str) -> E {
    E::Var(name)
}
pub fn int(i: i64) -> E {
    E::Int(i)
}
pub fn sym(s: &'static str) -> E {
    E::Sym(s)
}

impl E {
    pub fn add(self, other: E) -> E {
        E::Bin(BinOp::Add, Box::new(self), Box::new(other))
    }
    pub fn div(self, other: E) -> E {
        E::Bin(BinOp::Div, Box::new(self), Box::new(other))
    }
    pub fn cmp(self, op: CmpOp, other: E) -> E {
        E::Bin(BinOp::Cmp(op), Box::new(self), Box::new(other))
    }
}

/// One constraint of a pattern: bind the slot to a variable, or compare it.
#[derive(Clone, Debug)]
pub enum Sp {
    Bind(&'static str),
    Cmp(CmpOp, E),
}

pub fn bind(var: &'static str) -> Sp {
    Sp::Bind(var)
}
pub fn is(e: E) -> Sp {
    Sp::Cmp(CmpOp::Eq, e)
}
pub fn cmp(op: CmpOp, e: E) -> Sp {
    Sp::Cmp(op, e)
}

#[derive(Default)]
pub struct ProgramBuilder {
    pub program: Program,
}

impl ProgramBuilder {
    pub fn new() -> ProgramBuilder {
        ProgramBuilder::default()
    }

    /// A template whose slots default to their type's zero.
    pub fn template(&mut self, name: &str, slots: &[(&str, Type)]) -> TemplateId {
        let slots = slots
            .iter()
            .map(|(n, ty)| SlotDef {
                name: n.to_string(),
                ty: *ty,
                default: Value::zero(*ty, &self.program.symbols),
                span: Span::default(),
            })
            .collect();
        self.program.templates.push(prodc_ir::Template::new(name, slots, Span::default()));
        TemplateId(self.program.templates.len() as u32 - 1)
    }

    pub fn function(&mut self, name: &str, params: &[Type], ret: Option<Type>) {
        self.program.functions.push(HostFn {
            name: name.to_string(),
            doc: None,
            params: params.iter().enumerate().map(|(i, t)| (format!("a{i}"), *t)).collect(),
            ret,
            span: Span::default(),
        });
    }

    pub fn message(&mut self, name: &str, fields: &[(&str, Type)]) -> prodc_ir::SignalId {
        let fields = fields
            .iter()
            .map(|(n, ty)| FieldDef {
                name: n.to_string(),
                ty: *ty,
                default: Value::zero(*ty, &self.program.symbols),
                span: Span::default(),
            })
            .collect();
        self.program.signals.push(prodc_ir::Signal {
            name: name.to_string(),
            doc: None,
            kind: prodc_ir::SignalKind::Message,
            fields,
            ack: None,
            timeout_ms: None,
            span: Span::default(),
        });
        prodc_ir::SignalId(self.program.signals.len() as u32 - 1)
    }

    pub fn sym(&mut self, name: &str) -> Value {
        Value::Symbol(self.program.symbols.intern(name))
    }

    pub fn tid(&self, name: &str) -> TemplateId {
        self.program.template_by_name(name).unwrap_or_else(|| panic!("no template {name}"))
    }

    /// A fact of `program.facts`.
    pub fn fact(&mut self, template: &str, slots: &[(&str, E)]) {
        let t = self.tid(template);
        let mut values: Vec<Value> =
            self.program.template(t).slots.iter().map(|s| s.default.clone()).collect();
        for (slot, e) in slots {
            let s = self.program.template(t).slot_by_name(slot).expect("slot");
            values[s.index()] = match self.constant(e) {
                Some(v) => v,
                None => panic!("fact values are constants"),
            };
        }
        self.program.facts.push(prodc_ir::Fact::constant(t, values, Span::default()));
    }

    fn constant(&mut self, e: &E) -> Option<Value> {
        Some(match e {
            E::Int(i) => Value::Int(*i),
            E::Float(f) => Value::Float(*f),
            E::Bool(b) => Value::Bool(*b),
            E::Str(s) => Value::Str(Arc::from(*s)),
            E::Sym(s) => self.sym(s),
            _ => return None,
        })
    }

    pub fn rule(&mut self, name: &str) -> RuleBuilder<'_> {
        RuleBuilder {
            pb: self,
            rule: Rule {
                name: name.to_string(),
                doc: None,
                salience: 0,
                task: None,
                table: None,
                vars: Vec::new(),
                conditions: Vec::new(),
                actions: Vec::new(),
                span: Span::default(),
                module: prodc_ir::ModuleId::MAIN,
                auto_focus: false,
                logical_conditions: 0,
                specificity: 0,
            },
            stack: vec![Vec::new()],
        }
    }

    pub fn build(self) -> Arc<Program> {
        Arc::new(self.program)
    }
}

pub struct RuleBuilder<'a> {
    pb: &'a mut ProgramBuilder,
    pub rule: Rule,
    /// Condition lists being built: the rule's, then one per open `not`/`exists` group.
    stack: Vec<Vec<Condition>>,
}

impl RuleBuilder<'_> {
    pub fn salience(&mut self, s: i32) -> &mut Self {
        self.rule.salience = s;
        self
    }

    fn var(&mut self, name: &str, ty: Option<Type>) -> VarId {
        if let Some(i) = self.rule.vars.iter().position(|d| d.name == name) {
            if self.rule.vars[i].ty.is_none() {
                self.rule.vars[i].ty = ty;
            }
            return VarId(i as u32);
        }
        self.rule.vars.push(VarDef { name: name.to_string(), ty, span: Span::default() });
        VarId(self.rule.vars.len() as u32 - 1)
    }

    pub fn expr(&mut self, e: &E) -> Expr {
        match e {
            E::Var(n) => Expr::Var(self.var(n, None)),
            E::Bin(op, a, b) => Expr::Binary(*op, Box::new(self.expr(a)), Box::new(self.expr(b))),
            E::Call(f, args) => {
                let id = self.pb.program.functions.iter().position(|h| h.name == *f).expect("declared fn");
                Expr::Call(prodc_ir::FnId(id as u32), args.iter().map(|a| self.expr(a)).collect())
            }
            c => Expr::Const(self.pb.constant(c).expect("constant")),
        }
    }

    fn slot(&self, t: TemplateId, slot: &str) -> prodc_ir::SlotId {
        let template = self.pb.program.template(t);
        template.slot_by_name(slot).unwrap_or_else(|| panic!("no slot {}.{slot}", template.name))
    }

    fn push(&mut self, c: Condition) {
        self.stack.last_mut().expect("open condition list").push(c);
    }

    fn make_pattern(&mut self, fact_var: Option<&str>, template: &str, spec: &[(&str, Sp)]) -> Pattern {
        let t = self.pb.tid(template);
        let fact_var = fact_var.map(|f| self.var(f, None));
        let mut constraints = Vec::new();
        for (slot, sp) in spec {
            let s = self.slot(t, slot);
            let ty = self.pb.program.template(t).slots[s.index()].ty;
            constraints.push(match sp {
                Sp::Bind(var) => {
                    Constraint::Bind { slot: s, var: self.var(var, Some(ty)), span: Span::default() }
                }
                Sp::Cmp(op, e) => {
                    Constraint::Compare { slot: s, op: *op, rhs: self.expr(e), span: Span::default() }
                }
            });
        }
        Pattern { template: t, fact_var, constraints, span: Span::default(), own_alpha: false }
    }

    pub fn pattern(&mut self, template: &str, spec: &[(&str, Sp)]) -> &mut Self {
        let p = self.make_pattern(None, template, spec);
        self.push(Condition::Pattern(p));
        self
    }

    /// `?f <- template { ... }`
    pub fn fact_pattern(&mut self, fact_var: &str, template: &str, spec: &[(&str, Sp)]) -> &mut Self {
        let p = self.make_pattern(Some(fact_var), template, spec);
        self.push(Condition::Pattern(p));
        self
    }

    pub fn not(&mut self, group: impl FnOnce(&mut Self)) -> &mut Self {
        self.stack.push(Vec::new());
        group(self);
        let inner = self.stack.pop().expect("group");
        self.push(Condition::Not(inner, Span::default()));
        self
    }

    pub fn exists(&mut self, group: impl FnOnce(&mut Self)) -> &mut Self {
        self.stack.push(Vec::new());
        group(self);
        let inner = self.stack.pop().expect("group");
        self.push(Condition::Exists(inner, Span::default()));
        self
    }

    pub fn test(&mut self, e: E) -> &mut Self {
        let e = self.expr(&e);
        self.push(Condition::Test(e, Span::default()));
        self
    }

    fn slot_exprs(&mut self, t: TemplateId, slots: &[(&str, E)]) -> Vec<(prodc_ir::SlotId, Expr)> {
        slots.iter().map(|(s, e)| (self.slot(t, s), self.expr(e))).collect()
    }

    pub fn insert(&mut self, template: &str, slots: &[(&str, E)]) -> &mut Self {
        let t = self.pb.tid(template);
        let slots = self.slot_exprs(t, slots);
        self.rule.actions.push(Action::Insert { template: t, slots, logical: false, result: None });
        self
    }

    pub fn insert_logical(&mut self, template: &str, slots: &[(&str, E)]) -> &mut Self {
        let t = self.pb.tid(template);
        let slots = self.slot_exprs(t, slots);
        self.rule.actions.push(Action::Insert { template: t, slots, logical: true, result: None });
        self
    }

    /// `modify ?f { ... }`; the template is the one `?f` was bound to.
    pub fn modify(&mut self, fact_var: &str, template: &str, slots: &[(&str, E)]) -> &mut Self {
        let t = self.pb.tid(template);
        let fact = self.var(fact_var, None);
        let slots = self.slot_exprs(t, slots);
        self.rule.actions.push(Action::Modify { fact, slots, of: None, result: None });
        self
    }

    pub fn rewrite(&mut self, template: &str, slots: &[(&str, E)]) -> &mut Self {
        let t = self.pb.tid(template);
        let slots = self.slot_exprs(t, slots);
        self.rule.actions.push(Action::Rewrite { template: t, slots });
        self
    }

    pub fn retract(&mut self, fact_var: &str) -> &mut Self {
        let fact = self.var(fact_var, None);
        self.rule.actions.push(Action::Retract { fact });
        self
    }

    pub fn print(&mut self, parts: &[E]) -> &mut Self {
        let parts = parts.iter().map(|p| self.expr(p)).collect();
        self.rule.actions.push(Action::Print { parts });
        self
    }

    pub fn post(&mut self, signal: &str, args: &[(&str, E)]) -> &mut Self {
        let id = self.pb.program.signal_by_name(signal).expect("signal");
        let args = args
            .iter()
            .map(|(f, e)| (self.pb.program.signal(id).field_by_name(f).expect("field"), self.expr(e)))
            .collect();
        self.rule.actions.push(Action::Post { signal: id, args });
        self
    }

    pub fn call(&mut self, func: &str, args: &[E]) -> &mut Self {
        let id = self.pb.program.functions.iter().position(|h| h.name == func).expect("declared fn");
        let args = args.iter().map(|a| self.expr(a)).collect();
        self.rule.actions.push(Action::Call { func: prodc_ir::FnId(id as u32), args });
        self
    }

    pub fn halt(&mut self) -> &mut Self {
        self.rule.actions.push(Action::Halt);
        self
    }

    /// The rule, without adding it to the program (for `Session::add_rule`).
    pub fn take(&mut self) -> Rule {
        let mut rule = self.rule.clone();
        rule.conditions = self.stack[0].clone();
        rule
    }

    pub fn done(&mut self) -> RuleId {
        let rule = self.take();
        self.pb.program.rules.push(rule);
        RuleId(self.pb.program.rules.len() as u32 - 1)
    }
}

/// A session loaded from `s`'s network image after a trip through bytes (what a compiled file
/// holds), with no facts: checks that the loaded network's image is the one it was loaded from.
pub fn from_round_trip(s: &prodc_engine::Session) -> prodc_engine::Session {
    let image = s.network_image();
    let bytes = image.to_bytes();
    let back = prodc_engine::NetworkImage::from_bytes(&bytes).expect("image decodes");
    assert_eq!(back, image, "the image survives bytes");
    let loaded = prodc_engine::Session::from_image(s.program().clone(), back).expect("image loads");
    assert_eq!(loaded.network_image(), image, "a loaded network images as the one it came from");
    loaded
}

thread_local! {
    /// Set by a test that runs a case again with every session loaded from its image
    /// (`semantics.rs`, module `from_image`): tests run one per thread, so this is per case.
    pub static FROM_IMAGE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Sets [`FROM_IMAGE`] for the guard's life (cleared even if the case panics).
pub struct FromImage;

impl FromImage {
    pub fn on() -> FromImage {
        FROM_IMAGE.with(|f| f.set(true));
        FromImage
    }
}

impl Drop for FromImage {
    fn drop(&mut self) {
        FROM_IMAGE.with(|f| f.set(false));
    }
}

fn maybe_from_image(
    s: Result<prodc_engine::Session, prodc_engine::EngineError>,
) -> Result<prodc_engine::Session, prodc_engine::EngineError> {
    match s {
        Ok(s) if FROM_IMAGE.with(|f| f.get()) => Ok(from_round_trip(&s)),
        other => other,
    }
}

/// `Session::new`, or (with [`FROM_IMAGE`]) the same session loaded from its round-tripped image.
pub fn new_session(p: Arc<Program>) -> Result<prodc_engine::Session, prodc_engine::EngineError> {
    maybe_from_image(prodc_engine::Session::new(p))
}

/// `Session::for_task`, or (with [`FROM_IMAGE`]) the same loaded from its image.
pub fn task_session(
    p: Arc<Program>,
    task: prodc_ir::TaskId,
) -> Result<prodc_engine::Session, prodc_engine::EngineError> {
    maybe_from_image(prodc_engine::Session::for_task(p, task))
}
