//! P0510-P0514: the task hierarchy (Sec. II-A, II-B). A child has exactly one parent,
//! `parent` and `children` agree, the hierarchy has no cycle, a child's level is the same as
//! or lower than its parent's, and production rules live in conscious tasks only.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use prodc_ir::{Level, Program, RuleId, TaskId};

use super::{ProgramExt, join_names};
use crate::diag::Diagnostic;

pub(super) fn check(program: &Program, out: &mut Vec<Diagnostic>) {
    let edges = parent_child_edges(program);
    one_parent(program, out);
    cycles(program, &edges, out);
    level_order(program, &edges, out);
    rules_in_conscious_tasks(program, out);
}

/// Every (parent, child) pair that either side declares.
fn parent_child_edges(program: &Program) -> BTreeSet<(TaskId, TaskId)> {
    let mut edges = BTreeSet::new();
    for (i, task) in program.tasks.iter().enumerate() {
        let id = TaskId(i as u32);
        if let Some(p) = task.parent {
            edges.insert((p, id));
        }
        edges.extend(task.children.iter().map(|&c| (id, c)));
    }
    edges
}

/// P0510 (listed as a child by two tasks) and P0511 (`parent` and `children` disagree).
fn one_parent(program: &Program, out: &mut Vec<Diagnostic>) {
    let mut listers: BTreeMap<TaskId, BTreeSet<TaskId>> = BTreeMap::new();
    for (i, task) in program.tasks.iter().enumerate() {
        for &c in &task.children {
            listers.entry(c).or_default().insert(TaskId(i as u32));
        }
    }
    for (i, child) in program.tasks.iter().enumerate() {
        let id = TaskId(i as u32);
        let by: Vec<TaskId> = listers.get(&id).map(|s| s.iter().copied().collect()).unwrap_or_default();
        // Every task that either side names as the parent.
        let parents: BTreeSet<TaskId> = by.iter().copied().chain(child.parent).collect();
        if parents.len() >= 2 {
            let names: Vec<&str> = parents.iter().map(|&p| program.task_name(p)).collect();
            let mut d = Diagnostic::error(
                "P0510",
                format!(
                    "task {} has {} parents, {}, but a task has exactly one parent",
                    child.name,
                    parents.len(),
                    join_names(&names)
                ),
            )
            .primary(child.span, format!("{} has more than one parent", child.name));
            for &p in &parents {
                let how =
                    if by.contains(&p) { "lists it among its children" } else { "is named by its `parent`" };
                d = d.secondary(program.task(p).span, format!("{} {how}", program.task_name(p)));
            }
            out.push(d.help(format!(
                "give {} one parent: keep one `parent` declaration or `children` entry that names it",
                child.name
            )));
            continue;
        }
        match (child.parent, by.first()) {
            (Some(p), Some(&l)) if p != l => out.push(
                Diagnostic::error(
                    "P0511",
                    format!(
                        "task {} names {} as its parent, but {} lists it among its children",
                        child.name,
                        program.task_name(p),
                        program.task_name(l)
                    ),
                )
                .primary(child.span, format!("`parent {}`", program.task_name(p)))
                .secondary(
                    program.task(l).span,
                    format!("{} lists {} as a child", program.task_name(l), child.name),
                )
                .help("a task has one parent: make `parent` and `children` name the same task"),
            ),
            (Some(p), None) => out.push(
                Diagnostic::error(
                    "P0511",
                    format!(
                        "task {} names {} as its parent, but {} does not list it among its children",
                        child.name,
                        program.task_name(p),
                        program.task_name(p)
                    ),
                )
                .primary(child.span, format!("`parent {}`", program.task_name(p)))
                .secondary(
                    program.task(p).span,
                    format!("the children of {} do not include {}", program.task_name(p), child.name),
                )
                .help(format!(
                    "add {} to the `children` of {}",
                    child.name,
                    program.task_name(p)
                )),
            ),
            (None, Some(&l)) => out.push(
                Diagnostic::error(
                    "P0511",
                    format!(
                        "task {} lists {} as a child, but {} names no parent",
                        program.task_name(l),
                        child.name,
                        child.name
                    ),
                )
                .primary(child.span, format!("{} has no `parent`", child.name))
                .secondary(
                    program.task(l).span,
                    format!("{} lists {} as a child", program.task_name(l), child.name),
                )
                .help(format!(
                    "add `parent {};` to task {}",
                    program.task_name(l),
                    child.name
                )),
            ),
            _ => {}
        }
    }
}

/// P0512: one error per strongly connected group of tasks, naming one cycle through its first
/// task.
fn cycles(program: &Program, edges: &BTreeSet<(TaskId, TaskId)>, out: &mut Vec<Diagnostic>) {
    let mut down: BTreeMap<TaskId, Vec<TaskId>> = BTreeMap::new();
    for &(p, c) in edges {
        down.entry(p).or_default().push(c);
    }
    let n = program.tasks.len();
    let reach: Vec<BTreeSet<TaskId>> = (0..n).map(|i| reachable(&down, TaskId(i as u32))).collect();
    let mut reported = BTreeSet::new();
    for i in 0..n {
        let id = TaskId(i as u32);
        if reported.contains(&id) || !reach[i].contains(&id) {
            continue;
        }
        // The tasks on a cycle with `id`: reachable from it and reaching it.
        let group: BTreeSet<TaskId> =
            reach[i].iter().copied().filter(|t| reach[t.index()].contains(&id)).collect();
        reported.extend(group.iter().copied());
        let cycle = shortest_cycle(&down, id, &group);
        let names: Vec<&str> = cycle.iter().map(|&t| program.task_name(t)).collect();
        let mut d =
            Diagnostic::error("P0512", format!("the task hierarchy has a cycle: {}", names.join(" -> ")))
                .primary(program.task(id).span, format!("{} is its own ancestor", program.task_name(id)));
        for &t in cycle.iter().skip(1).take(cycle.len().saturating_sub(2)) {
            d = d.secondary(program.task(t).span, format!("{} is on the cycle", program.task_name(t)));
        }
        out.push(
            d.note("`A -> B` reads \"A is the parent of B\"")
                .help("the hierarchy is a tree: remove one of the parent/child links on the cycle"),
        );
    }
}

fn reachable(down: &BTreeMap<TaskId, Vec<TaskId>>, from: TaskId) -> BTreeSet<TaskId> {
    let mut seen = BTreeSet::new();
    let mut queue = VecDeque::from([from]);
    while let Some(t) = queue.pop_front() {
        for &c in down.get(&t).into_iter().flatten() {
            if seen.insert(c) {
                queue.push_back(c);
            }
        }
    }
    seen
}

/// The shortest path `start -> ... -> start` inside `group` (breadth-first, so deterministic).
fn shortest_cycle(
    down: &BTreeMap<TaskId, Vec<TaskId>>,
    start: TaskId,
    group: &BTreeSet<TaskId>,
) -> Vec<TaskId> {
    let mut came_from: BTreeMap<TaskId, TaskId> = BTreeMap::new();
    let mut queue = VecDeque::from([start]);
    while let Some(t) = queue.pop_front() {
        for &c in down.get(&t).into_iter().flatten() {
            if !group.contains(&c) {
                continue;
            }
            if c == start {
                let mut path = vec![start, t];
                let mut at = t;
                while at != start {
                    at = came_from[&at];
                    path.push(at);
                }
                path.reverse();
                return path;
            }
            if let std::collections::btree_map::Entry::Vacant(e) = came_from.entry(c) {
                e.insert(t);
                queue.push_back(c);
            }
        }
    }
    vec![start, start]
}

/// P0513: a child's level must be the same as or lower than its parent's.
fn level_order(program: &Program, edges: &BTreeSet<(TaskId, TaskId)>, out: &mut Vec<Diagnostic>) {
    for &(p, c) in edges {
        let (parent, child) = (program.task(p), program.task(c));
        // `Level` orders conscious < unconscious < control: a smaller level is a higher one.
        if child.level >= parent.level {
            continue;
        }
        out.push(
            Diagnostic::error(
                "P0513",
                format!(
                    "task {} is {} but its parent {} is {}: a child's level must be the same as its parent's or lower",
                    child.name,
                    child.level.name(),
                    parent.name,
                    parent.level.name()
                ),
            )
            .primary(child.span, format!("{} is {}", child.name, child.level.name()))
            .secondary(parent.span, format!("{} is {}", parent.name, parent.level.name()))
            .note("levels, from the top: conscious > unconscious > control")
            .help(format!(
                "put {} under a task of its own level or a higher one, or swap the two tasks' places",
                child.name
            )),
        );
    }
}

/// P0514: the production system lives inside conscious tasks.
fn rules_in_conscious_tasks(program: &Program, out: &mut Vec<Diagnostic>) {
    let mut owned: BTreeSet<(TaskId, RuleId)> = BTreeSet::new();
    for (i, task) in program.tasks.iter().enumerate() {
        owned.extend(task.rules.iter().map(|&r| (TaskId(i as u32), r)));
    }
    for (i, rule) in program.rules.iter().enumerate() {
        if let Some(t) = rule.task {
            owned.insert((t, RuleId(i as u32)));
        }
    }
    for (t, r) in owned {
        let task = program.task(t);
        if task.level == Level::Conscious {
            continue;
        }
        let rule = program.rule(r);
        out.push(
            Diagnostic::error(
                "P0514",
                format!(
                    "rule {} is inside task {}, which is {}: only conscious tasks run production rules",
                    rule.name,
                    task.name,
                    task.level.name()
                ),
            )
            .primary(rule.span, format!("rule {} of {}", rule.name, task.name))
            .secondary(task.span, format!("{} is {}", task.name, task.level.name()))
            .help(format!("move rule {} into a conscious task (or make {} conscious)", rule.name, task.name)),
        );
    }
}
