//! Rules: conditions (patterns, constraints, `not`, `exists`, `test`) and variable binding.

use prodc_ir::{CmpOp, Condition, Constraint, Expr, Pattern, Rule as IrRule, RuleId, TableId, TaskId, Type};

use super::expr::{Lookup, Scope};
use super::{Lowerer, docs_text, first_ident};
use crate::diag::{Diagnostic, did_you_mean};
use crate::parse::{Node, Rule};

impl Lowerer<'_> {
    /// Lowers a `rule_def` (with its docs) into `program.rules`.
    pub(crate) fn lower_rule(
        &mut self,
        docs: &[Node<'_>],
        node: Node<'_>,
        task: Option<TaskId>,
        table: Option<TableId>,
    ) -> Option<RuleId> {
        let name = first_ident(&node);
        let span = self.span(&name);
        if self.rules.get(name.as_str()).is_some_and(|d| d.span != span) {
            return None; // a duplicate name, already reported
        }
        let mut salience = 0;
        let mut scope = Scope::rule(task);
        let mut conditions = Vec::new();
        let mut actions = Vec::new();
        let mut in_actions = false;
        for p in node.into_inner() {
            match p.as_rule() {
                Rule::salience => match p.as_str().parse::<i32>() {
                    Ok(s) => salience = s,
                    Err(_) => {
                        let sspan = self.span(&p);
                        self.error(
                            Diagnostic::error(
                                "P0102",
                                format!("the salience `{}` is out of range", p.as_str()),
                            )
                            .primary(sspan, "salience is a 32-bit integer"),
                        );
                    }
                },
                Rule::kw_then => in_actions = true,
                Rule::condition => {
                    if let Some(c) = self.condition(p, &mut scope, 0) {
                        conditions.push(c);
                    }
                }
                Rule::action if in_actions => {
                    if let Some(a) = self.action(p, &mut scope) {
                        actions.push(a);
                    }
                }
                _ => {}
            }
        }
        let id = RuleId(self.program.rules.len() as u32);
        self.rules.get_mut(name.as_str()).expect("declared in pass 1").id = id;
        self.program.rules.push(IrRule {
            name: name.as_str().to_string(),
            doc: docs_text(docs),
            salience,
            task,
            table,
            vars: scope.rule.map(|r| r.defs).unwrap_or_default(),
            conditions,
            actions,
            span,
            module: prodc_ir::ModuleId::MAIN,
            auto_focus: false,
            logical_conditions: 0,
            specificity: 0,
        });
        Some(id)
    }

    fn condition(&mut self, node: Node<'_>, scope: &mut Scope, depth: u32) -> Option<Condition> {
        let inner = node.into_inner().next().expect("grammar: a condition kind");
        let span = self.span(&inner);
        match inner.as_rule() {
            Rule::pattern_ce => self.pattern(inner, scope, depth).map(Condition::Pattern),
            Rule::test_ce => {
                let e = inner.into_inner().find(|p| p.as_rule() == Rule::expr).expect("grammar: test expr");
                let t = self.expr(e, scope, Some(Type::Bool))?;
                if let Expr::Const(v) = &t.expr {
                    let always = if v.as_bool() == Some(true) { "always holds" } else { "never holds" };
                    self.error(
                        Diagnostic::warning("P0307", format!("this test {always}"))
                            .primary(t.span, "a constant condition"),
                    );
                }
                Some(Condition::Test(t.expr, span))
            }
            Rule::not_ce | Rule::exists_ce => {
                let negated = inner.as_rule() == Rule::not_ce;
                let body = inner.into_inner().nth(1).expect("grammar: group or pattern");
                let vars = scope.rule.as_ref().expect("conditions are in rules");
                let mark = vars.open();
                let mut inner_conds = Vec::new();
                match body.as_rule() {
                    Rule::group => {
                        for c in body.into_inner() {
                            if let Some(c) = self.condition(c, scope, depth + 1) {
                                inner_conds.push(c);
                            }
                        }
                    }
                    _ => inner_conds.extend(self.pattern(body, scope, depth + 1).map(Condition::Pattern)),
                }
                scope.rule.as_mut().expect("in a rule").close(mark);
                if inner_conds.is_empty() {
                    return None;
                }
                Some(if negated {
                    Condition::Not(inner_conds, span)
                } else {
                    Condition::Exists(inner_conds, span)
                })
            }
            other => unreachable!("grammar: {other:?} is not a condition"),
        }
    }

    fn pattern(&mut self, node: Node<'_>, scope: &mut Scope, depth: u32) -> Option<Pattern> {
        let span = self.span(&node);
        let mut inner = node.into_inner().peekable();
        let fact_var = match inner.peek() {
            Some(p) if p.as_rule() == Rule::variable => inner.next(),
            _ => None,
        };
        let tnode = inner.next().expect("grammar: pattern template");
        let template = self.template_ref(&tnode)?;
        let mut constraints = Vec::new();
        let mut ok = true;
        for c in inner {
            match self.constraint(c, template, scope) {
                Some(c) => constraints.push(c),
                None => ok = false,
            }
        }
        let fact_var = match fact_var {
            Some(v) => Some(self.bind_fact(&v, template, scope, depth)?),
            None => None,
        };
        ok.then_some(Pattern { template, fact_var, constraints, span, own_alpha: false })
    }

    fn bind_fact(
        &mut self,
        var: &Node<'_>,
        template: prodc_ir::TemplateId,
        scope: &mut Scope,
        depth: u32,
    ) -> Option<prodc_ir::VarId> {
        let span = self.span(var);
        let name = &var.as_str()[1..];
        if depth > 0 {
            self.error(
                Diagnostic::error("P0304", format!("`?{name}` binds a fact inside `not` or `exists`"))
                    .primary(span, "nothing outside the group could use it")
                    .help("remove the binding"),
            );
            return None;
        }
        let vars = scope.rule.as_mut().expect("in a rule");
        if let Lookup::Bound(_, _) | Lookup::LocalTo(_) = vars.lookup(name) {
            self.error(
                Diagnostic::error("P0304", format!("`?{name}` is already bound"))
                    .primary(span, "a fact variable must be new")
                    .help("give the fact its own variable"),
            );
            return None;
        }
        let id = vars.bind(name, None, span);
        vars.facts.push((id, template));
        Some(id)
    }

    fn constraint(
        &mut self,
        node: Node<'_>,
        template: prodc_ir::TemplateId,
        scope: &mut Scope,
    ) -> Option<Constraint> {
        let span = self.span(&node);
        let mut inner = node.into_inner();
        let sname = inner.next().expect("grammar: slot name");
        let op = inner.next().expect("grammar: constraint op");
        let rhs = inner.next().expect("grammar: constraint value");
        let t = self.program.template(template);
        let Some(slot) = t.slot_by_name(sname.as_str()) else {
            let (tname, tspan) = (t.name.clone(), t.span);
            if self.broken_slots.contains(&format!("{tname}.{}", sname.as_str())) {
                return None; // its declaration had an error, reported already
            }
            let known: Vec<String> = t.slots.iter().map(|s| s.name.clone()).collect();
            let nspan = self.span(&sname);
            let mut diag =
                Diagnostic::error("P0203", format!("template `{tname}` has no slot `{}`", sname.as_str()))
                    .primary(nspan, "unknown slot")
                    .secondary(tspan, format!("`{tname}` is declared here"));
            diag = match did_you_mean(sname.as_str(), known.iter().map(String::as_str)) {
                Some(best) => diag.help(format!("did you mean `{best}`?")),
                None if known.is_empty() => diag.help(format!("`{tname}` has no slots")),
                None => diag.help(format!("its slots are: {}", known.join(", "))),
            };
            self.error(diag);
            return None;
        };
        let slot_ty = t.slots[slot.index()].ty;
        let cmp = match op.as_str() {
            ":" | "==" => CmpOp::Eq,
            "!=" => CmpOp::Ne,
            "<" => CmpOp::Lt,
            "<=" => CmpOp::Le,
            ">" => CmpOp::Gt,
            _ => CmpOp::Ge,
        };
        // `slot: ?x` binds ?x on its first occurrence, and joins on later ones.
        if let Some(var) = lone_variable(&rhs).filter(|_| op.as_str() == ":") {
            let vspan = self.span(&var);
            let name = &var.as_str()[1..];
            let vars = scope.rule.as_mut().expect("in a rule");
            if let Lookup::Unbound = vars.lookup(name) {
                let id = vars.bind(name, Some(slot_ty), vspan);
                return Some(Constraint::Bind { slot, var: id, span });
            }
        }
        let ordered = !matches!(cmp, CmpOp::Eq | CmpOp::Ne);
        let rhs = if ordered {
            if !matches!(slot_ty, Type::Int | Type::Float | Type::Str) {
                let tn = self.type_name(slot_ty);
                let sspan = self.span(&sname);
                self.error(
                    Diagnostic::error("P0301", format!("type mismatch: a slot of type `{tn}` can be compared only with `:`, `==` and `!=`"))
                        .primary(sspan, format!("this slot is `{tn}`")),
                );
                return None;
            }
            let t = self.expr(rhs, scope, None)?;
            let numeric = |ty: Type| matches!(ty, Type::Int | Type::Float);
            if !(numeric(slot_ty) && numeric(t.ty)) && slot_ty != t.ty {
                let expected = format!("`{}`", self.type_name(slot_ty));
                let found = self.type_name(t.ty);
                self.error(
                    Diagnostic::error(
                        "P0301",
                        format!("type mismatch: expected {expected}, found `{found}`"),
                    )
                    .primary(t.span, format!("this is `{found}`")),
                );
                return None;
            }
            t.expr
        } else {
            self.expr(rhs, scope, Some(slot_ty))?.expr
        };
        Some(Constraint::Compare { slot, op: cmp, rhs, span })
    }
}

/// The variable an expression consists of, if it is just one variable.
fn lone_variable<'i>(expr: &Node<'i>) -> Option<Node<'i>> {
    let mut inner = expr.clone().into_inner();
    match (inner.next(), inner.next()) {
        (Some(v), None) if v.as_rule() == Rule::variable => Some(v),
        _ => None,
    }
}
