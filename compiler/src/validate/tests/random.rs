//! The validator on many small random programs, half of them with dangling handles: it must
//! never panic, must be deterministic and sorted, reports P0400 alone when it reports it, and
//! (over the whole run) reaches every code.
//! A fixed-seed generator keeps the run reproducible without a dependency.

use prodc_ir::*;

use super::super::{CODES, validate};

/// xorshift64*: small, fast, and the same sequence on every machine.
pub(super) struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// 0..n (0 when n is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
    pub fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

struct Gen {
    rng: Rng,
    /// Whether handles may point one past the end.
    dangling: bool,
    span: u32,
}

impl Gen {
    /// An index for a list of `n` items: in range, or (when dangling) sometimes one past the
    /// end; `None` for an empty list of a program that must stay in range.
    fn id(&mut self, n: usize) -> Option<u32> {
        match (self.dangling, n) {
            (true, _) => Some(self.rng.below(n + 1) as u32),
            (false, 0) => None,
            (false, _) => Some(self.rng.below(n) as u32),
        }
    }
    fn maybe(&mut self, percent: u64, n: usize) -> Option<u32> {
        if self.rng.chance(percent) { self.id(n) } else { None }
    }
    fn ids(&mut self, max: usize, n: usize) -> Vec<u32> {
        self.list(max, |g| g.id(n)).into_iter().flatten().collect()
    }
    fn span(&mut self) -> Span {
        self.span += 1;
        Span { file: 0, start: self.span, end: self.span + 1 }
    }
    fn list<T>(&mut self, max: usize, mut f: impl FnMut(&mut Gen) -> T) -> Vec<T> {
        let n = self.rng.below(max + 1);
        (0..n).map(|_| f(self)).collect()
    }
}

fn program(g: &mut Gen) -> Program {
    let enums: Vec<EnumDef> = g.list(3, |g| {
        let n = 1 + g.rng.below(3);
        EnumDef {
            name: format!("E{}", g.span),
            doc: None,
            variants: (0..n).map(|i| format!("v{i}")).collect(),
            span: g.span(),
        }
    });
    let n_enums = enums.len();
    let types = |g: &mut Gen| match g.rng.below(3) {
        0 => Type::Bool,
        1 => g.id(n_enums).map_or(Type::Int, |e| Type::Enum(EnumId(e))),
        _ => Type::Int,
    };
    let templates: Vec<Template> = g.list(3, |g| Template {
        name: format!("t{}", g.span),
        doc: None,
        slots: g.list(3, |g| {
            let ty = types(g);
            SlotDef { name: format!("s{}", g.span), ty, default: Value::Int(0), span: g.span() }
        }),
        views: Vec::new(),
        segments: None,
        span: g.span(),
    });
    let n_signals = 1 + g.rng.below(5);
    let signals: Vec<Signal> = (0..n_signals)
        .map(|i| {
            let kind = [SignalKind::Event, SignalKind::Ack, SignalKind::Message][g.rng.below(3)];
            let ack = g.maybe(50, n_signals).map(SignalId);
            let timeout_ms = g.rng.chance(50).then_some(100);
            Signal { name: format!("S{i}"), doc: None, kind, fields: vec![], ack, timeout_ms, span: g.span() }
        })
        .collect();
    let n_tasks = g.rng.below(5);
    let n_rules = g.rng.below(5);
    let n_tables = g.rng.below(2);
    let trigger = |g: &mut Gen| {
        let s = SignalId(g.id(n_signals).unwrap_or(0));
        match g.rng.below(7) {
            0 => Trigger::Event(s),
            1 => Trigger::Ack(s),
            2 => Trigger::Message(s),
            3 => Trigger::Timeout(s),
            4 => Trigger::After(g.rng.below(2) as u64),
            // Triggers live in tasks, so there is at least one task to name.
            5 => Trigger::ChildFailed(TaskId(g.id(n_tasks).unwrap_or(0))),
            _ => Trigger::Done,
        }
    };
    let action = |g: &mut Gen| {
        let signal = SignalId(g.id(n_signals).unwrap_or(0));
        match g.rng.below(3) {
            0 => match g.id(n_tasks) {
                Some(to) => Action::Send { signal, to: TaskId(to), args: vec![] },
                None => Action::Halt,
            },
            1 => Action::Ack { signal, args: vec![] },
            _ => Action::Post { signal, args: vec![] },
        }
    };
    let tasks: Vec<Task> = (0..n_tasks)
        .map(|i| {
            let n_states = g.rng.below(4);
            let states = (0..n_states)
                .map(|j| State {
                    name: format!("St{j}"),
                    doc: None,
                    primitive: false,
                    entry: g.list(2, action),
                    transitions: g.list(3, |g| Transition {
                        trigger: trigger(g),
                        guard: None,
                        actions: g.list(1, action),
                        target: StateId(g.id(n_states).unwrap_or(0)),
                        span: g.span(),
                    }),
                    span: g.span(),
                })
                .collect();
            Task {
                name: format!("T{i}"),
                doc: None,
                level: [Level::Conscious, Level::Unconscious, Level::Control][g.rng.below(3)],
                parent: g.maybe(60, n_tasks).map(TaskId),
                children: g.ids(2, n_tasks).into_iter().map(TaskId).collect(),
                accepts: g.ids(2, n_signals).into_iter().map(SignalId).collect(),
                posts: g.ids(1, n_signals).into_iter().map(SignalId).collect(),
                registers: g.ids(1, n_signals).into_iter().map(SignalId).collect(),
                vars: vec![],
                states,
                initial: g.maybe(80, n_states).map(StateId),
                handlers: g.list(2, |g| Handler {
                    trigger: trigger(g),
                    actions: g.list(2, action),
                    span: g.span(),
                }),
                rules: g.ids(1, n_rules).into_iter().map(RuleId).collect(),
                restart: RestartPolicy::Never,
                binding: None,
                span: g.span(),
            }
        })
        .collect();
    let pattern = |g: &mut Gen| {
        let Some(t) = g.id(templates.len()) else {
            return Condition::Test(Expr::Const(Value::Bool(true)), g.span());
        };
        let slots = templates.get(t as usize).map(|t| t.slots.clone()).unwrap_or_default();
        let constraints = g.list(3, |g| {
            let s = g.id(slots.len())?;
            let value = match slots.get(s as usize).map(|s| s.ty) {
                Some(Type::Enum(e)) => {
                    let n = enums.get(e.index()).map_or(1, |d| d.variants.len());
                    Value::Enum(e, g.id(n).unwrap_or(0) as u16)
                }
                Some(Type::Int) => Value::Int(g.rng.below(3) as i64),
                _ => Value::Bool(g.rng.chance(50)),
            };
            let op = [CmpOp::Eq, CmpOp::Ne, CmpOp::Lt][g.rng.below(3)];
            Some(Constraint::Compare { slot: SlotId(s), op, rhs: Expr::Const(value), span: g.span() })
        });
        let constraints = constraints.into_iter().flatten().collect();
        Condition::Pattern(Pattern {
            template: TemplateId(t),
            fact_var: None,
            constraints,
            span: g.span(),
            own_alpha: false,
        })
    };
    let rules: Vec<Rule> = (0..n_rules)
        .map(|i| {
            let mut conditions = g.list(3, pattern);
            if g.rng.chance(20) {
                let inner = g.list(1, pattern);
                conditions.push(Condition::Not(inner, g.span()));
            }
            Rule {
                name: format!("r{i}"),
                doc: None,
                salience: g.rng.below(2) as i32,
                task: g.maybe(50, n_tasks).map(TaskId),
                table: g.maybe(50, n_tables).map(TableId),
                vars: vec![],
                conditions,
                actions: g.list(2, action),
                span: g.span(),
                module: prodc_ir::ModuleId::MAIN,
                auto_focus: false,
                logical_conditions: 0,
                specificity: 0,
            }
        })
        .collect();
    let tables: Vec<DecisionTable> = (0..n_tables)
        .map(|i| DecisionTable {
            name: format!("tab{i}"),
            doc: None,
            rules: g.ids(4, n_rules).into_iter().map(RuleId).collect(),
            span: g.span(),
        })
        .collect();
    Program {
        symbols: Symbols::default(),
        enums,
        templates,
        functions: vec![],
        signals,
        rules,
        tables,
        tasks,
        facts: vec![],
        ..Program::default()
    }
}

#[test]
fn random_programs_never_panic_and_give_sorted_deterministic_output() {
    let mut g = Gen { rng: Rng(0x9E37_79B9_7F4A_7C15), dangling: false, span: 0 };
    let mut analysed = 0;
    let mut seen = std::collections::BTreeSet::new();
    for round in 0..2000 {
        g.dangling = round % 2 == 1;
        g.span = 0;
        let p = program(&mut g);
        let diags = validate(&p);
        assert_eq!(diags, validate(&p), "not deterministic in round {round}");
        let keys: Vec<_> = diags.iter().map(|d| (d.span().start, d.code)).collect();
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "unsorted in round {round}");
        seen.extend(diags.iter().map(|d| d.code));
        if diags.iter().any(|d| d.code == "P0400") {
            assert_eq!(diags.len(), 1, "P0400 must come alone (round {round})");
        } else {
            analysed += 1;
        }
        if !g.dangling {
            assert!(diags.iter().all(|d| d.code != "P0400"), "in-range program flagged in round {round}");
        }
    }
    // Most dangling programs are still in range somewhere; make sure both paths ran a lot.
    assert!(analysed > 1000, "{analysed}");
    // And the generator is rich enough to reach every check.
    let missing: Vec<&str> = CODES.iter().map(|c| c.code).filter(|c| !seen.contains(c)).collect();
    assert!(missing.is_empty(), "never reported: {missing:?}");
}
