//! A naive matcher: every rule re-evaluated over all facts by backtracking search, with the
//! same expression evaluator. The differential test compares its conflict sets with Rete's.

use prodc_engine::{Fact, FactId};
use prodc_ir::eval::{self, Env, EvalError};
use prodc_ir::{Condition, Constraint, Pattern, Program, RuleId, Value, VarId};

struct Bindings<'a>(&'a [Option<Value>]);

impl Env for Bindings<'_> {
    fn var(&self, var: VarId) -> Result<Value, EvalError> {
        self.0.get(var.index()).cloned().flatten().ok_or(EvalError::Unavailable("unbound"))
    }
}

fn match_pattern(p: &Pattern, fact: &Fact, vars: &mut [Option<Value>]) -> bool {
    if fact.template != p.template {
        return false;
    }
    for c in &p.constraints {
        match c {
            Constraint::Bind { slot, var, .. } => {
                let value = fact.slots[slot.index()].clone();
                match &vars[var.index()] {
                    None => vars[var.index()] = Some(value),
                    Some(bound) => {
                        if eval::compare(prodc_ir::CmpOp::Eq, &value, bound) != Ok(true) {
                            return false;
                        }
                    }
                }
            }
            Constraint::Test { expr, .. } => {
                if eval::eval_bool(expr, &Bindings(vars)) != Ok(true) {
                    return false;
                }
            }
            Constraint::Compare { slot, op, rhs, .. } => {
                let Ok(rhs) = eval::eval(rhs, &Bindings(vars)) else { return false };
                if eval::compare(*op, &fact.slots[slot.index()], &rhs) != Ok(true) {
                    return false;
                }
            }
        }
    }
    true
}

fn solve(
    conds: &[Condition],
    facts: &[(FactId, Fact)],
    vars: &mut Vec<Option<Value>>,
    token: &mut Vec<FactId>,
    out: &mut Vec<Vec<FactId>>,
    first_only: bool,
) {
    let Some((cond, rest)) = conds.split_first() else {
        out.push(token.clone());
        return;
    };
    match cond {
        Condition::Pattern(p) => {
            for (id, fact) in facts {
                let saved = vars.clone();
                if match_pattern(p, fact, vars) {
                    token.push(*id);
                    solve(rest, facts, vars, token, out, first_only);
                    token.pop();
                }
                *vars = saved;
                if first_only && !out.is_empty() {
                    return;
                }
            }
        }
        Condition::Not(group, _) | Condition::Exists(group, _) => {
            let mut found = Vec::new();
            solve(group, facts, &mut vars.clone(), &mut token.clone(), &mut found, true);
            if found.is_empty() == matches!(cond, Condition::Not(..)) {
                solve(rest, facts, vars, token, out, first_only);
            }
        }
        Condition::Test(e, _) => {
            if eval::eval_bool(e, &Bindings(vars)) == Ok(true) {
                solve(rest, facts, vars, token, out, first_only);
            }
        }
    }
}

/// Every (rule, token) that matches `facts`, sorted.
pub fn conflict_set(program: &Program, facts: &[(FactId, Fact)]) -> Vec<(RuleId, Vec<FactId>)> {
    let mut all = Vec::new();
    for (i, rule) in program.rules.iter().enumerate() {
        let mut out = Vec::new();
        solve(&rule.conditions, facts, &mut vec![None; rule.vars.len()], &mut Vec::new(), &mut out, false);
        out.sort();
        out.dedup();
        all.extend(out.into_iter().map(|t| (RuleId(i as u32), t)));
    }
    all.sort();
    all
}
