//! `prodc-ir`: the typed intermediate representation of a `.rules` program.
//!
//! The IR is the contract between the front end (`prodc-compiler`, which parses and checks source
//! text and lowers it into a [`Program`]) and its consumers (`prodc-engine`, which builds a Rete
//! network from the rules, and `prodc-runtime`, which executes the task state machines). It is
//! documented as a spec in `docs/ir.md`; keep the two in step.
//!
//! What the IR must not know: source syntax (no tokens, no parse trees; only [`Span`]s, kept so
//! that later stages can point at the source) and execution (no Rete nodes, no task inboxes).
//!
//! Storage follows rapier's Set + Handle style: every kind of item lives in one `Vec` of the
//! [`Program`], and is referred to by a typed index (`TemplateId`, `RuleId`, ...). A well-formed
//! program (one that `prodc check` accepts) has every handle in range and every expression
//! well-typed; consumers may rely on it.

use serde::{Deserialize, Serialize};

pub mod compiled;
pub mod eval;
pub mod funcs;
mod value;

pub use funcs::Func;
pub use value::{Symbol, Symbols, Type, Value};

/// Version of the IR's serialized form; bumped on every incompatible change.
pub const IR_VERSION: u32 = 12;

macro_rules! handle {
    ($($(#[$doc:meta])* $name:ident),* $(,)?) => {$(
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        pub struct $name(pub u32);
        impl $name {
            /// The index of the item in its `Vec`.
            pub fn index(self) -> usize { self.0 as usize }
        }
    )*};
}

handle!(
    /// A source file, as numbered by the front end.
    FileId,
    /// An [`EnumDef`] in [`Program::enums`].
    EnumId,
    /// A [`Template`] in [`Program::templates`].
    TemplateId,
    /// A slot of a template: index into [`Template::slots`].
    SlotId,
    /// A [`HostFn`] in [`Program::functions`].
    FnId,
    /// A [`Signal`] (event, ack or message type) in [`Program::signals`].
    SignalId,
    /// A field of a signal: index into [`Signal::fields`].
    FieldId,
    /// A [`Rule`] in [`Program::rules`].
    RuleId,
    /// A [`DecisionTable`] in [`Program::tables`].
    TableId,
    /// A [`Task`] in [`Program::tasks`].
    TaskId,
    /// A [`State`] of a task: index into [`Task::states`].
    StateId,
    /// A variable of a rule: index into [`Rule::vars`].
    VarId,
    /// A variable of a task: index into [`Task::vars`].
    TaskVarId,
    /// A [`Procedure`] in [`Program::procedures`].
    ProcId,
    /// A [`Global`] in [`Program::globals`].
    GlobalId,
    /// A [`Module`] in [`Program::modules`]; `ModuleId::MAIN` is the first.
    ModuleId,
);

impl ModuleId {
    /// The module every program has: the only one of a `.rules` program.
    pub const MAIN: ModuleId = ModuleId(0);
}

impl Default for ModuleId {
    fn default() -> ModuleId {
        ModuleId::MAIN
    }
}

/// A byte range in a source file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Span {
    pub file: u32,
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Span {
        Span { file: file.0, start: start as u32, end: end as u32 }
    }
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// A whole checked program.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Program {
    pub symbols: Symbols,
    pub enums: Vec<EnumDef>,
    pub templates: Vec<Template>,
    pub functions: Vec<HostFn>,
    pub signals: Vec<Signal>,
    pub rules: Vec<Rule>,
    pub tables: Vec<DecisionTable>,
    pub tasks: Vec<Task>,
    /// Facts asserted when a session starts (the language's `facts { ... }` blocks).
    pub facts: Vec<Fact>,
    /// Functions defined in the program (CLIPS `deffunction`).
    #[serde(default)]
    pub procedures: Vec<Procedure>,
    /// Global variables (CLIPS `defglobal`), set to their initial values at every reset.
    #[serde(default)]
    pub globals: Vec<Global>,
    /// CLIPS modules, `MAIN` first; empty means `MAIN` alone. Each has its own agenda, and the
    /// engine fires from the module on top of the focus stack.
    #[serde(default)]
    pub modules: Vec<Module>,
}

impl Program {
    pub fn template(&self, id: TemplateId) -> &Template {
        &self.templates[id.index()]
    }
    pub fn rule(&self, id: RuleId) -> &Rule {
        &self.rules[id.index()]
    }
    pub fn task(&self, id: TaskId) -> &Task {
        &self.tasks[id.index()]
    }
    pub fn signal(&self, id: SignalId) -> &Signal {
        &self.signals[id.index()]
    }
    pub fn enum_def(&self, id: EnumId) -> &EnumDef {
        &self.enums[id.index()]
    }
    pub fn template_by_name(&self, name: &str) -> Option<TemplateId> {
        position(&self.templates, |t| t.name == name).map(TemplateId)
    }
    /// How many agendas a session keeps: one per module, at least `MAIN`'s.
    pub fn module_count(&self) -> usize {
        self.modules.len().max(1)
    }
    /// A module's name (`MAIN` for a program without modules).
    pub fn module_name(&self, id: ModuleId) -> &str {
        self.modules.get(id.index()).map_or("MAIN", |m| m.name.as_str())
    }
    pub fn module_by_name(&self, name: &str) -> Option<ModuleId> {
        match position(&self.modules, |m| m.name == name) {
            Some(i) => Some(ModuleId(i)),
            None if name == "MAIN" => Some(ModuleId::MAIN),
            None => None,
        }
    }
    pub fn rule_by_name(&self, name: &str) -> Option<RuleId> {
        position(&self.rules, |r| r.name == name).map(RuleId)
    }
    pub fn task_by_name(&self, name: &str) -> Option<TaskId> {
        position(&self.tasks, |t| t.name == name).map(TaskId)
    }
    pub fn signal_by_name(&self, name: &str) -> Option<SignalId> {
        position(&self.signals, |s| s.name == name).map(SignalId)
    }
}

fn position<T>(items: &[T], pred: impl Fn(&T) -> bool) -> Option<u32> {
    items.iter().position(pred).map(|i| i as u32)
}

/// `enum Name { a, b, c }`: a closed set of named values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnumDef {
    pub name: String,
    pub doc: Option<String>,
    pub variants: Vec<String>,
    pub span: Span,
}

/// `template name { slot: type = default, ... }`: the shape of a fact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Template {
    pub name: String,
    pub doc: Option<String>,
    pub slots: Vec<SlotDef>,
    /// Values derived from multifield slots, computed once per fact when it is asserted or
    /// modified, so that patterns constrain and join on parts of a multifield (`(point ?x $?)`)
    /// like on slots. View `i` is addressed as `SlotId(slots.len() + i)`.
    #[serde(default)]
    pub views: Vec<SlotView>,
    /// Set on a template the front end made for patterns that match a multifield slot in
    /// several ways (CLIPS's `(list $?a $?b)`): its facts are the splits of the facts of
    /// `Segments::of`, one per way (`Template::split_views`), which the engine makes and drops
    /// with the fact they split. They are not facts of the working memory's listings.
    #[serde(default)]
    pub segments: Option<Segments>,
    pub span: Span,
}

/// How a split template's facts cut the multifield slots of the template they split.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Segments {
    /// The template whose facts are split; the split template has the same slots.
    pub of: TemplateId,
    /// The slots cut, each with its elements in order: `true` for a multifield element (any
    /// number of values), `false` for a single value.
    pub slots: Vec<(SlotId, Vec<bool>)>,
}

impl Template {
    /// A template with slots and no views.
    pub fn new(name: impl Into<String>, slots: Vec<SlotDef>, span: Span) -> Template {
        Template { name: name.into(), doc: None, slots, views: Vec::new(), segments: None, span }
    }

    pub fn slot_by_name(&self, name: &str) -> Option<SlotId> {
        position(&self.slots, |s| s.name == name).map(SlotId)
    }

    /// The type of a slot or a view; `None` past both.
    pub fn slot_type(&self, slot: SlotId) -> Option<Type> {
        match self.slots.get(slot.index()) {
            Some(def) => Some(def.ty),
            None => self.views.get(slot.index() - self.slots.len()).map(|v| v.part.ty()),
        }
    }

    /// How a description names an addressable slot: a slot by its name, a view by its slot's
    /// (`length(items)`, `items[0]` from the start, `items[-1]` the last, `items[1..-0]` a
    /// range, `items#2` a split's element).
    pub fn slot_label(&self, slot: SlotId) -> String {
        if let Some(def) = self.slots.get(slot.index()) {
            return def.name.clone();
        }
        let Some(view) = slot.index().checked_sub(self.slots.len()).and_then(|i| self.views.get(i)) else {
            return "?".to_string();
        };
        let of = self.slots.get(view.slot.index()).map_or("?", |d| d.name.as_str());
        match view.part {
            Part::Length => format!("length({of})"),
            Part::Nth(i) => format!("{of}[{i}]"),
            Part::NthFromEnd(i) => format!("{of}[-{}]", i + 1),
            Part::Range { from, to_end } => format!("{of}[{from}..-{to_end}]"),
            Part::Element { index, .. } => format!("{of}#{index}"),
        }
    }

    /// How many slots and views a pattern may address.
    pub fn addressable(&self) -> usize {
        self.slots.len() + self.views.len()
    }

    /// The view's value for a fact with these slot values (a multifield's element that does not
    /// exist reads as an empty multifield, which no single-field constraint matches).
    pub fn view_values(&self, slots: &[Value]) -> Vec<Value> {
        self.views
            .iter()
            .map(|v| {
                slots
                    .get(v.slot.index())
                    .map_or_else(|| Value::Multi(std::sync::Arc::from([])), |s| v.part.of(s))
            })
            .collect()
    }

    /// The views of each split of a fact with these slot values, in the order CLIPS 6.30 makes
    /// the partial matches: the first cut slot outermost, and in a slot the first multifield
    /// element longest first, then the next. A template without `segments` has one split (its
    /// views); a fact too short for the elements has none.
    pub fn split_views(&self, slots: &[Value]) -> Vec<Vec<Value>> {
        let plain = self.view_values(slots);
        let Some(segments) = &self.segments else { return vec![plain] };
        let empty: &[Value] = &[];
        let items: Vec<&[Value]> = segments
            .slots
            .iter()
            .map(|(s, _)| match slots.get(s.index()) {
                Some(Value::Multi(items)) => &items[..],
                _ => empty,
            })
            .collect();
        // Per cut slot, its cuts: each element's (start, end).
        let cuts: Vec<Vec<Vec<(usize, usize)>>> = segments
            .slots
            .iter()
            .zip(&items)
            .map(|((_, elements), items)| {
                let mut all = Vec::new();
                cut(elements, 0, items.len(), &mut Vec::new(), &mut all);
                all
            })
            .collect();
        let mut out = Vec::new();
        let mut choice = vec![0usize; cuts.len()];
        if cuts.iter().any(Vec::is_empty) {
            return out;
        }
        loop {
            let views = self
                .views
                .iter()
                .zip(&plain)
                .map(|(view, plain)| {
                    let Part::Element { index: e, .. } = view.part else { return plain.clone() };
                    let Some(k) = segments.slots.iter().position(|(s, _)| *s == view.slot) else {
                        return plain.clone();
                    };
                    let (start, end) = cuts[k][choice[k]][e as usize];
                    match segments.slots[k].1[e as usize] {
                        true => Value::Multi(items[k][start..end].into()),
                        false => items[k][start].clone(),
                    }
                })
                .collect();
            out.push(views);
            // The next choice, the last slot fastest.
            let mut k = cuts.len();
            loop {
                if k == 0 {
                    return out;
                }
                k -= 1;
                choice[k] += 1;
                if choice[k] < cuts[k].len() {
                    break;
                }
                choice[k] = 0;
            }
        }
    }
}

/// Every way `elements[i..]` cut `from..to`, each as the elements' (start, end), appended to
/// `out`: a single element takes one value, a multifield any number, most first.
fn cut(
    elements: &[bool],
    from: usize,
    to: usize,
    taken: &mut Vec<(usize, usize)>,
    out: &mut Vec<Vec<(usize, usize)>>,
) {
    let Some((&multi, rest)) = elements.split_first() else {
        if from == to {
            out.push(taken.clone());
        }
        return;
    };
    let needed = rest.iter().filter(|m| !**m).count();
    let room = (to - from).saturating_sub(needed);
    let lengths: Vec<usize> = match multi {
        false if room >= 1 => vec![1],
        false => Vec::new(),
        // The last multifield takes what the singles after it leave.
        true if !rest.contains(&true) => vec![room],
        true => (0..=room).rev().collect(),
    };
    for n in lengths {
        taken.push((from, from + n));
        cut(rest, from + n, to, taken, out);
        taken.pop();
    }
}

/// A part of a multifield slot that patterns address.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SlotView {
    pub slot: SlotId,
    pub part: Part,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Part {
    /// The number of elements (an int).
    Length,
    /// The element at this 0-based position from the start.
    Nth(u32),
    /// The element at this 0-based position from the end (0 is the last).
    NthFromEnd(u32),
    /// The elements from position `from` up to `to_end` before the end, as a multifield.
    Range { from: u32, to_end: u32 },
    /// Element `index` of the slot's cut, in a split template (`Template::segments`): a value,
    /// or a multifield for a `multi` element. Its value comes with each split
    /// (`Template::split_views`).
    Element { index: u32, multi: bool },
}

impl Part {
    pub fn ty(self) -> Type {
        match self {
            Part::Length => Type::Int,
            Part::Nth(_) | Part::NthFromEnd(_) => Type::Any,
            Part::Range { .. } => Type::Multi,
            Part::Element { multi: true, .. } => Type::Multi,
            Part::Element { multi: false, .. } => Type::Any,
        }
    }

    pub fn of(self, v: &Value) -> Value {
        let empty = || Value::Multi(std::sync::Arc::from([]));
        let Value::Multi(items) = v else { return empty() };
        let n = items.len();
        match self {
            Part::Length => Value::Int(n as i64),
            Part::Nth(i) => items.get(i as usize).cloned().unwrap_or_else(empty),
            Part::NthFromEnd(i) => {
                let i = i as usize;
                if i < n { items[n - 1 - i].clone() } else { empty() }
            }
            Part::Range { from, to_end } => {
                let (from, to) = (from as usize, n.saturating_sub(to_end as usize));
                if from <= to { Value::Multi(items[from..to].into()) } else { empty() }
            }
            // Known only with a split.
            Part::Element { .. } => empty(),
        }
    }
}

/// A function defined in the program (CLIPS `deffunction`): parameters and locals are its own
/// variables; it returns the value of `Action::Return`, or an empty string (CLIPS's "void",
/// which prints as nothing) if it ends without one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Procedure {
    pub name: String,
    /// The first `params` variables are the parameters, in order.
    pub params: u32,
    /// `$?rest`: the variable that takes the remaining arguments as a multifield.
    pub rest: Option<VarId>,
    pub vars: Vec<VarDef>,
    pub body: Vec<Action>,
    pub span: Span,
}

/// A global variable (CLIPS `?*name*`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Global {
    pub name: String,
    pub init: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlotDef {
    pub name: String,
    pub ty: Type,
    /// The declared default, or the type's zero value (0, 0.0, false, "", the first variant...).
    pub default: Value,
    pub span: Span,
}

/// `extern fn name(a: type, ...) -> type;`: a function the host application provides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HostFn {
    pub name: String,
    pub doc: Option<String>,
    pub params: Vec<(String, Type)>,
    /// `None` for a function called only for its effect.
    pub ret: Option<Type>,
    pub span: Span,
}

/// The three kinds of communication of the paper (Sec. II-B).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SignalKind {
    /// Sent by a task to its children or to tasks of its own level.
    Event,
    /// Sent back to the sender of an event.
    Ack,
    /// Posted by a child, delivered upward by the Post-office to the tasks that registered.
    Message,
}

/// `event Name { field: type } -> AckName timeout 2s;`, `ack Name {...}`, `message Name {...}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    pub name: String,
    pub doc: Option<String>,
    pub kind: SignalKind,
    pub fields: Vec<FieldDef>,
    /// For an event: the ack its receiver answers with.
    pub ack: Option<SignalId>,
    /// For an event with an ack: how long the sender waits before it gets a timeout.
    pub timeout_ms: Option<u64>,
    pub span: Span,
}

impl Signal {
    pub fn field_by_name(&self, name: &str) -> Option<FieldId> {
        position(&self.fields, |f| f.name == name).map(FieldId)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldDef {
    pub name: String,
    pub ty: Type,
    pub default: Value,
    pub span: Span,
}

/// A production rule: `rule name salience N { when ... then ... }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rule {
    pub name: String,
    pub doc: Option<String>,
    pub salience: i32,
    /// The conscious task whose production system holds the rule; `None` for a top-level rule.
    pub task: Option<TaskId>,
    /// The decision table the rule belongs to, if any.
    pub table: Option<TableId>,
    /// Every variable of the rule, fact variables included. A variable is bound by its first
    /// occurrence in the conditions, in order (`Constraint::Bind` or `Pattern::fact_var`).
    pub vars: Vec<VarDef>,
    pub conditions: Vec<Condition>,
    pub actions: Vec<Action>,
    pub span: Span,
    /// The module whose agenda holds the rule's activations.
    #[serde(default)]
    pub module: ModuleId,
    /// CLIPS `auto-focus`: an activation pushes the rule's module onto the focus stack.
    #[serde(default)]
    pub auto_focus: bool,
    /// CLIPS `logical` CEs: a logical insert is supported by the match of the first
    /// `logical_conditions` top-level conditions alone, and loses that support when they stop
    /// matching (not when later conditions do). 0: by the whole activation (`.rules`'s
    /// `insert logical`).
    #[serde(default)]
    pub logical_conditions: u32,
    /// How specific the left-hand side is: the tests it makes (CLIPS 6.30's rule complexity).
    /// The `simplicity` and `complexity` strategies order activations of equal salience by it.
    #[serde(default)]
    pub specificity: u32,
}

/// A CLIPS module: a name for a group of rules with their own agenda.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Module {
    pub name: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarDef {
    /// Without the leading `?`.
    pub name: String,
    /// `None` for a fact variable (`?f <- pattern`).
    pub ty: Option<Type>,
    pub span: Span,
}

/// A conditional element of a rule's left-hand side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Condition {
    /// A fact of the template matching every constraint.
    Pattern(Pattern),
    /// No combination of facts matches the inner conditions (with the outer bindings).
    /// Variables first bound inside are local to it.
    Not(Vec<Condition>, Span),
    /// At least one combination matches; the rule fires once however many do.
    Exists(Vec<Condition>, Span),
    /// A boolean expression over variables bound before it.
    Test(Expr, Span),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pattern {
    pub template: TemplateId,
    /// `?f <- template {...}`: binds the fact itself, for `modify` and `retract`.
    pub fact_var: Option<VarId>,
    pub constraints: Vec<Constraint>,
    pub span: Span,
    /// The pattern matches through an alpha memory of its own, shared with no other pattern:
    /// CLIPS never shares the pattern node of an ordered pattern without tests (`(list $?all)`),
    /// so neither its joins, nor the order in which a fact reaches them and theirs.
    #[serde(default)]
    pub own_alpha: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Constraint {
    /// First occurrence of a variable: binds it to the slot's value.
    Bind { slot: SlotId, var: VarId, span: Span },
    /// `slot op rhs`. The front end folds constant right-hand sides to `Expr::Const`; an
    /// `Expr::Var` right-hand side bound in an earlier pattern is a join.
    Compare { slot: SlotId, op: CmpOp, rhs: Expr, span: Span },
    /// A condition (without effects) the fact must satisfy: it matches only if `expr` is
    /// `true`. Its variables are bound by earlier `Bind`s of the same pattern (CLIPS's
    /// `?x&:(pred ?x)`, a test of the fact alone, as CLIPS tests it in its pattern network) or
    /// by earlier conditions (`?z&:(< ?x ?z)`, a test of the pattern's join).
    Test { expr: Expr, span: Span },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CmpOp {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

impl CmpOp {
    pub fn symbol(self) -> &'static str {
        match self {
            CmpOp::Eq => "==",
            CmpOp::Ne => "!=",
            CmpOp::Lt => "<",
            CmpOp::Le => "<=",
            CmpOp::Gt => ">",
            CmpOp::Ge => ">=",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    And,
    Or,
    Cmp(CmpOp),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UnOp {
    Neg,
    Not,
}

/// Functions every program has, without a declaration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Builtin {
    /// `vec(x, y, z)`
    Vec3,
    /// `abs(x)`, int or float
    Abs,
    /// `min(a, b)`, `max(a, b)`
    Min,
    Max,
    /// `sqrt(x)`
    Sqrt,
    /// `norm(v)`: Euclidean length of a vector
    Norm,
    /// `dist(a, b)`: Euclidean distance between two vectors
    Dist,
    /// `int(x)`: truncates a float; `float(x)`: widens an int
    Int,
    Float,
}

impl Builtin {
    pub const ALL: [Builtin; 9] = [
        Builtin::Vec3,
        Builtin::Abs,
        Builtin::Min,
        Builtin::Max,
        Builtin::Sqrt,
        Builtin::Norm,
        Builtin::Dist,
        Builtin::Int,
        Builtin::Float,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Vec3 => "vec",
            Builtin::Abs => "abs",
            Builtin::Min => "min",
            Builtin::Max => "max",
            Builtin::Sqrt => "sqrt",
            Builtin::Norm => "norm",
            Builtin::Dist => "dist",
            Builtin::Int => "int",
            Builtin::Float => "float",
        }
    }
}

/// An expression. Arithmetic on an int and a float widens the int; `/` on two ints truncates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Expr {
    Const(Value),
    /// A rule variable.
    Var(VarId),
    /// A task variable (`var name: type = init` in a task).
    TaskVar(TaskVarId),
    /// `data.field`: a field of the event, ack or message that triggered the running handler,
    /// transition or state entry.
    Data(FieldId),
    /// `v.x`, `v.y`, `v.z`: a component (0, 1, 2) of a vector.
    Component(Box<Expr>, u8),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Builtin(Builtin, Vec<Expr>),
    Call(FnId, Vec<Expr>),
    /// A function of the CLIPS dialect (dynamically typed; see [`Func`]).
    Fn(Func, Vec<Expr>),
    /// A global variable's current value.
    Global(GlobalId),
}

impl Expr {
    /// Whether the value depends on the expression's variables alone: no effects, and nothing
    /// read from the session (globals, task variables, data, procedures, the focus stack...),
    /// so that it is the same whenever it is evaluated.
    pub fn reads_only_vars(&self) -> bool {
        match self {
            Expr::Const(_) | Expr::Var(_) => true,
            Expr::TaskVar(_) | Expr::Data(_) | Expr::Global(_) | Expr::Call(..) => false,
            Expr::Component(e, _) | Expr::Unary(_, e) => e.reads_only_vars(),
            Expr::Binary(_, a, b) => a.reads_only_vars() && b.reads_only_vars(),
            Expr::Fn(f, args) => !f.reads_session() && args.iter().all(Expr::reads_only_vars),
            Expr::Builtin(_, args) => args.iter().all(Expr::reads_only_vars),
        }
    }

    /// Whether evaluating the expression may have an effect: a call of a CLIPS function that
    /// has one, or of a host function (whose effects are unknown), anywhere in it. Without,
    /// evaluating it again while nothing changed gives the same value and changes nothing.
    pub fn has_effects(&self) -> bool {
        match self {
            Expr::Const(_) | Expr::Var(_) | Expr::TaskVar(_) | Expr::Data(_) | Expr::Global(_) => false,
            Expr::Component(e, _) | Expr::Unary(_, e) => e.has_effects(),
            Expr::Binary(_, a, b) => a.has_effects() || b.has_effects(),
            Expr::Call(..) => true,
            Expr::Fn(f, args) => f.has_effects() || args.iter().any(Expr::has_effects),
            Expr::Builtin(_, args) => args.iter().any(Expr::has_effects),
        }
    }
}

/// A right-hand-side action, or an entry/transition/handler action of a task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Action {
    /// `insert t { slot: e }` and `insert logical t {...}`; slots not given take defaults.
    /// A logical insert is supported by the activation that made it (truth maintenance).
    /// `result` receives the fact's address (CLIPS's `(bind ?f (assert ...))`), or `FALSE` when
    /// an equal fact existed.
    Insert { template: TemplateId, slots: Vec<(SlotId, Expr)>, logical: bool, result: Option<VarId> },
    /// `modify ?f { slot: e }`: changes slots in place; the fact keeps its identity (and gets
    /// a new time tag). `result` receives its new address (CLIPS's value of `modify`).
    /// `of`: the template `slots` are numbered in, when the front end could not know the
    /// fact's (a CLIPS fact index, a deffunction's parameter): the engine finds the slots by
    /// name in the fact's own template, an error if one is not there.
    Modify { fact: VarId, slots: Vec<(SlotId, Expr)>, of: Option<TemplateId>, result: Option<VarId> },
    /// `retract ?f`
    Retract { fact: VarId },
    /// `rewrite t { slot: e }`: modify the one fact of the template (insert it when there is
    /// none). This is how sensor values are "rewritten in the working memory" (Sec. II-D).
    Rewrite { template: TemplateId, slots: Vec<(SlotId, Expr)> },
    /// `send Event { field: e } to TASK`
    Send { signal: SignalId, to: TaskId, args: Vec<(FieldId, Expr)> },
    /// `ack Ack { field: e }`: answers the event being handled, to its sender.
    Ack { signal: SignalId, args: Vec<(FieldId, Expr)> },
    /// `post Message { field: e }`: hands a message to the Post-office.
    Post { signal: SignalId, args: Vec<(FieldId, Expr)> },
    /// `set var = e`: assigns a task variable.
    Set { var: TaskVarId, value: Expr },
    /// `call f(args)`: a host function, for its effect.
    Call { func: FnId, args: Vec<Expr> },
    /// `print "text", e, ...`: writes a line to the trace.
    Print { parts: Vec<Expr> },
    /// `halt`: stops the rule engine after this activation.
    Halt,
    /// CLIPS's `(reset)` in a rule's actions: every fact goes, the initial facts come and the
    /// globals are reset as at a top-level reset; the firing's later actions then run.
    Reset,
    /// CLIPS's `(exit)`: stops at once (no later action of the firing runs, nor any
    /// procedure's) and asks the host to end.
    Exit,
    /// `(bind ?x e)`: assigns a variable of the rule or procedure.
    Bind { var: VarId, value: Expr },
    /// `(bind ?*g* e)`
    SetGlobal { global: GlobalId, value: Expr },
    /// `(if c then ... else ...)`: `cond` is a bool.
    If { cond: Expr, then: Vec<Action>, otherwise: Vec<Action> },
    /// `(while c do ...)`: `pre` runs before each evaluation of `cond` (what the condition's
    /// calls of procedures need done first).
    While { pre: Vec<Action>, cond: Expr, body: Vec<Action> },
    /// `(progn$ (?x list) ...)` / `(foreach ...)`: `var` takes each element of the multifield
    /// in turn, `index` its 1-based position.
    ForEach { var: VarId, index: Option<VarId>, list: Expr, body: Vec<Action> },
    /// `(break)`: leaves the innermost loop.
    Break,
    /// `(return e)`: leaves the procedure (or the rule's actions) with a value.
    Return(Option<Expr>),
    /// Calls a procedure; its value goes into `result`.
    CallProc { proc: ProcId, args: Vec<Expr>, result: Option<VarId> },
    /// `(printout router e ...)`: the values go to the host, which renders and routes them;
    /// the router is a logical name's symbol or string (`t`), or what gives one (`?*out*`).
    Write { router: Expr, parts: Vec<Expr> },
    /// `(duplicate ?f (slot e))`: a copy of the fact with changed slots, asserted as new.
    /// `result` receives the copy's address, or `FALSE` when an equal fact existed.
    /// `of` as for `Modify`.
    Duplicate { fact: VarId, slots: Vec<(SlotId, Expr)>, of: Option<TemplateId>, result: Option<VarId> },
    /// A question about a fact of the working memory (CLIPS's `fact-existp` and the like), its
    /// answer into `result`. `args[0]` names the fact: its address, or its CLIPS index (an int).
    FactQuery { query: FactQuery, args: Vec<Expr>, result: VarId },
    /// A CLIPS fact-set query (`any-factp`, `do-for-all-facts`, ...): every combination of
    /// facts, one for each member `(var, templates)`, each of one of its templates, is bound
    /// to the members' variables (fact addresses) and kept when `query` (after `pre`) is true.
    /// The first member varies slowest; a member takes its templates in turn, each template's
    /// facts oldest first, reaching facts asserted on the way (the next fact is the first
    /// newer than the last one taken). What is done with the sets, and what goes into
    /// `result`, is `kind`'s.
    FactSet {
        kind: FactSetKind,
        members: Vec<(VarId, Vec<TemplateId>)>,
        pre: Vec<Action>,
        query: Expr,
        body: Vec<Action>,
        result: VarId,
    },
    /// CLIPS's `(sort f items...)`: `items` (a multifield) in the order of a stable merge
    /// sort that puts `b` before `a` where `swap` (after `pre`) is true with the two bound to
    /// `a` and `b` (CLIPS's `f`, called on them); into `result`.
    Sort { items: Expr, a: VarId, b: VarId, pre: Vec<Action>, swap: Expr, result: VarId },
}

/// What `Action::FactSet` does with the fact sets its query keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FactSetKind {
    /// `any-factp`: stops at the first; `TRUE` if there is one, else `FALSE`.
    Any,
    /// `find-fact`: stops at the first; its facts (a multifield, empty if none).
    Find,
    /// `find-all-facts`: the facts of every set, one after the other (a multifield).
    FindAll,
    /// `do-for-fact`: runs the body for the first (`body` leaves its value in `result`,
    /// which is `FALSE` when there is none).
    Do,
    /// `do-for-all-facts`: runs the body for each set as it is found (`break` stops); `result`
    /// as for `Do`, from the last run.
    DoAll,
    /// `delayed-do-for-all-facts`: finds every set first, then runs the body for each.
    DelayedDoAll,
}

impl FactSetKind {
    /// Each kind with its CLIPS name.
    pub const ALL: &'static [(&'static str, FactSetKind)] = &[
        ("any-factp", FactSetKind::Any),
        ("find-fact", FactSetKind::Find),
        ("find-all-facts", FactSetKind::FindAll),
        ("do-for-fact", FactSetKind::Do),
        ("do-for-all-facts", FactSetKind::DoAll),
        ("delayed-do-for-all-facts", FactSetKind::DelayedDoAll),
    ];

    /// Whether the kind runs a body of actions (the others only look).
    pub fn has_body(self) -> bool {
        matches!(self, FactSetKind::Do | FactSetKind::DoAll | FactSetKind::DelayedDoAll)
    }
}

/// What `Action::FactQuery` asks; of a fact that does not exist, the answer is `FALSE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FactQuery {
    /// `(fact-existp f)`: `TRUE` or `FALSE`.
    Exists,
    /// `(fact-relation f)`: its template's name.
    Relation,
    /// `(fact-slot-value f slot)`: a slot's value (`implied` for an ordered fact's fields).
    SlotValue,
    /// `(fact-slot-names f)`: its template's slot names, a multifield.
    SlotNames,
    /// `?f:slot` in a fact-set query (`FactSet`): as `SlotValue`, but of the fact as its set
    /// was found, also once the query's actions have retracted or modified it (as CLIPS reads
    /// it). Not a CLIPS function.
    MemberSlot,
}

impl FactQuery {
    /// Each query with its CLIPS name and number of arguments.
    pub const ALL: &'static [(&'static str, FactQuery, usize)] = &[
        ("fact-existp", FactQuery::Exists, 1),
        ("fact-relation", FactQuery::Relation, 1),
        ("fact-slot-value", FactQuery::SlotValue, 2),
        ("fact-slot-names", FactQuery::SlotNames, 1),
    ];
}

/// `table name { rule ... }`: rules meant to cover every combination of their enum and bool
/// conditions exactly once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionTable {
    pub name: String,
    pub doc: Option<String>,
    pub rules: Vec<RuleId>,
    pub span: Span,
}

/// The three levels of the task hierarchy (Sec. II-A, Fig. 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Level {
    Conscious,
    Unconscious,
    Control,
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Conscious => "conscious",
            Level::Unconscious => "unconscious",
            Level::Control => "control",
        }
    }
}

/// What the Supervisor does when a task fails.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RestartPolicy {
    /// Leave it failed; its parent is told.
    #[default]
    Never,
    /// Start it again, at most this many times.
    Limit(u32),
}

/// A task of the hierarchy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Task {
    pub name: String,
    pub doc: Option<String>,
    pub level: Level,
    pub parent: Option<TaskId>,
    pub children: Vec<TaskId>,
    /// The events this task can receive. For a task with states: the events its transitions
    /// and handlers name; for a control task: those it declares with `accepts`.
    pub accepts: Vec<SignalId>,
    /// The messages this task may post.
    pub posts: Vec<SignalId>,
    /// The messages this task registered for at the Post-office.
    pub registers: Vec<SignalId>,
    pub vars: Vec<TaskVar>,
    pub states: Vec<State>,
    /// `None` only for a task without states (a control task, or a conscious task that only
    /// runs rules and handlers).
    pub initial: Option<StateId>,
    /// Task-level `on` handlers, run in every state, before any transition.
    pub handlers: Vec<Handler>,
    /// The rules of the task's production system.
    pub rules: Vec<RuleId>,
    pub restart: RestartPolicy,
    /// For a control task: the name of the hardware implementation it is bound to.
    pub binding: Option<String>,
    pub span: Span,
}

impl Task {
    /// A task with a name and a level and nothing else yet: no parent, children, signals,
    /// variables, states, handlers or rules; restart policy `Never`; no binding.
    pub fn new(name: impl Into<String>, level: Level, span: Span) -> Task {
        Task {
            name: name.into(),
            doc: None,
            level,
            parent: None,
            children: Vec::new(),
            accepts: Vec::new(),
            posts: Vec::new(),
            registers: Vec::new(),
            vars: Vec::new(),
            states: Vec::new(),
            initial: None,
            handlers: Vec::new(),
            rules: Vec::new(),
            restart: RestartPolicy::Never,
            binding: None,
            span,
        }
    }

    pub fn state_by_name(&self, name: &str) -> Option<StateId> {
        position(&self.states, |s| s.name == name).map(StateId)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskVar {
    pub name: String,
    pub ty: Type,
    pub init: Value,
    pub span: Span,
}

/// A state of a task's state machine. A primitive task (Fig. 6) is a state whose entry
/// actions do its work and whose transitions lead back to the idle state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub name: String,
    pub doc: Option<String>,
    pub primitive: bool,
    pub entry: Vec<Action>,
    pub transitions: Vec<Transition>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub trigger: Trigger,
    /// `if e`: the transition is taken only when it holds.
    pub guard: Option<Expr>,
    pub actions: Vec<Action>,
    pub target: StateId,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Handler {
    pub trigger: Trigger,
    pub actions: Vec<Action>,
    pub span: Span,
}

/// What fires a transition or handler.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Trigger {
    /// `on Event`
    Event(SignalId),
    /// `on ack Ack`
    Ack(SignalId),
    /// `on message Message` (the task must register for it)
    Message(SignalId),
    /// `on timeout Event`: an event this task sent was not acknowledged in time.
    Timeout(SignalId),
    /// `after 250ms`: time spent in the state.
    After(u64),
    /// `done`: taken as soon as the entry actions have run.
    Done,
    /// `on failed CHILD`: the child task failed (the Supervisor tells its parent). Carries no
    /// data; the reason is in the trace and the TMDB.
    ChildFailed(TaskId),
}

impl Trigger {
    /// The signal whose fields `data.f` reads where this trigger leads; `after`, `done` and
    /// `failed` carry none.
    pub fn signal(self) -> Option<SignalId> {
        match self {
            Trigger::Event(s) | Trigger::Ack(s) | Trigger::Message(s) | Trigger::Timeout(s) => Some(s),
            Trigger::After(_) | Trigger::Done | Trigger::ChildFailed(_) => None,
        }
    }
}

/// A fact given in the program or a facts file: every slot's value, defaults filled in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fact {
    pub template: TemplateId,
    pub slots: Vec<Value>,
    /// Slots whose values are worked out each time the fact is asserted, in this order (a
    /// CLIPS deffacts' `default-dynamic` slot, a `(gensym*)` in a deffacts: evaluated at
    /// `reset`); their `slots` entries are placeholders.
    pub dynamic: Vec<(SlotId, Expr)>,
    /// Actions run first, each time, whose variables (`vars`) `dynamic` reads: the calls of
    /// deffunctions a `default-dynamic` makes (`(default-dynamic (next-name))`).
    pub pre: Vec<Action>,
    pub vars: Vec<VarDef>,
    pub span: Span,
}

impl Fact {
    /// A fact of constant values.
    pub fn constant(template: TemplateId, slots: Vec<Value>, span: Span) -> Fact {
        Fact { template, slots, dynamic: Vec::new(), pre: Vec::new(), vars: Vec::new(), span }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ints(v: &[i64]) -> Value {
        Value::Multi(v.iter().map(|&i| Value::Int(i)).collect())
    }

    /// `(p (a $?x ?y $?z) (b $?u $?v))`: views x, y, z over slot a, then u, v over slot b.
    fn split_template() -> Template {
        let slot = |name: &str| SlotDef {
            name: name.into(),
            ty: Type::Multi,
            default: ints(&[]),
            span: Span::default(),
        };
        let mut t = Template::new("p (split 1)", vec![slot("a"), slot("b")], Span::default());
        t.segments = Some(Segments {
            of: TemplateId(0),
            slots: vec![(SlotId(0), vec![true, false, true]), (SlotId(1), vec![true, true])],
        });
        let element =
            |slot, index, multi| SlotView { slot: SlotId(slot), part: Part::Element { index, multi } };
        t.views = vec![element(0, 0, true), element(0, 1, false), element(0, 2, true), element(1, 0, true)];
        t.views.push(SlotView { slot: SlotId(1), part: Part::Length });
        t
    }

    /// CLIPS's order: the first slot outermost; in a slot, the first multifield longest first.
    #[test]
    fn split_views_enumerate_every_cut_in_clips_order() {
        let t = split_template();
        let splits = t.split_views(&[ints(&[1, 2]), ints(&[7])]);
        let expected = vec![
            vec![ints(&[1]), Value::Int(2), ints(&[]), ints(&[7]), Value::Int(1)],
            vec![ints(&[1]), Value::Int(2), ints(&[]), ints(&[]), Value::Int(1)],
            vec![ints(&[]), Value::Int(1), ints(&[2]), ints(&[7]), Value::Int(1)],
            vec![ints(&[]), Value::Int(1), ints(&[2]), ints(&[]), Value::Int(1)],
        ];
        assert_eq!(splits, expected);
        // Too short for the single element: no split at all.
        assert!(t.split_views(&[ints(&[]), ints(&[7])]).is_empty());
        // A template without segments has its one set of views.
        let plain = Template::new("q", Vec::new(), Span::default());
        assert_eq!(plain.split_views(&[]), vec![Vec::<Value>::new()]);
    }
}
