//! The production system of a conscious task over the Rete engine: [`ProductionSystem`] for
//! `prodc-engine`'s `Session`, holding the rules whose `Rule::task` is the task.

use std::sync::Arc;

use prodc_engine::{Host, NetworkImage, Session, StopReason};
use prodc_ir::eval::Effect;
use prodc_ir::{Program, SlotId, TaskId, TemplateId, Value};

use crate::production::{EffectSink, Firing, ProductionSystem};

/// A conscious task's working memory, rules and agenda.
pub struct EngineProduction {
    session: Session,
    /// Set by a rule's or a task action's `halt`; cleared by `reset`.
    halted: bool,
}

impl EngineProduction {
    /// The production system of `task`: its rules, and the program's initial facts.
    pub fn new(program: Arc<Program>, task: TaskId) -> Result<EngineProduction, String> {
        let session = Session::for_task(program, task).map_err(|e| e.to_string())?;
        Ok(EngineProduction { session, halted: false })
    }

    /// The production system of a task from the network image of its session (a compiled
    /// program's): no rule is compiled.
    pub fn from_image(program: Arc<Program>, image: NetworkImage) -> Result<EngineProduction, String> {
        let session = Session::from_image(program, image).map_err(|e| e.to_string())?;
        Ok(EngineProduction { session, halted: false })
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    pub fn session_mut(&mut self) -> &mut Session {
        &mut self.session
    }

    pub fn halted(&self) -> bool {
        self.halted
    }
}

/// Hands the engine's effects to the runtime's sink.
struct Sink<'a, 'b>(&'a mut EffectSink<'b>);

impl Host for Sink<'_, '_> {
    fn effect(&mut self, effect: Effect) -> Result<(), String> {
        (self.0)(Firing::Effect(effect))
    }
}

impl ProductionSystem for EngineProduction {
    fn reset(&mut self) -> Result<(), String> {
        self.halted = false;
        self.session.reset().map_err(|e| e.to_string())
    }

    fn rewrite(&mut self, template: TemplateId, changes: &[(SlotId, Value)]) -> Result<(), String> {
        self.session.rewrite(template, changes).map(drop).map_err(|e| e.to_string())
    }

    fn insert(&mut self, template: TemplateId, slots: &[(SlotId, Value)]) -> Result<(), String> {
        let t = self.session.program().templates.get(template.index()).ok_or("unknown template")?;
        let mut values: Vec<Value> = t.slots.iter().map(|s| s.default.clone()).collect();
        for (slot, v) in slots {
            *values.get_mut(slot.index()).ok_or("unknown slot")? = v.clone();
        }
        self.session.insert(template, values).map(drop).map_err(|e| e.to_string())
    }

    fn halt(&mut self) {
        self.halted = true;
    }

    fn run(&mut self, host: &mut EffectSink<'_>) -> Result<u64, String> {
        // One firing at a time, so that each is reported, by name, before its effects.
        let mut fired = 0;
        while !self.halted {
            let Some(next) = self.session.agenda().into_iter().next() else { break };
            host(Firing::Rule(next.name))?;
            let outcome = self.session.run(Some(1), &mut Sink(host)).map_err(|e| e.to_string())?;
            fired += outcome.fired;
            self.halted = outcome.reason == StopReason::Halt;
        }
        Ok(fired)
    }
}
