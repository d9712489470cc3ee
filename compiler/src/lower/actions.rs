//! Actions: the right-hand sides of rules and the entry, transition and handler actions of tasks.

use prodc_ir::{Action, Expr, Level, SignalId, SignalKind, Span, TemplateId, Type};

use super::expr::{Lookup, Scope};
use super::{Lowerer, Target};
use crate::diag::{Diagnostic, did_you_mean};
use crate::parse::{Node, Rule};

impl Lowerer<'_> {
    pub(crate) fn action(&mut self, node: Node<'_>, scope: &mut Scope) -> Option<Action> {
        let a = node.into_inner().next().expect("grammar: an action kind");
        let span = self.span(&a);
        let rule = a.as_rule();
        let logical = a.clone().into_inner().any(|p| p.as_rule() == Rule::kw_logical);
        let mut inner = a.into_inner().filter(|p| !is_keyword(p.as_rule())).peekable();
        match rule {
            Rule::insert_a | Rule::rewrite_a => {
                self.require_working_memory(
                    scope,
                    span,
                    if rule == Rule::insert_a { "insert" } else { "rewrite" },
                )?;
                let tnode = inner.next().expect("grammar: template");
                let template = self.template_ref(&tnode)?;
                let slots = self.slot_inits(
                    inner.next().expect("grammar: slots"),
                    Target::Template(template),
                    scope,
                )?;
                let slots = slots.into_iter().map(|(i, e)| (prodc_ir::SlotId(i as u32), e)).collect();
                if rule == Rule::rewrite_a {
                    Some(Action::Rewrite { template, slots })
                } else {
                    Some(Action::Insert { template, slots, logical, result: None })
                }
            }
            Rule::modify_a | Rule::retract_a => {
                let var = inner.next().expect("grammar: fact variable");
                let (fact, template) = self.fact_var(&var, scope)?;
                if rule == Rule::retract_a {
                    return Some(Action::Retract { fact });
                }
                let slots = self.slot_inits(
                    inner.next().expect("grammar: slots"),
                    Target::Template(template),
                    scope,
                )?;
                Some(Action::Modify {
                    fact,
                    slots: slots.into_iter().map(|(i, e)| (prodc_ir::SlotId(i as u32), e)).collect(),
                    of: None,
                    result: None,
                })
            }
            Rule::send_a | Rule::ack_a | Rule::post_a => {
                let kind = match rule {
                    Rule::send_a => SignalKind::Event,
                    Rule::ack_a => SignalKind::Ack,
                    _ => SignalKind::Message,
                };
                let snode = inner.next().expect("grammar: signal");
                let signal = self.signal_ref(&snode, kind);
                let args = match inner.peek().map(|p| p.as_rule()) {
                    Some(Rule::slot_inits) => {
                        let inits = inner.next().expect("peeked");
                        match signal {
                            Some(s) => Some(self.slot_inits(inits, Target::Signal(s), scope)?),
                            None => None,
                        }
                    }
                    _ => Some(Vec::new()),
                };
                let to = match rule {
                    Rule::send_a => Some(self.task_ref(&inner.next().expect("grammar: target task"))?),
                    _ => None,
                };
                let (signal, args) = (signal?, args?);
                let args = args.into_iter().map(|(i, e)| (prodc_ir::FieldId(i as u32), e)).collect();
                Some(match rule {
                    Rule::send_a => Action::Send { signal, to: to.expect("send has a target"), args },
                    Rule::ack_a => Action::Ack { signal, args },
                    _ => Action::Post { signal, args },
                })
            }
            Rule::call_a => {
                let fname = inner.next().expect("grammar: function");
                let args: Vec<Node<'_>> = inner.collect();
                let Some(f) = self.functions.get(fname.as_str()).map(|d| d.id) else {
                    let fspan = self.span(&fname);
                    let mut known: Vec<String> = self.functions.keys().cloned().collect();
                    known.sort();
                    let is_builtin = prodc_ir::Builtin::ALL.iter().any(|b| b.name() == fname.as_str());
                    if is_builtin {
                        self.error(
                            Diagnostic::error(
                                "P0210",
                                format!("`{}` is a built-in function with no effect", fname.as_str()),
                            )
                            .primary(fspan, "`call` is for host functions")
                            .help("use it inside an expression instead"),
                        );
                    } else {
                        self.unknown(
                            "P0210",
                            "function",
                            fname.as_str(),
                            fspan,
                            known.iter().map(String::as_str),
                        );
                    }
                    return None;
                };
                let def = self.program.functions[f.index()].clone();
                let args = self.call_args(&def, args, scope, span)?;
                Some(Action::Call { func: f, args })
            }
            Rule::print_a => {
                let mut parts = Vec::new();
                let mut ok = true;
                for e in inner {
                    match self.expr(e, scope, None) {
                        Some(t) => parts.push(t.expr),
                        None => ok = false,
                    }
                }
                ok.then_some(Action::Print { parts })
            }
            Rule::set_a => {
                let name = inner.next().expect("grammar: variable name");
                let value = inner.next().expect("grammar: value");
                let (var, ty) = self.task_var(&name, scope.task, span)?;
                let value = self.expr(value, scope, Some(ty))?;
                Some(Action::Set { var, value: value.expr })
            }
            Rule::halt_a => Some(Action::Halt),
            other => unreachable!("grammar: {other:?} is not an action"),
        }
    }

    /// `insert` and `rewrite` need a working memory: a rule's, or a conscious task's.
    fn require_working_memory(&mut self, scope: &Scope, span: Span, what: &str) -> Option<()> {
        if scope.rule.is_some() {
            return Some(());
        }
        let task = scope.task.map(|t| &self.program.tasks[t.index()]);
        if let Some(t) = task.filter(|t| t.level != Level::Conscious) {
            let (name, level) = (t.name.clone(), t.level.name());
            self.error(
                Diagnostic::error(
                    "P0310",
                    format!("`{what}` in the {level} task `{name}`, which has no working memory"),
                )
                .primary(span, "working-memory action here")
                .help("the production system lives in conscious tasks: post a message to one instead"),
            );
            return None;
        }
        Some(())
    }

    fn fact_var(&mut self, var: &Node<'_>, scope: &mut Scope) -> Option<(prodc_ir::VarId, TemplateId)> {
        let span = self.span(var);
        let name = &var.as_str()[1..];
        let Some(vars) = scope.rule.as_ref() else {
            self.error(
                Diagnostic::error("P0302", format!("variables such as `?{name}` exist only in rules"))
                    .primary(span, "not in a rule")
                    .help("`modify` and `retract` act on facts matched by a rule"),
            );
            return None;
        };
        match vars.lookup(name) {
            Lookup::Bound(id, None) => {
                let template = vars
                    .facts
                    .iter()
                    .find(|(v, _)| *v == id)
                    .map(|(_, t)| *t)
                    .expect("fact vars have templates");
                Some((id, template))
            }
            Lookup::Bound(id, Some(_)) => {
                let def = vars.defs[id.index()].span;
                self.error(
                    Diagnostic::error("P0304", format!("`?{name}` is a value, not a fact"))
                        .primary(span, "a fact variable is needed here")
                        .secondary(def, "bound to a slot's value here")
                        .help(format!("bind the fact with `?{name} <- template {{ ... }}`")),
                );
                None
            }
            Lookup::LocalTo(def) => {
                self.error(
                    Diagnostic::error("P0303", format!("`?{name}` is bound only inside a `not` or `exists`"))
                        .primary(span, "used outside it here")
                        .secondary(def, "first bound here"),
                );
                None
            }
            Lookup::Unbound => {
                let known: Vec<String> =
                    vars.facts.iter().map(|(v, _)| format!("?{}", vars.defs[v.index()].name)).collect();
                let mut diag = Diagnostic::error("P0302", format!("unbound variable `?{name}`"))
                    .primary(span, "no pattern binds this fact")
                    .help(format!("bind the fact with `?{name} <- template {{ ... }}`"));
                if let Some(best) = did_you_mean(&format!("?{name}"), known.iter().map(String::as_str)) {
                    diag = diag.help(format!("did you mean `{best}`?"));
                }
                self.error(diag);
                None
            }
        }
    }

    /// `{ name: expr, ... }` for a template's slots or a signal's fields: (index, value) pairs.
    pub(crate) fn slot_inits(
        &mut self,
        node: Node<'_>,
        target: Target,
        scope: &mut Scope,
    ) -> Option<Vec<(usize, Expr)>> {
        let (owner_name, owner, what, names, types, decl): (
            String,
            String,
            &str,
            Vec<String>,
            Vec<Type>,
            Span,
        ) = match target {
            Target::Template(t) => {
                let t = self.program.template(t);
                let names = t.slots.iter().map(|s| s.name.clone()).collect();
                let types = t.slots.iter().map(|s| s.ty).collect();
                (t.name.clone(), format!("template `{}`", t.name), "slot", names, types, t.span)
            }
            Target::Signal(s) => {
                let s = self.program.signal(s);
                let names = s.fields.iter().map(|f| f.name.clone()).collect();
                (
                    s.name.clone(),
                    format!("`{}`", s.name),
                    "field",
                    names,
                    s.fields.iter().map(|f| f.ty).collect(),
                    s.span,
                )
            }
        };
        let mut out: Vec<(usize, Expr)> = Vec::new();
        let mut given: Vec<(usize, Span)> = Vec::new();
        let mut ok = true;
        for init in node.into_inner() {
            let mut inner = init.into_inner();
            let name = inner.next().expect("grammar: slot name");
            let value = inner.next().expect("grammar: slot value");
            let nspan = self.span(&name);
            let Some(index) = names.iter().position(|n| n == name.as_str()) else {
                ok = false;
                if self.broken_slots.contains(&format!("{owner_name}.{}", name.as_str())) {
                    continue; // its declaration had an error, reported already
                }
                let mut diag =
                    Diagnostic::error("P0203", format!("{owner} has no {what} `{}`", name.as_str()))
                        .primary(nspan, format!("unknown {what}"))
                        .secondary(decl, format!("{owner} is declared here"));
                diag = match did_you_mean(name.as_str(), names.iter().map(String::as_str)) {
                    Some(best) => diag.help(format!("did you mean `{best}`?")),
                    None if names.is_empty() => diag.help(format!("{owner} has no {what}s")),
                    None => diag.help(format!("its {what}s are: {}", names.join(", "))),
                };
                self.error(diag);
                continue;
            };
            if let Some((_, prev)) = given.iter().find(|(i, _)| *i == index) {
                let prev = *prev;
                self.error(
                    Diagnostic::error("P0215", format!("the {what} `{}` is given twice", name.as_str()))
                        .primary(nspan, "given again here")
                        .secondary(prev, "first given here"),
                );
                ok = false;
                continue;
            }
            given.push((index, nspan));
            match self.expr(value, scope, Some(types[index])) {
                Some(t) => out.push((index, t.expr)),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    /// The events, acks or messages a list of names resolves to (`accepts`, `posts`, `register`).
    pub(crate) fn signal_list(&mut self, node: Node<'_>, kind: SignalKind) -> Vec<SignalId> {
        let list = node.into_inner().find(|p| p.as_rule() == Rule::ident_list).expect("grammar: a list");
        list.into_inner().filter_map(|n| self.signal_ref(&n, kind)).collect()
    }
}

fn is_keyword(rule: Rule) -> bool {
    matches!(
        rule,
        Rule::kw_insert
            | Rule::kw_logical
            | Rule::kw_rewrite
            | Rule::kw_modify
            | Rule::kw_retract
            | Rule::kw_send
            | Rule::kw_to
            | Rule::kw_ack
            | Rule::kw_post
            | Rule::kw_call
            | Rule::kw_print
            | Rule::kw_set
            | Rule::kw_self
            | Rule::kw_halt
    )
}
