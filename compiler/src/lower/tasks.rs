//! Tasks: members, the hierarchy links, state machines, handlers, and the rules and tables that
//! live inside tasks (top-level rules and tables are lowered here too, after the tasks).

use prodc_ir::{
    Handler, Level, RestartPolicy, SignalId, SignalKind, Span, State, StateId, TableId, Task, TaskId,
    TaskVar, Transition, Trigger, Value,
};

use super::expr::Scope;
use super::{Lowerer, docs_text, first_ident, split_docs};
use crate::diag::Diagnostic;
use crate::parse::{Node, ParsedItem, Rule};

impl Lowerer<'_> {
    pub(super) fn declare_task(&mut self, node: Node<'_>, doc: Option<String>) {
        let name = first_ident(&node);
        let span = self.span(&name);
        let id = TaskId(self.program.tasks.len() as u32);
        if !Self::check_unique(&mut self.tasks, self.diags, "task", name.as_str(), span, id) {
            return;
        }
        // The level is read with the task's members, in pass 3 (P0216 if it is missing).
        self.program.tasks.push(Task { doc, ..Task::new(name.as_str(), Level::Conscious, span) });
        for member in node.into_inner().filter(|p| p.as_rule() == Rule::task_member) {
            let (docs, m) = split_docs(member);
            match m.as_rule() {
                Rule::rule_def => self.declare_rule_name(&m),
                Rule::table_def => {
                    self.declare_table(m, docs_text(&docs));
                }
                _ => {}
            }
        }
    }

    /// The task a `task_def` node declared, unless it was a duplicate.
    fn declared_task(&self, node: &Node<'_>) -> Option<TaskId> {
        let name = first_ident(node);
        let d = self.tasks.get(name.as_str())?;
        (d.span == self.span(&name)).then_some(d.id)
    }

    pub(super) fn lower_tasks_and_rules(&mut self, items: &[ParsedItem<'_>]) {
        let tasks: Vec<(usize, Node<'_>)> = items
            .iter()
            .filter_map(|item| {
                let (_, node) = split_docs(item.node.clone());
                (node.as_rule() == Rule::task_def).then_some((item.offset, node))
            })
            .collect();
        // Headers first: the hierarchy and every task's variables are known before any body.
        let mut parents: Vec<(TaskId, TaskId, Span)> = Vec::new();
        let mut children: Vec<(TaskId, TaskId, Span)> = Vec::new();
        for (offset, node) in &tasks {
            self.offset = *offset;
            if let Some(id) = self.declared_task(node) {
                self.task_header(id, node.clone(), &mut parents, &mut children);
            }
        }
        self.link_hierarchy(&parents, &children);
        for (offset, node) in &tasks {
            self.offset = *offset;
            if let Some(id) = self.declared_task(node) {
                self.task_body(id, node.clone());
            }
        }
        for item in items {
            self.offset = item.offset;
            let (docs, node) = split_docs(item.node.clone());
            match node.as_rule() {
                Rule::rule_def => {
                    self.lower_rule(&docs, node, None, None);
                }
                Rule::table_def => self.lower_table(node, None),
                _ => {}
            }
        }
    }

    fn task_header(
        &mut self,
        id: TaskId,
        node: Node<'_>,
        parents: &mut Vec<(TaskId, TaskId, Span)>,
        children: &mut Vec<(TaskId, TaskId, Span)>,
    ) {
        let mut level = None;
        let mut seen: Vec<(Rule, Span)> = Vec::new();
        for member in node.clone().into_inner().filter(|p| p.as_rule() == Rule::task_member) {
            let (_, m) = split_docs(member);
            let span = self.span(&m);
            let rule = m.as_rule();
            if matches!(
                rule,
                Rule::level_m | Rule::parent_m | Rule::restart_m | Rule::binding_m | Rule::initial_m
            ) {
                if let Some((_, prev)) = seen.iter().find(|(r, _)| *r == rule) {
                    let prev = *prev;
                    self.error(
                        Diagnostic::error("P0217", "this task member is declared twice")
                            .primary(span, "declared again here")
                            .secondary(prev, "first declared here"),
                    );
                    continue;
                }
                seen.push((rule, span));
            }
            let mut inner = m.clone().into_inner();
            match rule {
                Rule::level_m => {
                    let l = inner.nth(1).expect("grammar: level").into_inner().next().expect("level kw");
                    level = Some(match l.as_rule() {
                        Rule::kw_conscious => Level::Conscious,
                        Rule::kw_unconscious => Level::Unconscious,
                        _ => Level::Control,
                    });
                }
                Rule::parent_m => {
                    let p = inner.nth(1).expect("grammar: parent");
                    if let Some(p) = self.task_ref(&p) {
                        parents.push((id, p, span));
                    }
                }
                Rule::children_m => {
                    let list = inner.nth(1).expect("grammar: children");
                    for c in list.into_inner() {
                        let cspan = self.span(&c);
                        if let Some(c) = self.task_ref(&c) {
                            children.push((id, c, cspan));
                        }
                    }
                }
                Rule::accepts_m => {
                    let s = self.signal_list(m, SignalKind::Event);
                    push_unique(&mut self.program.tasks[id.index()].accepts, s);
                }
                Rule::posts_m => {
                    let s = self.signal_list(m, SignalKind::Message);
                    push_unique(&mut self.program.tasks[id.index()].posts, s);
                }
                Rule::register_m => {
                    let s = self.signal_list(m, SignalKind::Message);
                    push_unique(&mut self.program.tasks[id.index()].registers, s);
                }
                Rule::restart_m => {
                    let r = inner.nth(1).expect("grammar: restart policy");
                    let policy = match r.as_rule() {
                        Rule::kw_never => Some(RestartPolicy::Never),
                        _ => match r.as_str().parse::<u32>() {
                            Ok(n) => Some(RestartPolicy::Limit(n)),
                            Err(_) => {
                                let rspan = self.span(&r);
                                self.error(
                                    Diagnostic::error(
                                        "P0102",
                                        format!("the restart count `{}` is out of range", r.as_str()),
                                    )
                                    .primary(rspan, "at most 4294967295"),
                                );
                                None
                            }
                        },
                    };
                    if let Some(p) = policy {
                        self.program.tasks[id.index()].restart = p;
                    }
                }
                Rule::binding_m => {
                    let s = inner.nth(1).expect("grammar: binding string");
                    let text = s.into_inner().next().expect("grammar: string inner").as_str().to_string();
                    self.program.tasks[id.index()].binding = Some(text);
                }
                Rule::var_m => {
                    let name = inner.nth(1).expect("grammar: var name");
                    let ty_node =
                        inner.next().expect("grammar: var type").into_inner().next().expect("type name");
                    let vspan = self.span(&name);
                    let Some(ty) = self.type_ref(&ty_node) else { continue };
                    let init = match inner.next() {
                        Some(e) => match self.const_expr(e, ty) {
                            Some(v) => v,
                            None => continue,
                        },
                        None => Value::zero(ty, &self.program.symbols),
                    };
                    let vars = &self.program.tasks[id.index()].vars;
                    if let Some(prev) = vars.iter().find(|v| v.name == name.as_str()) {
                        let prev = prev.span;
                        self.error(
                            Diagnostic::error(
                                "P0201",
                                format!("the task variable `{}` is declared twice", name.as_str()),
                            )
                            .primary(vspan, "declared again here")
                            .secondary(prev, "first declared here"),
                        );
                        continue;
                    }
                    self.program.tasks[id.index()].vars.push(TaskVar {
                        name: name.as_str().to_string(),
                        ty,
                        init,
                        span: vspan,
                    });
                }
                _ => {}
            }
        }
        match level {
            Some(l) => self.program.tasks[id.index()].level = l,
            None => {
                let t = &self.program.tasks[id.index()];
                let (name, span) = (t.name.clone(), t.span);
                self.error(
                    Diagnostic::error("P0216", format!("the task `{name}` has no level"))
                        .primary(span, "every task needs a level")
                        .help("add `level conscious;`, `level unconscious;` or `level control;`"),
                );
            }
        }
    }

    /// Fills `parent` and `children` from both ways of saying it: `parent P;` in the child and
    /// `children C;` in the parent. Disagreements stay visible (a child listed by two tasks keeps
    /// its first parent) for the validator to report.
    fn link_hierarchy(&mut self, parents: &[(TaskId, TaskId, Span)], children: &[(TaskId, TaskId, Span)]) {
        for &(child, parent, _) in parents {
            self.program.tasks[child.index()].parent = Some(parent);
        }
        for &(parent, child, _) in children {
            let t = &mut self.program.tasks[child.index()];
            if t.parent.is_none() {
                t.parent = Some(parent);
            }
            let p = &mut self.program.tasks[parent.index()];
            if !p.children.contains(&child) {
                p.children.push(child);
            }
        }
        for &(child, parent, _) in parents {
            let p = &mut self.program.tasks[parent.index()];
            if !p.children.contains(&child) {
                p.children.push(child);
            }
        }
    }

    fn task_body(&mut self, id: TaskId, node: Node<'_>) {
        let members: Vec<(Vec<Node<'_>>, Node<'_>)> =
            node.into_inner().filter(|p| p.as_rule() == Rule::task_member).map(split_docs).collect();
        // State names first, so that transitions may lead to states declared further down.
        let mut states: Vec<State> = Vec::new();
        for (docs, m) in members.iter().filter(|(_, m)| m.as_rule() == Rule::state_def) {
            let mut inner = m.clone().into_inner();
            let kind = inner.next().expect("grammar: state kind");
            let name = inner.next().expect("grammar: state name");
            let span = self.span(&name);
            if let Some(prev) = states.iter().find(|s| s.name == name.as_str()) {
                let prev = prev.span;
                self.error(
                    Diagnostic::error("P0201", format!("the state `{}` is defined twice", name.as_str()))
                        .primary(span, "defined again here")
                        .secondary(prev, "first defined here"),
                );
                continue;
            }
            let primitive = kind.into_inner().next().is_some_and(|k| k.as_rule() == Rule::kw_primitive);
            states.push(State {
                name: name.as_str().to_string(),
                doc: docs_text(docs),
                primitive,
                entry: Vec::new(),
                transitions: Vec::new(),
                span,
            });
        }
        self.program.tasks[id.index()].states = states;
        for (_, m) in members.iter().filter(|(_, m)| m.as_rule() == Rule::initial_m) {
            let name = m.clone().into_inner().nth(1).expect("grammar: initial state");
            self.program.tasks[id.index()].initial = self.state_ref(id, &name);
        }
        // Transitions, then entries: an entry reads the data of the signals that lead into it.
        let mut entries: Vec<(StateId, Node<'_>)> = Vec::new();
        for (_, m) in members.iter().filter(|(_, m)| m.as_rule() == Rule::state_def) {
            let name = m.clone().into_inner().nth(1).expect("grammar: state name");
            let Some(sid) = self
                .state_ref(id, &name)
                .filter(|s| self.program.tasks[id.index()].states[s.index()].span == self.span(&name))
            else {
                continue;
            };
            for sm in m.clone().into_inner().filter(|p| p.as_rule() == Rule::state_member) {
                let (_, sm) = split_docs(sm);
                match sm.as_rule() {
                    Rule::entry_m => entries.push((sid, sm)),
                    _ => {
                        if let Some(t) = self.transition(id, sm) {
                            self.program.tasks[id.index()].states[sid.index()].transitions.push(t);
                        }
                    }
                }
            }
        }
        for (sid, entry) in entries {
            let data = self.entry_data(id, sid);
            let mut scope = Scope::task(id, data);
            let block =
                entry.into_inner().find(|p| p.as_rule() == Rule::action_block).expect("grammar: entry block");
            let actions = block.into_inner().filter_map(|a| self.action(a, &mut scope)).collect::<Vec<_>>();
            self.program.tasks[id.index()].states[sid.index()].entry.extend(actions);
        }
        for (docs, m) in members {
            match m.as_rule() {
                Rule::handler_m => {
                    let span = self.span(&m);
                    let mut inner = m.into_inner();
                    let trig = inner.nth(1).expect("grammar: trigger");
                    let Some(trigger) = self.trigger(trig) else { continue };
                    let data = trigger.signal().map(|s| vec![s]).ok_or("here: `failed` carries no signal");
                    let mut scope = Scope::task(id, data);
                    let block = inner.next().expect("grammar: handler block");
                    let actions = block.into_inner().filter_map(|a| self.action(a, &mut scope)).collect();
                    self.program.tasks[id.index()].handlers.push(Handler { trigger, actions, span });
                }
                Rule::rule_def => {
                    if let Some(r) = self.lower_rule(&docs, m, Some(id), None) {
                        self.program.tasks[id.index()].rules.push(r);
                    }
                }
                Rule::table_def => self.lower_table(m, Some(id)),
                _ => {}
            }
        }
        // A task accepts the events it declares and those its transitions and handlers name.
        let t = &self.program.tasks[id.index()];
        let named: Vec<SignalId> = t
            .handlers
            .iter()
            .map(|h| h.trigger)
            .chain(t.states.iter().flat_map(|s| s.transitions.iter().map(|tr| tr.trigger)))
            .filter_map(|tr| match tr {
                Trigger::Event(s) => Some(s),
                _ => None,
            })
            .collect();
        push_unique(&mut self.program.tasks[id.index()].accepts, named);
    }

    fn state_ref(&mut self, task: TaskId, name: &Node<'_>) -> Option<StateId> {
        let t = &self.program.tasks[task.index()];
        match t.state_by_name(name.as_str()) {
            Some(s) => Some(s),
            None => {
                let tname = t.name.clone();
                let known: Vec<String> = t.states.iter().map(|s| s.name.clone()).collect();
                let span = self.span(name);
                self.unknown_in(
                    "P0206",
                    "state",
                    Some(&tname),
                    name.as_str(),
                    span,
                    known.iter().map(String::as_str),
                );
                None
            }
        }
    }

    fn trigger(&mut self, node: Node<'_>) -> Option<Trigger> {
        let t = match node.as_rule() {
            Rule::trigger => node.into_inner().next().expect("grammar: trigger kind"),
            _ => node,
        };
        let name = t.clone().into_inner().find(|p| p.as_rule() == Rule::ident);
        match t.as_rule() {
            Rule::event_t => {
                self.signal_ref(&name.expect("event name"), SignalKind::Event).map(Trigger::Event)
            }
            Rule::ack_t => self.signal_ref(&name.expect("ack name"), SignalKind::Ack).map(Trigger::Ack),
            Rule::message_t => {
                self.signal_ref(&name.expect("message name"), SignalKind::Message).map(Trigger::Message)
            }
            Rule::timeout_t => {
                self.signal_ref(&name.expect("event name"), SignalKind::Event).map(Trigger::Timeout)
            }
            Rule::failed_t => self.task_ref(&name.expect("task name")).map(Trigger::ChildFailed),
            Rule::after_t => {
                let d = t.into_inner().find(|p| p.as_rule() == Rule::duration).expect("grammar: duration");
                self.duration(&d).map(Trigger::After)
            }
            Rule::done_t => Some(Trigger::Done),
            other => unreachable!("grammar: {other:?} is not a trigger"),
        }
    }

    fn transition(&mut self, task: TaskId, node: Node<'_>) -> Option<Transition> {
        let span = self.span(&node);
        let mut trigger = None;
        let mut guard_node = None;
        let mut target = None;
        let mut block = None;
        let mut ok = true;
        let mut inner = node.into_inner().peekable();
        while let Some(p) = inner.next() {
            match p.as_rule() {
                Rule::trigger | Rule::after_t | Rule::done_t => {
                    trigger = self.trigger(p);
                    ok &= trigger.is_some();
                }
                Rule::kw_if => guard_node = inner.next(),
                Rule::ident => {
                    target = self.state_ref(task, &p);
                    ok &= target.is_some();
                }
                Rule::action_block => block = Some(p),
                _ => {}
            }
        }
        let trigger = trigger?;
        let data = match trigger.signal() {
            Some(s) => Ok(vec![s]),
            None => Err(match trigger {
                Trigger::After(_) => "here: `after` carries no signal",
                Trigger::ChildFailed(_) => "here: `failed` carries no signal",
                _ => "here: `done` carries no signal",
            }),
        };
        let mut scope = Scope::task(task, data);
        let guard = match guard_node {
            Some(g) => {
                let t = self.expr(g, &mut scope, Some(prodc_ir::Type::Bool));
                ok &= t.is_some();
                t.map(|t| t.expr)
            }
            None => None,
        };
        let actions = match block {
            Some(b) => b.into_inner().filter_map(|a| self.action(a, &mut scope)).collect(),
            None => Vec::new(),
        };
        if !ok {
            return None;
        }
        Some(Transition { trigger, guard, actions, target: target?, span })
    }

    /// The signals whose data a state's entry can read: those of every transition into it, or
    /// why none can be read.
    fn entry_data(&self, task: TaskId, state: StateId) -> Result<Vec<SignalId>, &'static str> {
        let t = &self.program.tasks[task.index()];
        if t.initial == Some(state) {
            return Err("in the entry of the initial state: it is entered at start, with no signal");
        }
        let mut signals = Vec::new();
        for tr in t.states.iter().flat_map(|s| &s.transitions).filter(|tr| tr.target == state) {
            match tr.trigger.signal() {
                Some(s) => {
                    if !signals.contains(&s) {
                        signals.push(s);
                    }
                }
                None => {
                    return Err(match tr.trigger {
                        Trigger::After(_) => {
                            "in this entry: the state can be entered by `after`, with no signal"
                        }
                        Trigger::ChildFailed(_) => {
                            "in this entry: the state can be entered by `failed`, with no signal"
                        }
                        _ => "in this entry: the state can be entered by `done`, with no signal",
                    });
                }
            }
        }
        Ok(signals)
    }

    fn lower_table(&mut self, node: Node<'_>, task: Option<TaskId>) {
        let name = first_ident(&node);
        let Some(tid) = self.tables.get(name.as_str()).map(|d| d.id) else { return };
        if self.program.tables[tid.index()].span != self.span(&name) {
            return;
        }
        let mut docs = Vec::new();
        for p in node.into_inner() {
            match p.as_rule() {
                Rule::doc => docs.push(p),
                Rule::rule_def => {
                    if let Some(r) = self.lower_rule(&docs, p, task, Some(tid)) {
                        self.program.tables[tid.index()].rules.push(r);
                        if let Some(task) = task {
                            self.program.tasks[task.index()].rules.push(r);
                        }
                    }
                    docs.clear();
                }
                _ => {}
            }
        }
        let _: TableId = tid;
    }
}

fn push_unique(list: &mut Vec<SignalId>, items: Vec<SignalId>) {
    for s in items {
        if !list.contains(&s) {
            list.push(s);
        }
    }
}
