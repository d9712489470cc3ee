//! Randomized differential test: random small rule programs (constant tests, joins, intra-
//! pattern tests, `not`, `exists`, multi-pattern groups, tests) and random insert / modify /
//! retract sequences, run through the Rete engine and a naive matcher; the conflict sets must
//! agree after every change. Rules are added and removed on the running session too.

mod support;

use std::sync::Arc;

use prodc_engine::{Fact, FactId, Session};
use prodc_ir::{
    BinOp, CmpOp, Condition, Constraint, Expr, Pattern, Program, Rule, SlotId, Span, TemplateId, Type, Value,
    VarDef, VarId,
};
use proptest::prelude::*;

/// xorshift64*: the program and the operations are a function of one proptest-chosen seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }
}

const TEMPLATES: u32 = 2;
const SLOTS: u32 = 2;
const VALUES: i64 = 3;
const OPS: [CmpOp; 6] = [CmpOp::Eq, CmpOp::Ne, CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge];

struct RuleGen<'a> {
    rng: &'a mut Rng,
    vars: Vec<VarDef>,
}

impl RuleGen<'_> {
    fn new_var(&mut self) -> VarId {
        self.vars.push(VarDef {
            name: format!("v{}", self.vars.len()),
            ty: Some(Type::Int),
            span: Span::default(),
        });
        VarId(self.vars.len() as u32 - 1)
    }

    fn operand(&mut self, bound: &[VarId]) -> Expr {
        if !bound.is_empty() && self.rng.chance(70) {
            let v = bound[self.rng.below(bound.len() as u64) as usize];
            if self.rng.chance(20) {
                return Expr::Binary(
                    BinOp::Add,
                    Box::new(Expr::Var(v)),
                    Box::new(Expr::Const(Value::Int(1))),
                );
            }
            Expr::Var(v)
        } else {
            Expr::Const(Value::Int(self.rng.below(VALUES as u64) as i64))
        }
    }

    fn comparison(&mut self, bound: &[VarId]) -> Expr {
        let a = self.operand(bound);
        let b = self.operand(bound);
        let op = OPS[self.rng.below(6) as usize];
        Expr::Binary(BinOp::Cmp(op), Box::new(a), Box::new(b))
    }

    /// A pattern; `bound` holds the variables visible here and gets the ones it binds.
    fn pattern(&mut self, bound: &mut Vec<VarId>) -> Pattern {
        let template = TemplateId(self.rng.below(TEMPLATES as u64) as u32);
        let mut constraints = Vec::new();
        let outer = bound.clone();
        for slot in 0..SLOTS {
            let slot = SlotId(slot);
            match self.rng.below(6) {
                0 => {}
                1 | 2 => {
                    let var = self.new_var();
                    constraints.push(Constraint::Bind { slot, var, span: Span::default() });
                    bound.push(var);
                }
                3 => {
                    // A constant test.
                    let op = OPS[self.rng.below(6) as usize];
                    let rhs = Expr::Const(Value::Int(self.rng.below(VALUES as u64) as i64));
                    constraints.push(Constraint::Compare { slot, op, rhs, span: Span::default() });
                }
                4 if !bound.is_empty() && self.rng.chance(30) => {
                    // A condition on the fact and earlier patterns' variables (a join's test, or
                    // the fact's alone when it reads only this pattern's).
                    let expr = self.comparison(bound);
                    constraints.push(Constraint::Test { expr, span: Span::default() });
                }
                _ => {
                    // A join (or an intra-pattern test when the variable is from this pattern).
                    let op = if self.rng.chance(60) { CmpOp::Eq } else { OPS[self.rng.below(6) as usize] };
                    let from_outer = self.rng.chance(80);
                    let rhs = self.operand(if from_outer { &outer } else { bound });
                    constraints.push(Constraint::Compare { slot, op, rhs, span: Span::default() });
                }
            }
        }
        Pattern { template, fact_var: None, constraints, span: Span::default(), own_alpha: false }
    }

    fn conditions(&mut self, bound: &mut Vec<VarId>, depth: u32, max: u64) -> Vec<Condition> {
        let n = 1 + self.rng.below(max);
        let mut conds = Vec::new();
        for _ in 0..n {
            let roll = self.rng.below(10);
            if roll < 5 || depth > 1 {
                conds.push(Condition::Pattern(self.pattern(bound)));
            } else if roll < 8 {
                let mut inner = bound.clone();
                let group = self.conditions(&mut inner, depth + 1, 2);
                conds.push(if roll < 7 {
                    Condition::Not(group, Span::default())
                } else {
                    Condition::Exists(group, Span::default())
                });
            } else if !bound.is_empty() {
                // One comparison, or a conjunction of two (whose first conjunct the engine may
                // try at an earlier join).
                let mut test = self.comparison(bound);
                if self.rng.chance(40) {
                    test = Expr::Binary(BinOp::And, Box::new(test), Box::new(self.comparison(bound)));
                }
                conds.push(Condition::Test(test, Span::default()));
            }
        }
        conds
    }
}

fn random_rule(rng: &mut Rng, name: String) -> Rule {
    let mut g = RuleGen { rng, vars: Vec::new() };
    let mut bound = Vec::new();
    let conditions = g.conditions(&mut bound, 0, 4);
    Rule {
        name,
        doc: None,
        salience: 0,
        task: None,
        table: None,
        vars: g.vars,
        conditions,
        actions: Vec::new(),
        span: Span::default(),
        module: prodc_ir::ModuleId::MAIN,
        auto_focus: false,
        logical_conditions: 0,
        specificity: 0,
    }
}

fn base_program() -> support::ProgramBuilder {
    let mut pb = support::ProgramBuilder::new();
    pb.template("a", &[("x", Type::Int), ("y", Type::Int)]);
    pb.template("b", &[("x", Type::Int), ("y", Type::Int)]);
    pb
}

fn snapshot(s: &Session) -> Vec<(FactId, Fact)> {
    s.facts().map(|(id, f)| (id, f.clone())).collect()
}

/// The rules the session has now, as a program the naive matcher can read (ids kept).
fn live_program(base: &Program, rules: &[Option<Rule>]) -> Program {
    let mut p = base.clone();
    p.rules = rules.iter().map(|r| r.clone().unwrap_or_else(empty_rule)).collect();
    p
}

/// Stands in for a removed rule: `not` of an empty group never holds, so it never matches.
fn empty_rule() -> Rule {
    Rule {
        name: "removed".into(),
        doc: None,
        salience: 0,
        task: None,
        table: None,
        vars: Vec::new(),
        conditions: vec![Condition::Not(Vec::new(), Span::default())],
        actions: Vec::new(),
        span: Span::default(),
        module: prodc_ir::ModuleId::MAIN,
        auto_focus: false,
        logical_conditions: 0,
        specificity: 0,
    }
}

fn show_expr(e: &Expr) -> String {
    match e {
        Expr::Const(v) => format!("{v:?}"),
        Expr::Var(v) => format!("?v{}", v.0),
        Expr::Binary(op, a, b) => format!("({} {op:?} {})", show_expr(a), show_expr(b)),
        other => format!("{other:?}"),
    }
}

fn show_conditions(conds: &[Condition]) -> String {
    let parts: Vec<String> = conds
        .iter()
        .map(|c| match c {
            Condition::Pattern(p) => {
                let cs: Vec<String> = p
                    .constraints
                    .iter()
                    .map(|c| match c {
                        Constraint::Bind { slot, var, .. } => format!("s{}: ?v{}", slot.0, var.0),
                        Constraint::Compare { slot, op, rhs, .. } => {
                            format!("s{} {} {}", slot.0, op.symbol(), show_expr(rhs))
                        }
                        Constraint::Test { expr, .. } => format!(": {}", show_expr(expr)),
                    })
                    .collect();
                format!("t{} {{{}}}", p.template.0, cs.join(", "))
            }
            Condition::Not(g, _) => format!("not {{{}}}", show_conditions(g)),
            Condition::Exists(g, _) => format!("exists {{{}}}", show_conditions(g)),
            Condition::Test(e, _) => format!("test {}", show_expr(e)),
        })
        .collect();
    parts.join("; ")
}

fn show_rules(rules: &[Option<Rule>]) -> String {
    let lines: Vec<String> = rules
        .iter()
        .enumerate()
        .map(|(i, r)| match r {
            Some(r) => format!("  {i}: {}", show_conditions(&r.conditions)),
            None => format!("  {i}: removed"),
        })
        .collect();
    lines.join("\n")
}

fn check(seed: u64) -> Result<(), TestCaseError> {
    let mut rng = Rng(seed | 1);
    let mut pb = base_program();
    let n_rules = 1 + rng.below(4);
    for i in 0..n_rules {
        let rule = random_rule(&mut rng, format!("r{i}"));
        pb.program.rules.push(rule);
    }
    let base: Arc<Program> = pb.build();
    let mut rules: Vec<Option<Rule>> = base.rules.iter().cloned().map(Some).collect();
    let mut session = Session::new(base.clone()).expect("random rules build");
    for step in 0..30 {
        let live: Vec<FactId> = session.facts().map(|(id, _)| id).collect();
        let roll = rng.below(20);
        let what = if let Some(change) = FactChange::draw(&mut rng, &live, roll, [10, 14, 18]) {
            change.apply(&mut session);
            format!("{change:?}")
        } else if roll < 19 {
            let rule = random_rule(&mut rng, format!("added{step}"));
            let id = session.add_rule(rule.clone()).expect("add rule");
            assert_eq!(id.index(), rules.len());
            rules.push(Some(rule));
            format!("add rule {id:?}")
        } else {
            let live_rules: Vec<usize> = (0..rules.len()).filter(|&i| rules[i].is_some()).collect();
            if live_rules.is_empty() {
                continue;
            }
            let i = live_rules[rng.below(live_rules.len() as u64) as usize];
            session.remove_rule(prodc_ir::RuleId(i as u32)).expect("remove rule");
            rules[i] = None;
            format!("remove rule {i}")
        };
        let expected = support::naive::conflict_set(&live_program(&base, &rules), &snapshot(&session));
        let actual = session.conflict_set();
        prop_assert_eq!(
            &actual,
            &expected,
            "seed {} step {} after {}\nrules:\n{}\nfacts: {:?}",
            seed,
            step,
            what,
            show_rules(&rules),
            snapshot(&session)
        );
        // The agenda never holds more than the conflict set.
        prop_assert!(session.agenda().len() <= actual.len());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        // DIFF_CASES=n runs a longer campaign.
        cases: std::env::var("DIFF_CASES").ok().and_then(|n| n.parse().ok())
            .unwrap_or(if cfg!(debug_assertions) { 1000 } else { 5000 }),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn rete_agrees_with_naive_matching(seed in any::<u64>()) {
        check(seed)?;
    }
}

/// One to four random rules over the base templates.
fn random_program(rng: &mut Rng) -> Arc<Program> {
    let mut pb = base_program();
    for i in 0..1 + rng.below(4) {
        let rule = random_rule(rng, format!("r{i}"));
        pb.program.rules.push(rule);
    }
    pb.build()
}

/// An insert, retract or modify, drawn at random by `draw` and applied alike to each session
/// a test compares.
#[derive(Debug)]
enum FactChange {
    Insert(TemplateId, Vec<Value>),
    Retract(FactId),
    Modify(FactId, SlotId, Value),
}

impl FactChange {
    /// The change for `roll` (0..20) against the facts `live`: an insert below `bounds[0]` (or
    /// when no fact is live), a retract below `bounds[1]`, a modify below `bounds[2]`; `None`
    /// above, for the test's own kinds of change.
    fn draw(rng: &mut Rng, live: &[FactId], roll: u64, bounds: [u64; 3]) -> Option<FactChange> {
        let t = TemplateId(rng.below(TEMPLATES as u64) as u32);
        let x = Value::Int(rng.below(VALUES as u64) as i64);
        let y = Value::Int(rng.below(VALUES as u64) as i64);
        let pick = |rng: &mut Rng| live[rng.below(live.len() as u64) as usize];
        Some(if roll < bounds[0] || live.is_empty() {
            FactChange::Insert(t, vec![x, y])
        } else if roll < bounds[1] {
            FactChange::Retract(pick(rng))
        } else if roll < bounds[2] {
            let f = pick(rng);
            FactChange::Modify(f, SlotId(rng.below(SLOTS as u64) as u32), x)
        } else {
            return None;
        })
    }

    fn apply(&self, s: &mut Session) {
        match self {
            FactChange::Insert(t, values) => {
                s.insert(*t, values.clone()).expect("insert");
            }
            FactChange::Retract(f) => s.retract(*f).expect("retract"),
            FactChange::Modify(f, slot, x) => s.modify(*f, &[(*slot, x.clone())]).expect("modify"),
        }
    }
}

/// Makes one random change (a fact change, fire one, or with `resets` a reset) to both
/// sessions alike, checking that they fire alike; returns what it did.
fn random_change(rng: &mut Rng, pair: [&mut Session; 2], resets: bool) -> Result<String, TestCaseError> {
    let [a, b] = pair;
    let live: Vec<FactId> = a.facts().map(|(id, _)| id).collect();
    let roll = rng.below(20);
    Ok(if let Some(change) = FactChange::draw(rng, &live, roll, [8, 10, 16]) {
        change.apply(a);
        change.apply(b);
        format!("{change:?}")
    } else if roll < 19 || !resets {
        let fa = a.run(Some(1), &mut prodc_engine::NullHost).expect("runs").fired;
        let fb = b.run(Some(1), &mut prodc_engine::NullHost).expect("runs").fired;
        prop_assert_eq!(fa, fb);
        "fire one".to_string()
    } else {
        a.reset().expect("reset");
        b.reset().expect("reset");
        "reset".to_string()
    })
}

/// A modify that skips rematching (nothing the network keeps reads the changed slots) must leave
/// the agenda exactly as retracting and asserting would: same activations, same order, the same
/// refraction. `watch activations` turns the shortcut off, so a watched session is the
/// reference; both get the same random changes and fire one activation now and then.
fn check_in_place_modify(seed: u64) -> Result<(), TestCaseError> {
    let mut rng = Rng(seed | 1);
    let program = random_program(&mut rng);
    let mut fast = Session::new(program.clone()).expect("random rules build");
    let mut slow = Session::new(program).expect("random rules build");
    slow.set_watch(prodc_engine::Watch { activations: true, ..Default::default() });
    for step in 0..30 {
        let what = random_change(&mut rng, [&mut fast, &mut slow], false)?;
        prop_assert_eq!(fast.agenda(), slow.agenda(), "seed {} step {} after {}", seed, step, what);
        prop_assert_eq!(fast.conflict_set(), slow.conflict_set());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("DIFF_CASES").ok().and_then(|n| n.parse().ok())
            .unwrap_or(if cfg!(debug_assertions) { 500 } else { 3000 }),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn in_place_modify_agrees_with_rematching(seed in any::<u64>()) {
        check_in_place_modify(seed)?;
    }
}

/// A session loaded from its round-tripped network image (as from a compiled file) behaves
/// exactly as the one built from the rules: the same conflict set, agenda and trace (everything
/// watched) after every random change and firing.
fn check_image(seed: u64) -> Result<(), TestCaseError> {
    let mut rng = Rng(seed | 1);
    let mut built = Session::new(random_program(&mut rng)).expect("random rules build");
    let mut loaded = support::from_round_trip(&built);
    // One pair traced (no shortcuts), one not (modify in place and parking on).
    let watch =
        if seed.is_multiple_of(2) { prodc_engine::Watch::all() } else { prodc_engine::Watch::default() };
    built.set_watch(watch);
    loaded.set_watch(watch);
    for step in 0..30 {
        let what = random_change(&mut rng, [&mut built, &mut loaded], true)?;
        prop_assert_eq!(built.agenda(), loaded.agenda(), "seed {} step {} after {}", seed, step, what);
        prop_assert_eq!(built.conflict_set(), loaded.conflict_set());
        prop_assert_eq!(built.take_trace_text(), loaded.take_trace_text());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("DIFF_CASES").ok().and_then(|n| n.parse().ok())
            .unwrap_or(if cfg!(debug_assertions) { 100 } else { 500 }),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn image_session_agrees_with_rules_session(seed in any::<u64>()) {
        check_image(seed)?;
    }
}

/// Seeds that once failed `in_place_modify_agrees_with_rematching`: an `exists` record that
/// shut and opened again in one modify, blocking a `not` record below it again (its block
/// number); and a `not` record whose subtree was parked and then unparked among records whose
/// creation keys tie (the order the rebuild makes them in breaks the tie).
#[test]
fn in_place_modify_regressions() {
    for seed in [3407851993447516586, 7972434162279953514] {
        check_in_place_modify(seed).unwrap();
    }
}
