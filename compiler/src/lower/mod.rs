//! Lowering: parse trees to the IR, resolving every name and checking every type on the way.
//!
//! Passes, so that names may be used before their declaration: (1) declare every named item,
//! (2) lower enums, templates, host functions and signals, (3) lower tasks (members, states,
//! handlers) and rules, (4) lower initial facts. Errors are reported and lowering goes on, so that
//! one run reports as much as it can; an item with an error is left out or partly filled, and the
//! caller drops the program if any error was reported.

mod actions;
mod expr;
mod rules;
mod tasks;

use std::collections::{HashMap, HashSet};

use prodc_ir::{
    DecisionTable, EnumDef, EnumId, FieldDef, FileId, FnId, HostFn, Program, RuleId, Signal, SignalId,
    SignalKind, SlotDef, Span, TableId, TaskId, Template, TemplateId, Type, Value,
};

use crate::diag::{Diagnostic, did_you_mean};
use crate::parse::{Node, Parsed, ParsedItem, Rule};

pub(crate) use expr::Scope;

/// Lowers the parsed items of one file.
pub(crate) fn lower(file: FileId, parsed: &Parsed<'_>, diags: &mut Vec<Diagnostic>) -> Program {
    let items = &parsed.items;
    let mut cx = Lowerer::new(file, diags);
    cx.broken_names = parsed.broken_names.iter().cloned().collect();
    cx.declare(items);
    cx.lower_declarations(items);
    cx.lower_tasks_and_rules(items);
    cx.lower_fact_blocks(items);
    cx.program
}

/// Lowers a facts file against an already lowered program.
pub(crate) fn lower_facts(
    program: &Program,
    file: FileId,
    items: &[ParsedItem<'_>],
    diags: &mut Vec<Diagnostic>,
) -> (Vec<prodc_ir::Fact>, prodc_ir::Symbols) {
    let mut cx = Lowerer::over(program, file, diags);
    let mut facts = Vec::new();
    for item in items {
        cx.offset = item.offset;
        if let Some(fact) = cx.fact(item.node.clone()) {
            facts.push(fact);
        }
    }
    (facts, cx.program.symbols)
}

/// Lowers a hand-written signal literal against an already lowered program: the signal of
/// `kind` it names and every field's value (constants only; fields not given take their
/// defaults), with the program's symbol table extended by any symbol the literal introduces.
pub(crate) fn lower_signal(
    program: &Program,
    file: FileId,
    node: Node<'_>,
    kind: SignalKind,
    diags: &mut Vec<Diagnostic>,
) -> Option<(SignalId, Vec<Value>, prodc_ir::Symbols)> {
    let mut cx = Lowerer::over(program, file, diags);
    let mut inner = node.into_inner();
    let name = inner.next().expect("grammar: signal name");
    let signal = cx.signal_ref(&name, kind)?;
    let args = cx.constant_values(inner.next(), Target::Signal(signal))?;
    Some((signal, args, cx.program.symbols))
}

/// The milliseconds a duration literal (`250ms`, `1.5s`, `2min`, as the grammar's `duration`
/// reads it) stands for; `None` if out of range.
pub(crate) fn duration_ms(text: &str) -> Option<u64> {
    let (number, unit_ms) = if let Some(n) = text.strip_suffix("ms") {
        (n, 1.0)
    } else if let Some(n) = text.strip_suffix("min") {
        (n, 60_000.0)
    } else {
        (text.strip_suffix('s').unwrap_or(text), 1000.0)
    };
    number.parse::<f64>().ok().map(|n| n * unit_ms).filter(|ms| *ms < 1e15).map(|ms| ms.round() as u64)
}

/// A name, its span, and what it was declared as.
struct Declared<T> {
    id: T,
    span: Span,
}

pub(crate) struct Lowerer<'d> {
    file: FileId,
    /// Byte offset of the item being lowered: its parse tree's spans are relative to it.
    offset: usize,
    diags: &'d mut Vec<Diagnostic>,
    program: Program,
    enums: HashMap<String, Declared<EnumId>>,
    templates: HashMap<String, Declared<TemplateId>>,
    functions: HashMap<String, Declared<FnId>>,
    signals: HashMap<String, Declared<SignalId>>,
    tasks: HashMap<String, Declared<TaskId>>,
    rules: HashMap<String, Declared<RuleId>>,
    tables: HashMap<String, Declared<TableId>>,
    /// Names of items that failed to parse: already reported, not to be reported as unknown.
    broken_names: HashSet<String>,
    /// Slots and fields left out because their declaration had an error.
    broken_slots: HashSet<String>,
}

impl<'d> Lowerer<'d> {
    fn new(file: FileId, diags: &'d mut Vec<Diagnostic>) -> Lowerer<'d> {
        Lowerer {
            file,
            offset: 0,
            diags,
            program: Program::default(),
            enums: HashMap::new(),
            templates: HashMap::new(),
            functions: HashMap::new(),
            signals: HashMap::new(),
            tasks: HashMap::new(),
            rules: HashMap::new(),
            tables: HashMap::new(),
            broken_names: HashSet::new(),
            broken_slots: HashSet::new(),
        }
    }

    /// A lowerer over an already lowered program (for facts files and hand-written signals),
    /// with its names indexed.
    fn over(program: &Program, file: FileId, diags: &'d mut Vec<Diagnostic>) -> Lowerer<'d> {
        let mut cx = Lowerer::new(file, diags);
        cx.program = program.clone();
        cx.index_program();
        cx
    }

    /// Fills the name maps from `self.program`.
    fn index_program(&mut self) {
        fn index<T>(
            names: impl Iterator<Item = (String, Span)>,
            id: impl Fn(u32) -> T,
        ) -> HashMap<String, Declared<T>> {
            names.enumerate().map(|(i, (n, span))| (n, Declared { id: id(i as u32), span })).collect()
        }
        let p = &self.program;
        self.enums = index(p.enums.iter().map(|e| (e.name.clone(), e.span)), EnumId);
        self.templates = index(p.templates.iter().map(|t| (t.name.clone(), t.span)), TemplateId);
        self.functions = index(p.functions.iter().map(|f| (f.name.clone(), f.span)), FnId);
        self.signals = index(p.signals.iter().map(|s| (s.name.clone(), s.span)), SignalId);
        self.tasks = index(p.tasks.iter().map(|t| (t.name.clone(), t.span)), TaskId);
    }

    fn span(&self, node: &Node<'_>) -> Span {
        let s = node.as_span();
        Span::new(self.file, self.offset + s.start(), self.offset + s.end())
    }

    fn error(&mut self, diag: Diagnostic) {
        self.diags.push(diag);
    }

    /// Reports a name that resolves to nothing, suggesting the closest known one.
    fn unknown<'a>(
        &mut self,
        code: &'static str,
        what: &str,
        name: &str,
        span: Span,
        known: impl IntoIterator<Item = &'a str>,
    ) {
        self.unknown_in(code, what, None, name, span, known)
    }

    /// Like [`Lowerer::unknown`], for names that live in an owner (a task's states and variables).
    fn unknown_in<'a>(
        &mut self,
        code: &'static str,
        what: &str,
        owner: Option<&str>,
        name: &str,
        span: Span,
        known: impl IntoIterator<Item = &'a str>,
    ) {
        if self.broken_names.contains(name) {
            return; // its declaration has a syntax error, reported already
        }
        let (message, label) = match owner {
            Some(owner) => (
                format!("unknown {what} `{name}` in `{owner}`"),
                format!("`{owner}` has no {what} of this name"),
            ),
            None => (format!("unknown {what} `{name}`"), format!("no {what} of this name")),
        };
        let mut diag = Diagnostic::error(code, message).primary(span, label);
        if let Some(best) = did_you_mean(name, known) {
            diag = diag.help(format!("did you mean `{best}`?"));
        }
        self.error(diag);
    }

    fn check_unique<T: Copy>(
        map: &mut HashMap<String, Declared<T>>,
        diags: &mut Vec<Diagnostic>,
        what: &str,
        name: &str,
        span: Span,
        id: T,
    ) -> bool {
        if let Some(prev) = map.get(name) {
            diags.push(
                Diagnostic::error("P0201", format!("the {what} `{name}` is defined twice"))
                    .primary(span, "defined again here")
                    .secondary(prev.span, "first defined here")
                    .help(format!("rename one of the two {what}s")),
            );
            false
        } else {
            map.insert(name.to_string(), Declared { id, span });
            true
        }
    }

    // ---- pass 1: declare ------------------------------------------------------------------

    fn declare(&mut self, items: &[ParsedItem<'_>]) {
        for item in items {
            self.offset = item.offset;
            let (docs, node) = split_docs(item.node.clone());
            let doc = docs_text(&docs);
            match node.as_rule() {
                Rule::enum_def => self.declare_enum(node, doc),
                Rule::template_def => {
                    let name = first_ident(&node);
                    let span = self.span(&name);
                    let id = TemplateId(self.program.templates.len() as u32);
                    if Self::check_unique(
                        &mut self.templates,
                        self.diags,
                        "template",
                        name.as_str(),
                        span,
                        id,
                    ) {
                        self.program
                            .templates
                            .push(Template { doc, ..Template::new(name.as_str(), Vec::new(), span) });
                    }
                }
                Rule::extern_fn => {
                    let name = first_ident(&node);
                    let span = self.span(&name);
                    if prodc_ir::Builtin::ALL.iter().any(|b| b.name() == name.as_str()) {
                        self.error(
                            Diagnostic::error("P0201", format!("`{}` is a built-in function", name.as_str()))
                                .primary(span, "declared here")
                                .help("give the host function another name"),
                        );
                        continue;
                    }
                    let id = FnId(self.program.functions.len() as u32);
                    if Self::check_unique(
                        &mut self.functions,
                        self.diags,
                        "function",
                        name.as_str(),
                        span,
                        id,
                    ) {
                        self.program.functions.push(HostFn {
                            name: name.as_str().to_string(),
                            doc,
                            params: Vec::new(),
                            ret: None,
                            span,
                        });
                    }
                }
                Rule::event_def | Rule::ack_def | Rule::message_def => {
                    let kind = match node.as_rule() {
                        Rule::event_def => SignalKind::Event,
                        Rule::ack_def => SignalKind::Ack,
                        _ => SignalKind::Message,
                    };
                    let name = first_ident(&node);
                    let span = self.span(&name);
                    let id = SignalId(self.program.signals.len() as u32);
                    if Self::check_unique(&mut self.signals, self.diags, "signal", name.as_str(), span, id) {
                        self.program.signals.push(Signal {
                            name: name.as_str().to_string(),
                            doc,
                            kind,
                            fields: Vec::new(),
                            ack: None,
                            timeout_ms: None,
                            span,
                        });
                    }
                }
                Rule::task_def => self.declare_task(node, doc),
                Rule::rule_def => self.declare_rule_name(&node),
                Rule::table_def => {
                    self.declare_table(node, doc);
                }
                _ => {}
            }
        }
    }

    fn declare_enum(&mut self, node: Node<'_>, doc: Option<String>) {
        let mut inner = node.into_inner();
        inner.next(); // kw_enum
        let name = inner.next().expect("grammar: enum name");
        let span = self.span(&name);
        let id = EnumId(self.program.enums.len() as u32);
        if !Self::check_unique(&mut self.enums, self.diags, "enum", name.as_str(), span, id) {
            return;
        }
        let mut variants: Vec<(String, Span)> = Vec::new();
        for v in inner {
            let vname = v.into_inner().find(|p| p.as_rule() == Rule::ident).expect("grammar: variant name");
            let vspan = self.span(&vname);
            if let Some((_, prev)) = variants.iter().find(|(n, _)| n == vname.as_str()) {
                let prev = *prev;
                self.error(
                    Diagnostic::error("P0201", format!("the variant `{}` is listed twice", vname.as_str()))
                        .primary(vspan, "listed again here")
                        .secondary(prev, "first listed here"),
                );
            } else {
                variants.push((vname.as_str().to_string(), vspan));
            }
        }
        if variants.is_empty() {
            self.error(
                Diagnostic::error("P0301", format!("the enum `{}` has no variants", name.as_str()))
                    .primary(span, "an enum needs at least one variant"),
            );
        }
        self.program.enums.push(EnumDef {
            name: name.as_str().to_string(),
            doc,
            variants: variants.into_iter().map(|(n, _)| n).collect(),
            span,
        });
    }

    fn declare_rule_name(&mut self, node: &Node<'_>) {
        let name = first_ident(node);
        let span = self.span(&name);
        // The rule's id is assigned when it is lowered; the map only guards uniqueness here.
        Self::check_unique(&mut self.rules, self.diags, "rule", name.as_str(), span, RuleId(u32::MAX));
    }

    fn declare_table(&mut self, node: Node<'_>, doc: Option<String>) -> Option<TableId> {
        let name = first_ident(&node);
        let span = self.span(&name);
        let id = TableId(self.program.tables.len() as u32);
        if !Self::check_unique(&mut self.tables, self.diags, "table", name.as_str(), span, id) {
            return None;
        }
        self.program.tables.push(DecisionTable {
            name: name.as_str().to_string(),
            doc,
            rules: Vec::new(),
            span,
        });
        for rule in node.into_inner().filter(|p| p.as_rule() == Rule::rule_def) {
            self.declare_rule_name(&rule);
        }
        Some(id)
    }

    // ---- pass 2: declarations ---------------------------------------------------------------

    fn lower_declarations(&mut self, items: &[ParsedItem<'_>]) {
        for item in items {
            self.offset = item.offset;
            let (_, node) = split_docs(item.node.clone());
            match node.as_rule() {
                Rule::template_def => self.lower_template(node),
                Rule::extern_fn => self.lower_extern_fn(node),
                Rule::event_def | Rule::ack_def | Rule::message_def => self.lower_signal(node),
                _ => {}
            }
        }
    }

    /// Resolves a type name.
    fn type_ref(&mut self, node: &Node<'_>) -> Option<Type> {
        let name = node.as_str();
        Some(match name {
            "int" => Type::Int,
            "float" => Type::Float,
            "bool" => Type::Bool,
            "string" => Type::Str,
            "symbol" => Type::Symbol,
            "vec3" => Type::Vec3,
            _ => match self.enums.get(name) {
                Some(d) => Type::Enum(d.id),
                None => {
                    let span = self.span(node);
                    let builtin = ["int", "float", "bool", "string", "symbol", "vec3"];
                    let known: Vec<String> =
                        builtin.iter().map(|s| s.to_string()).chain(self.enums.keys().cloned()).collect();
                    self.unknown("P0211", "type", name, span, known.iter().map(String::as_str));
                    return None;
                }
            },
        })
    }

    /// Lowers `name: type = default` (slots, signal fields): the field and its default value.
    fn field_def(&mut self, node: Node<'_>) -> Option<(String, Type, Value, Span)> {
        let mut inner = node.into_inner().filter(|p| p.as_rule() != Rule::doc);
        let name = inner.next().expect("grammar: field name");
        let ty_node = inner.next().expect("grammar: field type");
        let span = self.span(&name);
        let ty = self.type_ref(&ty_node.into_inner().next().expect("grammar: type name"))?;
        let default = match inner.next() {
            Some(e) => self.const_expr(e, ty)?,
            None => Value::zero(ty, &self.program.symbols),
        };
        Some((name.as_str().to_string(), ty, default, span))
    }

    fn lower_template(&mut self, node: Node<'_>) {
        let name = first_ident(&node);
        let Some(id) = self.templates.get(name.as_str()).map(|d| d.id) else { return };
        if self.program.templates[id.index()].span != self.span(&name) {
            return; // a duplicate, already reported
        }
        let mut slots: Vec<SlotDef> = Vec::new();
        for slot in node.into_inner().filter(|p| p.as_rule() == Rule::slot_def) {
            let slot_name =
                slot.clone().into_inner().find(|p| p.as_rule() == Rule::name).map(|n| n.as_str().to_string());
            let Some((sname, ty, default, span)) = self.field_def(slot) else {
                self.broken_slots.extend(slot_name.map(|n| format!("{}.{n}", name.as_str())));
                continue;
            };
            if let Some(prev) = slots.iter().find(|s| s.name == sname) {
                let prev = prev.span;
                self.error(
                    Diagnostic::error("P0201", format!("the slot `{sname}` is declared twice"))
                        .primary(span, "declared again here")
                        .secondary(prev, "first declared here"),
                );
                continue;
            }
            slots.push(SlotDef { name: sname, ty, default, span });
        }
        self.program.templates[id.index()].slots = slots;
    }

    fn lower_extern_fn(&mut self, node: Node<'_>) {
        let name = first_ident(&node);
        let Some(id) = self.functions.get(name.as_str()).map(|d| d.id) else { return };
        if self.program.functions[id.index()].span != self.span(&name) {
            return;
        }
        let mut params = Vec::new();
        let mut ret = None;
        for p in node.into_inner() {
            match p.as_rule() {
                Rule::param => {
                    let mut inner = p.into_inner();
                    let pname = inner.next().expect("grammar: param name");
                    let pty =
                        inner.next().expect("grammar: param type").into_inner().next().expect("type name");
                    if let Some(ty) = self.type_ref(&pty) {
                        params.push((pname.as_str().to_string(), ty));
                    }
                }
                Rule::type_ref => ret = self.type_ref(&p.into_inner().next().expect("grammar: type name")),
                _ => {}
            }
        }
        let f = &mut self.program.functions[id.index()];
        f.params = params;
        f.ret = ret;
    }

    fn lower_signal(&mut self, node: Node<'_>) {
        let name = first_ident(&node);
        let Some(id) = self.signals.get(name.as_str()).map(|d| d.id) else { return };
        if self.program.signals[id.index()].span != self.span(&name) {
            return;
        }
        let mut fields: Vec<FieldDef> = Vec::new();
        let mut ack = None;
        let mut timeout_ms = None;
        let mut idents = 0;
        for p in node.into_inner() {
            match p.as_rule() {
                Rule::fields => {
                    for f in p.into_inner() {
                        let field_name = f
                            .clone()
                            .into_inner()
                            .find(|p| p.as_rule() == Rule::name)
                            .map(|n| n.as_str().to_string());
                        let Some((fname, ty, default, span)) = self.field_def(f) else {
                            self.broken_slots.extend(field_name.map(|n| format!("{}.{n}", name.as_str())));
                            continue;
                        };
                        if let Some(prev) = fields.iter().find(|x| x.name == fname) {
                            let prev = prev.span;
                            self.error(
                                Diagnostic::error("P0201", format!("the field `{fname}` is declared twice"))
                                    .primary(span, "declared again here")
                                    .secondary(prev, "first declared here"),
                            );
                            continue;
                        }
                        fields.push(FieldDef { name: fname, ty, default, span });
                    }
                }
                Rule::ident => {
                    idents += 1;
                    if idents == 2 {
                        ack = self.signal_ref(&p, SignalKind::Ack);
                    }
                }
                Rule::duration => timeout_ms = self.duration(&p),
                _ => {}
            }
        }
        let s = &mut self.program.signals[id.index()];
        s.fields = fields;
        s.ack = ack;
        s.timeout_ms = timeout_ms;
    }

    /// Resolves a signal name that must be of `kind`.
    fn signal_ref(&mut self, node: &Node<'_>, kind: SignalKind) -> Option<SignalId> {
        let name = node.as_str();
        let span = self.span(node);
        let what = kind_word(kind);
        match self.signals.get(name) {
            Some(d) => {
                let found = self.program.signals[d.id.index()].kind;
                if found == kind {
                    Some(d.id)
                } else {
                    let decl = d.span;
                    self.error(
                        Diagnostic::error(
                            "P0218",
                            format!(
                                "`{name}` is {} {}, not {} {what}",
                                article(found),
                                kind_word(found),
                                article(kind)
                            ),
                        )
                        .primary(span, format!("expected {} {what}", article(kind)))
                        .secondary(decl, format!("declared as {} {} here", article(found), kind_word(found))),
                    );
                    None
                }
            }
            None => {
                let known: Vec<String> =
                    self.program.signals.iter().filter(|s| s.kind == kind).map(|s| s.name.clone()).collect();
                let code = match kind {
                    SignalKind::Event => "P0207",
                    SignalKind::Ack => "P0208",
                    SignalKind::Message => "P0209",
                };
                self.unknown(code, what, name, span, known.iter().map(String::as_str));
                None
            }
        }
    }

    fn task_ref(&mut self, node: &Node<'_>) -> Option<TaskId> {
        let found = self.tasks.get(node.as_str()).map(|d| d.id);
        self.or_unknown(found, node, "P0205", "task", |cx| cx.tasks.keys().cloned().collect())
    }

    fn template_ref(&mut self, node: &Node<'_>) -> Option<TemplateId> {
        let found = self.templates.get(node.as_str()).map(|d| d.id);
        self.or_unknown(found, node, "P0202", "template", |cx| cx.templates.keys().cloned().collect())
    }

    /// `found`, or a report that `node` names no `what` (with the closest of `known`).
    fn or_unknown<T>(
        &mut self,
        found: Option<T>,
        node: &Node<'_>,
        code: &'static str,
        what: &str,
        known: impl FnOnce(&Self) -> Vec<String>,
    ) -> Option<T> {
        if found.is_none() {
            let span = self.span(node);
            let known = known(self);
            self.unknown(code, what, node.as_str(), span, known.iter().map(String::as_str));
        }
        found
    }

    /// `250ms`, `2s`, `1.5s`, `1min` in milliseconds.
    fn duration(&mut self, node: &Node<'_>) -> Option<u64> {
        let text = node.as_str();
        let ms = duration_ms(text);
        if ms.is_none() {
            let span = self.span(node);
            self.error(
                Diagnostic::error("P0102", format!("the duration `{text}` is out of range"))
                    .primary(span, "too long"),
            );
        }
        ms
    }

    // ---- pass 4: facts ------------------------------------------------------------------------

    fn lower_fact_blocks(&mut self, items: &[ParsedItem<'_>]) {
        for item in items {
            self.offset = item.offset;
            let (_, node) = split_docs(item.node.clone());
            if node.as_rule() == Rule::facts_block {
                for f in node.into_inner().filter(|p| p.as_rule() == Rule::fact) {
                    if let Some(fact) = self.fact(f) {
                        self.program.facts.push(fact);
                    }
                }
            }
        }
    }

    /// `template { slot: constant, ... }`, defaults filled in.
    fn fact(&mut self, node: Node<'_>) -> Option<prodc_ir::Fact> {
        let span = self.span(&node);
        let mut inner = node.into_inner();
        let tname = inner.next().expect("grammar: fact template");
        let template = self.template_ref(&tname)?;
        let slots = self.constant_values(inner.next(), Target::Template(template))?;
        Some(prodc_ir::Fact::constant(template, slots, span))
    }

    /// Every slot or field of `target`: the constants `inits` gives (`{ name: value, ... }`),
    /// defaults for the rest.
    fn constant_values(&mut self, inits: Option<Node<'_>>, target: Target) -> Option<Vec<Value>> {
        let mut values: Vec<Value> = match target {
            Target::Template(t) => self.program.template(t).slots.iter().map(|s| s.default.clone()).collect(),
            Target::Signal(s) => self.program.signal(s).fields.iter().map(|f| f.default.clone()).collect(),
        };
        if let Some(inits) = inits {
            for (i, e) in self.slot_inits(inits, target, &mut Scope::constant())? {
                match e {
                    prodc_ir::Expr::Const(v) => values[i] = v,
                    _ => unreachable!("constant scope yields constants"),
                }
            }
        }
        Some(values)
    }
}

/// What a `{ name: expr, ... }` list fills: a template's slots or a signal's fields.
#[derive(Clone, Copy)]
pub(crate) enum Target {
    Template(TemplateId),
    Signal(SignalId),
}

fn kind_word(kind: SignalKind) -> &'static str {
    match kind {
        SignalKind::Event => "event",
        SignalKind::Ack => "ack",
        SignalKind::Message => "message",
    }
}

fn article(kind: SignalKind) -> &'static str {
    match kind {
        SignalKind::Event | SignalKind::Ack => "an",
        SignalKind::Message => "a",
    }
}

/// Splits an `item`/`task_member`/`state_member` node into its doc comments and its one node.
pub(crate) fn split_docs(node: Node<'_>) -> (Vec<Node<'_>>, Node<'_>) {
    if !matches!(node.as_rule(), Rule::item | Rule::task_member | Rule::state_member) {
        return (Vec::new(), node);
    }
    let mut docs = Vec::new();
    let mut main = None;
    for p in node.into_inner() {
        if p.as_rule() == Rule::doc { docs.push(p) } else { main = Some(p) }
    }
    (docs, main.expect("grammar: a member after its docs"))
}

/// The text of doc comments, `///` and one leading space stripped, lines joined.
pub(crate) fn docs_text(docs: &[Node<'_>]) -> Option<String> {
    if docs.is_empty() {
        return None;
    }
    let lines: Vec<&str> = docs
        .iter()
        .map(|d| {
            let t = d.as_str().trim_start_matches("///");
            t.strip_prefix(' ').unwrap_or(t).trim_end()
        })
        .collect();
    Some(lines.join("\n"))
}

/// The first `ident` child: the name of an item.
pub(crate) fn first_ident<'i>(node: &Node<'i>) -> Node<'i> {
    node.clone().into_inner().find(|p| p.as_rule() == Rule::ident).expect("grammar: every item has a name")
}
