//! The production system embedded in a conscious task (Sec. II-D, Fig. 7): sensor values are
//! rewritten into its working memory, the rules run, and the selected rules' actions come back
//! as [`Effect`]s that the runtime routes exactly like task actions.
//!
//! The runtime knows the engine only through this trait; the adapter over `prodc-engine`'s
//! `Session` implements it.

use prodc_ir::eval::Effect;
use prodc_ir::{SlotId, TemplateId, Value};

/// What a running production system reports, in order: each firing, then that firing's effects.
#[derive(Clone, Debug, PartialEq)]
pub enum Firing {
    /// The rule named fires now; its effects follow.
    Rule(String),
    Effect(Effect),
}

/// Where a running production system hands its firings and their effects. An `Err` (a refused
/// send, say) should stop the run and be returned from [`ProductionSystem::run`].
pub type EffectSink<'a> = dyn FnMut(Firing) -> Result<(), String> + 'a;

pub trait ProductionSystem {
    /// Called when the task starts (and restarts): back to the initial working memory.
    fn reset(&mut self) -> Result<(), String>;
    /// `rewrite t { slot: v }`: modify the one fact of `template`, inserting it if absent.
    fn rewrite(&mut self, template: TemplateId, changes: &[(SlotId, Value)]) -> Result<(), String>;
    /// `insert t { slot: v }` from a task action; slots not given take their defaults.
    fn insert(&mut self, template: TemplateId, slots: &[(SlotId, Value)]) -> Result<(), String>;
    /// `halt` from a task action: the production system stops firing rules until it is reset.
    fn halt(&mut self);
    /// Fires rules until the agenda is empty (or a halt), handing every firing and effect to
    /// `host`. Returns the number of rules fired.
    fn run(&mut self, host: &mut EffectSink<'_>) -> Result<u64, String>;
}
