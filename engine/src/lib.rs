//! `prodc-engine`: the Rete matcher, working memory and agenda that run a program's rules.
//!
//! Consumes `prodc-ir`; knows nothing of syntax (no parser, no source text) and nothing of
//! tasks or time (the runtime hosts it inside a conscious task).
//!
//! A [`Session`] builds one Rete network for a program's rules (or one task's), keeps the
//! working memory (facts with time tags, CLIPS duplicate policy, truth maintenance for
//! `insert logical`) and the agenda (salience, then the depth / breadth / LEX / MEA strategy,
//! refraction), and runs match-select-act. Actions that change the working memory it executes
//! itself; every other action is evaluated into a [`prodc_ir::eval::Effect`] and handed to the
//! [`Host`]. Every expression is evaluated by `prodc_ir::eval`: the engine has no evaluator of
//! its own. The design (network, unlinking, tie-breaking) is written up in `docs/engine.md`.

pub mod clips_facts;

mod agenda;
mod describe;
mod hash;
mod network;
mod report;
mod trace;
mod wm;

use std::rc::Rc;
use std::sync::Arc;

use prodc_ir::eval::{self, Effect, Env, EvalError};
use prodc_ir::{
    Action, Expr, FactQuery, FactSetKind, FieldId, FnId, ModuleId, Program, Rule, RuleId, SignalId, SlotId,
    TaskId, TemplateId, Type, Value, VarId,
};

pub use agenda::Strategy;
pub use describe::{NetworkDescription, NodeDescription, NodeKind};
pub use network::image::{IMAGE_VERSION, NetworkImage};
pub use report::{MatchesReport, PatternMatches};
pub use trace::{FactView, TraceEvent, Watch, render_effect, render_fact, render_trace};
pub use wm::{Fact, FactId};

use network::{Ctx, Functions, Loc, ModifyPath, Network, RuleNet, Tok, TokenId};
use wm::FactStore;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error("rule `{rule}` cannot be built: {message}")]
    Build { rule: String, message: String },
    #[error("unknown template #{0}")]
    UnknownTemplate(u32),
    #[error("unknown task #{0}")]
    UnknownTask(u32),
    #[error("unknown rule #{0}")]
    UnknownRule(u32),
    #[error("no such fact: {0:?}")]
    UnknownFact(FactId),
    #[error("`{template}` has {expected} slots, {got} given")]
    Arity { template: String, expected: usize, got: usize },
    #[error("slot `{template}.{slot}` is {expected:?}, got a {got:?}")]
    SlotType { template: String, slot: String, expected: Type, got: Type },
    #[error("template `{template}` has no slot #{slot}")]
    UnknownSlot { template: String, slot: u32 },
    #[error("no extern fn `{0}` in the program")]
    UnknownFunction(String),
    #[error("rule `{rule}`: {error}")]
    Eval { rule: String, error: EvalError },
    /// Expressions failed while facts were matched (each such test counts as failed), in the
    /// order met; `during` is what was running (a rule's actions, [`TOP_LEVEL`]).
    #[error("rule `{}`, matching: {} (during {during})", .failures[0].rule, .failures[0].error)]
    Matching { failures: Vec<MatchFailure>, during: String },
    #[error("rule `{rule}`: {message}")]
    Action { rule: String, message: String },
    #[error("rule `{rule}`: the host failed: {message}")]
    Host { rule: String, message: String },
    #[error("{0}")]
    Image(String),
    /// `Action::Exit` ran: not a failure, the program asked its host to end.
    #[error("rule `{rule}` asked to exit")]
    Exit { rule: String },
    /// A `modify` / `duplicate` whose fact's template has no slot of that name
    /// (`Action::Modify::of`).
    #[error("rule `{rule}`: template `{template}` has no slot `{slot}`")]
    NoSuchSlot { rule: String, template: String, slot: String },
    /// A rule's action named a fact by a CLIPS fact index that no live fact has.
    #[error("rule `{rule}`: no fact f-{index}")]
    NoFactIndex { rule: String, index: i64 },
    /// An error in the actions of a procedure (a CLIPS deffunction), with the procedure's name.
    #[error("{error} (in function `{procedure}`)")]
    InProcedure { procedure: String, error: Box<EngineError> },
}

/// An expression that failed while facts were matched: in `rule`'s pattern network, or (with
/// `join_of_pattern`, from 1) in the join of one of its patterns; the rule is the one that
/// made the node.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchFailure {
    pub rule: String,
    pub join_of_pattern: Option<u32>,
    pub error: EvalError,
}

/// The name errors give the actions of [`Session::exec_actions`] (run outside any rule).
pub const TOP_LEVEL: &str = "top level";

/// Where the effects of firings go: the runtime (events, acks, messages, task variables, host
/// calls, prints), or a test.
pub trait Host {
    fn effect(&mut self, effect: Effect) -> Result<(), String>;

    /// Called after each firing of [`Session::run`] that ended without an error (a halt
    /// included), with the session as the firing left it: where a host samples what it
    /// reports per firing (CLIPS's `watch statistics`) without running one firing at a time.
    fn fired(&mut self, _session: &Session) {}
}

/// A host that keeps every effect, for tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recorder(pub Vec<Effect>);

impl Host for Recorder {
    fn effect(&mut self, effect: Effect) -> Result<(), String> {
        self.0.push(effect);
        Ok(())
    }
}

/// A host that drops every effect (benchmarks).
#[derive(Clone, Copy, Debug, Default)]
pub struct NullHost;

impl Host for NullHost {
    fn effect(&mut self, _: Effect) -> Result<(), String> {
        Ok(())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The agenda is empty.
    Empty,
    /// A rule executed `halt`.
    Halt,
    /// The firing limit was reached.
    Limit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOutcome {
    /// Firings in this run.
    pub fired: u64,
    /// The rule fired last (the one that halted, with `StopReason::Halt`).
    pub last: Option<RuleId>,
    pub reason: StopReason,
}

/// An activation on the agenda.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Activation {
    pub rule: RuleId,
    pub name: String,
    pub salience: i32,
    /// The token's facts, in pattern order (negated patterns contribute none).
    pub facts: Vec<FactId>,
    pub tags: Vec<u64>,
}

/// Rules are shared by reference count (not atomic: a session stays on one thread), so a
/// firing holds its rule while its actions change the session.
struct RuleEntry {
    rule: Rc<Rule>,
    net: RuleNet,
}

/// A rule engine session: network, working memory and agenda of one program (or one task).
pub struct Session {
    program: Arc<Program>,
    net: Network,
    facts: FactStore,
    fns: Rc<Functions>,
    rules: Vec<Option<RuleEntry>>,
    fired: u64,
    watch: Watch,
    trace: Vec<TraceEvent>,
    in_firing: bool,
    /// A spare slot vector for the next modify (see `changed_slots`).
    slot_buf: Vec<Value>,
    /// By template: the split templates (`Template::segments`) whose facts split its facts.
    split_templates: Rc<[Vec<TemplateId>]>,
    /// CLIPS's fact addresses (`set_modify_makes_new_fact`): off, a modified fact keeps its
    /// identity, as the `.rules` language has it.
    modify_makes_new_fact: bool,
    /// The facts of the sets that fact-set queries' bodies are running on, as they were
    /// found: `(address bits, time tag, template, slots)`. CLIPS reads a member's slots as they
    /// were when its set was found, even once the body has retracted or modified the fact.
    query_facts: Vec<(u64, u64, TemplateId, Vec<Value>)>,
    /// CLIPS's fact addresses: the facts the firing under way retracted or modified away, as
    /// they were (`(address bits, time tag, template, slots)`). CLIPS keeps a retracted fact's
    /// data while the firing runs: a `modify` or `duplicate` of its address copies it.
    retired: Vec<(u64, u64, TemplateId, Vec<Value>)>,
}

/// Inline for rules of up to 8 variables: firing allocates nothing for them.
type VarValues = smallvec::SmallVec<[Option<Value>; 8]>;
type Changes = smallvec::SmallVec<[(SlotId, Value); 4]>;

/// A fact variable's fact, with its time tag when the firing started (what `<Fact-N>` shows).
type FactVars = smallvec::SmallVec<[Option<(FactId, u64)>; 8]>;

/// The variables of a running rule or procedure (CLIPS binds a rule's variables at the start
/// of its RHS; `bind` changes them there).
struct Frame {
    values: VarValues,
    fact_vars: FactVars,
    fns: Rc<Functions>,
}

impl Env for Frame {
    fn var(&self, var: VarId) -> Result<Value, EvalError> {
        if let Some(Some(v)) = self.values.get(var.index()) {
            return Ok(v.clone());
        }
        match self.fact_vars.get(var.index()).copied().flatten() {
            Some((id, tag)) => Ok(Value::Fact(id.to_bits(), tag)),
            None => Err(EvalError::Unavailable("unbound variables")),
        }
    }
    fn var_ref(&self, var: VarId) -> Option<&Value> {
        self.values.get(var.index())?.as_ref()
    }
    fn outer(&self) -> Option<&dyn Env> {
        Some(&*self.fns)
    }
    // The leaves actions read most, straight from the session's functions: one call, not a
    // dynamic one through `outer`.
    fn symbols(&self) -> Result<&prodc_ir::Symbols, EvalError> {
        self.fns.symbols()
    }
    fn global(&self, global: prodc_ir::GlobalId) -> Result<Value, EvalError> {
        self.fns.global(global)
    }
}

/// Gives a rule's or procedure's variable a value (an action's result).
fn set_var(frame: &mut Frame, var: VarId, value: Value) {
    if let Some(slot) = frame.values.get_mut(var.index()) {
        *slot = Some(value);
    }
}

/// What a list of actions ends with.
enum Flow {
    Next,
    Break,
    Return(Option<Value>),
}

/// The parts of an `Action::FactSet`, borrowed.
struct FactSet<'a> {
    kind: FactSetKind,
    members: &'a [(VarId, Vec<TemplateId>)],
    pre: &'a [Action],
    query: &'a Expr,
    body: &'a [Action],
    result: VarId,
}

/// The comparison of an `Action::Sort`, borrowed.
struct SortOrder<'a> {
    a: VarId,
    b: VarId,
    pre: &'a [Action],
    swap: &'a Expr,
}

/// The firing that runs actions: for error messages, logical support and `halt`.
struct Firing {
    rule: Rc<Rule>,
    token: TokenId,
    serial: u64,
    /// With CLIPS `logical` CEs: the partial match of those CEs, which supports the firing's
    /// logical inserts while it lives (whatever becomes of the rest of the activation's), with
    /// its serial; `None`: the activation does.
    support: Option<(TokenId, u64)>,
    halted: bool,
    /// Procedure calls in progress (a bound on recursion).
    depth: u32,
}

/// How deep procedures may recurse before the firing fails (CLIPS would exhaust its stack).
const MAX_CALL_DEPTH: u32 = 2_000;

impl Firing {
    fn eval_err(&self, error: EvalError) -> EngineError {
        EngineError::Eval { rule: self.rule.name.clone(), error }
    }
    fn action_err(&self, message: String) -> EngineError {
        EngineError::Action { rule: self.rule.name.clone(), message }
    }
    fn slot_err(&self, e: Result<EvalError, String>) -> EngineError {
        match e {
            Ok(error) => self.eval_err(error),
            Err(message) => self.action_err(message),
        }
    }
}

fn type_ok(ty: Type, v: &Value, program: &Program) -> bool {
    match (ty, v) {
        (Type::Enum(e), Value::Enum(f, variant)) => {
            e == *f && program.enums.get(e.index()).is_some_and(|d| (*variant as usize) < d.variants.len())
        }
        _ => ty.admits(v),
    }
}

impl Session {
    /// Builds the network for every rule of the program; asserts nothing yet (rules without
    /// patterns are activated at once, as after a CLIPS reset).
    pub fn new(program: Arc<Program>) -> Result<Session, EngineError> {
        let ids: Vec<RuleId> = (0..program.rules.len() as u32).map(RuleId).collect();
        Session::with_rules(program, &ids)
    }

    /// Only the rules whose `Rule::task == Some(task)` (a conscious task's production system).
    pub fn for_task(program: Arc<Program>, task: TaskId) -> Result<Session, EngineError> {
        if task.index() >= program.tasks.len() {
            return Err(EngineError::UnknownTask(task.0));
        }
        let ids: Vec<RuleId> = (0..program.rules.len() as u32)
            .map(RuleId)
            .filter(|r| program.rules[r.index()].task == Some(task))
            .collect();
        Session::with_rules(program, &ids)
    }

    /// The built network's static structure (see `NetworkImage`), to be stored and loaded
    /// with [`Session::from_image`] instead of compiling the rules again.
    pub fn network_image(&self) -> NetworkImage {
        self.net.image(self.rules.iter().map(|e| e.as_ref().map(|e| e.net.clone())).collect())
    }

    /// The session [`Session::new`] (or [`Session::for_task`]) makes for `program`, from the
    /// network image of such a session: no rule is compiled. An image that does not fit the
    /// program is an error.
    pub fn from_image(program: Arc<Program>, image: NetworkImage) -> Result<Session, EngineError> {
        let (net, nets) = Network::from_image(image, &program).map_err(EngineError::Image)?;
        let rules = nets
            .into_iter()
            .enumerate()
            .map(|(i, n)| n.map(|net| RuleEntry { rule: Rc::new(program.rules[i].clone()), net }))
            .collect();
        let mut s = Session::empty(program, net, rules)?;
        let ctx = Ctx { facts: &s.facts, fns: &s.fns };
        s.net.clear(&ctx);
        s.flush_activations();
        s.after_change()?;
        Ok(s)
    }

    fn with_rules(program: Arc<Program>, ids: &[RuleId]) -> Result<Session, EngineError> {
        let rules = (0..program.rules.len()).map(|_| None).collect();
        let mut s = Session::empty(program.clone(), Network::new(), rules)?;
        for &id in ids {
            let rule = Rc::new(program.rules[id.index()].clone());
            s.install(id, rule)?;
        }
        Ok(s)
    }

    /// A session of `program` over `net` and its `rules`, with no facts and the globals at
    /// their initial values (first: the root token's flow may evaluate tests that read them).
    fn empty(
        program: Arc<Program>,
        net: Network,
        rules: Vec<Option<RuleEntry>>,
    ) -> Result<Session, EngineError> {
        let mut split_templates = vec![Vec::new(); program.templates.len()];
        for (i, t) in program.templates.iter().enumerate() {
            if let Some(of) = t.segments.as_ref().and_then(|s| split_templates.get_mut(s.of.index())) {
                of.push(TemplateId(i as u32));
            }
        }
        let mut s = Session {
            fns: Rc::new(Functions::new(program.clone())),
            split_templates: split_templates.into(),
            program,
            net,
            facts: FactStore::default(),
            rules,
            fired: 0,
            watch: Watch::default(),
            trace: Vec::new(),
            in_firing: false,
            slot_buf: Vec::new(),
            modify_makes_new_fact: false,
            query_facts: Vec::new(),
            retired: Vec::new(),
        };
        s.reset_globals()?;
        Ok(s)
    }

    /// Sets every global to its initial value, in order (an initializer may read the globals
    /// before it).
    fn reset_globals(&mut self) -> Result<(), EngineError> {
        let old = std::mem::take(&mut *self.fns.globals.borrow_mut());
        let program = self.program.clone();
        for (i, g) in program.globals.iter().enumerate() {
            let v = eval::eval(&g.init, &*self.fns)
                .map_err(|error| EngineError::Eval { rule: format!("?*{}*", g.name), error })?;
            self.fns.globals.borrow_mut().push(v);
            if let Some(old) = old.get(i) {
                self.watch_global(prodc_ir::GlobalId(i as u32), old.clone());
            }
        }
        Ok(())
    }

    /// With `watch globals`, the trace tells of global `id`'s new value (and `old`, before).
    fn watch_global(&mut self, id: prodc_ir::GlobalId, old: Value) {
        if !self.watch.globals {
            return;
        }
        let Some(value) = self.fns.globals.borrow().get(id.index()).cloned() else { return };
        let name = self.program.globals.get(id.index()).map_or_else(String::new, |g| g.name.clone());
        self.trace.push(TraceEvent::Global { name, value, old });
    }

    /// Carries over what expressions keep between calls (globals, the `gensym` counter, the
    /// random generator) from a session of an earlier version of the same program.
    pub fn take_state_from(&mut self, other: &Session) {
        let theirs = other.fns.globals.borrow();
        for (o, t) in self.fns.globals.borrow_mut().iter_mut().zip(theirs.iter()) {
            *o = t.clone();
        }
        self.fns.focus.borrow_mut().clone_from(&other.fns.focus.borrow());
        self.take_settings_from(other);
    }

    /// Carries over what outlives the program itself from any earlier session: the `gensym`
    /// counter, the random generator and the settings of fact duplication and of resetting
    /// globals (what CLIPS's `(clear)` keeps).
    pub fn take_settings_from(&mut self, other: &Session) {
        self.fns.gensym.set(other.fns.gensym.get());
        self.fns.set_rng(other.fns.settled_rng().clone());
        self.fns.duplication.set(other.fns.duplication.get());
        self.fns.reset_globals.set(other.fns.reset_globals.get());
    }

    /// Sets the random generator to `other`'s, advanced by `draws` numbers: one for each
    /// activation made since, as CLIPS draws one for every activation it makes
    /// (`Network::queue`). For a session built again from an earlier one's facts, which makes
    /// again activations that CLIPS would have kept.
    pub fn continue_random_from(&mut self, other: &Session, draws: usize) {
        let mut rng = other.fns.settled_rng().clone();
        for _ in 0..draws {
            rng.next_number();
        }
        self.fns.set_rng(rng);
    }

    /// Asserts the facts of `other` (a session of an earlier version of the program) with
    /// their time tags, in order, and continues `other`'s tags: what CLIPS keeps when a
    /// construct is added to a running environment. `template` maps each fact's template to
    /// this program's (`None`: the fact is dropped). Returns the facts the program refused.
    pub fn carry_facts_from(
        &mut self,
        other: &Session,
        template: impl Fn(&Fact) -> Option<TemplateId>,
    ) -> Vec<EngineError> {
        let mut refused = Vec::new();
        for (_, fact) in other.facts() {
            let Some(t) = template(fact) else { continue };
            self.facts.skip_tags_to(fact.time_tag - 1);
            if let Err(e) = self.insert(t, fact.slots.clone()) {
                refused.push(e);
            }
        }
        self.facts.skip_tags_to(other.facts.last_tag());
        refused
    }

    /// Gives the activations on the agenda that `other`'s has too (the same rule, by `same`,
    /// with facts of the same time tags) the places they have there, and puts the others after
    /// them, as made since: for a session built again from `other`'s facts
    /// ([`Session::carry_facts_from`]), whose agenda is otherwise in the order the carried facts
    /// made it, not the order `other`'s changes did.
    pub fn keep_agenda_order_of(&mut self, other: &Session, same: impl Fn(RuleId) -> Option<RuleId>) {
        let places: std::collections::HashMap<(RuleId, Vec<u64>), network::Place> = other
            .net
            .activation_places(&other.facts)
            .into_iter()
            .map(|(rule, facts, place)| ((rule, facts.iter().map(|&f| other.facts.tag(f)).collect()), place))
            .collect();
        let facts = &self.facts;
        let place = |rule: RuleId, tok: &[FactId]| {
            let tags: Vec<u64> = tok.iter().map(|&f| facts.tag(f)).collect();
            places.get(&(same(rule)?, tags)).copied()
        };
        self.net.place_activations(place, other.net.stamp + 1, facts);
    }

    /// Orders the activations on the agenda as CLIPS makes them when the rules are defined one
    /// after the other: each rule's as a change of its own, after those of the rules defined
    /// before it (for a session just built from a program).
    pub fn order_as_defined(&mut self) {
        self.net.place_activations(|_, _| None, 0, &self.facts);
    }

    /// Takes the activations for which `fired` holds off the agenda as if they had fired
    /// (refraction): with [`Session::carry_facts_from`], a rebuilt session's agenda can be the
    /// old one's. `fired` sees the rule and the time tags of the activation's facts.
    pub fn refract_where(&mut self, fired: impl Fn(RuleId, &[u64]) -> bool) {
        let facts = &self.facts;
        self.net.refract_where(facts, |rule, tok| {
            let tags: Vec<u64> = tok.iter().map(|&f| facts.tag(f)).collect();
            fired(rule, &tags)
        });
    }

    /// Puts the matches of `rule` that already fired back on the agenda (CLIPS `refresh`).
    pub fn refresh(&mut self, rule: RuleId) -> Result<(), EngineError> {
        let terminal = self
            .rules
            .get(rule.index())
            .and_then(Option::as_ref)
            .ok_or(EngineError::UnknownRule(rule.0))?
            .net
            .terminal;
        self.net.stamp += 1;
        let ctx = Ctx { facts: &self.facts, fns: &self.fns };
        self.net.refresh(terminal, &ctx);
        self.flush_activations();
        Ok(())
    }

    /// The focus stack, top first (CLIPS modules; a `.rules` program has only `MAIN`).
    pub fn focus_stack(&self) -> Vec<ModuleId> {
        self.fns.focus.borrow().iter().rev().copied().collect()
    }

    /// Whether the focus stack is empty (`focus_stack` without the allocation: a host may ask
    /// after every firing).
    pub fn focus_is_empty(&self) -> bool {
        self.fns.focus.borrow().is_empty()
    }

    /// The module whose agenda the next firing takes from, as CLIPS chooses it: with an empty
    /// focus stack (and `push_main`), `MAIN` is focused first; modules with empty agendas are
    /// popped off the top. `None` when the stack runs empty.
    fn focus_top(&mut self, push_main: bool) -> Option<ModuleId> {
        if push_main && self.fns.focus.borrow().is_empty() {
            self.fns.push_focus(ModuleId::MAIN);
        }
        let found = loop {
            // Read first: the stack is not borrowed while the top is popped.
            let top = self.fns.focus.borrow().last().copied();
            match top {
                Some(top) if self.net.module_agenda_len(top) > 0 => break Some(top),
                Some(_) => {
                    self.fns.pop_focus_top();
                }
                None => break None,
            }
        };
        self.flush_focus();
        found
    }

    /// The focus stack's changes, into the trace (see `Functions::focus_changes`).
    fn flush_focus(&mut self) {
        let Some(changes) = self.fns.focus_changes.borrow_mut().as_mut().map(std::mem::take) else { return };
        let name = |m: ModuleId| self.program.module_name(m).to_string();
        for (pushed, module, other) in changes {
            self.trace.push(TraceEvent::Focus { module: name(module), pushed, other: other.map(name) });
        }
    }

    /// A global's current value.
    pub fn global(&self, id: prodc_ir::GlobalId) -> Option<Value> {
        self.fns.globals.borrow().get(id.index()).cloned()
    }

    fn install(&mut self, id: RuleId, rule: Rc<Rule>) -> Result<(), EngineError> {
        let ctx = Ctx { facts: &self.facts, fns: &self.fns };
        let net = self
            .net
            .add_rule(id, &rule, &self.program, &ctx)
            .map_err(|message| EngineError::Build { rule: rule.name.clone(), message })?;
        if self.rules.len() <= id.index() {
            self.rules.resize_with(id.index() + 1, || None);
        }
        self.rules[id.index()] = Some(RuleEntry { rule, net });
        self.flush_activations();
        self.after_change()
    }

    pub fn program(&self) -> &Arc<Program> {
        &self.program
    }

    /// Clears the working memory and the agenda, then asserts `program.facts` (CLIPS reset).
    /// Time tags start again from 1; ids of facts from before are invalid. Watched, it is done
    /// as CLIPS 6.30 does it, so that the trace is CLIPS's: the root's own matches go, then
    /// each fact, oldest first, each with its activations.
    pub fn reset(&mut self) -> Result<(), EngineError> {
        self.reset_with(&mut NullHost)
    }

    /// [`Session::reset`], the effects of the deffunctions that initial facts call (their
    /// `Fact::pre`) going to `host`.
    pub fn reset_with(&mut self, host: &mut dyn Host) -> Result<(), EngineError> {
        // CLIPS: the focus stack holds MAIN alone (auto-focus activations push above it),
        // first of all.
        while self.fns.pop_focus_top().is_some() {}
        self.fns.push_focus(ModuleId::MAIN);
        self.flush_focus();
        // The facts go one by one, oldest first, as in CLIPS: what they stop blocking activates
        // on the way (and draws a random number, as every activation does).
        self.net.begin_log_phase(false);
        self.net.unroot(&Ctx { facts: &self.facts, fns: &self.fns });
        self.flush_activations();
        let ids: Vec<FactId> = self.facts().map(|(id, _)| id).collect();
        for id in ids {
            self.retract_fact(id);
        }
        self.facts.clear();
        self.net.stamp += 1;
        let ctx = Ctx { facts: &self.facts, fns: &self.fns };
        self.net.clear(&ctx);
        self.flush_activations();
        if self.fns.reset_globals.get() {
            self.reset_globals()?;
        }
        let program = self.program.clone();
        for f in &program.facts {
            let mut slots = f.slots.clone();
            if !f.dynamic.is_empty() {
                let (mut frame, mut firing) = self.outside_rules("deffacts", &f.pre, &f.vars);
                // A rule's `(reset)` may be what runs this: it is in the firing still.
                let in_firing = self.in_firing;
                self.exec(&f.pre, &mut frame, &mut firing, host)?;
                self.in_firing = in_firing;
                for (slot, e) in &f.dynamic {
                    let value = eval::eval(e, &frame)
                        .map_err(|error| EngineError::Eval { rule: "deffacts".into(), error })?;
                    if let Some(v) = slots.get_mut(slot.index()) {
                        *v = value;
                    }
                }
            }
            self.validate(f.template, &slots)?;
            self.assert_fact(f.template, slots, None);
        }
        self.after_change()
    }

    fn template(&self, id: TemplateId) -> Result<&prodc_ir::Template, EngineError> {
        // Not `ok_or`: the error would be built (and dropped) on every call.
        match self.program.templates.get(id.index()) {
            Some(t) => Ok(t),
            None => Err(EngineError::UnknownTemplate(id.0)),
        }
    }

    fn validate(&self, template: TemplateId, slots: &[Value]) -> Result<(), EngineError> {
        self.validate_only(template, slots, u64::MAX)
    }

    /// `validate` of the slots in `mask` (bit i: slot i; slots past the 64th always count), in
    /// slot order: the first wrong slot is the one a full check reports when the others are
    /// known to be right.
    fn validate_only(&self, template: TemplateId, slots: &[Value], mask: u64) -> Result<(), EngineError> {
        let t = self.template(template)?;
        if t.slots.len() != slots.len() {
            return Err(EngineError::Arity {
                template: t.name.clone(),
                expected: t.slots.len(),
                got: slots.len(),
            });
        }
        let checked = t
            .slots
            .iter()
            .zip(slots)
            .enumerate()
            .filter(|(i, _)| mask.checked_shr(*i as u32).is_none_or(|m| m & 1 != 0));
        for (_, (def, v)) in checked {
            if !type_ok(def.ty, v, &self.program) {
                return Err(EngineError::SlotType {
                    template: t.name.clone(),
                    slot: def.name.clone(),
                    expected: def.ty,
                    got: v.ty(),
                });
            }
        }
        Ok(())
    }

    /// Asserts a fact. A fact equal to a live one is not asserted again: its id is returned
    /// (CLIPS duplicate policy); a logically supported fact asserted this way becomes
    /// unconditional.
    pub fn insert(&mut self, template: TemplateId, slots: Vec<Value>) -> Result<FactId, EngineError> {
        self.validate(template, &slots)?;
        let id = self.assert_fact(template, slots, None);
        self.after_change()?;
        Ok(id)
    }

    /// Changes slots of a fact in place: same id, new time tag; for matching it is a retract
    /// and an assert (refraction starts afresh). If the new contents equal another live fact,
    /// the modified fact is retracted instead (the assert half is a duplicate).
    pub fn modify(&mut self, fact: FactId, changes: &[(SlotId, Value)]) -> Result<(), EngineError> {
        let slots = self.changed_slots(fact, changes)?;
        self.modify_fact(fact, slots);
        self.after_change()
    }

    pub fn retract(&mut self, fact: FactId) -> Result<(), EngineError> {
        if self.facts.get(fact).is_none() {
            return Err(EngineError::UnknownFact(fact));
        }
        self.retract_fact(fact);
        self.after_change()
    }

    /// Modifies the fact of `template` (the oldest, if there are several), inserting it
    /// (defaults + changes) if there is none.
    pub fn rewrite(
        &mut self,
        template: TemplateId,
        changes: &[(SlotId, Value)],
    ) -> Result<FactId, EngineError> {
        let id = self.rewrite_fact(template, changes)?;
        self.after_change()?;
        Ok(id)
    }

    fn rewrite_fact(
        &mut self,
        template: TemplateId,
        changes: &[(SlotId, Value)],
    ) -> Result<FactId, EngineError> {
        match self.facts.oldest_of(template) {
            Some(id) => {
                let slots = self.changed_slots(id, changes)?;
                Ok(self.modify_fact(id, slots))
            }
            None => {
                let mut slots: Vec<Value> =
                    self.template(template)?.slots.iter().map(|s| s.default.clone()).collect();
                self.apply_changes(template, &mut slots, changes)?;
                self.validate(template, &slots)?;
                Ok(self.assert_fact(template, slots, None))
            }
        }
    }

    fn apply_changes(
        &self,
        template: TemplateId,
        slots: &mut [Value],
        changes: &[(SlotId, Value)],
    ) -> Result<(), EngineError> {
        for (slot, v) in changes {
            let Some(target) = slots.get_mut(slot.index()) else {
                return Err(EngineError::UnknownSlot {
                    template: self.template(template)?.name.clone(),
                    slot: slot.0,
                });
            };
            *target = v.clone();
        }
        Ok(())
    }

    /// The fact's slots with `changes` applied, type-checked, in the session's spare buffer
    /// (a modify then allocates nothing: the store hands the replaced slots back as the next
    /// buffer). Only the changed slots are checked: a live fact's slots were checked when it
    /// got them.
    fn changed_slots(
        &mut self,
        fact: FactId,
        changes: &[(SlotId, Value)],
    ) -> Result<Vec<Value>, EngineError> {
        let Some(f) = self.facts.fact(fact) else { return Err(EngineError::UnknownFact(fact)) };
        let mut slots = std::mem::take(&mut self.slot_buf);
        slots.clone_from(&f.slots);
        let template = f.template;
        self.check_changes(template, &mut slots, changes)?;
        Ok(slots)
    }

    /// Applies `changes` to `slots` (a fact of `template`), type-checked.
    fn check_changes(
        &self,
        template: TemplateId,
        slots: &mut [Value],
        changes: &[(SlotId, Value)],
    ) -> Result<(), EngineError> {
        self.apply_changes(template, slots, changes)?;
        // Usually all right: each changed slot checked on its own; only if one is wrong does
        // `validate_only` find the first wrong one in slot order, to report it.
        let t = self.template(template)?;
        let all_ok = t.slots.len() == slots.len()
            && changes.iter().all(|(s, _)| type_ok(t.slots[s.index()].ty, &slots[s.index()], &self.program));
        if !all_ok {
            let changed = changes.iter().fold(0u64, |m, (s, _)| m | 1u64.checked_shl(s.0).unwrap_or(0));
            self.validate_only(template, slots, changed)?;
        }
        Ok(())
    }

    fn view(&self, id: FactId) -> Option<FactView> {
        self.facts.fact(self.facts.owner(id)).map(|f| FactView {
            tag: f.time_tag,
            template: f.template,
            slots: f.slots.clone(),
        })
    }

    fn views(&self, template: TemplateId, slots: &[Value]) -> Vec<Value> {
        match self.program.templates.get(template.index()) {
            Some(t) if !t.views.is_empty() => t.view_values(slots),
            _ => Vec::new(),
        }
    }

    /// Asserts (or finds the duplicate of) a fact; `logical` is the supporting activation.
    /// With fact duplication on (CLIPS `set-fact-duplication`), an equal fact is asserted
    /// again as a fact of its own.
    fn assert_fact(&mut self, template: TemplateId, slots: Vec<Value>, logical: Option<u64>) -> FactId {
        let content = self.facts.content_key(template, &slots);
        let duplicate = match self.fns.duplication.get() {
            false => self.facts.find_duplicate(template, &slots, content, None),
            true => None,
        };
        if let Some(dup) = duplicate {
            if let Some(e) = self.facts.get_mut(dup) {
                match logical {
                    None => e.unconditional = true,
                    Some(serial) if !e.unconditional => {
                        e.support += 1;
                        self.net.supports.entry(serial).or_default().push(dup);
                    }
                    Some(_) => {}
                }
            }
            return dup;
        }
        self.net.stamp += 1;
        let views = self.views(template, &slots);
        let id = self.facts.add(template, slots, views, logical.is_none(), content);
        if let Some(serial) = logical {
            if let Some(e) = self.facts.get_mut(id) {
                e.support = 1;
            }
            self.net.supports.entry(serial).or_default().push(id);
        }
        if self.watch.facts || (self.watch.rules && self.in_firing) {
            let fact = self.view(id).expect("just asserted");
            self.trace.push(TraceEvent::Assert { fact, in_firing: self.in_firing });
        }
        let ctx = Ctx { facts: &self.facts, fns: &self.fns };
        self.net.begin_log_phase(true);
        self.net.add_fact(id, &ctx);
        self.add_splits(id);
        self.flush_activations();
        id
    }

    /// Makes the splits of fact `id` for its template's split templates and puts them in the
    /// network, each split template's in CLIPS's order.
    fn add_splits(&mut self, id: FactId) {
        let Some(fact) = self.facts.fact(id) else { return };
        if self.split_templates.get(fact.template.index()).is_none_or(Vec::is_empty) {
            return;
        }
        let (templates, slots) = (self.split_templates.clone(), fact.slots.clone());
        for &t in &templates[fact.template.index()] {
            let Some(template) = self.program.templates.get(t.index()) else { continue };
            for (i, views) in template.split_views(&slots).into_iter().enumerate() {
                let split = self.facts.add_split(t, id, i as u32, slots.clone(), views);
                self.net.add_fact(split, &Ctx { facts: &self.facts, fns: &self.fns });
            }
        }
    }

    /// Takes the splits of fact `id` out of the network and the store.
    fn drop_splits(&mut self, id: FactId) {
        let Some(e) = self.facts.get_mut(id) else { return };
        for split in std::mem::take(&mut e.splits) {
            self.net.remove_fact(split, &Ctx { facts: &self.facts, fns: &self.fns });
            self.facts.remove(split);
        }
    }

    fn retract_fact(&mut self, id: FactId) {
        if self.facts.get(id).is_none() {
            return;
        }
        self.net.stamp += 1;
        if self.watch.facts || (self.watch.rules && self.in_firing) {
            let fact = self.view(id).expect("live");
            self.trace.push(TraceEvent::Retract { fact, in_firing: self.in_firing });
        }
        self.net.begin_log_phase(false);
        self.drop_splits(id);
        let ctx = Ctx { facts: &self.facts, fns: &self.fns };
        self.net.remove_fact(id, &ctx);
        if let Some(entry) = self.facts.remove(id)
            && self.in_firing
            && self.modify_makes_new_fact
        {
            let fact = entry.fact;
            self.retired.push((id.to_bits(), fact.time_tag, fact.template, fact.slots));
        }
        self.flush_activations();
    }

    /// Returns the fact that holds the new contents (the duplicate, if there was one).
    fn modify_fact(&mut self, id: FactId, slots: Vec<Value>) -> FactId {
        let Some(entry) = self.facts.get(id) else { return id };
        let template = entry.fact.template;
        let content = self.facts.content_key(template, &slots);
        if let Some(dup) = self.facts.find_duplicate(template, &slots, content, Some(id)) {
            self.retract_fact(id);
            return dup;
        }
        let old_tag = entry.fact.time_tag;
        let tracing = self.watch.facts || (self.watch.rules && self.in_firing);
        let old_slots = if tracing { entry.fact.slots.clone() } else { Vec::new() };
        self.net.stamp += 1;
        let split = self.split_templates.get(template.index()).is_some_and(|t| !t.is_empty());
        let retract_phase = self.net.begin_log_phase(false);
        if split {
            self.drop_splits(id);
        }
        let ctx = Ctx { facts: &self.facts, fns: &self.fns };
        let views = self.views(template, &slots);
        match self.net.modify_in_place(id, &slots, &ctx) {
            ModifyPath::InPlace => {
                let old = self.facts.update(id, slots, views, content);
                self.retire(id, old_tag, template, old);
                self.net.reissue_activations(id, &Ctx { facts: &self.facts, fns: &self.fns });
            }
            ModifyPath::Rematch(found) => {
                self.net.remove_for_modify(id, &ctx);
                // The memberships were found without the views: reused only for a template
                // without any.
                let found = found.filter(|_| views.is_empty());
                let old = self.facts.update(id, slots, views, content);
                self.retire(id, old_tag, template, old);
                // CLIPS's modify is a retract, then an assert: what the assert makes is newer
                // than what the retract made (`not`s it unblocked).
                self.net.stamp += 1;
                self.net.begin_log_phase(true);
                let ctx = Ctx { facts: &self.facts, fns: &self.fns };
                match found {
                    Some(found) => self.net.add_fact_to(id, found, &ctx),
                    None => self.net.add_fact(id, &ctx),
                }
            }
        }
        if split {
            self.add_splits(id);
        }
        if tracing {
            let fact = self.view(id).expect("live");
            let retract_activations =
                self.net.activation_log.iter().filter(|c| c.phase == retract_phase).count();
            let in_firing = self.in_firing;
            self.trace.push(TraceEvent::Modify { fact, old_tag, old_slots, in_firing, retract_activations });
        }
        self.flush_activations();
        id
    }

    /// The slots a modify replaced: kept in `retired` while a firing runs with CLIPS's fact
    /// addresses, else the next modify's buffer.
    fn retire(&mut self, id: FactId, tag: u64, template: TemplateId, slots: Vec<Value>) {
        match self.in_firing && self.modify_makes_new_fact {
            true => self.retired.push((id.to_bits(), tag, template, slots)),
            false => self.slot_buf = slots,
        }
    }

    fn rule_name(&self, id: RuleId) -> String {
        self.rules
            .get(id.index())
            .and_then(Option::as_ref)
            .map_or_else(|| format!("#{}", id.0), |e| e.rule.name.clone())
    }

    fn flush_activations(&mut self) {
        self.flush_focus();
        if self.net.activation_log.is_empty() {
            return;
        }
        let mut log = std::mem::take(&mut self.net.activation_log);
        // Stable: what no order tells apart stays in the order it happened.
        log.sort_by(|a, b| (a.phase, &a.order).cmp(&(b.phase, &b.order)));
        for change in log {
            let (rule, rule_id) = (self.rule_name(change.rule), change.rule);
            let in_firing = self.in_firing;
            self.trace.push(if change.added {
                TraceEvent::Activate { rule, rule_id, tags: change.tags, in_firing }
            } else {
                TraceEvent::Deactivate { rule, rule_id, tags: change.tags, in_firing }
            });
        }
    }

    /// Truth maintenance, then the errors matching met: after every top-level change.
    fn after_change(&mut self) -> Result<(), EngineError> {
        self.flush_focus();
        // Depth first, as CLIPS: what a fact's retraction takes the support of goes before the
        // next fact of the same loss. Each loss in the order the supports were made (stable:
        // the facts of one support in the order it gave them).
        let mut pending: Vec<std::vec::IntoIter<(u64, FactId)>> = Vec::new();
        loop {
            let mut lost = std::mem::take(&mut self.net.lost_support);
            if !lost.is_empty() {
                lost.sort_by_key(|&(made, _)| made);
                pending.push(lost.into_iter());
            }
            let Some(next) = pending.last_mut() else { break };
            let Some((_, f)) = next.next() else {
                pending.pop();
                continue;
            };
            let Some(e) = self.facts.get_mut(f) else { continue };
            e.support = e.support.saturating_sub(1);
            if e.support == 0 && !e.unconditional {
                self.retract_fact(f);
            }
        }
        if self.net.errors.is_empty() {
            return Ok(());
        }
        let failures = std::mem::take(&mut self.net.errors)
            .into_iter()
            .map(|e| MatchFailure {
                rule: self.rule_name(e.rule),
                join_of_pattern: e.join_of_pattern,
                error: e.error,
            })
            .collect();
        Err(EngineError::Matching { failures, during: TOP_LEVEL.to_string() })
    }

    pub fn fact(&self, id: FactId) -> Option<&Fact> {
        self.facts.fact(id)
    }

    /// The live facts, in time-tag order.
    pub fn facts(&self) -> impl Iterator<Item = (FactId, &Fact)> {
        self.facts.iter()
    }

    pub fn fact_count(&self) -> usize {
        self.facts.len()
    }

    /// Registers the implementation of a program's `extern fn` (used in tests and actions).
    pub fn register_fn(
        &mut self,
        name: &str,
        f: impl Fn(&[Value]) -> Result<Value, String> + 'static,
    ) -> Result<(), EngineError> {
        let id = self
            .program
            .functions
            .iter()
            .position(|h| h.name == name)
            .ok_or_else(|| EngineError::UnknownFunction(name.to_string()))?;
        Rc::make_mut(&mut self.fns).by_id.insert(FnId(id as u32), Rc::new(f));
        Ok(())
    }

    pub fn set_strategy(&mut self, strategy: Strategy) {
        self.fns.strategy.set(strategy);
        self.net.set_strategy(strategy, &self.facts);
    }

    pub fn strategy(&self) -> Strategy {
        self.net.strategy
    }

    pub fn set_watch(&mut self, watch: Watch) {
        self.watch = watch;
        self.net.watch_activations = watch.activations;
        let mut changes = self.fns.focus_changes.borrow_mut();
        match watch.focus {
            true => *changes = Some(changes.take().unwrap_or_default()),
            false => *changes = None,
        }
    }

    pub fn take_trace(&mut self) -> Vec<TraceEvent> {
        std::mem::take(&mut self.trace)
    }

    /// Renders and clears the trace.
    pub fn take_trace_text(&mut self) -> String {
        let events = self.take_trace();
        render_trace(&events, &self.program)
    }

    /// The agenda, in firing order.
    pub fn agenda(&self) -> Vec<Activation> {
        self.net
            .agenda_entries(&self.facts)
            .into_iter()
            .map(|(rule, salience, tok)| Activation {
                rule,
                name: self.rule_name(rule),
                salience,
                facts: tok.iter().map(|&f| self.facts.owner(f)).collect(),
                tags: tok.iter().map(|&f| self.facts.tag(f)).collect(),
            })
            .collect()
    }

    /// How many activations are on the agenda.
    pub fn agenda_len(&self) -> usize {
        self.net.agenda_len()
    }

    /// Runs actions outside any rule, as a rule without facts would (a CLIPS command at the
    /// top level): `vars` variables, all unbound at first.
    pub fn exec_actions(
        &mut self,
        actions: &[Action],
        vars: &[prodc_ir::VarDef],
        host: &mut dyn Host,
    ) -> Result<bool, EngineError> {
        let (mut frame, mut firing) = self.outside_rules(TOP_LEVEL, actions, vars);
        let result = self.exec(actions, &mut frame, &mut firing, host);
        self.in_firing = false;
        result.map(|_| firing.halted)
    }

    /// The frame and the firing that `actions`, of variables `vars`, run in outside any rule,
    /// errors naming them `name`.
    fn outside_rules(&self, name: &str, actions: &[Action], vars: &[prodc_ir::VarDef]) -> (Frame, Firing) {
        let rule = Rc::new(Rule {
            name: name.into(),
            doc: None,
            salience: 0,
            task: None,
            table: None,
            vars: vars.to_vec(),
            conditions: Vec::new(),
            actions: actions.to_vec(),
            span: prodc_ir::Span::default(),
            module: prodc_ir::ModuleId::MAIN,
            auto_focus: false,
            logical_conditions: 0,
            specificity: 0,
        });
        let frame = Frame {
            values: smallvec::smallvec![None; vars.len()],
            fact_vars: smallvec::smallvec![None; vars.len()],
            fns: self.fns.clone(),
        };
        let firing = Firing { rule, token: TokenId::NONE, serial: 0, support: None, halted: false, depth: 0 };
        (frame, firing)
    }

    /// Every (rule, token) that matches now, fired or not, sorted: the conflict set without
    /// refraction. The differential test compares it with a naive matcher.
    pub fn conflict_set(&self) -> Vec<(RuleId, Vec<FactId>)> {
        let mut out: Vec<(RuleId, Vec<FactId>)> = self
            .rules
            .iter()
            .enumerate()
            .filter_map(|(i, e)| e.as_ref().map(|e| (RuleId(i as u32), e)))
            .flat_map(|(id, e)| {
                let owners = move |t: Tok| t.iter().map(|&f| self.facts.owner(f)).collect();
                self.net.terminal_tokens(e.net.terminal).into_iter().map(move |t| (id, owners(t)))
            })
            .collect();
        out.sort();
        out
    }

    /// Adds a rule to a running session; it sees the facts already asserted.
    pub fn add_rule(&mut self, rule: Rule) -> Result<RuleId, EngineError> {
        let id = RuleId(self.rules.len() as u32);
        self.install(id, Rc::new(rule))?;
        Ok(id)
    }

    /// Removes a rule: its activations go, and logical facts only it supported are retracted.
    pub fn remove_rule(&mut self, id: RuleId) -> Result<(), EngineError> {
        let entry =
            self.rules.get_mut(id.index()).and_then(Option::take).ok_or(EngineError::UnknownRule(id.0))?;
        self.net.remove_rule(&entry.net, &self.facts);
        // Names are looked up while flushing: keep the rule's name reachable until then.
        self.rules[id.index()] = Some(entry);
        self.flush_activations();
        self.rules[id.index()] = None;
        self.after_change()
    }

    pub fn rule(&self, id: RuleId) -> Option<&Rule> {
        self.rules.get(id.index()).and_then(Option::as_ref).map(|e| &*e.rule)
    }

    /// What the rule's part of the network holds (CLIPS `matches`).
    pub fn matches(&self, rule: RuleId) -> MatchesReport {
        let Some(entry) = self.rules.get(rule.index()).and_then(Option::as_ref) else {
            return MatchesReport {
                rule: format!("#{} (not in this session)", rule.0),
                patterns: Vec::new(),
                partial: Vec::new(),
                activations: Vec::new(),
            };
        };
        let tags = |toks: Vec<Tok>| {
            let mut v: Vec<Vec<u64>> =
                toks.iter().map(|t| t.iter().map(|&f| self.facts.tag(f)).collect()).collect();
            v.sort();
            v
        };
        let patterns = entry
            .net
            .patterns
            .iter()
            .map(|&(alpha, template, nested)| {
                let mut facts: Vec<u64> =
                    self.net.alpha_facts(alpha).iter().map(|&f| self.facts.tag(f)).collect();
                facts.sort();
                // A split template's pattern is on the template it splits.
                let split_of = |t: &prodc_ir::Template| t.segments.as_ref().map(|s| s.of);
                let template =
                    self.program.templates.get(template.index()).and_then(split_of).unwrap_or(template);
                PatternMatches {
                    template: self
                        .program
                        .templates
                        .get(template.index())
                        .map_or("?".into(), |t| t.name.clone()),
                    nested,
                    facts,
                }
            })
            .collect();
        let partial = entry.net.top_nodes.iter().map(|&n| tags(self.net.node_tokens(n))).collect();
        MatchesReport {
            rule: entry.rule.name.clone(),
            patterns,
            partial,
            activations: tags(self.net.pending(entry.net.terminal)),
        }
    }

    /// How many alpha memories and beta nodes (root and terminals included) the network has:
    /// what node sharing saves shows here.
    pub fn network_size(&self) -> (usize, usize) {
        (self.net.alpha_count(), self.net.node_count())
    }

    /// The built network as plain data (nodes with labels, edges), for drawing it.
    pub fn network_description(&self) -> NetworkDescription {
        self.net.describe(&self.program, &|id| self.rule_name(id))
    }

    /// How many times a node was activated (from the left or the right) since the session was
    /// made: with unlinking, an insert visits only nodes whose other side is non-empty.
    pub fn match_visits(&self) -> u64 {
        self.net.visits
    }

    /// Total firings since the session was made.
    pub fn fired(&self) -> u64 {
        self.fired
    }

    /// Match-select-act until the agenda is empty, a rule halts, or `limit` firings.
    ///
    /// Firings take from the agenda of the module on top of the focus stack. As in CLIPS, the
    /// next module is chosen after every firing, the limit notwithstanding (so a module whose
    /// agenda the last firing emptied is off the stack when `run` returns).
    pub fn run(&mut self, limit: Option<u64>, host: &mut dyn Host) -> Result<RunOutcome, EngineError> {
        let (mut fired, mut last) = (0, None);
        let mut top = self.focus_top(true);
        loop {
            if limit.is_some_and(|l| fired >= l) {
                return Ok(RunOutcome { fired, last, reason: StopReason::Limit });
            }
            let Some(module) = top else {
                return Ok(RunOutcome { fired, last, reason: StopReason::Empty });
            };
            let Some((rule, token, serial)) = self.net.pop(module, &self.facts) else {
                top = self.focus_top(false);
                continue;
            };
            fired += 1;
            self.fired += 1;
            last = Some(rule);
            let halted = self.fire(rule, token, serial, host);
            self.in_firing = false;
            top = self.focus_top(true);
            if halted.is_ok() {
                host.fired(self);
            }
            if halted? {
                return Ok(RunOutcome { fired, last, reason: StopReason::Halt });
            }
        }
    }

    fn fire(
        &mut self,
        rule_id: RuleId,
        token: TokenId,
        serial: u64,
        host: &mut dyn Host,
    ) -> Result<bool, EngineError> {
        let Some(entry) = self.rules.get(rule_id.index()).and_then(Option::as_ref) else {
            return Err(EngineError::UnknownRule(rule_id.0));
        };
        let rule = entry.rule.clone();
        // Read in place: the token stays in its terminal's memory (refraction).
        let tok = self.net.token_facts(token);
        // Built in place: the frame is a few hundred bytes inline, better not moved.
        let mut frame = Frame { values: VarValues::new(), fact_vars: FactVars::new(), fns: self.fns.clone() };
        // Pushes, not `resize` or `extend`: for a rule's few variables their set-up costs
        // more than the values.
        for _ in 0..rule.vars.len() {
            frame.values.push(None);
            frame.fact_vars.push(None);
        }
        for (v, loc) in entry.net.locs.iter().enumerate() {
            let Some(Loc { pos, slot }) = *loc else { continue };
            let Some(&fid) = tok.get(pos as usize) else { continue };
            match slot {
                None => frame.fact_vars[v] = Some((self.facts.owner(fid), self.facts.tag(fid))),
                Some(s) => frame.values[v] = self.facts.fact(fid).and_then(|f| f.slot(s).cloned()),
            }
        }
        if self.watch.rules {
            let facts = tok.iter().filter_map(|&f| self.view(f)).collect();
            let (cycle, name) = (self.fired, rule.name.clone());
            self.trace.push(TraceEvent::Fire { cycle, rule: name, rule_id, facts });
        }
        self.in_firing = true;
        let support = match rule.logical_conditions as usize {
            0 => None,
            k => entry.net.top_nodes.get(k - 1).and_then(|&node| self.net.support_serial(token, node)),
        };
        let mut firing = Firing { rule: rule.clone(), token, serial, support, halted: false, depth: 0 };
        self.retired.clear();
        // CLIPS's `return` in a rule's actions also pops the current focus.
        if let Flow::Return(_) = self.exec(&rule.actions, &mut frame, &mut firing, host)? {
            self.fns.pop_focus_top();
            self.flush_focus();
        }
        // The last retired fact's slots are the next modify's buffer (a modify per firing
        // then allocates nothing).
        if let Some(last) = self.retired.pop()
            && self.slot_buf.capacity() == 0
        {
            self.slot_buf = last.3;
        }
        self.retired.clear();
        Ok(firing.halted)
    }

    /// Runs actions in order; truth maintenance and matching errors are settled after each.
    fn exec(
        &mut self,
        actions: &[Action],
        frame: &mut Frame,
        firing: &mut Firing,
        host: &mut dyn Host,
    ) -> Result<Flow, EngineError> {
        for action in actions {
            let flow = self.exec_one(action, frame, firing, host)?;
            self.after_change().map_err(|e| match e {
                EngineError::Matching { failures, .. } => {
                    EngineError::Matching { failures, during: firing.rule.name.clone() }
                }
                e => e,
            })?;
            if !matches!(flow, Flow::Next) {
                return Ok(flow);
            }
        }
        Ok(Flow::Next)
    }

    /// Inlined into `exec`, its one caller: the call is most of a one-action firing's overhead.
    #[inline]
    fn exec_one(
        &mut self,
        action: &Action,
        frame: &mut Frame,
        firing: &mut Firing,
        host: &mut dyn Host,
    ) -> Result<Flow, EngineError> {
        let eval = |e: &Expr, frame: &Frame| eval::eval(e, frame);
        match action {
            Action::Insert { template, slots, logical, result } => {
                let values = self.slot_values(*template, slots, frame).map_err(|e| firing.slot_err(e))?;
                let stamp = self.net.stamp;
                let id = match *logical {
                    true => self.support_of(firing).map(|s| self.assert_fact(*template, values, Some(s))),
                    false => Some(self.assert_fact(*template, values, None)),
                };
                if let Some(var) = result {
                    let value = match id {
                        Some(id) => self.new_fact_value(id, stamp),
                        None => Value::Symbol(self.program.symbols.truth(false)),
                    };
                    set_var(frame, *var, value);
                }
            }
            // An address from before the fact's last modify names a fact CLIPS has retracted:
            // modifying it asserts the changed copy, as `duplicate` does.
            Action::Modify { fact, slots, of, result } if !self.is_current(frame, *fact) => {
                self.duplicate(*fact, slots, *of, *result, frame, firing)?;
            }
            Action::Modify { fact, slots, of, result } => {
                let id = match self.fact_var(frame, *fact, &firing.rule) {
                    Err(EngineError::NoFactIndex { index, .. }) => {
                        self.no_fact_index(index, *result, frame, host, &firing.rule)?;
                        return Ok(Flow::Next);
                    }
                    id => id?,
                };
                let template = self.facts.fact(id).map(|f| f.template).ok_or(EngineError::UnknownFact(id))?;
                let mut changes = Changes::new();
                self.changes_in(*of, template, slots, frame, firing, &mut changes)?;
                let new = self.changed_slots(id, &changes).map_err(|e| firing.action_err(e.to_string()))?;
                self.modify_fact(id, new);
                if let Some(var) = result {
                    let address = self.fact_address(id);
                    set_var(frame, *var, address);
                }
            }
            Action::Duplicate { fact, slots, of, result } => {
                match self.duplicate(*fact, slots, *of, *result, frame, firing) {
                    Err(EngineError::NoFactIndex { index, .. }) => {
                        self.no_fact_index(index, *result, frame, host, &firing.rule)?
                    }
                    done => done?,
                }
            }
            // An address from before a modify names a fact that is gone already.
            Action::Retract { fact } if !self.is_current(frame, *fact) => {}
            Action::Retract { fact } => {
                let id = self.fact_var(frame, *fact, &firing.rule)?;
                self.retract_fact(id);
            }
            Action::Rewrite { template, slots } => {
                let mut changes = Changes::new();
                self.changes(slots, frame, &mut changes).map_err(|e| firing.eval_err(e))?;
                self.rewrite_fact(*template, &changes).map_err(|e| firing.action_err(e.to_string()))?;
            }
            Action::Send { signal, to, args } => {
                let args = self.signal_args(*signal, args, frame).map_err(|e| firing.slot_err(e))?;
                self.effect(Effect::Send { signal: *signal, to: *to, args }, host, &firing.rule)?;
            }
            Action::Ack { signal, args } => {
                let args = self.signal_args(*signal, args, frame).map_err(|e| firing.slot_err(e))?;
                self.effect(Effect::Ack { signal: *signal, args }, host, &firing.rule)?;
            }
            Action::Post { signal, args } => {
                let args = self.signal_args(*signal, args, frame).map_err(|e| firing.slot_err(e))?;
                self.effect(Effect::Post { signal: *signal, args }, host, &firing.rule)?;
            }
            Action::Set { var, value } => {
                let value = eval(value, frame).map_err(|e| firing.eval_err(e))?;
                self.effect(Effect::Set { var: *var, value }, host, &firing.rule)?;
            }
            Action::Call { func, args } => {
                let mut values = prodc_ir::eval::CallArgs::new();
                // A loop, not `collect` into a `Result`: that pushes through an adapter that
                // costs more than the evaluation.
                for e in args {
                    values.push(eval(e, frame).map_err(|e| firing.eval_err(e))?);
                }
                let args = values;
                self.effect(Effect::Call { func: *func, args }, host, &firing.rule)?;
            }
            Action::Print { parts } => {
                let mut text = String::new();
                for p in parts {
                    match eval(p, frame).map_err(|e| firing.eval_err(e))? {
                        Value::Str(s) => text.push_str(&s),
                        v => text.push_str(&v.display(&*self.program).to_string()),
                    }
                }
                self.effect(Effect::Print(text), host, &firing.rule)?;
            }
            Action::Write { router, parts } => self.write(router, parts, frame, firing, host)?,
            // An error, so that it unwinds every loop and procedure the firing is in.
            Action::Exit => return Err(EngineError::Exit { rule: firing.rule.name.clone() }),
            Action::Reset => self.reset_with(host)?,
            Action::Halt => {
                firing.halted = true;
                if self.watch.rules {
                    self.trace.push(TraceEvent::Halt);
                }
            }
            Action::Bind { var, value } => {
                let value = eval(value, frame).map_err(|e| firing.eval_err(e))?;
                let slot = frame
                    .values
                    .get_mut(var.index())
                    .ok_or_else(|| firing.action_err(format!("variable #{} is not declared", var.0)))?;
                *slot = Some(value);
            }
            Action::SetGlobal { global, value } => {
                let value = eval(value, frame).map_err(|e| firing.eval_err(e))?;
                let mut globals = self.fns.globals.borrow_mut();
                let slot = globals
                    .get_mut(global.index())
                    .ok_or_else(|| firing.action_err(format!("global #{} is not declared", global.0)))?;
                let old = std::mem::replace(slot, value);
                drop(globals);
                self.watch_global(*global, old);
            }
            Action::If { cond, then, otherwise } => {
                let holds = eval::eval_bool(cond, frame).map_err(|e| firing.eval_err(e))?;
                return self.exec(if holds { then } else { otherwise }, frame, firing, host);
            }
            Action::While { pre, cond, body } => loop {
                if let flow @ (Flow::Return(_) | Flow::Break) = self.exec(pre, frame, firing, host)? {
                    return Ok(if let Flow::Return(v) = flow { Flow::Return(v) } else { Flow::Next });
                }
                if !eval::eval_bool(cond, frame).map_err(|e| firing.eval_err(e))? {
                    break;
                }
                match self.exec(body, frame, firing, host)? {
                    Flow::Next => {}
                    Flow::Break => break,
                    flow @ Flow::Return(_) => return Ok(flow),
                }
            },
            Action::ForEach { var, index, list, body } => {
                let items = match eval(list, frame).map_err(|e| firing.eval_err(e))? {
                    Value::Multi(items) => items,
                    _ => return Err(firing.eval_err(EvalError::Type("progn$ over a non-multifield"))),
                };
                for (i, item) in items.iter().enumerate() {
                    frame.values[var.index()] = Some(item.clone());
                    if let Some(ix) = index {
                        frame.values[ix.index()] = Some(Value::Int(i as i64 + 1));
                    }
                    match self.exec(body, frame, firing, host)? {
                        Flow::Next => {}
                        Flow::Break => break,
                        flow @ Flow::Return(_) => return Ok(flow),
                    }
                }
            }
            Action::Break => return Ok(Flow::Break),
            Action::Return(value) => {
                let value =
                    value.as_ref().map(|e| eval(e, frame)).transpose().map_err(|e| firing.eval_err(e))?;
                return Ok(Flow::Return(value));
            }
            Action::CallProc { proc, args, result } => {
                let args = self.values(args, frame).map_err(|e| firing.eval_err(e))?;
                let value = self.call_proc(*proc, args, firing, host)?;
                if let Some(var) = result {
                    frame.values[var.index()] = Some(value);
                }
            }
            Action::FactQuery { query, args, result } => {
                let args = self.values(args, frame).map_err(|e| firing.eval_err(e))?;
                // A fact index that names no fact: `fact-slot-value` and `fact-slot-names` say
                // so, as CLIPS's do, and the answer is `FALSE`.
                if matches!(query, FactQuery::SlotValue | FactQuery::SlotNames)
                    && let Some(index @ Value::Int(i)) = args.first()
                    && self.fact_named(index).is_none()
                {
                    self.no_fact_index(*i, None, frame, host, &firing.rule)?;
                }
                let value = self.fact_query(*query, &args).map_err(|m| firing.action_err(m))?;
                set_var(frame, *result, value);
            }
            Action::Sort { items, a, b, pre, swap, result } => {
                let order = SortOrder { a: *a, b: *b, pre, swap };
                self.sort(items, &order, *result, frame, firing, host)?;
            }
            Action::FactSet { kind, members, pre, query, body, result } => {
                let set = FactSet { kind: *kind, members, pre, query, body, result: *result };
                let saved = self.query_facts.len();
                self.facts.begin_query();
                let flow = self.fact_set(&set, frame, firing, host);
                self.facts.end_query();
                self.query_facts.truncate(saved);
                if let flow @ Flow::Return(_) = flow? {
                    return Ok(flow);
                }
            }
        }
        Ok(Flow::Next)
    }

    /// Runs `Action::FactSet` (see there): the sets' members are found with a cursor per member
    /// (its template's place in its list, the key of its last fact), the first member's
    /// outermost.
    #[inline(never)]
    fn fact_set(
        &mut self,
        set: &FactSet,
        frame: &mut Frame,
        firing: &mut Firing,
        host: &mut dyn Host,
    ) -> Result<Flow, EngineError> {
        let truth = |s: &Session, b: bool| Value::Symbol(s.program.symbols.truth(b));
        set_var(frame, set.result, truth(self, false));
        // The members' facts as found, of the set being run on (the caller drops them).
        let kept_from = self.query_facts.len();
        let mut found: Vec<Value> = Vec::new();
        let mut cursors = vec![(0usize, 0u64); set.members.len()];
        let mut depth = 0;
        loop {
            let (var, templates) = &set.members[depth];
            let (place, key) = &mut cursors[depth];
            let next = loop {
                let Some(&template) = templates.get(*place) else { break None };
                match self.facts.template_fact_after(template, *key) {
                    Some((k, id)) => {
                        *key = k;
                        break Some(id);
                    }
                    None => (*place, *key) = (*place + 1, 0),
                }
            };
            let Some(id) = next else {
                if depth == 0 {
                    break;
                }
                depth -= 1;
                continue;
            };
            set_var(frame, *var, self.fact_address(id));
            if depth + 1 < set.members.len() {
                depth += 1;
                cursors[depth] = (0, 0);
                continue;
            }
            if let flow @ Flow::Return(_) = self.exec(set.pre, frame, firing, host)? {
                return Ok(flow);
            }
            if !eval::eval_bool(set.query, frame).map_err(|e| firing.eval_err(e))? {
                continue;
            }
            match set.kind {
                FactSetKind::Do | FactSetKind::DoAll => {
                    self.keep_query_facts(set, frame, kept_from);
                    match self.exec(set.body, frame, firing, host)? {
                        Flow::Next if set.kind == FactSetKind::DoAll => {}
                        Flow::Next | Flow::Break => break,
                        flow @ Flow::Return(_) => return Ok(flow),
                    }
                }
                _ => {
                    for (v, _) in set.members {
                        found.push(frame.var(*v).map_err(|e| firing.eval_err(e))?);
                    }
                    if matches!(set.kind, FactSetKind::Any | FactSetKind::Find) {
                        break;
                    }
                }
            }
        }
        let value = match set.kind {
            FactSetKind::Any => truth(self, !found.is_empty()),
            FactSetKind::Find | FactSetKind::FindAll => Value::Multi(found.into()),
            FactSetKind::Do | FactSetKind::DoAll => return Ok(Flow::Next),
            FactSetKind::DelayedDoAll => {
                for facts in found.chunks(set.members.len()) {
                    for ((var, _), fact) in set.members.iter().zip(facts) {
                        set_var(frame, *var, fact.clone());
                    }
                    self.keep_query_facts(set, frame, kept_from);
                    match self.exec(set.body, frame, firing, host)? {
                        Flow::Next => {}
                        Flow::Break => break,
                        flow @ Flow::Return(_) => return Ok(flow),
                    }
                }
                return Ok(Flow::Next);
            }
        };
        set_var(frame, set.result, value);
        Ok(Flow::Next)
    }

    /// `(printout router parts...)`: CLIPS prints each part as it is evaluated, so a part that
    /// fails leaves those before it printed. Out of line: `exec_one` stays small.
    #[inline(never)]
    fn write(
        &mut self,
        router: &Expr,
        parts: &[Expr],
        frame: &Frame,
        firing: &Firing,
        host: &mut dyn Host,
    ) -> Result<(), EngineError> {
        let router = match eval::eval(router, frame).map_err(|e| firing.eval_err(e))? {
            Value::Symbol(s) => self.program.symbols.name(s).to_string(),
            Value::Str(s) => s.to_string(),
            other => other.display(&*self.program).to_string(),
        };
        let mut values = Vec::with_capacity(parts.len());
        let mut failed = None;
        for p in parts {
            match eval::eval(p, frame) {
                // `(printout t (expand$ ?m))` prints the elements, one after the other.
                Ok(v) => eval::push_argument(&mut values, p, v),
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        if failed.is_none() || !values.is_empty() {
            self.effect(Effect::Write { router, parts: values }, host, &firing.rule)?;
        }
        match failed {
            Some(e) => Err(firing.eval_err(e)),
            None => Ok(()),
        }
    }

    /// `Action::Sort`: `items`' value (a multifield, or one value) sorted into `result`.
    #[inline(never)]
    fn sort(
        &mut self,
        items: &Expr,
        order: &SortOrder,
        result: VarId,
        frame: &mut Frame,
        firing: &mut Firing,
        host: &mut dyn Host,
    ) -> Result<(), EngineError> {
        let items = match eval::eval(items, frame).map_err(|e| firing.eval_err(e))? {
            Value::Multi(items) => items.to_vec(),
            item => vec![item],
        };
        let sorted = self.merge_sort(items, order, frame, firing, host)?;
        set_var(frame, result, Value::Multi(sorted.into()));
        Ok(())
    }

    /// `items` sorted as CLIPS's `sort` sorts them: a stable top-down merge sort, the left half
    /// the larger, which takes the right item first only when `order` swaps the two.
    fn merge_sort(
        &mut self,
        mut items: Vec<Value>,
        order: &SortOrder,
        frame: &mut Frame,
        firing: &mut Firing,
        host: &mut dyn Host,
    ) -> Result<Vec<Value>, EngineError> {
        if items.len() < 2 {
            return Ok(items);
        }
        let right = items.split_off(items.len().div_ceil(2));
        let left = self.merge_sort(items, order, frame, firing, host)?;
        let right = self.merge_sort(right, order, frame, firing, host)?;
        let mut merged = Vec::with_capacity(left.len() + right.len());
        let (mut left, mut right) = (left.into_iter().peekable(), right.into_iter().peekable());
        while let (Some(l), Some(r)) = (left.peek(), right.peek()) {
            set_var(frame, order.a, l.clone());
            set_var(frame, order.b, r.clone());
            // The calls the comparison needs (a deffunction's): they cannot return or break.
            self.exec(order.pre, frame, firing, host)?;
            let swap = eval::eval_bool(order.swap, frame).map_err(|e| firing.eval_err(e))?;
            merged.extend(if swap { right.next() } else { left.next() });
        }
        merged.extend(left.chain(right));
        Ok(merged)
    }

    /// Records the slots of the set's facts as they are now (see `query_facts`), one entry per
    /// member from `from` on. A member still bound to the fact it had keeps its entry: that fact
    /// was found before the actions run on the previous set changed it.
    fn keep_query_facts(&mut self, set: &FactSet, frame: &Frame, from: usize) {
        let none = (0, 0, TemplateId(0), Vec::new()); // tag 0: no fact's
        self.query_facts.resize(from + set.members.len(), none);
        for (i, (var, _)) in set.members.iter().enumerate() {
            if let Some(Some(Value::Fact(bits, tag))) = frame.values.get(var.index())
                && (self.query_facts[from + i].0, self.query_facts[from + i].1) != (*bits, *tag)
                && let Some(fact) = self.facts.fact(FactId::from_bits(*bits))
            {
                self.query_facts[from + i] = (*bits, *tag, fact.template, fact.slots.clone());
            }
        }
    }

    /// `(duplicate ?f ...)`: the fact's copy with changed slots, asserted; `result` gets its
    /// address, or `FALSE` when an equal fact existed.
    fn duplicate(
        &mut self,
        fact: VarId,
        slots: &[(SlotId, Expr)],
        of: Option<TemplateId>,
        result: Option<VarId>,
        frame: &mut Frame,
        firing: &Firing,
    ) -> Result<(), EngineError> {
        // A fact this firing retracted or modified away is copied as it was.
        let (template, new) = match self.retired_fact(frame, fact) {
            Some((template, old)) => {
                let mut new = old.to_vec();
                let mut changes = Changes::new();
                self.changes_in(of, template, slots, frame, firing, &mut changes)?;
                self.check_changes(template, &mut new, &changes)
                    .map_err(|e| firing.action_err(e.to_string()))?;
                (template, new)
            }
            None => {
                let id = self.fact_var(frame, fact, &firing.rule)?;
                let template = self.facts.fact(id).map(|f| f.template).ok_or(EngineError::UnknownFact(id))?;
                let mut changes = Changes::new();
                self.changes_in(of, template, slots, frame, firing, &mut changes)?;
                (template, self.changed_slots(id, &changes).map_err(|e| firing.action_err(e.to_string()))?)
            }
        };
        let stamp = self.net.stamp;
        let copy = self.assert_fact(template, new, None);
        if let Some(var) = result {
            let value = self.new_fact_value(copy, stamp);
            set_var(frame, var, value);
        }
        Ok(())
    }

    /// The template and slots, as they were, of the fact variable `var` names if this firing
    /// retracted or modified it away (`retired`).
    fn retired_fact(&self, frame: &Frame, var: VarId) -> Option<(TemplateId, &[Value])> {
        let bound = frame.fact_vars.get(var.index()).copied().flatten().map(|(id, tag)| (id.to_bits(), tag));
        let held = match frame.values.get(var.index()) {
            Some(Some(Value::Fact(bits, tag))) => Some((*bits, *tag)),
            _ => None,
        };
        let (bits, tag) = bound.or(held)?;
        let k = self.retired.iter().rev().find(|k| k.0 == bits && k.1 == tag)?;
        Some((k.2, &k.3))
    }

    /// The live fact a value names: its address, or its CLIPS index (`f-N`, an int).
    fn fact_named(&self, v: &Value) -> Option<FactId> {
        match *v {
            Value::Fact(bits, _) => Some(FactId::from_bits(bits)).filter(|&id| self.facts.get(id).is_some()),
            // Time tags are indices + 1 (`f-0` is tag 1).
            Value::Int(i) => {
                i.checked_add(1).and_then(|t| u64::try_from(t).ok()).and_then(|t| self.facts.with_tag(t))
            }
            _ => None,
        }
    }

    /// The template and slots of the fact `v` names: a live fact, or with `as_found`, a
    /// fact-set query's member as its set found it (`query_facts`), which CLIPS still reads
    /// once it is gone.
    fn fact_contents(&self, v: &Value, as_found: bool) -> Option<(TemplateId, &[Value])> {
        if let Value::Fact(bits, tag) = *v
            && as_found
            && let Some(k) = self.query_facts.iter().rev().find(|k| k.0 == bits && k.1 == tag)
            && self.facts.fact(FactId::from_bits(bits)).is_none_or(|f| f.time_tag != tag)
        {
            return Some((k.2, &k.3));
        }
        let fact = self.fact_named(v).and_then(|id| self.facts.fact(id))?;
        // An address from before a modify names a fact CLIPS has retracted.
        if let Value::Fact(_, tag) = *v
            && self.modify_makes_new_fact
            && fact.time_tag != tag
        {
            return None;
        }
        Some((fact.template, &fact.slots[..]))
    }

    /// Answers `Action::FactQuery` of `args[0]`'s fact (`FALSE` if there is none).
    fn fact_query(&self, query: FactQuery, args: &[Value]) -> Result<Value, String> {
        let symbols = &self.program.symbols;
        let no = Value::Symbol(symbols.truth(false));
        let as_found = query == FactQuery::MemberSlot;
        let Some((template, slots)) = args.first().and_then(|v| self.fact_contents(v, as_found)) else {
            return Ok(no);
        };
        let template = &self.program.templates[template.index()];
        let name = |s: &str| Value::Symbol(symbols.intern(s));
        Ok(match query {
            FactQuery::Exists => Value::Symbol(symbols.truth(true)),
            FactQuery::Relation => name(&template.name),
            FactQuery::SlotNames => Value::Multi(template.slots.iter().map(|s| name(&s.name)).collect()),
            FactQuery::SlotValue | FactQuery::MemberSlot => {
                let slot = match args.get(1) {
                    Some(Value::Symbol(s)) => symbols.name(*s).to_string(),
                    Some(Value::Str(s)) => s.to_string(),
                    _ => return Err("fact-slot-value expects a slot name".into()),
                };
                match template.slot_by_name(&slot).and_then(|s| slots.get(s.index())) {
                    Some(v) => v.clone(),
                    None => {
                        return Err(format!(
                            "Invalid slot {slot} not defined in corresponding deftemplate {}.",
                            template.name
                        ));
                    }
                }
            }
        })
    }

    /// Runs a procedure in a frame of its own; its value is what it returns, else `FALSE`.
    fn call_proc(
        &mut self,
        id: prodc_ir::ProcId,
        mut args: Vec<Value>,
        firing: &mut Firing,
        host: &mut dyn Host,
    ) -> Result<Value, EngineError> {
        let program = self.program.clone();
        let proc = program
            .procedures
            .get(id.index())
            .ok_or_else(|| firing.action_err(format!("unknown procedure #{}", id.0)))?;
        let params = proc.params as usize;
        if args.len() < params || (proc.rest.is_none() && args.len() > params) {
            return Err(firing.action_err(format!(
                "function `{}` expects {}{} argument(s), got {}",
                proc.name,
                if proc.rest.is_some() { "at least " } else { "" },
                params,
                args.len()
            )));
        }
        if firing.depth >= MAX_CALL_DEPTH {
            return Err(firing.action_err(format!("function `{}` recursed too deep", proc.name)));
        }
        let mut values: VarValues = smallvec::smallvec![None; proc.vars.len()];
        if let Some(rest) = proc.rest {
            // CLIPS spreads multifield arguments into the wildcard parameter's list.
            let mut items = Vec::new();
            for v in args.split_off(params) {
                match v {
                    Value::Multi(more) => items.extend(more.iter().cloned()),
                    v => items.push(v),
                }
            }
            values[rest.index()] = Some(Value::Multi(items.into()));
        }
        for (i, v) in args.into_iter().enumerate() {
            values[i] = Some(v);
        }
        let mut frame = Frame { values, fact_vars: FactVars::new(), fns: self.fns.clone() };
        firing.depth += 1;
        let flow = self.exec(&proc.body, &mut frame, firing, host).map_err(|e| match e {
            EngineError::Exit { .. } => e,
            e => EngineError::InProcedure { procedure: proc.name.clone(), error: Box::new(e) },
        });
        firing.depth -= 1;
        // Without a value to return, a function gives CLIPS's "void", which prints as nothing.
        Ok(match flow? {
            Flow::Return(Some(v)) => v,
            _ => Value::Str(Arc::from("")),
        })
    }

    /// The values of a call's arguments (a procedure's, a fact query's), `expand$` ones spread.
    fn values(&self, exprs: &[Expr], frame: &Frame) -> Result<Vec<Value>, EvalError> {
        eval::spread_args(exprs, frame)
    }

    /// The serial that keys the support of the firing's logical inserts: the activation's, or
    /// that of the partial match of its `logical` CEs. `None` when that is already gone (the
    /// RHS retracted one of its facts): it supports nothing. A fact of the activation's past
    /// its `logical` CEs may go: the support stays, as in CLIPS.
    fn support_of(&self, firing: &Firing) -> Option<u64> {
        let (token, serial) = firing.support.unwrap_or((firing.token, firing.serial));
        self.net.activation_alive(token, serial).then_some(serial)
    }

    fn fact_address(&self, id: FactId) -> Value {
        Value::Fact(id.to_bits(), self.facts.tag(id))
    }

    /// CLIPS's value of an `assert` or `duplicate` that ran at `stamp`: the fact's address if
    /// it is new (a new fact moves the stamp), `FALSE` if an equal fact existed.
    fn new_fact_value(&self, id: FactId, stamp: u64) -> Value {
        match self.net.stamp != stamp {
            true => self.fact_address(id),
            false => Value::Symbol(self.program.symbols.truth(false)),
        }
    }

    /// CLIPS's view of a modify: the fact is retracted and a new one asserted, so an address
    /// taken before names a retracted fact (modifying it asserts the changed copy, retracting
    /// it does nothing). Off by default: the fact keeps its identity.
    pub fn set_modify_makes_new_fact(&mut self, on: bool) {
        self.modify_makes_new_fact = on;
    }

    /// Whether fact variable `var` names its fact as it is now: always, unless modifies make
    /// new facts and this address is from before one (the fact's tag then differs from the
    /// one the address was taken with).
    fn is_current(&self, frame: &Frame, var: VarId) -> bool {
        if !self.modify_makes_new_fact {
            return true;
        }
        let bound = frame.fact_vars.get(var.index()).copied().flatten();
        let held = match frame.values.get(var.index()) {
            Some(Some(Value::Fact(bits, tag))) => Some((FactId::from_bits(*bits), *tag)),
            _ => None,
        };
        // A fact retracted since (by this firing, or modified away) is not current either: CLIPS
        // ignores its retraction and makes its modify a duplicate.
        bound.or(held).is_none_or(|(id, tag)| self.facts.fact(id).is_some_and(|f| f.time_tag == tag))
    }

    /// The fact a variable names: bound by a pattern (`?f <- ...`), or holding a fact address.
    fn fact_var(&self, frame: &Frame, var: VarId, rule: &Rule) -> Result<FactId, EngineError> {
        let bound = frame.fact_vars.get(var.index()).copied().flatten().map(|(id, _)| id);
        let held = match frame.values.get(var.index()) {
            Some(Some(Value::Fact(bits, _))) => Some(FactId::from_bits(*bits)),
            // A fact index (`(modify 3 ...)`): the live fact of that index, or CLIPS's error.
            Some(Some(index @ Value::Int(i))) => match self.fact_named(index) {
                Some(id) => Some(id),
                None => return Err(EngineError::NoFactIndex { rule: rule.name.clone(), index: *i }),
            },
            _ => None,
        };
        let id = bound.or(held).ok_or_else(|| EngineError::Action {
            rule: rule.name.clone(),
            message: format!("variable #{} is not a fact variable", var.0),
        })?;
        if self.facts.get(id).is_none() {
            return Err(EngineError::Action {
                rule: rule.name.clone(),
                message: format!(
                    "fact ?{} was retracted earlier in this firing",
                    rule.vars.get(var.index()).map_or("?", |d| d.name.as_str())
                ),
            });
        }
        Ok(id)
    }

    /// Says on `werror` that no fact has CLIPS index `index`, as CLIPS's fact functions do
    /// where they go on (`modify`, `duplicate`, `fact-slot-value`), their value, into
    /// `result`, `FALSE`.
    fn no_fact_index(
        &mut self,
        index: i64,
        result: Option<VarId>,
        frame: &mut Frame,
        host: &mut dyn Host,
        rule: &Rule,
    ) -> Result<(), EngineError> {
        if let Some(var) = result {
            set_var(frame, var, Value::Symbol(self.program.symbols.truth(false)));
        }
        let text = format!("[PRNTUTIL1] Unable to find fact f-{index}.\n");
        self.effect(
            Effect::Write { router: "werror".into(), parts: vec![Value::Str(text.into())] },
            host,
            rule,
        )
    }

    /// The changes `slots` of a `modify` / `duplicate` of a fact of `template`, evaluated into
    /// `out` (filled in place: returned, the inline vector was copied at each level). Slots
    /// numbered in another template (`Action::Modify::of`) are found by name in `template`
    /// first, as CLIPS checks them before it evaluates a value: an error names the first one
    /// not there.
    fn changes_in(
        &self,
        of: Option<TemplateId>,
        template: TemplateId,
        slots: &[(SlotId, Expr)],
        frame: &Frame,
        firing: &Firing,
        out: &mut Changes,
    ) -> Result<(), EngineError> {
        let Some(of) = of.filter(|&t| t != template) else {
            return self.changes(slots, frame, out).map_err(|e| firing.eval_err(e));
        };
        let (from, to) = (self.template(of)?, self.template(template)?);
        let mut renumbered: smallvec::SmallVec<[SlotId; 4]> = smallvec::SmallVec::new();
        for (slot, _) in slots {
            let Some(name) = from.slots.get(slot.index()).map(|s| &s.name) else {
                return Err(EngineError::UnknownSlot { template: from.name.clone(), slot: slot.0 });
            };
            renumbered.push(to.slot_by_name(name).ok_or_else(|| EngineError::NoSuchSlot {
                rule: firing.rule.name.clone(),
                template: to.name.clone(),
                slot: name.clone(),
            })?);
        }
        self.changes(slots, frame, out).map_err(|e| firing.eval_err(e))?;
        for ((slot, _), new) in out.iter_mut().zip(renumbered) {
            *slot = new;
        }
        Ok(())
    }

    /// A modify's or rewrite's slot changes, evaluated into `out`; inline for up to four (no
    /// allocation per action).
    fn changes(&self, slots: &[(SlotId, Expr)], env: &Frame, out: &mut Changes) -> Result<(), EvalError> {
        // A loop, not `collect` into a `Result` (see `Action::Call`).
        for (s, e) in slots {
            out.push((*s, eval::eval(e, env)?));
        }
        Ok(())
    }

    /// A template's defaults overridden by the action's slot expressions, type-checked.
    /// `Err(Ok(_))` is an evaluation error, `Err(Err(_))` a malformed action.
    fn slot_values(
        &self,
        template: TemplateId,
        slots: &[(SlotId, Expr)],
        env: &Frame,
    ) -> Result<Vec<Value>, Result<EvalError, String>> {
        let t = self.template(template).map_err(|e| Err(e.to_string()))?;
        let mut values: Vec<Value> = t.slots.iter().map(|s| s.default.clone()).collect();
        for (slot, e) in slots {
            let v = eval::eval(e, env).map_err(Ok)?;
            let target = values
                .get_mut(slot.index())
                .ok_or_else(|| Err(format!("template `{}` has no slot #{}", t.name, slot.0)))?;
            *target = v;
        }
        self.validate(template, &values).map_err(|e| Err(e.to_string()))?;
        Ok(values)
    }

    /// Every field of the signal, defaults filled in, in field order.
    fn signal_args(
        &self,
        signal: SignalId,
        args: &[(FieldId, Expr)],
        env: &Frame,
    ) -> Result<Vec<Value>, Result<EvalError, String>> {
        let sig = self
            .program
            .signals
            .get(signal.index())
            .ok_or_else(|| Err(format!("unknown signal #{}", signal.0)))?;
        let mut values: Vec<Value> = sig.fields.iter().map(|f| f.default.clone()).collect();
        for (field, e) in args {
            let v = eval::eval(e, env).map_err(Ok)?;
            let target = values
                .get_mut(field.index())
                .ok_or_else(|| Err(format!("signal `{}` has no field #{}", sig.name, field.0)))?;
            *target = v;
        }
        Ok(values)
    }

    fn effect(&mut self, effect: Effect, host: &mut dyn Host, rule: &Rule) -> Result<(), EngineError> {
        if self.watch.rules {
            self.trace.push(TraceEvent::Effect { effect: effect.clone() });
        }
        host.effect(effect).map_err(|message| EngineError::Host { rule: rule.name.clone(), message })
    }
}
