//! The trace: what `watch facts / rules / activations` records, with a stable text rendering
//! that snapshot tests compare.

use std::fmt::Write;

use prodc_ir::eval::Effect;
use prodc_ir::{Program, RuleId, TemplateId, Value};

/// What to record (CLIPS `watch`). Everything off costs one branch per event.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Watch {
    /// Fact assertions, modifications and retractions, inside and outside firings.
    pub facts: bool,
    /// Firings, with the matched facts, the fact changes they made and the effects they produced.
    pub rules: bool,
    /// Activations entering and leaving the agenda.
    pub activations: bool,
    /// Modules pushed onto and popped off the focus stack (CLIPS's `watch focus`).
    pub focus: bool,
    /// Global variables given values (CLIPS's `watch globals`).
    pub globals: bool,
}

impl Watch {
    /// Facts, rules and activations: what a `.rules` program's trace shows. Not the focus
    /// stack, which such a program (one module, `MAIN`) changes only at a reset and at the end
    /// of a run; the CLIPS shell watches it when asked to.
    pub fn all() -> Watch {
        Watch { facts: true, rules: true, activations: true, focus: false, globals: false }
    }
}

/// A fact as it was when the event happened.
#[derive(Clone, Debug, PartialEq)]
pub struct FactView {
    pub tag: u64,
    pub template: TemplateId,
    pub slots: Vec<Value>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TraceEvent {
    /// A rule fired: the cycle (counted since the session was made), the rule, its token's facts.
    Fire {
        cycle: u64,
        rule: String,
        /// The rule's id: rules of one CLIPS `defrule` with an `or` share a name.
        rule_id: RuleId,
        facts: Vec<FactView>,
    },
    Assert {
        fact: FactView,
        in_firing: bool,
    },
    Retract {
        fact: FactView,
        in_firing: bool,
    },
    /// The fact keeps its id; `old_tag` was its time tag before, `old_slots` its values.
    Modify {
        fact: FactView,
        old_tag: u64,
        old_slots: Vec<Value>,
        in_firing: bool,
        /// How many of the activation events that follow came of the retract half (CLIPS's
        /// modify is a retract, then an assert); the others came of the assert.
        retract_activations: usize,
    },
    Activate {
        rule: String,
        rule_id: RuleId,
        tags: Vec<u64>,
        in_firing: bool,
    },
    Deactivate {
        rule: String,
        rule_id: RuleId,
        tags: Vec<u64>,
        in_firing: bool,
    },
    /// A global variable given a value (`old`: its value before), by a bind or a reset.
    Global {
        name: String,
        value: Value,
        old: Value,
    },
    /// A module pushed onto the focus stack (`other`: the module below it) or popped off it
    /// (`other`: the module now on top).
    Focus {
        module: String,
        pushed: bool,
        other: Option<String>,
    },
    /// An effect handed to the host.
    Effect {
        effect: Effect,
    },
    Halt,
}

/// Renders a fact as the language writes it: `f-3 guest { name: n1, sex: m }`.
pub fn render_fact(fact: &FactView, program: &Program) -> String {
    let mut out = format!("f-{} ", fact.tag);
    match program.templates.get(fact.template.index()) {
        Some(t) => {
            out.push_str(&t.name);
            out.push_str(" {");
            for (i, v) in fact.slots.iter().enumerate() {
                let name = t.slots.get(i).map_or("?", |s| s.name.as_str());
                let _ = write!(out, "{}{name}: {}", if i == 0 { " " } else { ", " }, v.display(program));
            }
            out.push_str(if fact.slots.is_empty() { "}" } else { " }" });
        }
        None => out.push_str("<unknown template>"),
    }
    out
}

fn tags(tags: &[u64]) -> String {
    let parts: Vec<String> = tags.iter().map(|t| format!("f-{t}")).collect();
    if parts.is_empty() { "*".to_string() } else { parts.join(",") }
}

fn fields(program: &Program, signal: prodc_ir::SignalId, args: &[Value]) -> String {
    let sig = program.signals.get(signal.index());
    let name = sig.map_or("?", |s| s.name.as_str());
    let parts: Vec<String> = args
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let field = sig.and_then(|s| s.fields.get(i)).map_or("?", |f| f.name.as_str());
            format!("{field}: {}", v.display(program))
        })
        .collect();
    if parts.is_empty() { format!("{name} {{}}") } else { format!("{name} {{ {} }}", parts.join(", ")) }
}

/// Renders an effect on one line: `send Lock { target: vec(0.0, 0.0, 0.0) } to LOOK`.
pub fn render_effect(effect: &Effect, program: &Program) -> String {
    match effect {
        Effect::Send { signal, to, args } => {
            let task = program.tasks.get(to.index()).map_or("?", |t| t.name.as_str());
            format!("send {} to {task}", fields(program, *signal, args))
        }
        Effect::Ack { signal, args } => format!("ack {}", fields(program, *signal, args)),
        Effect::Post { signal, args } => format!("post {}", fields(program, *signal, args)),
        Effect::Set { var, value } => format!("set self.#{} = {}", var.0, value.display(program)),
        Effect::Call { func, args } => {
            let name = program.functions.get(func.index()).map_or("?", |f| f.name.as_str());
            let args: Vec<String> = args.iter().map(|v| v.display(program).to_string()).collect();
            format!("call {name}({})", args.join(", "))
        }
        Effect::Print(text) => format!("print {text:?}"),
        Effect::Write { router, parts } => {
            let parts: Vec<String> = parts.iter().map(|v| v.display(program).to_string()).collect();
            format!("printout {router} {}", parts.join(" "))
        }
    }
}

/// The text form of a trace, one line per event; events inside a firing are indented.
pub fn render_trace(events: &[TraceEvent], program: &Program) -> String {
    let mut out = String::new();
    let indent = |nested: bool| if nested { "    " } else { "" };
    for e in events {
        match e {
            TraceEvent::Fire { cycle, rule, facts, .. } => {
                let tags: Vec<u64> = facts.iter().map(|f| f.tag).collect();
                let _ = writeln!(out, "FIRE {cycle} {rule}: {}", self::tags(&tags));
                for f in facts {
                    let _ = writeln!(out, "    match {}", render_fact(f, program));
                }
            }
            TraceEvent::Assert { fact, in_firing } => {
                let _ = writeln!(out, "{}==> {}", indent(*in_firing), render_fact(fact, program));
            }
            TraceEvent::Retract { fact, in_firing } => {
                let _ = writeln!(out, "{}<== {}", indent(*in_firing), render_fact(fact, program));
            }
            TraceEvent::Modify { fact, old_tag, in_firing, .. } => {
                let _ = writeln!(
                    out,
                    "{}<=> {} (was f-{old_tag})",
                    indent(*in_firing),
                    render_fact(fact, program)
                );
            }
            TraceEvent::Activate { rule, tags, in_firing, .. } => {
                let _ = writeln!(out, "{}==> activation {rule}: {}", indent(*in_firing), self::tags(tags));
            }
            TraceEvent::Deactivate { rule, tags, in_firing, .. } => {
                let _ = writeln!(out, "{}<== activation {rule}: {}", indent(*in_firing), self::tags(tags));
            }
            TraceEvent::Effect { effect } => {
                let _ = writeln!(out, "    {}", render_effect(effect, program));
            }
            TraceEvent::Focus { module, pushed, other } => {
                let (arrow, word) = if *pushed { ("==>", "from") } else { ("<==", "to") };
                let other = other.as_ref().map_or(String::new(), |o| format!(" {word} {o}"));
                let _ = writeln!(out, "{arrow} focus {module}{other}");
            }
            TraceEvent::Global { name, value, old } => {
                let (value, old) = (value.display(program), old.display(program));
                let _ = writeln!(out, "    global {name} = {value} (was {old})");
            }
            TraceEvent::Halt => out.push_str("    halt\n"),
        }
    }
    out
}
