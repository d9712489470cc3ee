//! A small builder for IR programs, so the runtime's tests can be written before the parser
//! exists. Declare signals, templates and tasks first (in any order among themselves), then the
//! bodies: names resolve when a body is built; state targets resolve in `build`.
#![allow(dead_code)] // Each test file uses a different part of it.

use std::collections::BTreeSet;
use std::sync::Arc;

use prodc_ir::eval::Effect;
use prodc_ir::{
    Action, BinOp, Expr, FieldDef, FieldId, Handler, Level, Program, RestartPolicy, Signal, SignalId,
    SignalKind, SlotDef, SlotId, Span, State, StateId, Task, TaskId, TaskVar, TaskVarId, Template,
    TemplateId, Transition, Trigger, Type, Value,
};
use prodc_runtime::{EffectSink, Firing, ProductionSystem};

#[derive(Default)]
pub struct Builder {
    p: Program,
    /// (task, state, transition index, target name), resolved in `build`.
    targets: Vec<(TaskId, usize, usize, String)>,
    initial: Vec<(TaskId, String)>,
}

pub fn c(v: Value) -> Expr {
    Expr::Const(v)
}
pub fn int(i: i64) -> Expr {
    c(Value::Int(i))
}
pub fn vec3(x: f64, y: f64, z: f64) -> Value {
    Value::Vec3([x, y, z])
}
pub fn div(a: Expr, b: Expr) -> Expr {
    Expr::Binary(BinOp::Div, Box::new(a), Box::new(b))
}
pub fn add(a: Expr, b: Expr) -> Expr {
    Expr::Binary(BinOp::Add, Box::new(a), Box::new(b))
}

impl Builder {
    pub fn new() -> Builder {
        Builder::default()
    }

    fn signal(
        &mut self,
        name: &str,
        kind: SignalKind,
        fields: &[(&str, Type)],
        ack: Option<&str>,
        timeout_ms: Option<u64>,
    ) {
        let fields = fields
            .iter()
            .map(|(n, ty)| FieldDef {
                name: n.to_string(),
                ty: *ty,
                default: Value::zero(*ty, &self.p.symbols),
                span: Span::default(),
            })
            .collect();
        let ack = ack.map(|a| self.sig(a));
        self.p.signals.push(Signal {
            name: name.into(),
            doc: None,
            kind,
            fields,
            ack,
            timeout_ms,
            span: Span::default(),
        });
    }
    /// An ack; declare it before the event it answers.
    pub fn ack(&mut self, name: &str, fields: &[(&str, Type)]) -> &mut Self {
        self.signal(name, SignalKind::Ack, fields, None, None);
        self
    }
    pub fn event(
        &mut self,
        name: &str,
        fields: &[(&str, Type)],
        ack: Option<&str>,
        timeout_ms: Option<u64>,
    ) -> &mut Self {
        self.signal(name, SignalKind::Event, fields, ack, timeout_ms);
        self
    }
    pub fn message(&mut self, name: &str, fields: &[(&str, Type)]) -> &mut Self {
        self.signal(name, SignalKind::Message, fields, None, None);
        self
    }
    pub fn template(&mut self, name: &str, slots: &[(&str, Type)]) -> &mut Self {
        let slots = slots
            .iter()
            .map(|(n, ty)| SlotDef {
                name: n.to_string(),
                ty: *ty,
                default: Value::zero(*ty, &self.p.symbols),
                span: Span::default(),
            })
            .collect();
        self.p.templates.push(Template::new(name, slots, Span::default()));
        self
    }

    /// A task; its parent must be declared before it.
    pub fn task(&mut self, name: &str, level: Level, parent: Option<&str>) -> &mut Self {
        let id = TaskId(self.p.tasks.len() as u32);
        let parent = parent.map(|p| self.task_id(p));
        if let Some(parent) = parent {
            self.p.tasks[parent.index()].children.push(id);
        }
        self.p.tasks.push(Task { parent, ..Task::new(name, level, Span::default()) });
        self
    }

    pub fn task_id(&self, name: &str) -> TaskId {
        self.p.task_by_name(name).unwrap_or_else(|| panic!("test program: no task {name}"))
    }
    pub fn sig(&self, name: &str) -> SignalId {
        self.p.signal_by_name(name).unwrap_or_else(|| panic!("test program: no signal {name}"))
    }
    fn tpl(&self, name: &str) -> TemplateId {
        self.p.template_by_name(name).unwrap_or_else(|| panic!("test program: no template {name}"))
    }
    fn field(&self, signal: &str, field: &str) -> FieldId {
        self.p
            .signal(self.sig(signal))
            .field_by_name(field)
            .unwrap_or_else(|| panic!("no field {signal}.{field}"))
    }
    fn task_mut(&mut self, task: &str) -> &mut Task {
        let id = self.task_id(task);
        &mut self.p.tasks[id.index()]
    }

    pub fn var(&mut self, task: &str, name: &str, init: Value) -> &mut Self {
        let ty = init.ty();
        self.task_mut(task).vars.push(TaskVar { name: name.into(), ty, init, span: Span::default() });
        self
    }
    pub fn register(&mut self, task: &str, message: &str) -> &mut Self {
        let m = self.sig(message);
        self.task_mut(task).registers.push(m);
        self
    }
    pub fn accepts(&mut self, task: &str, events: &[&str]) -> &mut Self {
        let ids: Vec<SignalId> = events.iter().map(|e| self.sig(e)).collect();
        self.task_mut(task).accepts.extend(ids);
        self
    }
    pub fn posts(&mut self, task: &str, messages: &[&str]) -> &mut Self {
        let ids: Vec<SignalId> = messages.iter().map(|e| self.sig(e)).collect();
        self.task_mut(task).posts.extend(ids);
        self
    }
    pub fn restart(&mut self, task: &str, limit: u32) -> &mut Self {
        self.task_mut(task).restart = RestartPolicy::Limit(limit);
        self
    }
    pub fn binding(&mut self, task: &str, name: &str) -> &mut Self {
        self.task_mut(task).binding = Some(name.into());
        self
    }
    pub fn initial(&mut self, task: &str, state: &str) -> &mut Self {
        let id = self.task_id(task);
        self.initial.push((id, state.into()));
        self
    }

    /// A state with entry actions; the first state of a task is its initial state unless
    /// `initial` says otherwise.
    pub fn state(&mut self, task: &str, name: &str, primitive: bool, entry: Vec<Action>) -> &mut Self {
        let t = self.task_mut(task);
        t.states.push(State {
            name: name.into(),
            doc: None,
            primitive,
            entry,
            transitions: Vec::new(),
            span: Span::default(),
        });
        if t.initial.is_none() {
            t.initial = Some(StateId(0));
        }
        self
    }

    /// `trigger [if guard] -> target { actions }` in `state` of `task`.
    pub fn on(
        &mut self,
        task: &str,
        state: &str,
        trigger: Trigger,
        guard: Option<Expr>,
        actions: Vec<Action>,
        target: &str,
    ) -> &mut Self {
        let id = self.task_id(task);
        let t = &mut self.p.tasks[id.index()];
        let s = t.state_by_name(state).unwrap_or_else(|| panic!("no state {task}.{state}"));
        let transitions = &mut t.states[s.index()].transitions;
        transitions.push(Transition {
            trigger,
            guard,
            actions,
            target: StateId(u32::MAX),
            span: Span::default(),
        });
        let index = transitions.len() - 1;
        self.targets.push((id, s.index(), index, target.into()));
        self
    }
    pub fn handler(&mut self, task: &str, trigger: Trigger, actions: Vec<Action>) -> &mut Self {
        self.task_mut(task).handlers.push(Handler { trigger, actions, span: Span::default() });
        self
    }

    // Triggers.
    pub fn on_event(&self, name: &str) -> Trigger {
        Trigger::Event(self.sig(name))
    }
    pub fn on_ack(&self, name: &str) -> Trigger {
        Trigger::Ack(self.sig(name))
    }
    pub fn on_message(&self, name: &str) -> Trigger {
        Trigger::Message(self.sig(name))
    }
    pub fn on_timeout(&self, name: &str) -> Trigger {
        Trigger::Timeout(self.sig(name))
    }

    // Expressions.
    pub fn data(&self, signal: &str, field: &str) -> Expr {
        Expr::Data(self.field(signal, field))
    }
    pub fn self_var(&self, task: &str, var: &str) -> Expr {
        Expr::TaskVar(self.var_id(task, var))
    }
    fn var_id(&self, task: &str, var: &str) -> TaskVarId {
        let t = self.p.task(self.task_id(task));
        TaskVarId(
            t.vars.iter().position(|v| v.name == var).unwrap_or_else(|| panic!("no var {task}.{var}")) as u32
        )
    }

    // Actions.
    fn args(&self, signal: &str, args: Vec<(&str, Expr)>) -> Vec<(FieldId, Expr)> {
        args.into_iter().map(|(f, e)| (self.field(signal, f), e)).collect()
    }
    pub fn send(&self, signal: &str, args: Vec<(&str, Expr)>, to: &str) -> Action {
        Action::Send { signal: self.sig(signal), to: self.task_id(to), args: self.args(signal, args) }
    }
    pub fn ack_action(&self, signal: &str, args: Vec<(&str, Expr)>) -> Action {
        Action::Ack { signal: self.sig(signal), args: self.args(signal, args) }
    }
    pub fn post(&self, signal: &str, args: Vec<(&str, Expr)>) -> Action {
        Action::Post { signal: self.sig(signal), args: self.args(signal, args) }
    }
    pub fn set(&self, task: &str, var: &str, value: Expr) -> Action {
        Action::Set { var: self.var_id(task, var), value }
    }
    pub fn rewrite(&self, template: &str, slots: Vec<(&str, Expr)>) -> Action {
        let t = self.tpl(template);
        let slots = slots
            .into_iter()
            .map(|(s, e)| (self.p.template(t).slot_by_name(s).unwrap_or_else(|| panic!("no slot {s}")), e))
            .collect();
        Action::Rewrite { template: t, slots }
    }
    pub fn print(&self, parts: Vec<Expr>) -> Action {
        Action::Print { parts }
    }
    /// An effect as a rule of the production system would produce it (fields in order).
    pub fn send_effect(&self, signal: &str, to: &str, args: Vec<Value>) -> Effect {
        Effect::Send { signal: self.sig(signal), to: self.task_id(to), args }
    }

    /// Resolves state targets and initial states, and fills `accepts` (events named by triggers)
    /// and `posts` (messages posted by actions) of tasks with states or handlers, as the front end
    /// does.
    pub fn build(mut self) -> Arc<Program> {
        for (task, state, index, target) in std::mem::take(&mut self.targets) {
            let t = &mut self.p.tasks[task.index()];
            let id =
                t.state_by_name(&target).unwrap_or_else(|| panic!("no target state {}.{target}", t.name));
            t.states[state].transitions[index].target = id;
        }
        for (task, state) in std::mem::take(&mut self.initial) {
            let t = &mut self.p.tasks[task.index()];
            t.initial = Some(t.state_by_name(&state).unwrap_or_else(|| panic!("no initial state {state}")));
        }
        for t in &mut self.p.tasks {
            if t.level == Level::Control {
                continue;
            }
            let mut accepts: BTreeSet<SignalId> = t.accepts.iter().copied().collect();
            let mut posts: BTreeSet<SignalId> = t.posts.iter().copied().collect();
            let triggers = t
                .handlers
                .iter()
                .map(|h| h.trigger)
                .chain(t.states.iter().flat_map(|s| s.transitions.iter().map(|tr| tr.trigger)));
            for trigger in triggers {
                if let Trigger::Event(e) = trigger {
                    accepts.insert(e);
                }
            }
            let actions = t.handlers.iter().flat_map(|h| &h.actions).chain(
                t.states
                    .iter()
                    .flat_map(|s| s.entry.iter().chain(s.transitions.iter().flat_map(|tr| &tr.actions))),
            );
            for a in actions {
                if let Action::Post { signal, .. } = a {
                    posts.insert(*signal);
                }
            }
            t.accepts = accepts.into_iter().collect();
            t.posts = posts.into_iter().collect();
        }
        Arc::new(self.p)
    }
}

pub fn slot(template: &Template, name: &str) -> SlotId {
    template.slot_by_name(name).unwrap_or_else(|| panic!("no slot {name}"))
}

/// A stand-in production system for tests: working memory is one value per (template, slot);
/// each rule is a condition over it and the effects it produces, firing once per time its
/// condition becomes true (refraction).
/// The fake's working memory: one value per (template, slot).
pub type Memory = std::collections::BTreeMap<(TemplateId, SlotId), Value>;

pub struct FakeProductionSystem {
    pub memory: Memory,
    rules: Vec<FakeRule>,
    halted: bool,
    pub resets: u32,
}

pub struct FakeRule {
    pub name: String,
    pub when: Box<dyn Fn(&Memory) -> bool>,
    pub then: Vec<Effect>,
    fired_for_current_truth: bool,
}

impl FakeRule {
    pub fn new(name: &str, when: impl Fn(&Memory) -> bool + 'static, then: Vec<Effect>) -> FakeRule {
        FakeRule { name: name.into(), when: Box::new(when), then, fired_for_current_truth: false }
    }
}

impl FakeProductionSystem {
    pub fn new(rules: Vec<FakeRule>) -> FakeProductionSystem {
        FakeProductionSystem { memory: Default::default(), rules, halted: false, resets: 0 }
    }
}

impl ProductionSystem for FakeProductionSystem {
    fn reset(&mut self) -> Result<(), String> {
        self.memory.clear();
        self.halted = false;
        self.resets += 1;
        for r in &mut self.rules {
            r.fired_for_current_truth = false;
        }
        Ok(())
    }
    fn rewrite(&mut self, template: TemplateId, changes: &[(SlotId, Value)]) -> Result<(), String> {
        for (s, v) in changes {
            self.memory.insert((template, *s), v.clone());
        }
        Ok(())
    }
    fn insert(&mut self, template: TemplateId, slots: &[(SlotId, Value)]) -> Result<(), String> {
        self.rewrite(template, slots)
    }
    fn halt(&mut self) {
        self.halted = true;
    }
    fn run(&mut self, host: &mut EffectSink<'_>) -> Result<u64, String> {
        let mut fired = 0;
        for rule in &mut self.rules {
            if self.halted {
                break;
            }
            let holds = (rule.when)(&self.memory);
            if holds && !rule.fired_for_current_truth {
                rule.fired_for_current_truth = true;
                fired += 1;
                host(Firing::Rule(rule.name.to_string()))?;
                for e in &rule.then {
                    host(Firing::Effect(e.clone())).map_err(|err| format!("rule {}: {err}", rule.name))?;
                }
            } else if !holds {
                rule.fired_for_current_truth = false;
            }
        }
        Ok(fired)
    }
}

/// The grasping hierarchy of Fig. 5 reduced to what Fig. 6 needs: TOP (conscious) drives LOOK
/// and MOVE (unconscious, cooperating); LOOK drives EYECNT (control, bound to "eye").
pub fn fig6() -> Arc<Program> {
    let mut b = Builder::new();
    let v = Type::Vec3;
    b.ack("LockAck", &[("pos", v)]).event("Lock", &[("target", v)], Some("LockAck"), Some(2000));
    b.ack("ULockAck", &[]).event("ULock", &[], Some("ULockAck"), Some(2000));
    b.ack("AnalyzeAck", &[("pos", v)]).event("Analyze", &[], Some("AnalyzeAck"), Some(2000));
    b.ack("GoAck", &[("pos", v)]).event("Go", &[], Some("GoAck"), Some(5000));
    b.ack("ObservationStarted", &[]).event(
        "ObservationStart",
        &[("target", v)],
        Some("ObservationStarted"),
        Some(500),
    );
    b.ack("ObservationEnded", &[]).event("ObservationEnd", &[], Some("ObservationEnded"), Some(500));
    b.ack("Detected", &[("pos", v)]).event("Detect", &[], Some("Detected"), Some(500));
    b.message("Seen", &[("pos", v)]);

    b.task("TOP", Level::Conscious, None);
    b.task("LOOK", Level::Unconscious, Some("TOP"));
    b.task("MOVE", Level::Unconscious, Some("TOP"));
    b.task("EYECNT", Level::Control, Some("LOOK"));
    b.binding("EYECNT", "eye").accepts("EYECNT", &["ObservationStart", "ObservationEnd", "Detect"]);
    b.posts("EYECNT", &["Seen"]);

    // TOP: lock the eye on the block, let MOVE reach for it, release the eye.
    let lock = b.send("Lock", vec![("target", c(vec3(0.3, 0.0, 0.1)))], "LOOK");
    b.state("TOP", "Start", false, vec![lock]);
    b.state("TOP", "Locked", false, vec![b.send("Go", vec![], "MOVE")]);
    b.state("TOP", "Release", false, vec![b.send("ULock", vec![], "LOOK")]);
    b.state("TOP", "Finished", false, vec![b.print(vec![c(Value::Str("sequence done".into()))])]);
    b.state("TOP", "GaveUp", false, vec![]);
    b.on("TOP", "Start", b.on_ack("LockAck"), None, vec![], "Locked");
    b.on("TOP", "Start", b.on_timeout("Lock"), None, vec![], "GaveUp");
    b.on("TOP", "Locked", b.on_ack("GoAck"), None, vec![], "Release");
    b.on("TOP", "Release", b.on_ack("ULockAck"), None, vec![], "Finished");

    // LOOK, exactly the primitive tasks of Fig. 6.
    b.var("LOOK", "target", vec3(0.0, 0.0, 0.0)).register("LOOK", "Seen");
    let seen = b.set("LOOK", "target", b.data("Seen", "pos"));
    b.handler("LOOK", b.on_message("Seen"), vec![seen]);
    b.state("LOOK", "Idle", false, vec![]);
    let start = b.send("ObservationStart", vec![("target", b.data("Lock", "target"))], "EYECNT");
    b.state("LOOK", "Lock", true, vec![start]);
    b.state(
        "LOOK",
        "TermL",
        true,
        vec![b.ack_action("LockAck", vec![("pos", b.self_var("LOOK", "target"))])],
    );
    b.state("LOOK", "ULock", true, vec![b.send("ObservationEnd", vec![], "EYECNT")]);
    b.state("LOOK", "TermU", true, vec![b.ack_action("ULockAck", vec![])]);
    b.state("LOOK", "Analyze", true, vec![b.send("Detect", vec![], "EYECNT")]);
    b.state(
        "LOOK",
        "TermA",
        true,
        vec![b.ack_action("AnalyzeAck", vec![("pos", b.data("Detected", "pos"))])],
    );
    b.on("LOOK", "Idle", b.on_event("Lock"), None, vec![], "Lock");
    b.on("LOOK", "Idle", b.on_event("ULock"), None, vec![], "ULock");
    b.on("LOOK", "Idle", b.on_event("Analyze"), None, vec![], "Analyze");
    b.on("LOOK", "Lock", b.on_ack("ObservationStarted"), None, vec![], "TermL");
    b.on("LOOK", "Lock", b.on_timeout("ObservationStart"), None, vec![], "Idle");
    b.on("LOOK", "TermL", Trigger::Done, None, vec![], "Idle");
    b.on("LOOK", "ULock", b.on_ack("ObservationEnded"), None, vec![], "TermU");
    b.on("LOOK", "ULock", b.on_timeout("ObservationEnd"), None, vec![], "Idle");
    b.on("LOOK", "TermU", Trigger::Done, None, vec![], "Idle");
    let keep = b.set("LOOK", "target", b.data("Detected", "pos"));
    b.on("LOOK", "Analyze", b.on_ack("Detected"), None, vec![keep], "TermA");
    b.on("LOOK", "Analyze", b.on_timeout("Detect"), None, vec![], "Idle");
    b.on("LOOK", "TermA", Trigger::Done, None, vec![], "Idle");

    // MOVE cooperates with LOOK (same level): asks it for the object position, then reaches.
    b.var("MOVE", "goal", vec3(0.0, 0.0, 0.0));
    b.state("MOVE", "Idle", false, vec![]);
    b.state("MOVE", "Seek", true, vec![b.send("Analyze", vec![], "LOOK")]);
    let reach = b.print(vec![c(Value::Str("reaching ".into())), b.self_var("MOVE", "goal")]);
    b.state("MOVE", "Reach", true, vec![reach]);
    b.state("MOVE", "TermG", true, vec![b.ack_action("GoAck", vec![("pos", b.self_var("MOVE", "goal"))])]);
    b.on("MOVE", "Idle", b.on_event("Go"), None, vec![], "Seek");
    let goal = b.set("MOVE", "goal", b.data("AnalyzeAck", "pos"));
    b.on("MOVE", "Seek", b.on_ack("AnalyzeAck"), None, vec![goal], "Reach");
    b.on("MOVE", "Reach", Trigger::After(100), None, vec![], "TermG");
    b.on("MOVE", "TermG", Trigger::Done, None, vec![], "Idle");
    b.build()
}

/// EYECNT's script: acks observation start/end after 10 ms, detection after 5 ms with the
/// block's position, and posts one `Seen` 5 ms after it starts.
pub fn eye_script() -> prodc_runtime::ScriptedHardware {
    prodc_runtime::ScriptedHardware::new()
        .reply("ObservationStart", 10_000, "ObservationStarted", vec![])
        .reply("ObservationEnd", 10_000, "ObservationEnded", vec![])
        .reply("Detect", 5_000, "Detected", vec![vec3(0.31, 0.02, 0.1)])
        .post_at(5_000, "Seen", vec![vec3(0.3, 0.01, 0.1)])
}

/// A started runtime for `program` with `eye` bound to `eye`.
pub fn started(program: Arc<Program>, eye: prodc_runtime::ScriptedHardware) -> prodc_runtime::Runtime {
    let mut rt =
        prodc_runtime::Runtime::new(program, prodc_runtime::Config::default()).expect("valid program");
    rt.bind_hardware("eye", Box::new(eye));
    rt.start().expect("starts");
    rt
}

/// The state changes of `task` in the trace, as "from->to".
pub fn states_of(rt: &prodc_runtime::Runtime, task: &str) -> Vec<String> {
    rt.trace()
        .iter()
        .filter(|e| e.task == task)
        .filter_map(|e| match &e.what {
            prodc_runtime::TraceKind::State { from, to, .. } => {
                Some(format!("{}->{to}", from.as_deref().unwrap_or("")))
            }
            _ => None,
        })
        .collect()
}
