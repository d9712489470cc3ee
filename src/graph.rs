//! `prodc graph`: Graphviz DOT of a program's Rete network, of a task's state machine and of
//! the task hierarchy.
//!
//! The graphs are built with petgraph and printed with its DOT writer; node and edge labels say
//! what the state does and what fires each transition, in the language's own words.

use petgraph::dot::{Config, Dot};
use petgraph::graph::{DiGraph, NodeIndex};
use prodc_ir::{Action, Level, Program, Task, TaskId, Trigger};

/// One node or edge label and its extra DOT attributes.
struct Item {
    label: String,
    attrs: &'static str,
}

impl std::fmt::Display for Item {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label)
    }
}

fn dot(graph: &DiGraph<Item, Item>, name: &str, preamble: &str) -> String {
    let body = Dot::with_attr_getters(
        graph,
        &[Config::EdgeNoLabel, Config::NodeNoLabel, Config::GraphContentOnly],
        &|_, e| format!("label = {:?} {}", e.weight().label, e.weight().attrs),
        &|_, (_, n)| format!("label = {:?} {}", n.label, n.attrs),
    );
    format!("digraph {name:?} {{\n{preamble}{body}}}\n")
}

/// What a trigger says, as the language writes it.
pub fn trigger_words(program: &Program, trigger: Trigger) -> String {
    let name = |s: prodc_ir::SignalId| program.signal(s).name.clone();
    match trigger {
        Trigger::Event(s) => format!("on {}", name(s)),
        Trigger::Ack(s) => format!("on ack {}", name(s)),
        Trigger::Message(s) => format!("on message {}", name(s)),
        Trigger::Timeout(s) => format!("on timeout {}", name(s)),
        Trigger::After(ms) => format!("after {ms}ms"),
        Trigger::Done => "done".to_string(),
        Trigger::ChildFailed(t) => format!("on failed {}", program.task(t).name),
    }
}

/// A one-line summary of an action (its target, not its expressions).
pub fn action_words(program: &Program, task: Option<&Task>, action: &Action) -> String {
    match action {
        Action::Insert { template, logical, .. } => {
            format!("insert{} {}", if *logical { " logical" } else { "" }, program.template(*template).name)
        }
        Action::Modify { .. } => "modify".to_string(),
        Action::Retract { .. } => "retract".to_string(),
        Action::Rewrite { template, .. } => format!("rewrite {}", program.template(*template).name),
        Action::Send { signal, to, .. } => {
            format!("send {} to {}", program.signal(*signal).name, program.task(*to).name)
        }
        Action::Ack { signal, .. } => format!("ack {}", program.signal(*signal).name),
        Action::Post { signal, .. } => format!("post {}", program.signal(*signal).name),
        Action::Set { var, .. } => match task {
            Some(t) => format!("set self.{}", t.vars[var.index()].name),
            None => "set".to_string(),
        },
        Action::Call { func, .. } => format!("call {}", program.functions[func.index()].name),
        Action::Print { .. } => "print".to_string(),
        Action::Halt => "halt".to_string(),
        Action::Reset => "reset".to_string(),
        Action::Exit => "exit".to_string(),
        Action::Bind { .. } => "bind".to_string(),
        Action::SetGlobal { global, .. } => format!("bind ?*{}*", program.globals[global.index()].name),
        Action::If { .. } => "if".to_string(),
        Action::While { .. } => "while".to_string(),
        Action::ForEach { .. } => "foreach".to_string(),
        Action::Break => "break".to_string(),
        Action::Return(_) => "return".to_string(),
        Action::CallProc { proc, .. } => format!("call {}", program.procedures[proc.index()].name),
        Action::FactQuery { query, .. } => format!("{query:?}"),
        Action::Sort { .. } => "sort".to_string(),
        Action::FactSet { kind, .. } => {
            let name = prodc_ir::FactSetKind::ALL.iter().find(|k| k.1 == *kind).map_or("?", |k| k.0);
            name.to_string()
        }
        Action::Write { router: prodc_ir::Expr::Const(prodc_ir::Value::Symbol(s)), .. } => {
            format!("printout {}", program.symbols.name(*s))
        }
        Action::Write { .. } => "printout".to_string(),
        Action::Duplicate { .. } => "duplicate".to_string(),
    }
}

/// The Rete network the engine builds for a program's rules: alpha memories (ellipses) feed
/// the beta network (joins, negations, tests: boxes) from the root down to each rule's terminal.
pub fn rete_dot(network: &prodc_engine::NetworkDescription) -> String {
    use prodc_engine::NodeKind;
    let mut graph: DiGraph<Item, Item> = DiGraph::new();
    for node in &network.nodes {
        let kind = match node.kind {
            NodeKind::Root => "root",
            NodeKind::Alpha => "alpha",
            NodeKind::Join => "join",
            NodeKind::Not => "not",
            NodeKind::Exists => "exists",
            NodeKind::Ncc => "not/exists of a group",
            NodeKind::Test => "test",
            NodeKind::Never => "never",
            NodeKind::Terminal => "rule",
        };
        let attrs = match node.kind {
            NodeKind::Root => "shape = point",
            NodeKind::Alpha => "shape = ellipse",
            NodeKind::Join => "shape = box",
            NodeKind::Not | NodeKind::Exists | NodeKind::Ncc | NodeKind::Never => {
                "shape = box, style = dashed"
            }
            NodeKind::Test => "shape = hexagon",
            NodeKind::Terminal => "shape = box, style = bold",
        };
        let label = if node.label.is_empty() || node.label == kind {
            kind.to_string()
        } else {
            format!("{kind}\n{}", node.label)
        };
        graph.add_node(Item { label, attrs });
    }
    for &(from, to) in &network.edges {
        let alpha = network.nodes.get(from as usize).is_some_and(|n| n.kind == NodeKind::Alpha);
        let attrs = if alpha { "style = dotted" } else { "" };
        graph.add_edge(
            NodeIndex::new(from as usize),
            NodeIndex::new(to as usize),
            Item { label: String::new(), attrs },
        );
    }
    dot(&graph, "rete", "    node [fontname = \"Helvetica\"]\n")
}

/// The state machine of one task.
pub fn task_dot(program: &Program, id: TaskId) -> String {
    let task = program.task(id);
    let mut graph: DiGraph<Item, Item> = DiGraph::new();
    let nodes: Vec<NodeIndex> = task
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut label = s.name.clone();
            for a in &s.entry {
                label.push('\n');
                label.push_str(&action_words(program, Some(task), a));
            }
            let initial = task.initial.is_some_and(|init| init.index() == i);
            let attrs = match (initial, s.primitive) {
                (true, _) => "shape = doublecircle",
                (false, true) => "shape = box, style = rounded",
                (false, false) => "shape = ellipse",
            };
            graph.add_node(Item { label, attrs })
        })
        .collect();
    for (i, s) in task.states.iter().enumerate() {
        for t in &s.transitions {
            let mut label = trigger_words(program, t.trigger);
            if t.guard.is_some() {
                label.push_str(" [if]");
            }
            for a in &t.actions {
                label.push_str(" / ");
                label.push_str(&action_words(program, Some(task), a));
            }
            let attrs = if matches!(t.trigger, Trigger::Timeout(_)) { "style = dashed" } else { "" };
            graph.add_edge(nodes[i], nodes[t.target.index()], Item { label, attrs });
        }
    }
    dot(
        &graph,
        &task.name,
        "    rankdir = LR\n    node [fontname = \"Helvetica\"]\n    edge [fontname = \"Helvetica\", fontsize = 10]\n",
    )
}

/// The task hierarchy: parent -> child edges, ranked by level; events sent between tasks of one
/// level as dashed edges; Post-office registrations as dotted edges from the poster upward.
pub fn hierarchy_dot(program: &Program) -> String {
    let mut graph: DiGraph<Item, Item> = DiGraph::new();
    let nodes: Vec<NodeIndex> = program
        .tasks
        .iter()
        .map(|t| {
            let attrs = match t.level {
                Level::Conscious => "shape = box, style = bold",
                Level::Unconscious => "shape = box",
                Level::Control => "shape = box, style = dashed",
            };
            graph.add_node(Item { label: format!("{}\n({})", t.name, t.level.name()), attrs })
        })
        .collect();
    for (i, t) in program.tasks.iter().enumerate() {
        for c in &t.children {
            graph.add_edge(nodes[i], nodes[c.index()], Item { label: String::new(), attrs: "" });
        }
        let mut peers: Vec<TaskId> = sends_of(program, t)
            .into_iter()
            .filter(|to| program.task(*to).parent != Some(TaskId(i as u32)) && to.index() != i)
            .collect();
        peers.sort();
        peers.dedup();
        for to in peers {
            graph.add_edge(
                nodes[i],
                nodes[to.index()],
                Item { label: "events".into(), attrs: "style = dashed, constraint = false" },
            );
        }
        for m in &t.posts {
            for (j, r) in program.tasks.iter().enumerate() {
                if r.registers.contains(m) {
                    let label = format!("message {}", program.signal(*m).name);
                    graph.add_edge(
                        nodes[i],
                        nodes[j],
                        Item { label, attrs: "style = dotted, constraint = false" },
                    );
                }
            }
        }
    }
    dot(
        &graph,
        "hierarchy",
        "    node [fontname = \"Helvetica\"]\n    edge [fontname = \"Helvetica\", fontsize = 10]\n",
    )
}

/// Every task a task's actions (entries, transitions, handlers, rules) send events to.
fn sends_of(program: &Program, task: &Task) -> Vec<TaskId> {
    let rule_actions = task.rules.iter().flat_map(|r| program.rule(*r).actions.iter());
    let state_actions =
        task.states.iter().flat_map(|s| s.entry.iter().chain(s.transitions.iter().flat_map(|t| &t.actions)));
    let handler_actions = task.handlers.iter().flat_map(|h| &h.actions);
    rule_actions
        .chain(state_actions)
        .chain(handler_actions)
        .filter_map(|a| match a {
            Action::Send { to, .. } => Some(*to),
            _ => None,
        })
        .collect()
}
