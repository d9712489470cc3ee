//! A small builder for test IR: every item gets its own span, in creation order (so sorted
//! diagnostics come out in the order the test built the items), and names are resolved by the
//! builder so tests read like the `.rules` they stand for.

use prodc_ir::*;

use crate::diag::{Diagnostic, Severity};

pub struct B {
    pub p: Program,
    next_span: u32,
}

impl B {
    pub fn new() -> B {
        B { p: Program::default(), next_span: 0 }
    }

    pub fn build(&self) -> Program {
        self.p.clone()
    }

    fn span(&mut self) -> Span {
        self.next_span += 10;
        Span { file: 0, start: self.next_span, end: self.next_span + 5 }
    }

    pub fn enumeration(&mut self, name: &str, variants: &[&str]) -> EnumId {
        let span = self.span();
        let variants = variants.iter().map(|v| v.to_string()).collect();
        self.p.enums.push(EnumDef { name: name.into(), doc: None, variants, span });
        EnumId(self.p.enums.len() as u32 - 1)
    }

    pub fn template(&mut self, name: &str, slots: &[(&str, Type)]) -> TemplateId {
        let span = self.span();
        let slots = slots
            .iter()
            .map(|&(n, ty)| {
                let default = Value::zero(ty, &self.p.symbols);
                SlotDef { name: n.into(), ty, default, span }
            })
            .collect();
        self.p.templates.push(Template::new(name, slots, span));
        TemplateId(self.p.templates.len() as u32 - 1)
    }

    fn signal(
        &mut self,
        name: &str,
        kind: SignalKind,
        ack: Option<SignalId>,
        timeout_ms: Option<u64>,
    ) -> SignalId {
        let span = self.span();
        self.p.signals.push(Signal {
            name: name.into(),
            doc: None,
            kind,
            fields: vec![],
            ack,
            timeout_ms,
            span,
        });
        SignalId(self.p.signals.len() as u32 - 1)
    }

    pub fn ack(&mut self, name: &str) -> SignalId {
        self.signal(name, SignalKind::Ack, None, None)
    }

    /// `event NAME { } -> ACK timeout T;`
    pub fn event(&mut self, name: &str, ack: Option<SignalId>, timeout_ms: Option<u64>) -> SignalId {
        self.signal(name, SignalKind::Event, ack, timeout_ms)
    }

    pub fn message(&mut self, name: &str) -> SignalId {
        self.signal(name, SignalKind::Message, None, None)
    }

    pub fn task(&mut self, name: &str, level: Level) -> TaskId {
        let span = self.span();
        self.p.tasks.push(Task {
            name: name.into(),
            doc: None,
            level,
            parent: None,
            children: vec![],
            accepts: vec![],
            posts: vec![],
            registers: vec![],
            vars: vec![],
            states: vec![],
            initial: None,
            handlers: vec![],
            rules: vec![],
            restart: RestartPolicy::Never,
            binding: None,
            span,
        });
        TaskId(self.p.tasks.len() as u32 - 1)
    }

    pub fn t(&mut self, id: TaskId) -> &mut Task {
        &mut self.p.tasks[id.index()]
    }

    /// `parent` on the child and `children` on the parent, as the front end lowers either.
    pub fn child(&mut self, parent: TaskId, child: TaskId) {
        self.t(child).parent = Some(parent);
        self.t(parent).children.push(child);
    }

    /// A state; the first one of a task becomes its initial state.
    pub fn state(&mut self, task: TaskId, name: &str) -> StateId {
        let span = self.span();
        let t = self.t(task);
        t.states.push(State {
            name: name.into(),
            doc: None,
            primitive: false,
            entry: vec![],
            transitions: vec![],
            span,
        });
        let id = StateId(t.states.len() as u32 - 1);
        t.initial.get_or_insert(id);
        id
    }

    pub fn entry(&mut self, task: TaskId, state: StateId, actions: Vec<Action>) {
        self.t(task).states[state.index()].entry.extend(actions);
    }

    pub fn on(&mut self, task: TaskId, from: StateId, trigger: Trigger, to: StateId) {
        self.on_do(task, from, trigger, to, vec![]);
    }

    pub fn on_do(
        &mut self,
        task: TaskId,
        from: StateId,
        trigger: Trigger,
        to: StateId,
        actions: Vec<Action>,
    ) {
        let span = self.span();
        let tr = Transition { trigger, guard: None, actions, target: to, span };
        self.t(task).states[from.index()].transitions.push(tr);
    }

    /// Keeps `accepts` as the front end lowers it: the events a task's transitions name.
    pub fn accept(&mut self, task: TaskId, event: SignalId) {
        self.t(task).accepts.push(event);
    }

    pub fn handler(&mut self, task: TaskId, trigger: Trigger, actions: Vec<Action>) {
        let span = self.span();
        self.t(task).handlers.push(Handler { trigger, actions, span });
    }

    /// A rule; in a task when `task` is given (listed in the task's `rules` too).
    pub fn rule(
        &mut self,
        name: &str,
        task: Option<TaskId>,
        salience: i32,
        conditions: Vec<Condition>,
        actions: Vec<Action>,
    ) -> RuleId {
        let span = self.span();
        self.p.rules.push(Rule {
            name: name.into(),
            doc: None,
            salience,
            task,
            table: None,
            vars: vec![],
            conditions,
            actions,
            span,
            module: prodc_ir::ModuleId::MAIN,
            auto_focus: false,
            logical_conditions: 0,
            specificity: 0,
        });
        let id = RuleId(self.p.rules.len() as u32 - 1);
        if let Some(t) = task {
            self.t(t).rules.push(id);
        }
        id
    }

    pub fn table(&mut self, name: &str, rules: &[RuleId]) -> TableId {
        let span = self.span();
        let id = TableId(self.p.tables.len() as u32);
        for r in rules {
            self.p.rules[r.index()].table = Some(id);
        }
        self.p.tables.push(DecisionTable { name: name.into(), doc: None, rules: rules.to_vec(), span });
        id
    }

    /// `template { slot op value, ... }` where each value is read by the slot's type: an enum
    /// variant's name, `true`/`false`, or an integer.
    pub fn pat(&mut self, template: TemplateId, constraints: &[(&str, CmpOp, &str)]) -> Condition {
        let span = self.span();
        let t = &self.p.templates[template.index()];
        let constraints = constraints
            .iter()
            .map(|&(slot, op, value)| {
                let s = t.slot_by_name(slot).unwrap_or_else(|| panic!("no slot {slot}"));
                let v = match t.slots[s.index()].ty {
                    Type::Bool => Value::Bool(value == "true"),
                    Type::Enum(e) => {
                        let i = self.p.enums[e.index()].variants.iter().position(|n| n == value);
                        Value::Enum(e, i.unwrap_or_else(|| panic!("no variant {value}")) as u16)
                    }
                    Type::Int => Value::Int(value.parse().expect("an int")),
                    other => panic!("the builder does not write {other:?} constants"),
                };
                Constraint::Compare { slot: s, op, rhs: Expr::Const(v), span }
            })
            .collect();
        Condition::Pattern(Pattern { template, fact_var: None, constraints, span, own_alpha: false })
    }

    /// `template { slot: value, ... }` with `==` everywhere.
    pub fn eq(&mut self, template: TemplateId, constraints: &[(&str, &str)]) -> Condition {
        let c: Vec<(&str, CmpOp, &str)> = constraints.iter().map(|&(s, v)| (s, CmpOp::Eq, v)).collect();
        self.pat(template, &c)
    }
}

pub fn send(signal: SignalId, to: TaskId) -> Action {
    Action::Send { signal, to, args: vec![] }
}

pub fn ack(signal: SignalId) -> Action {
    Action::Ack { signal, args: vec![] }
}

pub fn post(signal: SignalId) -> Action {
    Action::Post { signal, args: vec![] }
}

/// The codes of a diagnostic list, in order.
pub fn codes(diags: &[Diagnostic]) -> Vec<&'static str> {
    diags.iter().map(|d| d.code).collect()
}

/// `code severity: message`, then indented help and notes: what the snapshots record.
pub fn render(diags: &[Diagnostic]) -> String {
    let mut out = String::new();
    for d in diags {
        let severity = match d.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        out.push_str(&format!("{} {severity}: {}\n", d.code, d.message));
        for l in &d.labels {
            let kind = if l.primary { "-->" } else { "   " };
            out.push_str(&format!("  {kind} @{}: {}\n", l.span.start, l.message));
        }
        for n in &d.notes {
            out.push_str(&format!("  note: {n}\n"));
        }
        if let Some(h) = &d.help {
            out.push_str(&format!("  help: {h}\n"));
        }
    }
    out
}
