//! The Rete network: alpha memories with hashed constant dispatch, beta nodes (joins with hashed
//! equality indices, negative/exists nodes, NCC groups, tests, terminals), sharing, left/right
//! unlinking and the agenda. `docs/engine.md` describes the design; the comments here say why
//! the order of operations is what it is.
//!
//! Tokens live in an arena (`TokenId`, reused through a free list). A token is its node, its
//! parent token and the tuple of facts matched by the positive patterns so far (inline, read
//! as a slice: a variable is located by (position in the tuple, slot)). Each token links its
//! children and each fact the join tokens it ends, so a retraction deletes exactly the
//! subtrees of the fact's tokens, with no token recomputed and none looked up by hashing.

use std::cell::{Cell, RefCell};
use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;
use std::sync::Arc;

use prodc_ir::funcs::GlibcRandom;

use serde::{Deserialize, Serialize};
use smallvec::SmallVec;

use prodc_ir::eval::{self, Env, EvalError, Setting};
use prodc_ir::{
    BinOp, CmpOp, Condition, Constraint, Expr, FnId, Func, ModuleId, Pattern, Program, Rule, RuleId, SlotId,
    TemplateId, Type, Value, VarId,
};

use crate::agenda::{Agenda, AgendaKey, Strategy, agenda_group, agenda_key_into};
use crate::describe::{NetworkDescription, NodeDescription, NodeKind};
use std::hash::{Hash, Hasher};

use crate::hash::{Buckets, FxHasher, FxMap, IndexedSet};
use crate::wm::{Fact, FactId, FactStore, split_ordinal};

/// A token's facts in pattern order, inline for rules of up to 8 positive patterns.
pub(crate) type Tok = SmallVec<[FactId; 8]>;

/// A token in the network's arena. Ids are reused once a token is deleted: an id is only
/// meaningful while the token lives (activations are also checked by serial).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct TokenId(u32);

impl TokenId {
    /// No token: what actions run outside a rule carry (nothing supports their facts).
    pub const NONE: TokenId = TokenId(NIL);
}

/// "No token" in the arena's links.
const NIL: u32 = u32::MAX;

/// The root's token (the empty tuple): never deleted.
const ROOT_TOKEN: TokenId = TokenId(0);

/// Block numbers (`Network::next_block_seq`) hold the blocking change's stamp above this many
/// bits, a count within the change below.
const BLOCK_CHANGE_SHIFT: u32 = 24;

/// Host functions callable from expressions, by the program's function id.
pub(crate) type HostFnBox = Rc<dyn Fn(&[Value]) -> Result<Value, String>>;

/// What expressions reach besides variables: host functions, the program's symbols, and the
/// session's globals, `gensym` counter and random generator (interior state: expressions are
/// evaluated through `&self`, also while matching).
#[derive(Clone)]
pub(crate) struct Functions {
    pub by_id: BTreeMap<FnId, HostFnBox>,
    pub names: Vec<String>,
    pub program: Arc<Program>,
    pub globals: RefCell<Vec<Value>>,
    pub gensym: Cell<u64>,
    rng: RefCell<GlibcRandom>,
    /// Numbers drawn from `rng` and thrown away (one per activation, as CLIPS draws them),
    /// not drawn yet: they are, before the generator is next read.
    skipped: Cell<u64>,
    /// The focus stack (CLIPS modules), top last.
    pub focus: RefCell<Vec<ModuleId>>,
    /// While the focus is watched: its changes since the session last took them, in order
    /// (`Session::flush_focus`).
    pub focus_changes: RefCell<Option<Vec<FocusChange>>>,
    /// Whether a fact equal to a live one is asserted again (CLIPS `set-fact-duplication`;
    /// off by default, as in CLIPS).
    pub duplication: Cell<bool>,
    /// Whether a reset gives the globals their initial values (CLIPS `set-reset-globals`; on
    /// by default).
    pub reset_globals: Cell<bool>,
    /// The agenda's strategy, for `get-strategy` (the network's, copied by `set_strategy`).
    pub strategy: Cell<Strategy>,
}

/// A change of the focus stack: pushed (or popped), the module, and the module below it (now
/// on top).
pub(crate) type FocusChange = (bool, ModuleId, Option<ModuleId>);

impl Env for Functions {
    fn var(&self, _: VarId) -> Result<Value, EvalError> {
        Err(EvalError::Unavailable("variables"))
    }
    fn call(&self, func: FnId, args: &[Value]) -> Result<Value, EvalError> {
        Functions::call(self, func, args)
    }
    fn symbols(&self) -> Result<&prodc_ir::Symbols, EvalError> {
        Ok(&self.program.symbols)
    }
    fn global(&self, global: prodc_ir::GlobalId) -> Result<Value, EvalError> {
        self.globals.borrow().get(global.index()).cloned().ok_or(EvalError::Unavailable("undefined globals"))
    }
    fn gensym(&self) -> Result<u64, EvalError> {
        self.gensym.set(self.gensym.get() + 1);
        Ok(self.gensym.get())
    }
    fn random(&self) -> Result<i64, EvalError> {
        Ok(self.settled_rng().next_number())
    }
    fn seed(&self, seed: i64) -> Result<(), EvalError> {
        self.skipped.set(0);
        *self.rng.borrow_mut() = GlibcRandom::new(seed as u32);
        Ok(())
    }
    fn set_gensym(&self, next: u64) -> Result<(), EvalError> {
        self.gensym.set(next.saturating_sub(1));
        Ok(())
    }
    fn focus(&self, module: ModuleId) -> Result<(), EvalError> {
        if module.index() >= self.program.module_count() {
            return Err(EvalError::Type("focus: no such module"));
        }
        self.push_focus(module);
        Ok(())
    }
    fn pop_focus(&self) -> Result<Option<String>, EvalError> {
        Ok(self.pop_focus_top().map(|m| self.program.module_name(m).to_string()))
    }
    fn setting(&self, setting: Setting, set: Option<bool>) -> Result<bool, EvalError> {
        let cell = match setting {
            Setting::FactDuplication => &self.duplication,
            Setting::ResetGlobals => &self.reset_globals,
        };
        Ok(match set {
            Some(on) => cell.replace(on),
            None => cell.get(),
        })
    }
    fn focus_stack(&self) -> Result<Vec<String>, EvalError> {
        Ok(self.focus.borrow().iter().rev().map(|&m| self.program.module_name(m).to_string()).collect())
    }
    fn strategy(&self) -> Result<&'static str, EvalError> {
        Ok(self.strategy.get().name())
    }
}

impl Functions {
    pub fn new(program: Arc<Program>) -> Functions {
        Functions {
            by_id: BTreeMap::new(),
            names: program.functions.iter().map(|f| f.name.clone()).collect(),
            program,
            globals: RefCell::new(Vec::new()),
            gensym: Cell::new(0),
            rng: RefCell::new(GlibcRandom::new(1)),
            skipped: Cell::new(0),
            // CLIPS: MAIN is focused from the start, as after a reset.
            focus: RefCell::new(vec![ModuleId::MAIN]),
            focus_changes: RefCell::new(None),
            duplication: Cell::new(false),
            reset_globals: Cell::new(true),
            strategy: Cell::new(Strategy::Depth),
        }
    }

    /// Pushes `module` onto the focus stack unless it is on top already (CLIPS's `focus`).
    /// Throws away the generator's next number (drawn when it is next read).
    pub fn skip_random(&self) {
        self.skipped.set(self.skipped.get() + 1);
    }

    /// The generator, with the numbers thrown away drawn.
    pub fn settled_rng(&self) -> std::cell::RefMut<'_, GlibcRandom> {
        let mut rng = self.rng.borrow_mut();
        for _ in 0..self.skipped.replace(0) {
            rng.next_number();
        }
        rng
    }

    /// Gives the generator `other`'s state.
    pub fn set_rng(&self, rng: GlibcRandom) {
        self.skipped.set(0);
        *self.rng.borrow_mut() = rng;
    }

    pub fn push_focus(&self, module: ModuleId) {
        let mut focus = self.focus.borrow_mut();
        if focus.last() != Some(&module) {
            let below = focus.last().copied();
            focus.push(module);
            self.note_focus(true, module, below);
        }
    }

    /// Takes the top module off the focus stack.
    pub fn pop_focus_top(&self) -> Option<ModuleId> {
        let mut focus = self.focus.borrow_mut();
        let top = focus.pop()?;
        let now = focus.last().copied();
        drop(focus);
        self.note_focus(false, top, now);
        Some(top)
    }

    fn note_focus(&self, pushed: bool, module: ModuleId, other: Option<ModuleId>) {
        if let Some(changes) = self.focus_changes.borrow_mut().as_mut() {
            changes.push((pushed, module, other));
        }
    }

    pub fn call(&self, func: FnId, args: &[Value]) -> Result<Value, EvalError> {
        match self.by_id.get(&func) {
            Some(f) => f(args).map_err(EvalError::Host),
            None => Err(EvalError::Host(format!(
                "no host function registered for `{}`",
                self.names.get(func.index()).map_or("?", String::as_str)
            ))),
        }
    }
}

/// What matching reads: the facts and the host functions.
pub(crate) struct Ctx<'a> {
    pub facts: &'a FactStore,
    pub fns: &'a Functions,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub(crate) struct NodeId(pub u32);
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub(crate) struct AlphaId(pub u32);

/// Where a variable's value lives: the fact at `pos` of the token (the candidate fact when
/// `pos` is the token's length), and its slot (`None` for a fact variable).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub(crate) struct Loc {
    pub pos: u32,
    pub slot: Option<SlotId>,
}

/// A join's candidates on the other side, read in place by position: a whole memory (of an
/// alpha memory or a node), or one bucket (memory, index number, bucket id). Reading in place
/// (instead of copying the candidates out) is sound because the memory on the other side of a
/// node never changes while something propagates through that node: alpha memories change only
/// between propagations (one fact at a time), and a node's activations change only its own
/// memory and those below it, never its parent's.
enum Candidates<Owner> {
    Whole(Owner),
    Bucket(Owner, usize, u32),
    None,
}
type Nodes = SmallVec<[NodeId; 8]>;

/// How a beta memory index computes a token's key.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
enum KeyPart {
    Slot(u32, SlotId),
    /// The fact itself: NCC partners are indexed by their owner-token prefix.
    Fact(u32),
}

struct Index<T: std::hash::Hash + Eq + Clone, S> {
    spec: S,
    map: Buckets<T>,
    /// Nodes reading it; an index nobody reads is not maintained.
    refs: u32,
    /// False for an empty spec: every item has the same (empty) key, so the bucket would be the
    /// whole memory. Such an index is never filled; readers use the memory's own item list,
    /// which holds the same items in the same order (both append and swap-remove).
    keyed: bool,
    /// Whether `map` holds the memory's items. An alpha memory's indices always do. A beta
    /// memory's index is filled when it is first read (by a fact entering the join below it, or
    /// an NCC counting its results: `Network::fill_beta_index`), kept up to date from then on,
    /// and dropped when the memory empties: the partial matches of a join that is only ever
    /// entered from the left (a phase's rules, whose phase fact comes after the facts they
    /// join) are put in no index at all.
    filled: bool,
}

impl<T: std::hash::Hash + Eq + Clone, K> Index<T, Vec<K>> {
    /// An empty index on `spec` with `refs` readers; `filled` for an alpha memory's (always
    /// filled), not for a beta memory's (filled when first read).
    fn new(spec: Vec<K>, refs: u32, filled: bool) -> Self {
        Index { keyed: !spec.is_empty(), spec, map: Buckets::default(), refs, filled }
    }
}

impl<T: std::hash::Hash + Eq + Clone, S> Index<T, S> {
    /// Whether the index has a reader (its items' keys are hashed, for the index or for the
    /// readers' lookups).
    fn maintained(&self) -> bool {
        self.refs > 0 && self.keyed
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum AlphaRhs {
    Const(Value),
    /// An expression whose variables are `VarId(slot index)` of the same fact.
    Intra(Expr),
    /// A condition on the fact alone (`Constraint::Test`), variables as in `Intra`: the test
    /// holds when it is `true`; the test's `slot`, `op` and `exact` are unused.
    Pred(Expr),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct AlphaTest {
    slot: SlotId,
    op: CmpOp,
    rhs: AlphaRhs,
    /// Equality by identity (an untyped CLIPS slot: `1` is not `1.0`).
    exact: bool,
}

/// A slot's value against a test's: `exact` equality is by identity, as CLIPS's `eq`; the
/// typed language's compares numbers across int and float.
/// Two ints (the common case of join tests: keys, counters, `?k2&:(< ?k2 ?k)`) are compared
/// inline, before the general comparison (the same result: `eval::compare` orders ints alike and
/// identity of two ints is equality).
#[inline(always)]
fn compare_slot(op: CmpOp, lhs: &Value, rhs: &Value, exact: bool) -> Result<bool, EvalError> {
    if let (Value::Int(a), Value::Int(b)) = (lhs, rhs) {
        return Ok(match op {
            CmpOp::Eq => a == b,
            CmpOp::Ne => a != b,
            CmpOp::Lt => a < b,
            CmpOp::Le => a <= b,
            CmpOp::Gt => a > b,
            CmpOp::Ge => a >= b,
        });
    }
    compare_values(op, lhs, rhs, exact)
}

/// `compare_slot` past its inline case. CLIPS's order comparisons (`exact`: an untyped slot)
/// take numbers only and fail as its `<`, `>`... fail, the slot being the first argument.
fn compare_values(op: CmpOp, lhs: &Value, rhs: &Value, exact: bool) -> Result<bool, EvalError> {
    let number = |v: &Value| matches!(v, Value::Int(_) | Value::Float(_));
    match op {
        CmpOp::Eq if exact => Ok(lhs == rhs),
        CmpOp::Ne if exact => Ok(lhs != rhs),
        _ if exact && !(number(lhs) && number(rhs)) => {
            let func = match op {
                CmpOp::Lt => Func::Lt,
                CmpOp::Le => Func::Le,
                CmpOp::Gt => Func::Gt,
                _ => Func::Ge,
            };
            let position = if number(lhs) { 2 } else { 1 };
            Err(EvalError::Argument { func, position, expected: "integer or float" })
        }
        _ => eval::compare(op, lhs, rhs),
    }
}

/// A fact's values as patterns address them: its slots, then its template's views.
#[derive(Clone, Copy)]
pub(crate) struct SlotValues<'a> {
    pub slots: &'a [Value],
    pub views: &'a [Value],
}

impl<'a> SlotValues<'a> {
    pub fn of(fact: &'a Fact) -> SlotValues<'a> {
        SlotValues { slots: &fact.slots, views: &fact.views }
    }

    fn get(self, slot: SlotId) -> Option<&'a Value> {
        let i = slot.index();
        match self.slots.get(i) {
            Some(v) => Some(v),
            None => self.views.get(i - self.slots.len()),
        }
    }
}

/// How a fact fares against an alpha memory's tests.
enum AlphaOutcome {
    Pass,
    /// A test was false, after tests that held, none of them with effects: re-running them
    /// could find no error to report.
    Fail,
    /// Failed otherwise (an error, a missing slot, or with tests that may have effects):
    /// `Network::alpha_errors` runs the tests again to report what they meet.
    Recheck,
}

fn alpha_outcome(mem: &AlphaMem, slots: SlotValues, ctx: &Ctx) -> AlphaOutcome {
    for t in &mem.tests {
        match alpha_test(t, slots, ctx) {
            Some(Ok(true)) => {}
            Some(Ok(false)) if !mem.effects => return AlphaOutcome::Fail,
            _ => return AlphaOutcome::Recheck,
        }
    }
    AlphaOutcome::Pass
}

/// One alpha test on a fact's values: `None` if the fact lacks the slot, else the comparison's
/// outcome.
fn alpha_test(t: &AlphaTest, slots: SlotValues, ctx: &Ctx) -> Option<Result<bool, EvalError>> {
    if let AlphaRhs::Pred(e) = &t.rhs {
        return Some(eval::eval_bool(e, &FactEnv { ctx, slots }));
    }
    let lhs = slots.get(t.slot)?;
    Some(match &t.rhs {
        AlphaRhs::Const(v) => compare_slot(t.op, lhs, v, t.exact),
        // A slot against a global (`?n&:(< ?n ?*limit*)`, a loop's bound): read straight from
        // the session, not through the interpreter.
        AlphaRhs::Intra(Expr::Global(g)) => {
            ctx.fns.global(*g).and_then(|rhs| compare_slot(t.op, lhs, &rhs, t.exact))
        }
        AlphaRhs::Intra(e) => {
            eval::eval(e, &FactEnv { ctx, slots }).and_then(|rhs| compare_slot(t.op, lhs, &rhs, t.exact))
        }
        AlphaRhs::Pred(_) => unreachable!("handled above"),
    })
}

struct AlphaMem {
    template: TemplateId,
    tests: Vec<AlphaTest>,
    /// Whether a test evaluates an expression that may have an effect (`tests_have_effects`).
    effects: bool,
    facts: IndexedSet<FactId>,
    indices: Vec<Index<FactId, Vec<SlotId>>>,
    /// Every node with this memory as right input.
    successors: Vec<NodeId>,
    /// The successors whose left memory is non-empty (right unlinking), deepest first.
    linked: SortedSet<(Reverse<u32>, NodeId)>,
    dispatch: Option<(SlotId, Value)>,
    share_key: String,
    refs: u32,
    rule: RuleId,
    /// Its tests as CLIPS's pattern nodes, and the template whose pattern tree they are in
    /// (`pattern_tree`).
    path: Vec<String>,
    tree: TemplateId,
    /// A split template's memory: how many of `tests` come before the pattern's first
    /// constraint on a cut slot, where CLIPS's pattern nodes of the cut begin
    /// (`pattern_tree::shape_position`).
    shape_at: Option<usize>,
}

/// Whether one of the tests evaluates an expression that may have an effect.
fn tests_have_effects(tests: &[AlphaTest]) -> bool {
    tests.iter().any(|t| matches!(&t.rhs, AlphaRhs::Intra(e) | AlphaRhs::Pred(e) if e.has_effects()))
}

/// An expression that failed while facts were matched (`crate::MatchFailure`, by rule id).
pub struct MatchingError {
    pub rule: RuleId,
    pub join_of_pattern: Option<u32>,
    pub error: EvalError,
}

/// What [`Network::modify_in_place`] found.
pub(crate) enum ModifyPath {
    /// Done in place: the caller updates the store, then calls
    /// [`Network::reissue_activations`].
    InPlace,
    /// Retract and assert; with the new contents' alpha memberships when the assert half may
    /// reuse them ([`Network::add_fact_to`]).
    Rematch(Option<(AlphaList, AlphaList)>),
}

/// A template's alpha memories, as a fact of it visits them: the unindexed ones, then by slot
/// (in slot order) the ones whose constant equals the fact's value; each list in creation
/// order.
#[derive(Default)]
struct TemplateDispatch {
    unindexed: Vec<AlphaId>,
    /// Sorted by slot: few templates have more than one or two dispatch slots.
    indexed: Vec<(SlotId, FxMap<Value, Vec<AlphaId>>)>,
    /// How many of the memories test an expression that may have an effect (a generator, a
    /// host function): with none, a fact's memberships depend on its slots and the globals
    /// alone, and finding them twice is finding them once.
    effectful: u32,
}

impl TemplateDispatch {
    fn add(&mut self, dispatch: Option<(SlotId, Value)>, a: AlphaId, effects: bool) {
        self.effectful += u32::from(effects);
        let Some((slot, value)) = dispatch else {
            self.unindexed.push(a);
            return;
        };
        let i = match self.indexed.binary_search_by_key(&slot, |e| e.0) {
            Ok(i) => i,
            Err(i) => {
                self.indexed.insert(i, (slot, FxMap::default()));
                i
            }
        };
        self.indexed[i].1.entry(value).or_default().push(a);
    }

    fn remove(&mut self, dispatch: &Option<(SlotId, Value)>, a: AlphaId, effects: bool) {
        self.effectful -= u32::from(effects);
        match dispatch {
            Some((slot, value)) => {
                let by_value = self.indexed.iter_mut().find(|e| e.0 == *slot).map(|e| &mut e.1);
                if let Some(list) = by_value.and_then(|m| m.get_mut(value)) {
                    list.retain(|&x| x != a);
                }
            }
            None => self.unindexed.retain(|&x| x != a),
        }
    }
}

/// `slot op rhs` between the candidate fact and the token.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct BetaTest {
    slot: SlotId,
    op: CmpOp,
    rhs: BetaRhs,
    /// Equality by identity (an untyped CLIPS slot: `1` is not `1.0`).
    exact: bool,
    /// A comparison with a variable of the slot's own type: it cannot fail to evaluate.
    infallible: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum BetaRhs {
    /// An expression over the token (and the candidate fact), compared with the slot.
    Value(Expr),
    /// A condition on the candidate fact and the token together (`Constraint::Test` reading
    /// earlier patterns' variables: CLIPS's `?z&:(< ?x ?z)`, a test of its pattern's join): the
    /// test holds when it is true; the test's `slot`, `op` and `exact` are unused.
    Pred(Expr),
    /// The first conjuncts of a later `test` condition, each a test of its own (see
    /// `test_filters`): a token for which they are false cannot pass the test, so it is
    /// dropped here, before the joins in between multiply it. The test holds unless they are
    /// false: an error is left for the `test` itself to meet (and report) where the rule has
    /// it. The first `head` conjuncts are an earlier join's filter, which the token passed.
    Filter { conjuncts: Vec<Expr>, head: usize },
    /// A `Pred` that is `and` / `or` / `not` over `eq` / `neq` of variables, constants and
    /// what is read in place from them (`nth$`, `if`): CLIPS's `|` connective
    /// (`(column ?c1 | ?c2 | ?c3)`), waltz's `(eq (nth$ ?kb ?ql) (converse (nth$ ?k ?ls)))`.
    /// Decided without the interpreter, with the same result; where a value needs the
    /// interpreter (an index out of range), it is evaluated as a `Pred`.
    Same(SameTest, Expr),
}

impl BetaRhs {
    fn exprs(&self) -> &[Expr] {
        match self {
            BetaRhs::Value(e) | BetaRhs::Pred(e) | BetaRhs::Same(_, e) => std::slice::from_ref(e),
            BetaRhs::Filter { conjuncts, .. } => conjuncts,
        }
    }
}

/// See [`BetaRhs::Same`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum SameTest {
    /// Whether two leaves are the same value (`eq`), or not (`neq`, `same: false`).
    Compare {
        a: SameLeaf,
        b: SameLeaf,
        same: bool,
    },
    /// Whether `a` is one of `options` (CLIPS's `?x&?a|?b|?c`: an `or` of `eq`s of one leaf),
    /// read once.
    OneOf {
        a: SameLeaf,
        options: Vec<SameLeaf>,
    },
    Any(Vec<SameTest>),
    All(Vec<SameTest>),
    Not(Box<SameTest>),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum SameLeaf {
    Var(VarId),
    Const(Value),
    /// `(nth$ index list)`, an element read in place.
    Nth(Box<SameLeaf>, Box<SameLeaf>),
    /// `(if test then a else b)` as a value (an inlined deffunction: `converse` in waltz).
    If(Box<SameTest>, Box<SameLeaf>, Box<SameLeaf>),
}

impl SameLeaf {
    fn of(e: &Expr) -> Option<SameLeaf> {
        let leaf = |e: &Expr| SameLeaf::of(e).map(Box::new);
        Some(match e {
            Expr::Var(v) => SameLeaf::Var(*v),
            Expr::Const(c) => SameLeaf::Const(c.clone()),
            Expr::Fn(Func::Nth, args) if let [index, list] = args.as_slice() => {
                SameLeaf::Nth(leaf(index)?, leaf(list)?)
            }
            Expr::Fn(Func::If, args) if let [c, then, otherwise] = args.as_slice() => {
                SameLeaf::If(Box::new(SameTest::of(c)?), leaf(then)?, leaf(otherwise)?)
            }
            _ => return None,
        })
    }

    /// The leaf's value, where it is (`None` where the interpreter is needed: an index out
    /// of range, whose `nil` it makes, or not an integer, which it reports).
    fn value<'v>(&'v self, var: &impl Fn(VarId) -> Option<&'v Value>) -> Option<&'v Value> {
        match self {
            SameLeaf::Var(v) => var(*v),
            SameLeaf::Const(c) => Some(c),
            SameLeaf::Nth(index, list) => {
                let (Value::Int(i), Value::Multi(items)) = (index.value(var)?, list.value(var)?) else {
                    return None;
                };
                items.get(usize::try_from(*i).ok()?.checked_sub(1)?)
            }
            SameLeaf::If(test, then, otherwise) => match test.holds(var)? {
                true => then.value(var),
                false => otherwise.value(var),
            },
        }
    }
}

impl SameTest {
    /// `expr` (a CLIPS test, `Func::Truth` around it) in this form, if it has it.
    fn of(expr: &Expr) -> Option<SameTest> {
        let Expr::Fn(f, args) = expr else { return None };
        let all = |args: &[Expr]| args.iter().map(SameTest::of).collect::<Option<Vec<_>>>();
        let leaf = SameLeaf::of;
        Some(match (f, args.as_slice()) {
            (Func::Truth, [a]) => SameTest::of(a)?,
            (Func::Not, [a]) => SameTest::Not(Box::new(SameTest::of(a)?)),
            // One alternative (`(and (eq ?x ?a))`, as a `|` of one term lowers): that one.
            (Func::Or | Func::And, [a]) => SameTest::of(a)?,
            (Func::Or, args) if !args.is_empty() => {
                let items = all(args)?;
                match SameTest::common_eq_leaf(&items) {
                    Some(a) => {
                        let options = items
                            .into_iter()
                            .filter_map(|t| match t {
                                SameTest::Compare { b, .. } => Some(b),
                                _ => None,
                            })
                            .collect();
                        SameTest::OneOf { a, options }
                    }
                    None => SameTest::Any(items),
                }
            }
            (Func::And, args) if !args.is_empty() => SameTest::All(all(args)?),
            (Func::Eq | Func::Neq, [a, b]) => {
                SameTest::Compare { a: leaf(a)?, b: leaf(b)?, same: *f == Func::Eq }
            }
            _ => return None,
        })
    }

    /// The leaf every item compares with `eq`, first (`(or (eq ?x ?a) (eq ?x ?b))`), if any.
    fn common_eq_leaf(items: &[SameTest]) -> Option<SameLeaf> {
        let mut common = None;
        for t in items {
            let SameTest::Compare { a, same: true, .. } = t else { return None };
            match &common {
                None => common = Some(a.clone()),
                Some(c) if c == a => {}
                Some(_) => return None,
            }
        }
        common
    }

    /// Whether the test holds, the variables' values read by `var` (`None` if one cannot be:
    /// the caller evaluates the expression instead).
    fn holds<'v>(&'v self, var: &impl Fn(VarId) -> Option<&'v Value>) -> Option<bool> {
        let value = |l: &'v SameLeaf| l.value(var);
        Some(match self {
            SameTest::Compare { a, b, same } => (value(a)? == value(b)?) == *same,
            SameTest::OneOf { a, options } => {
                let a = value(a)?;
                for o in options {
                    if value(o)? == a {
                        return Some(true);
                    }
                }
                false
            }
            SameTest::Any(items) => {
                for t in items {
                    if t.holds(var)? {
                        return Some(true);
                    }
                }
                false
            }
            SameTest::All(items) => {
                for t in items {
                    if !t.holds(var)? {
                        return Some(false);
                    }
                }
                true
            }
            SameTest::Not(t) => !t.holds(var)?,
        })
    }
}

/// Whether the conjuncts of a filter are false: in order, as `and` evaluates them, each true up
/// to one that is false (an error on the way, or none false: not false). The conjuncts after
/// `head` go first: those before passed an earlier filter, and are only looked at again when a
/// later one is false (they may have failed to evaluate there).
fn filter_is_false(conjuncts: &[Expr], head: usize, env: &dyn Env) -> bool {
    let holds = |c: &Expr| eval::eval_bool(c, env);
    let (before, after) = conjuncts.split_at(head);
    for c in after {
        match holds(c) {
            Ok(true) => {}
            Ok(false) => return before.iter().all(|c| holds(c) == Ok(true)),
            Err(_) => return false,
        }
    }
    false
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct JoinData {
    alpha: AlphaId,
    left_index: usize,
    right_index: usize,
    tests: Vec<BetaTest>,
    /// Locations of the tests' variables (`VarId(i)` is `locs[i]`).
    locs: Vec<Loc>,
}

/// An activation's time tags, inline: no allocation for rules of up to 8 positive patterns.
type ActTags = SmallVec<[u64; 8]>;

/// One token of the arena. `facts` is the whole tuple (a copy of the parent's plus, for a join
/// token, its own fact): reading a variable is one index, no walk up the parent chain.
struct Token {
    node: NodeId,
    parent: u32,
    facts: Tok,
    /// Position in the node's memory (`tokens`), for swap-removal; `NIL` while the token is not
    /// in it (a `not` / `exists` / NCC record whose condition does not hold).
    mem_pos: u32,
    /// The children (tokens whose parent this is), newest first, doubly linked.
    first_child: u32,
    next_sibling: u32,
    prev_sibling: u32,
    /// A join token is listed under its own fact (the tuple's last), doubly linked: retracting
    /// the fact deletes these tokens' subtrees. A `not` / `exists` record has no fact of its
    /// own: the same links list it under its blocker (`Arena::blocked_by`) instead.
    next_of_fact: u32,
    prev_of_fact: u32,
    /// `not` / `exists` records: the one fact that matches the pattern for it, found first and
    /// kept until that fact goes (CLIPS's blocker), `None` while no fact matches.
    blocker: Option<FactId>,
    /// NCC records: how many subnetwork results match.
    count: u32,
    /// While in the memory: the bucket it is in in each of the memory's first two indices
    /// (`NIL` for an index not maintained), so that leaving costs no hashing. Memories with
    /// more indices are rare: a token leaves the others by its key.
    buckets: [u32; BUCKET_IDS],
    /// Set while the token is being deleted: an NCC whose owner is going does not react to the
    /// owner's subnetwork results going with it.
    dying: bool,
    /// A `not` / `exists` record an assert blocked, its block number not settled yet
    /// (`Network::note_block`): meanwhile `entry` holds the part of the change that blocked it
    /// and `count` the node the blocking fact entered at (`NIL`: the record was new).
    pending: bool,
    /// In a parked subtree (see `Network::park`): kept up to date, but invisible (no
    /// activations, not in the conflict set or the partial matches).
    parked: bool,
    /// A `not` / `exists` record whose condition stopped holding, kept in its node's memory
    /// with its subtree parked rather than deleted (see `Network::shut`).
    shut: bool,
    /// A terminal's token (made by `Network::activate`): lets `Network::reissue_below` pass
    /// over the other tokens of a subtree without looking at their nodes.
    terminal: bool,
    /// Terminal tokens: the activation's identity (serial, 0 for other tokens), the change that
    /// made it (for a blocked `not` / `exists` record: its block number), and whether
    /// it is on the agenda (false once fired: refraction).
    serial: u64,
    stamp: u64,
    queued: bool,
    /// Terminal tokens: the node the change that made the activation entered the network at
    /// (`NIL` when unknown): part of its place among that change's activations (`creation_key`).
    entry: u32,
    /// Terminal tokens made by a retract: `Some`, with (for one that unblocked a `not`) the
    /// record's block number, which orders what CLIPS makes (`creation_key`).
    by_retract: Option<u64>,
}

impl Token {
    /// A fresh slot's contents, before `Arena::alloc` fills it.
    fn blank() -> Token {
        Token {
            node: ROOT,
            parent: NIL,
            facts: Tok::new(),
            mem_pos: NIL,
            first_child: NIL,
            next_sibling: NIL,
            prev_sibling: NIL,
            next_of_fact: NIL,
            prev_of_fact: NIL,
            blocker: None,
            count: 0,
            buckets: [NIL; BUCKET_IDS],
            dying: false,
            pending: false,
            parked: false,
            shut: false,
            terminal: false,
            serial: 0,
            stamp: 0,
            queued: false,
            entry: NIL,
            by_retract: None,
        }
    }
}

/// Where an activation stands on the agenda (`Network::activation_places`), in terms another
/// network built from the same rules can take over: its change, the step of its rule's path
/// the change entered at, and (made by a retract) the unblocked record's block number.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Place {
    stamp: u64,
    entry_step: Option<usize>,
    by_retract: Option<u64>,
}

/// The token arena: slots reused through a free list, so tokens cost no allocation once the
/// arena has grown to the largest conflict set.
struct Arena {
    toks: Vec<Token>,
    free: Vec<u32>,
    /// By a fact's slot index: the first join token ending with that fact (`NIL` if none).
    of_fact: Vec<u32>,
    /// By a fact's slot index: the first `not` / `exists` record (of any node) that the fact
    /// blocks (`NIL` if none). When the fact goes, only these records look for another blocker.
    /// One list for all nodes, each node taking its own from it: a vector lookup per blocker
    /// set or cleared, and a fact rarely blocks records of many nodes.
    blocked_by: Vec<u32>,
    /// Tokens made in parked subtrees since a shut record last opened or shut records were
    /// last let go, and how many tokens were live then (`Network::unshut_idle`).
    parked_made: usize,
    live_then: usize,
}

impl Arena {
    fn new() -> Arena {
        let mut arena = Arena {
            toks: Vec::new(),
            free: Vec::new(),
            of_fact: Vec::new(),
            blocked_by: Vec::new(),
            parked_made: 0,
            live_then: 0,
        };
        arena.alloc(ROOT, NIL, None);
        arena
    }

    fn get(&self, t: TokenId) -> &Token {
        &self.toks[t.0 as usize]
    }

    /// Starts counting `parked_made` afresh.
    fn mark_parked_made(&mut self) {
        self.parked_made = 0;
        self.live_then = self.toks.len() - self.free.len();
    }
    fn get_mut(&mut self, t: TokenId) -> &mut Token {
        &mut self.toks[t.0 as usize]
    }

    /// A new token, its tuple its parent's extended by `fact` (a join token's own fact), linked
    /// first among its parent's children and, for a join token, first among its fact's tokens.
    /// Built in place in its slot (a freed slot keeps its tuple's buffer): no token or tuple is
    /// assembled elsewhere and moved in.
    fn alloc(&mut self, node: NodeId, parent: u32, fact: Option<FactId>) -> TokenId {
        let (next_sibling, parked) = match parent {
            NIL => (NIL, false),
            p => (self.toks[p as usize].first_child, self.toks[p as usize].parked),
        };
        let next_of_fact = match fact {
            Some(f) => {
                let i = f.index() as usize;
                if self.of_fact.len() <= i {
                    self.of_fact.resize(i + 1, NIL);
                }
                self.of_fact[i]
            }
            None => NIL,
        };
        let id = match self.free.pop() {
            Some(i) => i,
            None => {
                self.toks.push(Token::blank());
                (self.toks.len() - 1) as u32
            }
        };
        // The parent is live and the slot was free: two distinct tokens.
        let (tok, parent_facts) = match parent {
            NIL => (&mut self.toks[id as usize], &[][..]),
            p => {
                let (lo, hi) = self.toks.split_at_mut(id.max(p) as usize);
                match p < id {
                    true => (&mut hi[0], &lo[p as usize].facts[..]),
                    false => (&mut lo[id as usize], &hi[0].facts[..]),
                }
            }
        };
        // By pushes: SmallVec's generic `extend` costs more than the few facts of a tuple.
        tok.facts.clear();
        for &f in parent_facts {
            tok.facts.push(f);
        }
        if let Some(f) = fact {
            tok.facts.push(f);
        }
        tok.node = node;
        tok.parent = parent;
        tok.mem_pos = NIL;
        tok.first_child = NIL;
        tok.next_sibling = next_sibling;
        tok.prev_sibling = NIL;
        tok.next_of_fact = next_of_fact;
        tok.prev_of_fact = NIL;
        tok.blocker = None;
        tok.count = 0;
        tok.buckets = [NIL; BUCKET_IDS];
        tok.dying = false;
        tok.pending = false;
        tok.parked = parked;
        self.parked_made += parked as usize;
        tok.shut = false;
        tok.terminal = false;
        tok.serial = 0;
        tok.entry = NIL;
        tok.by_retract = None;
        tok.stamp = 0;
        tok.queued = false;
        if next_sibling != NIL {
            self.toks[next_sibling as usize].prev_sibling = id;
        }
        if parent != NIL {
            self.toks[parent as usize].first_child = id;
        }
        if let Some(f) = fact {
            if next_of_fact != NIL {
                self.toks[next_of_fact as usize].prev_of_fact = id;
            }
            self.of_fact[f.index() as usize] = id;
        }
        TokenId(id)
    }

    /// Unlinks a token from its parent and its fact (or its blocker) and frees its slot. Its
    /// children must be gone already.
    fn release(&mut self, t: TokenId, is_join: bool) {
        self.unblock(t);
        let tok = &self.toks[t.0 as usize];
        let (parent, prev, next) = (tok.parent, tok.prev_sibling, tok.next_sibling);
        let (prev_f, next_f) = (tok.prev_of_fact, tok.next_of_fact);
        let fact = if is_join { tok.facts.last().copied() } else { None };
        if prev != NIL {
            self.toks[prev as usize].next_sibling = next;
        } else if parent != NIL {
            self.toks[parent as usize].first_child = next;
        }
        if next != NIL {
            self.toks[next as usize].prev_sibling = prev;
        }
        if let Some(f) = fact {
            if prev_f != NIL {
                self.toks[prev_f as usize].next_of_fact = next_f;
            } else if let Some(head) = self.of_fact.get_mut(f.index() as usize)
                && *head == t.0
            {
                *head = next_f;
            }
            if next_f != NIL {
                self.toks[next_f as usize].prev_of_fact = prev_f;
            }
        }
        let tok = &mut self.toks[t.0 as usize];
        tok.serial = 0;
        tok.queued = false;
        tok.shut = false;
        tok.mem_pos = NIL;
        tok.first_child = NIL;
        tok.facts.clear();
        self.free.push(t.0);
    }

    /// Makes fact `f` record `rec`'s blocker, listed first among the records `f` blocks.
    /// Fact `f` blocks record `rec`, as block number `seq` (`Network::next_block_seq`).
    fn block(&mut self, rec: TokenId, f: FactId, seq: u64) {
        debug_assert!(self.get(rec).blocker.is_none(), "a record has one blocker at a time");
        let i = f.index() as usize;
        if self.blocked_by.len() <= i {
            self.blocked_by.resize(i + 1, NIL);
        }
        let next = self.blocked_by[i];
        if next != NIL {
            self.toks[next as usize].prev_of_fact = rec.0;
        }
        self.blocked_by[i] = rec.0;
        let tok = self.get_mut(rec);
        tok.blocker = Some(f);
        tok.stamp = seq;
        tok.next_of_fact = next;
        tok.prev_of_fact = NIL;
    }

    /// Takes record `rec` off its blocker's list (if it has a blocker).
    fn unblock(&mut self, rec: TokenId) {
        let tok = self.get_mut(rec);
        let Some(f) = tok.blocker.take() else { return };
        let (prev, next) = (tok.prev_of_fact, tok.next_of_fact);
        tok.prev_of_fact = NIL;
        tok.next_of_fact = NIL;
        if prev != NIL {
            self.toks[prev as usize].next_of_fact = next;
        } else if let Some(head) = self.blocked_by.get_mut(f.index() as usize)
            && *head == rec.0
        {
            *head = next;
        }
        if next != NIL {
            self.toks[next as usize].prev_of_fact = prev;
        }
    }

    /// The first record that fact `f` blocks.
    fn first_blocked(&self, f: FactId) -> Option<TokenId> {
        match self.blocked_by.get(f.index() as usize) {
            Some(&t) if t != NIL => Some(TokenId(t)),
            _ => None,
        }
    }

    /// Whether the activation `serial` is token `t`'s and on the agenda.
    fn queued(&self, t: TokenId, serial: u64) -> bool {
        self.toks.get(t.0 as usize).is_some_and(|tok| tok.serial == serial && tok.queued)
    }

    /// The first join token ending with fact `f`.
    fn first_of_fact(&self, f: FactId) -> Option<TokenId> {
        match self.of_fact.get(f.index() as usize) {
            Some(&t) if t != NIL => Some(TokenId(t)),
            _ => None,
        }
    }

    fn first_child(&self, t: TokenId) -> Option<TokenId> {
        match self.toks[t.0 as usize].first_child {
            NIL => None,
            c => Some(TokenId(c)),
        }
    }
}

enum Kind {
    Root,
    Join(JoinData),
    /// `recs`: parent token -> this node's record of it (its blocker, the first fact found
    /// that matches the pattern for it; in the memory while the condition holds: no blocker
    /// for a `not`, one for an `exists`).
    Neg {
        join: JoinData,
        recs: FxMap<TokenId, TokenId>,
        exists: bool,
    },
    /// `recs`: owner token -> this node's record of it (its count of subnetwork results).
    Ncc {
        partner: NodeId,
        partner_index: usize,
        recs: FxMap<TokenId, TokenId>,
        exists: bool,
    },
    Test {
        expr: Expr,
        locs: Vec<Loc>,
    },
    /// Never matches: an empty `not {}`.
    Never,
    /// Its memory holds its activations' tokens, fired or not.
    Terminal {
        rule: RuleId,
        salience: i32,
    },
}

impl Kind {
    /// The alpha memory a join, `not` or `exists` node reads on its right.
    fn alpha(&self) -> Option<AlphaId> {
        match self {
            Kind::Join(j) | Kind::Neg { join: j, .. } => Some(j.alpha),
            _ => None,
        }
    }

    /// An NCC node's partner (the bottom of its subnetwork).
    fn partner(&self) -> Option<NodeId> {
        match self {
            Kind::Ncc { partner, .. } => Some(*partner),
            _ => None,
        }
    }
}

/// A node's output tokens (ids, swap-removed by the position kept in each token) and its hash
/// indices over them.
struct Memory {
    tokens: Vec<TokenId>,
    indices: Vec<Index<TokenId, Vec<KeyPart>>>,
}

struct Node {
    parent: Option<NodeId>,
    kind: Kind,
    depth: u32,
    /// Length of the tokens this node outputs.
    len: u32,
    memory: Memory,
    all_children: Vec<NodeId>,
    /// Children that receive left activations: all but joins whose alpha memory is empty (left
    /// unlinking).
    children: SortedSet<NodeId>,
    /// How many NCC nodes have this node as their subnetwork's bottom: only then does a token
    /// that goes need to tell its children apart.
    ncc_partners: u32,
    /// Joins: the slots of their own fact that they and the nodes below read (`reads_below`
    /// with no tests allowed, and with infallible tests allowed): what decides whether a modify
    /// can skip rematching and whether the join's tokens can be parked.
    reads: [Option<u64>; 2],
    /// `not` / `exists` nodes: whether every node below evaluates only expressions of its
    /// tokens' and facts' values (`Expr::reads_only_vars`) and none is an NCC, so that a
    /// subtree kept up to date while invisible is what rebuilding it later would make
    /// (`Network::shut`).
    pure_below: bool,
    share_key: Option<String>,
    refs: u32,
    rule: RuleId,
    /// The node CLIPS's network has in this one's place, for the order of ties
    /// (`creation_key`): itself, but for a join given filters (`BetaRhs::Filter`, which CLIPS
    /// does not move), the first join that is the same without them.
    tie: NodeId,
}

/// A small ordered set as a sorted vector: a node's linked children (creation order) and an
/// alpha memory's linked successors (deepest first). The hot path copies them out on every
/// token or fact (a slice copy); links change only on memory transitions.
struct SortedSet<T>(Vec<T>);

impl<T> Default for SortedSet<T> {
    fn default() -> Self {
        SortedSet(Vec::new())
    }
}

impl<T: Ord + Copy> SortedSet<T> {
    fn insert(&mut self, x: T) {
        if let Err(i) = self.0.binary_search(&x) {
            self.0.insert(i, x);
        }
    }
    fn remove(&mut self, x: &T) {
        if let Ok(i) = self.0.binary_search(x) {
            self.0.remove(i);
        }
    }
    /// The greatest element below `bound` (the last one when `bound` is `None`).
    fn last_below(&self, bound: Option<T>) -> Option<T> {
        let end = match bound {
            None => self.0.len(),
            Some(b) => self.0.partition_point(|x| *x < b),
        };
        end.checked_sub(1).map(|i| self.0[i])
    }
    fn clear(&mut self) {
        self.0.clear();
    }
}

/// The alpha memories each live fact is in, by the fact's slot index (a fact store slot holds
/// one live fact at a time): a vector lookup instead of a hash per assert and retract.
#[derive(Default)]
struct FactAlphas(Vec<AlphaList>);

pub(crate) type AlphaList = SmallVec<[AlphaId; 4]>;

impl FactAlphas {
    fn slot(&mut self, f: FactId) -> &mut AlphaList {
        let i = f.index() as usize;
        if self.0.len() <= i {
            self.0.resize_with(i + 1, AlphaList::new);
        }
        &mut self.0[i]
    }
    fn take(&mut self, f: FactId) -> AlphaList {
        self.0.get_mut(f.index() as usize).map(std::mem::take).unwrap_or_default()
    }
    fn clear(&mut self) {
        self.0.iter_mut().for_each(AlphaList::clear);
    }
}

/// Something that happened to the conflict set, for `watch activations`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ActivationChange {
    pub added: bool,
    pub rule: RuleId,
    pub facts: Vec<FactId>,
    pub tags: Vec<u64>,
    /// The part of a change it happened in (`Network::log_phase`), and its place in it as CLIPS
    /// makes one change's activations: by node as the change visits them (`creation_key`) for
    /// an activation made, by the node the change entered at for one withdrawn. The log is
    /// printed in this order (`Session::flush_activations`).
    pub phase: u64,
    pub order: Vec<u64>,
}

/// What the session knows of one rule's place in the network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct RuleNet {
    pub terminal: NodeId,
    /// Where each top-level variable is (RHS bindings).
    pub locs: Vec<Option<Loc>>,
    nodes: Vec<NodeId>,
    alphas: Vec<AlphaId>,
    /// For `matches`: every pattern's alpha memory (nested ones flagged) and the node after
    /// each top-level condition.
    pub patterns: Vec<(AlphaId, TemplateId, bool)>,
    pub top_nodes: Vec<NodeId>,
}

/// Which order `Network::creation_key` gives a change's tokens in: the order CLIPS makes them
/// in, or (for `watch activations`) the order it deletes the tokens below a `not` record the
/// change blocked: each node's tokens newest first (a partial match's children are listed
/// newest first), the nodes in the order they are made in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    Made,
    Deleted,
}

/// What `Network::creation_key` needs of a terminal's path from the root, worked out once per
/// network shape (`Network::tie_plans`, dropped when rules come or go).
struct TiePlan {
    /// The path's nodes, the root's child first.
    steps: Box<[TieStep]>,
    /// The index in `steps` of each join, in order: a token has one fact per join.
    joins: SmallVec<[usize; 8]>,
    /// For a path without joins, the creation key of its activation made by the root token
    /// alone (at a reset, or as the rule is defined); empty for the others. CLIPS 6.30 primes
    /// first the joins entered from the left (the one all rules without patterns share, made
    /// by the first of them; a leading `test`'s), then those entered from the right (a leading
    /// `not` / `exists`), each kind newest first; below each, children newest first.
    root_key: Vec<u64>,
    /// The nodes of the subnetworks of the path's NCCs (`forall`, `not (and ...)`), each with
    /// the index of its NCC's step: a change that enters one reaches the path at the NCC.
    subnets: Vec<(usize, TieStep)>,
}

struct TieStep {
    node: NodeId,
    /// `Node::tie`: the node whose place it has in CLIPS's order.
    tie: NodeId,
    /// `Network::alpha_rank`.
    rank: pattern_tree::AlphaRank,
    join: bool,
    /// A `not` / `exists` (of a pattern or a group).
    negated: bool,
}

impl TiePlan {
    /// The time tags of an activation's conditions in order (`tags`: its facts'), as CLIPS's
    /// lex and mea strategies read them: a pattern's fact's, 0 for a `not` / `exists`, which
    /// matches no fact (so `(a) (not (b))` is more recent than `(a)` alone).
    fn condition_tags(&self, tags: &[u64]) -> ActTags {
        let mut facts = tags.iter().copied();
        let tag = |s: &TieStep| match (s.join, s.negated) {
            (true, _) => facts.next(),
            (false, true) => Some(0),
            (false, false) => None,
        };
        self.steps.iter().filter_map(tag).collect()
    }

    /// The index in `steps` of the join of the newest fact's first position (a fact in two
    /// patterns of a rule enters at the first, the later join meeting it in its alpha memory).
    /// Returns it with the newest tag.
    fn newest_join(&self, tags: &[u64]) -> Option<(usize, u64)> {
        let newest = *tags.iter().max()?;
        let pos = tags.iter().position(|&t| t == newest)?;
        Some((*self.joins.get(pos)?, newest))
    }

    /// The creation key of the token of `steps[..len]` with `tags`, entered at `steps[entry]`
    /// (by this change) or, with `None`, made by the change of its newest fact; `flip` reverses
    /// the order (a memory walked newest first). `unblocked`: the entry is a `not` a retract
    /// unblocked, for the record of block number `unblocked` (see `creation_key`).
    /// `Order::Deleted` puts the facts below the entry newest first (see `Order`).
    #[allow(clippy::too_many_arguments)]
    fn creation_key_on(
        &self,
        len: usize,
        tags: &[u64],
        entry: Option<usize>,
        at: Option<&TieStep>,
        flip: bool,
        unblocked: Option<u64>,
        order: Order,
        out: &mut Vec<u64>,
    ) {
        let reverse_entry = unblocked.is_some();
        let below_w = |x: u64| if flip { u64::MAX - x } else { x };
        let w = |x: u64| if flip != reverse_entry { u64::MAX - x } else { x };
        let e = match entry {
            Some(e) => e,
            None => {
                let Some((e, newest)) = self.newest_join(tags) else { return };
                out.push(w(newest));
                e
            }
        };
        let step = &self.steps[e];
        // The node the change entered at: the entry step's, or one in its subnetwork (`at`).
        let from = at.unwrap_or(step);
        let left = self.joins.partition_point(|&j| j < e);
        out.push(w(u64::MAX - from.rank.block as u64));
        // The splits of one fact (`Template::segments`) go through the alpha nodes of their
        // block in turn; any other fact (and a `not` / `exists` entered) is split 0.
        let ordinal = tags.get(left).filter(|_| step.join).map_or(0, |&tag| split_ordinal(tag));
        out.push(w(ordinal));
        out.push(w(u64::MAX - from.rank.own as u64));
        // A retract unblocks the records its fact blocked through one alpha node last blocked
        // first, whatever their nodes (CLIPS keeps one list per alpha match): by the changes
        // that blocked them, then, of one change's, by node as that change met them, then by
        // block number. The tokens an entry is entered for are met newest first.
        match unblocked {
            Some(seq) => {
                let tie = w(u64::MAX - from.tie.0 as u64);
                out.extend([u64::MAX - (seq >> BLOCK_CHANGE_SHIFT), tie, u64::MAX - seq]);
            }
            None => {
                out.push(w(u64::MAX - from.tie.0 as u64));
                if left > 0 {
                    self.creation_key_on(e, &tags[..left], None, None, !flip, None, Order::Made, out);
                }
            }
        }
        // Below the entry: each node, and a join's fact (the entry's own fact is not repeated).
        let below = &self.steps[e + 1..len];
        out.reserve(2 * below.len());
        let mut t = left + usize::from(step.join);
        let tag_w = |tag: u64| match order {
            Order::Made => below_w(tag),
            Order::Deleted => u64::MAX - below_w(tag),
        };
        for s in below {
            out.push(below_w(u64::MAX - s.tie.0 as u64));
            if s.join {
                out.push(tag_w(tags[t]));
                t += 1;
            }
        }
    }
}

pub(crate) struct Network {
    nodes: Vec<Option<Node>>,
    alphas: Vec<Option<AlphaMem>>,
    /// By template index.
    dispatch: Vec<TemplateDispatch>,
    share: FxMap<String, NodeId>,
    /// Joins by their share key without filters: the first made (see `Node::tie`).
    tie_twins: FxMap<String, NodeId>,
    alpha_share: FxMap<String, AlphaId>,
    fact_alphas: FactAlphas,
    toks: Arena,
    /// The activations on the agendas, one per module (CLIPS modules; a `.rules` program has
    /// `MAIN`'s alone): terminal token and serial (a token id alone could name a later token in
    /// the same slot).
    agendas: Vec<Agenda<(TokenId, u64)>>,
    /// By rule id: the module whose agenda takes its activations, and whether an activation
    /// pushes that module onto the focus stack (`auto-focus`).
    rule_modules: Vec<(ModuleId, bool)>,
    /// Each rule's `Rule::specificity`, by rule id, for the simplicity and complexity keys.
    rule_specificity: Vec<u32>,
    pub strategy: Strategy,
    /// The stamp of the working-memory change being propagated.
    pub stamp: u64,
    /// Counts the blocks of `not` / `exists` records: a record's number orders it in its
    /// blocker's list as CLIPS orders it (the last blocked first).
    block_seq: u64,
    /// While a retract unblocks a `not` record: its block's number (`creation_key`).
    unblocking: u64,
    next_serial: u64,
    /// Truth maintenance: activation serial -> facts it logically supports.
    pub supports: FxMap<u64, Vec<FactId>>,
    /// Facts that lost one support during the last propagation.
    /// Facts that lost a support in this change, with when the support was made
    /// (`drop_support`).
    pub lost_support: Vec<(u64, FactId)>,
    pub watch_activations: bool,
    pub activation_log: Vec<ActivationChange>,
    /// The part of a change under way (`begin_log_phase`), for the activation log's order.
    log_phase: u64,
    /// Whether this part is an assert, whose log is put in creation order.
    log_in_creation_order: bool,
    /// Evaluation errors met while matching (the test counts as failed).
    pub errors: Vec<MatchingError>,
    /// Node activations (left and right) so far: what unlinking saves shows here.
    pub visits: u64,
    /// Parked join tokens (see `Network::park`), by node.
    parked: Vec<(NodeId, TokenId)>,
    /// Whether a test in a parked subtree failed to evaluate since the network was last
    /// cleared. The error was not reported (CLIPS would not have evaluated the test then), so
    /// shut records are rebuilt when they open, which meets and reports it as CLIPS does; none
    /// are shut meanwhile.
    parked_error: bool,
    /// `reissue_below`'s list of what it makes again (an activation's rule and salience, or a
    /// record to block again), kept for its buffer.
    remade: Vec<(TokenId, Option<(RuleId, i32)>)>,
    /// Reused buffers for an activation's time tags and agenda key (`queue`).
    tag_buf: Vec<u64>,
    key_buf: Vec<u64>,
    /// Terminal node id -> its `TiePlan`, made on first use.
    tie_plans: Vec<Option<Rc<TiePlan>>>,
    /// By CLIPS alpha node (an alpha memory and one of its indices): its rank in the order a
    /// fact visits them (`pattern_tree`), worked out when first needed after rules changed.
    alpha_ranks: FxMap<(AlphaId, usize), pattern_tree::AlphaRank>,
    alpha_ranks_ready: bool,
    /// The node the change being propagated entered at (a fact's right activation or removal).
    entry: Option<NodeId>,
}

const ROOT: NodeId = NodeId(0);

pub(crate) mod image;
mod pattern_tree;

struct MatchEnv<'a> {
    ctx: &'a Ctx<'a>,
    tok: &'a [FactId],
    extra: Option<FactId>,
    locs: &'a [Loc],
}

impl<'a> MatchEnv<'a> {
    /// A variable's value, borrowed from its fact's slot.
    fn is_fact_var(&self, var: VarId) -> bool {
        matches!(self.locs.get(var.index()), Some(Loc { slot: None, .. }))
    }

    fn slot_of(&self, var: VarId) -> Result<&'a Value, EvalError> {
        let loc = self.locs.get(var.index()).ok_or(EvalError::Unavailable("unlocated variables"))?;
        let fact = self.fact_at(loc)?;
        let slot = loc.slot.ok_or(EvalError::Unavailable("values of fact variables"))?;
        let fact = self.ctx.facts.fact(fact).ok_or(EvalError::Unavailable("retracted facts"))?;
        fact.slot(slot).ok_or(EvalError::Type("slot out of range"))
    }

    /// The fact at a variable's position: the token's, or the one being matched.
    fn fact_at(&self, loc: &Loc) -> Result<FactId, EvalError> {
        match self.tok.get(loc.pos as usize) {
            Some(&f) => Ok(f),
            None => self.extra.ok_or(EvalError::Unavailable("unbound variables")),
        }
    }
}

impl Env for MatchEnv<'_> {
    fn var(&self, var: VarId) -> Result<Value, EvalError> {
        // A fact variable (`?f <- (a)` read by `(test (neq ?f ?g))`): the fact's address.
        if let Some(loc @ Loc { slot: None, .. }) = self.locs.get(var.index()) {
            let fact = self.fact_at(loc)?;
            let facts = self.ctx.facts;
            return Ok(Value::Fact(facts.owner(fact).to_bits(), facts.tag(fact)));
        }
        self.slot_of(var).cloned()
    }
    fn var_ref(&self, var: VarId) -> Option<&Value> {
        self.slot_of(var).ok()
    }
    fn outer(&self) -> Option<&dyn Env> {
        Some(self.ctx.fns)
    }
    // The leaves tests read most, straight from the session's functions: one call, not a
    // dynamic one through `outer`.
    fn symbols(&self) -> Result<&prodc_ir::Symbols, EvalError> {
        self.ctx.fns.symbols()
    }
    fn global(&self, global: prodc_ir::GlobalId) -> Result<Value, EvalError> {
        self.ctx.fns.global(global)
    }
}

struct FactEnv<'a> {
    ctx: &'a Ctx<'a>,
    slots: SlotValues<'a>,
}

impl Env for FactEnv<'_> {
    fn var(&self, var: VarId) -> Result<Value, EvalError> {
        self.slots.get(SlotId(var.0)).cloned().ok_or(EvalError::Type("slot out of range"))
    }
    fn var_ref(&self, var: VarId) -> Option<&Value> {
        self.slots.get(SlotId(var.0))
    }
    fn outer(&self) -> Option<&dyn Env> {
        Some(self.ctx.fns)
    }
    // The leaves tests read most, straight from the session's functions: one call, not a
    // dynamic one through `outer`.
    fn symbols(&self) -> Result<&prodc_ir::Symbols, EvalError> {
        self.ctx.fns.symbols()
    }
    fn global(&self, global: prodc_ir::GlobalId) -> Result<Value, EvalError> {
        self.ctx.fns.global(global)
    }
}

/// Per test of a join, the value its variable has in one token, read once (`None`: a test
/// evaluated each time, a variable of the candidate fact, or a test past the fourth): what a
/// scan of many candidate facts for one token (a left activation's join, a `not`'s search for
/// a blocker) compares each fact with, instead of locating the variable again for every fact.
/// An array, not a vector: it is made once per scan, for one or two tests as a rule.
type TokenSide<'c> = [Option<&'c Value>; 4];

/// The token's side of `j`'s tests (see [`TokenSide`]).
fn token_side<'c>(j: &JoinData, tok: &[FactId], ctx: &Ctx<'c>) -> TokenSide<'c> {
    let facts: &'c FactStore = ctx.facts;
    let mut side = [None; 4];
    for (s, t) in side.iter_mut().zip(&j.tests) {
        if let BetaRhs::Value(Expr::Var(v)) = t.rhs
            && let Some(loc) = j.locs.get(v.index())
            && let (Some(&f), Some(slot)) = (tok.get(loc.pos as usize), loc.slot)
        {
            *s = facts.fact(f).and_then(|f| f.slot(slot));
        }
    }
    side
}

/// Whether fact `fact` passes `j`'s tests against token `tok`; `side`, if given, is the
/// token's side of them (`token_side`), else every variable is located here. Inline: it runs
/// once per candidate of every scan.
#[inline(always)]
fn run_beta_tests(
    j: &JoinData,
    side: Option<&[Option<&Value>]>,
    tok: &[FactId],
    fact: FactId,
    ctx: &Ctx,
) -> Result<bool, EvalError> {
    if j.tests.is_empty() {
        return Ok(true);
    }
    let Some(f) = ctx.facts.fact(fact) else { return Ok(false) };
    for (i, t) in j.tests.iter().enumerate() {
        let pass = match side.and_then(|s| s.get(i).copied().flatten()) {
            Some(rhs) => {
                let Some(lhs) = f.slot(t.slot) else { return Ok(false) };
                compare_slot(t.op, lhs, rhs, t.exact)?
            }
            None => beta_test(j, t, f, tok, fact, ctx)?,
        };
        if !pass {
            return Ok(false);
        }
    }
    Ok(true)
}

/// One test of `j` whose right-hand side is not read beforehand: the candidate fact's slot
/// against its variable, located now, or its expression, evaluated; or a predicate, evaluated.
fn beta_test(
    j: &JoinData,
    t: &BetaTest,
    f: &Fact,
    tok: &[FactId],
    fact: FactId,
    ctx: &Ctx,
) -> Result<bool, EvalError> {
    let env = MatchEnv { ctx, tok, extra: Some(fact), locs: &j.locs };
    let rhs = match &t.rhs {
        BetaRhs::Pred(e) => return eval::eval_bool(e, &env),
        BetaRhs::Same(test, e) => {
            return match test.holds(&|v| env.slot_of(v).ok()) {
                Some(holds) => Ok(holds),
                None => eval::eval_bool(e, &env),
            };
        }
        BetaRhs::Filter { conjuncts, head } => return Ok(!filter_is_false(conjuncts, *head, &env)),
        BetaRhs::Value(rhs) => rhs,
    };
    let Some(lhs) = f.slot(t.slot) else { return Ok(false) };
    match rhs {
        // A fact variable (`(moves (id ?node))`, `?node` a fact's address): its address.
        Expr::Var(v) if env.is_fact_var(*v) => compare_slot(t.op, lhs, &env.var(*v)?, t.exact),
        // A variable (`sex != ?s1`) is compared in place: no evaluation, no clone.
        Expr::Var(v) => compare_slot(t.op, lhs, env.slot_of(*v)?, t.exact),
        rhs => compare_slot(t.op, lhs, &eval::eval(rhs, &env)?, t.exact),
    }
}

fn new_memory() -> Memory {
    Memory { tokens: Vec::new(), indices: Vec::new() }
}

/// What a missing slot reads as in a key (facts are validated on entry; this keeps keys total).
static MISSING: Value = Value::Bool(false);

/// One component of a key read in place.
enum AtomRef<'a> {
    V(&'a Value),
    F(FactId),
}

/// A join key read in place from a token (by a beta index's spec) or a fact (by an alpha
/// index's spec): hashed and compared without being built, so a lookup clones no value.
#[derive(Clone, Copy)]
enum Probe<'a> {
    Tok(&'a [KeyPart], &'a [FactId], &'a FactStore),
    Fact(&'a [SlotId], &'a Fact),
}

impl<'a> Probe<'a> {
    fn len(&self) -> usize {
        match self {
            Probe::Tok(spec, ..) => spec.len(),
            Probe::Fact(spec, _) => spec.len(),
        }
    }

    fn atom(&self, i: usize) -> AtomRef<'a> {
        match *self {
            Probe::Tok(spec, tok, facts) => match spec[i] {
                KeyPart::Fact(pos) => AtomRef::F(tok[pos as usize]),
                KeyPart::Slot(pos, slot) => {
                    AtomRef::V(facts.fact(tok[pos as usize]).and_then(|f| f.slot(slot)).unwrap_or(&MISSING))
                }
            },
            Probe::Fact(spec, fact) => AtomRef::V(fact.slot(spec[i]).unwrap_or(&MISSING)),
        }
    }

    /// Equal keys hash equal whichever side they are read from.
    fn hash(&self) -> u64 {
        let mut h = FxHasher::default();
        for i in 0..self.len() {
            match self.atom(i) {
                AtomRef::V(v) => {
                    h.write_u8(0);
                    v.hash(&mut h);
                }
                AtomRef::F(f) => {
                    h.write_u8(1);
                    f.hash(&mut h);
                }
            }
        }
        h.finish()
    }

    /// Whether two keys read in place are equal (a probe against a bucket's first item).
    fn same(&self, other: &Probe) -> bool {
        self.len() == other.len()
            && (0..self.len()).all(|i| match (self.atom(i), other.atom(i)) {
                (AtomRef::V(a), AtomRef::V(b)) => a == b,
                (AtomRef::F(a), AtomRef::F(b)) => a == b,
                _ => false,
            })
    }
}

/// Whether beta index `spec`'s key of token `rep` equals `probe`.
fn tok_has_key(probe: &Probe, spec: &[KeyPart], toks: &Arena, facts: &FactStore, rep: TokenId) -> bool {
    probe.same(&Probe::Tok(spec, &toks.get(rep).facts, facts))
}

/// Whether alpha index `spec`'s key of fact `rep` equals `probe`.
fn fact_has_key(probe: &Probe, spec: &[SlotId], facts: &FactStore, rep: FactId) -> bool {
    facts.fact(rep).is_some_and(|f| probe.same(&Probe::Fact(spec, f)))
}

/// Records in a token that it is in bucket `b` of index `i`.
fn set_bucket(buckets: &mut [u32; BUCKET_IDS], i: usize, b: u32) {
    if let Some(slot) = buckets.get_mut(i) {
        *slot = b;
    }
}

/// How many bucket ids a token keeps (see `Token::buckets`).
const BUCKET_IDS: usize = 2;

/// Files token `t` in a beta index under its key (hashed as `hash`); returns the bucket's id
/// (tokens keep it, to leave the bucket without hashing).
fn beta_index_insert(
    idx: &mut Index<TokenId, Vec<KeyPart>>,
    hash: u64,
    t: TokenId,
    toks: &Arena,
    facts: &FactStore,
) -> u32 {
    let Index { spec, map, .. } = idx;
    let probe = Probe::Tok(spec, &toks.get(t).facts, facts);
    map.insert(hash, |&rep| tok_has_key(&probe, spec, toks, facts, rep), t)
}

/// The hashes of fact `fact`'s keys in alpha memory `mem`'s indices (`None` where an index is
/// not maintained): computed once per insert or remove, for the memory's indices and for its
/// successors' lookups, which probe their parents' indices with the same key.
fn alpha_hashes(mem: &AlphaMem, fact: &Fact) -> Hashes {
    mem.indices.iter().map(|idx| idx.maintained().then(|| Probe::Fact(&idx.spec, fact).hash())).collect()
}

/// Per index of a memory, the hash of one item's key (`None`: not maintained, or not known).
type Hashes = SmallVec<[Option<u64>; 4]>;

/// The hint for index `i` among `hashes`, else `probe`'s hash computed.
fn hash_of(hashes: &[Option<u64>], i: usize, probe: &Probe) -> u64 {
    hashes.get(i).copied().flatten().unwrap_or_else(|| probe.hash())
}

fn collect_vars(e: &Expr, out: &mut Vec<VarId>) {
    match e {
        Expr::Var(v) => out.push(*v),
        Expr::Const(_) | Expr::TaskVar(_) | Expr::Data(_) | Expr::Global(_) => {}
        Expr::Component(e, _) | Expr::Unary(_, e) => collect_vars(e, out),
        Expr::Binary(_, a, b) => {
            collect_vars(a, out);
            collect_vars(b, out);
        }
        Expr::Builtin(_, args) | Expr::Call(_, args) | Expr::Fn(_, args) => {
            args.iter().for_each(|a| collect_vars(a, out))
        }
    }
}

/// Rewrites every variable of `e` through `map`.
fn rename_vars(e: &Expr, map: &mut dyn FnMut(VarId) -> Result<VarId, String>) -> Result<Expr, String> {
    Ok(match e {
        Expr::Var(v) => Expr::Var(map(*v)?),
        Expr::Const(_) | Expr::TaskVar(_) | Expr::Data(_) | Expr::Global(_) => e.clone(),
        Expr::Component(x, i) => Expr::Component(Box::new(rename_vars(x, map)?), *i),
        Expr::Unary(op, x) => Expr::Unary(*op, Box::new(rename_vars(x, map)?)),
        Expr::Binary(op, a, b) => {
            Expr::Binary(*op, Box::new(rename_vars(a, map)?), Box::new(rename_vars(b, map)?))
        }
        Expr::Builtin(f, args) => {
            Expr::Builtin(*f, args.iter().map(|a| rename_vars(a, map)).collect::<Result<_, _>>()?)
        }
        Expr::Call(f, args) => {
            Expr::Call(*f, args.iter().map(|a| rename_vars(a, map)).collect::<Result<_, _>>()?)
        }
        Expr::Fn(f, args) => {
            Expr::Fn(*f, args.iter().map(|a| rename_vars(a, map)).collect::<Result<_, _>>()?)
        }
    })
}

/// Per top-level condition of `rule`, the filters its join gets: first conjuncts of a later
/// `test` condition that read only variables bound by then, run where the last of them is
/// bound (`BetaRhs::Filter`) so that the joins in between do not build the partial matches the
/// test would reject. `(e ?x ?y) (e ?y ?z) (e ?z ?x) (test (and (< ?x ?y) (< ?x ?z)))` drops a
/// token at the first join when `?x < ?y` is false, and at the second when the two are.
///
/// Nothing of this is observable; the `test` itself stays where it is. A filter drops a token
/// only when it evaluates to false; then so does the test for every extension of the token:
/// the same conjuncts (`and` of the test's first ones, in order, as CLIPS evaluates them: with
/// `?x < ?y` false, the test is false without its later conjuncts being evaluated) over the
/// same values. Hence the conditions on a filter:
/// - its conjuncts depend on their variables alone: no effects, no globals, nothing read from
///   the session (`Expr::reads_only_vars`), so evaluating them earlier gives the same value;
/// - the conditions it moves past are positive patterns whose join tests cannot fail to
///   evaluate (equality and inequality with a variable; fact-only tests are alpha tests, run
///   for every fact anyway): dropping a token there hides no error and no evaluation;
/// - an error in a filter keeps the token, for the test to report where the rule has it.
fn test_filters(rule: &Rule) -> Vec<Vec<Filter>> {
    let mut filters = vec![Vec::new(); rule.conditions.len()];
    // The top-level pattern that binds each variable.
    let mut bound_at: Vec<Option<usize>> = vec![None; rule.vars.len()];
    // The last condition so far that a filter may not move past.
    let mut floor = 0;
    for (t, cond) in rule.conditions.iter().enumerate() {
        match cond {
            Condition::Pattern(p) => {
                let own: Vec<VarId> = p
                    .constraints
                    .iter()
                    .filter_map(|c| match c {
                        Constraint::Bind { var, .. } if bound_at.get(var.index()) == Some(&None) => {
                            Some(*var)
                        }
                        _ => None,
                    })
                    .collect();
                if !p.constraints.iter().all(|c| join_test_cannot_fail(c, &own)) {
                    floor = t;
                }
                for v in own.into_iter().chain(p.fact_var) {
                    if let Some(b) = bound_at.get_mut(v.index()) {
                        *b = Some(t);
                    }
                }
            }
            Condition::Test(expr, _) => {
                let mut vars = Vec::new();
                // (pattern, how many conjuncts its filter takes), in order.
                let mut placed: Vec<(usize, usize)> = Vec::new();
                let conjuncts = conjuncts(expr);
                for (k, (conjunct, _)) in conjuncts.iter().enumerate() {
                    if !conjunct.reads_only_vars() {
                        break;
                    }
                    collect_vars(conjunct, &mut vars);
                    let levels: Option<Vec<usize>> =
                        vars.iter().map(|v| bound_at.get(v.index()).copied().flatten()).collect();
                    let Some(at) = levels.map(|l| l.into_iter().fold(floor, usize::max)) else { break };
                    if at + 1 >= t || !matches!(rule.conditions[at], Condition::Pattern(_)) {
                        break;
                    }
                    // The longest prefix placed at a pattern implies the shorter ones there.
                    match placed.last_mut() {
                        Some((last, n)) if *last == at => *n = k + 1,
                        _ => placed.push((at, k + 1)),
                    }
                }
                let mut head = 0;
                for (at, n) in placed {
                    let tests = conjuncts[..n].iter().map(|(_, test)| test.clone()).collect();
                    filters[at].push((tests, head));
                    head = n;
                }
                floor = t;
            }
            Condition::Not(..) | Condition::Exists(..) => floor = t,
        }
    }
    filters
}

/// Whether a pattern's constraint, as a test of its join, cannot fail to evaluate (`own`: the
/// variables the pattern binds): a binding, an equality join, an (in)equality with a variable,
/// or a test of the fact alone (an alpha test, not a join's).
fn join_test_cannot_fail(c: &Constraint, own: &[VarId]) -> bool {
    let local = |e: &Expr| {
        let mut vars = Vec::new();
        collect_vars(e, &mut vars);
        vars.iter().all(|v| own.contains(v))
    };
    match c {
        Constraint::Bind { .. } => true,
        Constraint::Compare { op, rhs, .. } => {
            local(rhs) || (matches!(op, CmpOp::Eq | CmpOp::Ne) && matches!(rhs, Expr::Var(_)))
        }
        Constraint::Test { expr, .. } => local(expr),
    }
}

/// A test's conjuncts in evaluation order, each as an expression and as a test of its own:
/// CLIPS's `(and a b)` (under `Truth`) gives `a` with `(Truth a)` and `b` with `(Truth b)`; a
/// left-nested `a && b && c` gives `a`, `b` and `c`; anything else is one conjunct, the whole.
fn conjuncts(test: &Expr) -> Vec<(&Expr, Expr)> {
    match test {
        Expr::Fn(Func::Truth, wrapped) => match wrapped.as_slice() {
            [Expr::Fn(Func::And, args)] => {
                args.iter().map(|a| (a, Expr::Fn(Func::Truth, vec![a.clone()]))).collect()
            }
            _ => vec![(test, test.clone())],
        },
        Expr::Binary(BinOp::And, a, b) => {
            let mut out = conjuncts(a);
            out.push((b, (**b).clone()));
            out
        }
        _ => vec![(test, test.clone())],
    }
}

/// A filter of a join: the conjuncts of a test, each a test, and how many of them an earlier
/// join's filter has (`BetaRhs::Filter`).
type Filter = (Vec<Expr>, usize);

/// Maps a rule's variables to a node-local location table, so that nodes of different rules with
/// the same tests compare (and share) equal.
fn localize(e: &Expr, scope: &[Option<Loc>], locs: &mut Vec<Loc>, rule: &Rule) -> Result<Expr, String> {
    rename_vars(e, &mut |v| {
        let loc = scope.get(v.index()).copied().flatten().ok_or_else(|| unbound(rule, v))?;
        let i = match locs.iter().position(|l| *l == loc) {
            Some(i) => i,
            None => {
                locs.push(loc);
                locs.len() - 1
            }
        };
        Ok(VarId(i as u32))
    })
}

fn var_name(rule: &Rule, v: VarId) -> &str {
    rule.vars.get(v.index()).map_or("?", |d| d.name.as_str())
}

fn unbound(rule: &Rule, v: VarId) -> String {
    format!("variable ?{} is used before it is bound", var_name(rule, v))
}

enum Mode {
    Positive,
    Negative,
    Exists,
}

/// What building one rule touched.
#[derive(Default)]
struct Build {
    nodes: Vec<NodeId>,
    new_nodes: Vec<NodeId>,
    alphas: Vec<AlphaId>,
    patterns: Vec<(AlphaId, TemplateId, bool)>,
    /// The filters (`test_filters`) of the top-level pattern being compiled.
    filters: Vec<Filter>,
}

impl Network {
    pub fn new() -> Network {
        let root = Node {
            parent: None,
            kind: Kind::Root,
            depth: 0,
            len: 0,
            memory: new_memory(),
            all_children: Vec::new(),
            children: SortedSet::default(),
            ncc_partners: 0,
            reads: [None; 2],
            pure_below: false,
            share_key: None,
            refs: 1,
            rule: RuleId(0),
            tie: ROOT,
        };
        let mut net = Network {
            nodes: vec![Some(root)],
            alphas: Vec::new(),
            dispatch: Vec::new(),
            share: FxMap::default(),
            tie_twins: FxMap::default(),
            alpha_share: FxMap::default(),
            fact_alphas: FactAlphas::default(),
            toks: Arena::new(),
            agendas: vec![Agenda::default()],
            rule_modules: Vec::new(),
            rule_specificity: Vec::new(),
            strategy: Strategy::Depth,
            stamp: 0,
            block_seq: 0,
            unblocking: 0,
            next_serial: 0,
            tie_plans: Vec::new(),
            alpha_ranks: FxMap::default(),
            alpha_ranks_ready: false,
            entry: None,
            supports: FxMap::default(),
            lost_support: Vec::new(),
            watch_activations: false,
            activation_log: Vec::new(),
            log_phase: 0,
            log_in_creation_order: false,
            errors: Vec::new(),
            visits: 0,
            parked: Vec::new(),
            parked_error: false,
            remade: Vec::new(),
            tag_buf: Vec::new(),
            key_buf: Vec::new(),
        };
        net.toks.get_mut(ROOT_TOKEN).mem_pos = 0;
        net.node_mut(ROOT).memory.tokens.push(ROOT_TOKEN);
        net
    }

    fn node(&self, n: NodeId) -> &Node {
        self.nodes[n.0 as usize].as_ref().expect("live node id")
    }
    fn node_mut(&mut self, n: NodeId) -> &mut Node {
        self.nodes[n.0 as usize].as_mut().expect("live node id")
    }
    fn dispatch_mut(&mut self, template: TemplateId) -> &mut TemplateDispatch {
        let i = template.index();
        if self.dispatch.len() <= i {
            self.dispatch.resize_with(i + 1, TemplateDispatch::default);
        }
        &mut self.dispatch[i]
    }

    fn alpha(&self, a: AlphaId) -> &AlphaMem {
        self.alphas[a.0 as usize].as_ref().expect("live alpha id")
    }
    fn alpha_mut(&mut self, a: AlphaId) -> &mut AlphaMem {
        self.alphas[a.0 as usize].as_mut().expect("live alpha id")
    }

    // ---------------------------------------------------------------- building

    /// Adds a rule's nodes (sharing what exists) and primes the new ones from the current
    /// memories, so a rule added to a running session sees the facts already asserted.
    pub fn add_rule(
        &mut self,
        id: RuleId,
        rule: &Rule,
        program: &Program,
        ctx: &Ctx,
    ) -> Result<RuleNet, String> {
        self.discard_parked(ctx);
        self.fill_agenda_keys(ctx.facts);
        self.tie_plans.clear();
        self.alpha_ranks_ready = false;
        self.note_module(id, rule);
        let built = self.build_rule(id, rule, program, ctx);
        // Whatever was built, even on an error part of the way.
        self.refresh_reads();
        built
    }

    /// Records the rule's module (and gives the module an agenda).
    pub(crate) fn note_module(&mut self, id: RuleId, rule: &Rule) {
        if self.rule_modules.len() <= id.index() {
            self.rule_modules.resize(id.index() + 1, (ModuleId::MAIN, false));
        }
        self.rule_modules[id.index()] = (rule.module, rule.auto_focus);
        if self.rule_specificity.len() <= id.index() {
            self.rule_specificity.resize(id.index() + 1, 0);
        }
        self.rule_specificity[id.index()] = rule.specificity;
        if self.agendas.len() <= rule.module.index() {
            self.agendas.resize_with(rule.module.index() + 1, Agenda::default);
        }
    }

    fn module_of(&self, rule: RuleId) -> (ModuleId, bool) {
        self.rule_modules.get(rule.index()).copied().unwrap_or((ModuleId::MAIN, false))
    }

    fn build_rule(
        &mut self,
        id: RuleId,
        rule: &Rule,
        program: &Program,
        ctx: &Ctx,
    ) -> Result<RuleNet, String> {
        let mut b = Build::default();
        let mut scope = vec![None; rule.vars.len()];
        let mut top_nodes = Vec::new();
        let mut parent = ROOT;
        let mut filters = test_filters(rule);
        for (i, cond) in rule.conditions.iter().enumerate() {
            b.filters = std::mem::take(&mut filters[i]);
            parent =
                self.compile_condition(&mut b, id, rule, program, ctx, parent, cond, &mut scope, false)?;
            top_nodes.push(parent);
        }
        let terminal =
            self.new_node(&mut b, parent, Kind::Terminal { rule: id, salience: rule.salience }, None, id);
        self.prime(&b.new_nodes, ctx);
        Ok(RuleNet {
            terminal,
            locs: scope,
            nodes: b.nodes,
            alphas: b.alphas,
            patterns: b.patterns,
            top_nodes,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn compile_condition(
        &mut self,
        b: &mut Build,
        id: RuleId,
        rule: &Rule,
        program: &Program,
        ctx: &Ctx,
        parent: NodeId,
        cond: &Condition,
        scope: &mut [Option<Loc>],
        nested: bool,
    ) -> Result<NodeId, String> {
        match cond {
            Condition::Pattern(p) => {
                self.compile_pattern(b, id, rule, program, ctx, parent, p, scope, Mode::Positive, nested)
            }
            Condition::Not(group, _) | Condition::Exists(group, _) => {
                let exists = matches!(cond, Condition::Exists(..));
                // Variables first bound inside are local: bind them in a copy.
                let mut inner = scope.to_vec();
                match group.as_slice() {
                    [] if exists => Ok(parent),
                    [] => Ok(self.new_node(b, parent, Kind::Never, Some(format!("{}|never", parent.0)), id)),
                    [Condition::Pattern(p)] => {
                        let mode = if exists { Mode::Exists } else { Mode::Negative };
                        self.compile_pattern(b, id, rule, program, ctx, parent, p, &mut inner, mode, true)
                    }
                    _ => {
                        let mut bottom = parent;
                        for c in group {
                            bottom = self
                                .compile_condition(b, id, rule, program, ctx, bottom, c, &mut inner, true)?;
                        }
                        if bottom == parent {
                            // An `exists {}` of nothing but empty groups: always true.
                            return Ok(parent);
                        }
                        let len = self.node(parent).len;
                        let spec: Vec<KeyPart> = (0..len).map(KeyPart::Fact).collect();
                        let partner_index = self.beta_index(bottom, spec);
                        let key = format!("{}|ncc|{}|{}", parent.0, bottom.0, exists);
                        let kind =
                            Kind::Ncc { partner: bottom, partner_index, recs: FxMap::default(), exists };
                        let n = self.new_node(b, parent, kind, Some(key), id);
                        if self.node(n).refs > 1 {
                            self.release_beta_index(bottom, partner_index);
                        }
                        Ok(n)
                    }
                }
            }
            Condition::Test(expr, _) => {
                let mut locs = Vec::new();
                let expr = localize(expr, scope, &mut locs, rule)?;
                let key = format!("{}|test|{:?}|{:?}", parent.0, expr, locs);
                Ok(self.new_node(b, parent, Kind::Test { expr, locs }, Some(key), id))
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn compile_pattern(
        &mut self,
        b: &mut Build,
        id: RuleId,
        rule: &Rule,
        program: &Program,
        ctx: &Ctx,
        parent: NodeId,
        p: &Pattern,
        scope: &mut [Option<Loc>],
        mode: Mode,
        nested: bool,
    ) -> Result<NodeId, String> {
        let template = program
            .templates
            .get(p.template.index())
            .ok_or_else(|| format!("unknown template #{}", p.template.0))?;
        let len = self.node(parent).len;
        let declared = |scope: &[Option<Loc>], v: VarId| {
            if v.index() < scope.len() {
                Ok(())
            } else {
                Err(format!("variable #{} is not declared in `Rule::vars`", v.0))
            }
        };
        if let Some(fv) = p.fact_var {
            declared(scope, fv)?;
            if scope[fv.index()].is_some() {
                return Err(format!("fact variable ?{} is bound twice", var_name(rule, fv)));
            }
            scope[fv.index()] = Some(Loc { pos: len, slot: None });
        }
        let mut alpha_tests = Vec::new();
        let mut left_spec = Vec::new();
        let mut right_spec = Vec::new();
        let mut tests = Vec::new();
        let mut locs = Vec::new();
        let mut shape_at = None;
        for c in &p.constraints {
            if shape_at.is_none() && pattern_tree::reads_cut_slot(template, c) {
                shape_at = Some(alpha_tests.len());
            }
            let (slot, op, rhs) = match c {
                Constraint::Bind { slot, var, .. } => {
                    declared(scope, *var)?;
                    if scope[var.index()].is_none() {
                        if slot.index() >= template.addressable() {
                            return Err(format!("template `{}` has no slot #{}", template.name, slot.0));
                        }
                        scope[var.index()] = Some(Loc { pos: len, slot: Some(*slot) });
                        continue;
                    }
                    (*slot, CmpOp::Eq, Expr::Var(*var))
                }
                Constraint::Compare { slot, op, rhs, .. } => (*slot, *op, rhs.clone()),
                Constraint::Test { expr, .. } => {
                    // Over the fact's own fields: an alpha test; else a test of the join.
                    let own_field = |v: VarId| {
                        scope.get(v.index()).copied().flatten().filter(|l| l.pos == len).and_then(|l| l.slot)
                    };
                    let mut vars = Vec::new();
                    collect_vars(expr, &mut vars);
                    if vars.iter().all(|&v| own_field(v).is_some()) {
                        let expr =
                            rename_vars(expr, &mut |v| Ok(VarId(own_field(v).expect("checked above").0)))?;
                        let rhs = AlphaRhs::Pred(expr);
                        alpha_tests.push(AlphaTest { slot: SlotId(0), op: CmpOp::Eq, rhs, exact: false });
                    } else {
                        let expr = localize(expr, scope, &mut locs, rule)?;
                        let rhs = match SameTest::of(&expr) {
                            Some(test) => BetaRhs::Same(test, expr),
                            None => BetaRhs::Pred(expr),
                        };
                        let (slot, op) = (SlotId(0), CmpOp::Eq);
                        tests.push(BetaTest { slot, op, rhs, exact: false, infallible: false });
                    }
                    continue;
                }
            };
            let Some(slot_ty) = template.slot_type(slot) else {
                return Err(format!("template `{}` has no slot #{}", template.name, slot.0));
            };
            let exact = matches!(slot_ty, Type::Any | Type::Multi);
            let mut vars = Vec::new();
            collect_vars(&rhs, &mut vars);
            let mut all_local = true;
            for v in &vars {
                let loc = scope.get(v.index()).copied().flatten().ok_or_else(|| unbound(rule, *v))?;
                all_local &= loc.pos == len;
            }
            if all_local {
                let rhs = match rhs {
                    Expr::Const(v) => AlphaRhs::Const(v),
                    e => AlphaRhs::Intra(rename_vars(&e, &mut |v| {
                        scope[v.index()].and_then(|l| l.slot).map(|s| VarId(s.0)).ok_or_else(|| {
                            format!("fact variable ?{} used in an expression", var_name(rule, v))
                        })
                    })?),
                };
                alpha_tests.push(AlphaTest { slot, op, rhs, exact });
                continue;
            }
            if let (CmpOp::Eq, Expr::Var(v)) = (op, &rhs) {
                let loc = scope[v.index()].expect("checked above");
                let same_type = rule.vars.get(v.index()).and_then(|d| d.ty) == Some(slot_ty);
                if let (Some(vslot), true) = (loc.slot, same_type) {
                    left_spec.push(KeyPart::Slot(loc.pos, vslot));
                    right_spec.push(slot);
                    continue;
                }
            }
            let infallible = matches!(rhs, Expr::Var(v)
                if rule.vars.get(v.index()).and_then(|d| d.ty) == Some(slot_ty)
                    && scope[v.index()].is_some_and(|l| l.slot.is_some()));
            let rhs = BetaRhs::Value(localize(&rhs, scope, &mut locs, rule)?);
            tests.push(BetaTest { slot, op, rhs, exact, infallible });
        }
        // The join's variables before filters add theirs (`Node::tie`).
        let unfiltered_locs = locs.clone();
        if !nested {
            for (conjuncts, head) in std::mem::take(&mut b.filters) {
                let conjuncts = conjuncts
                    .iter()
                    .map(|c| localize(c, scope, &mut locs, rule))
                    .collect::<Result<_, _>>()?;
                let rhs = BetaRhs::Filter { conjuncts, head };
                tests.push(BetaTest { slot: SlotId(0), op: CmpOp::Eq, rhs, exact: false, infallible: false });
            }
        }
        // A cut no constraint names is taken to come first.
        let shape_at = template.segments.as_ref().map(|_| shape_at.unwrap_or(0));
        let alpha = self.alpha_for(b, id, p, template, (alpha_tests, shape_at), ctx);
        b.patterns.push((alpha, p.template, nested));
        let left_index = self.beta_index(parent, left_spec.clone());
        let right_index = self.alpha_index(alpha, right_spec.clone());
        let tag = match mode {
            Mode::Positive => "join",
            Mode::Negative => "not",
            Mode::Exists => "exists",
        };
        let key_of = |tests: &[&BetaTest], locs: &[Loc]| {
            format!("{}|{tag}|{}|{:?}|{:?}|{:?}|{:?}", parent.0, alpha.0, left_spec, right_spec, tests, locs)
        };
        let key = key_of(&tests.iter().collect::<Vec<_>>(), &locs);
        let unfiltered = key_of(
            &tests.iter().filter(|t| !matches!(t.rhs, BetaRhs::Filter { .. })).collect::<Vec<_>>(),
            &unfiltered_locs,
        );
        let join = JoinData { alpha, left_index, right_index, tests, locs };
        let kind = match mode {
            Mode::Positive => Kind::Join(join),
            Mode::Negative => Kind::Neg { join, recs: FxMap::default(), exists: false },
            Mode::Exists => Kind::Neg { join, recs: FxMap::default(), exists: true },
        };
        let n = self.new_node(b, parent, kind, Some(key), id);
        if self.node(n).refs == 1 {
            let twin = *self.tie_twins.entry(unfiltered).or_insert(n);
            self.node_mut(n).tie = twin;
        }
        // An index registered for a node that turned out to be shared is released again.
        if self.node(n).refs > 1 {
            self.release_beta_index(parent, left_index);
            self.release_alpha_index(alpha, right_index);
        }
        Ok(n)
    }

    fn alpha_for(
        &mut self,
        b: &mut Build,
        rule: RuleId,
        pattern: &Pattern,
        def: &prodc_ir::Template,
        (tests, shape_at): (Vec<AlphaTest>, Option<usize>),
        ctx: &Ctx,
    ) -> AlphaId {
        let template = pattern.template;
        // A split template's cut is a pattern node of its own, at its place among the tests.
        let key = match pattern.own_alpha {
            true => format!("{}|{:?}|own {}", template.0, tests, self.alphas.len()),
            false => format!("{}|{:?}|{shape_at:?}", template.0, tests),
        };
        if let Some(&a) = self.alpha_share.get(&key) {
            self.alpha_mut(a).refs += 1;
            b.alphas.push(a);
            return a;
        }
        // Hashing finds only values equal by `Value`'s own equality: a constant of another type
        // than the slot's (an int against a float slot) is left to `compare`, unhashed.
        let slot_types: Vec<Type> =
            (0..def.addressable()).filter_map(|i| def.slot_type(SlotId(i as u32))).collect();
        let dispatch = tests.iter().find_map(|t| match (&t.rhs, t.op) {
            // An untyped (CLIPS) slot's constant is matched by identity, as CLIPS's `eq`: hashed.
            (AlphaRhs::Const(v), CmpOp::Eq)
                if matches!(slot_types.get(t.slot.index()), Some(&ty) if ty == v.ty() || ty == Type::Any) =>
            {
                Some((t.slot, v.clone()))
            }
            _ => None,
        });
        let id = AlphaId(self.alphas.len() as u32);
        let path = pattern_tree::pattern_path(def, &tests, shape_at);
        let mut mem = AlphaMem {
            template,
            effects: tests_have_effects(&tests),
            tests,
            facts: IndexedSet::default(),
            indices: Vec::new(),
            successors: Vec::new(),
            linked: SortedSet::default(),
            dispatch: dispatch.clone(),
            share_key: key.clone(),
            refs: 1,
            rule,
            path,
            tree: pattern_tree::tree_of(template, def),
            shape_at,
        };
        // Prime from the working memory (rules added to a running session).
        let existing: Vec<FactId> = ctx.facts.of_template(template).collect();
        for f in existing {
            if let Some(fact) = ctx.facts.fact(f)
                && self.alpha_tests_pass(&mem, SlotValues::of(fact), ctx)
            {
                mem.facts.insert(f);
                self.fact_alphas.slot(f).push(id);
            }
        }
        self.alphas.push(Some(mem));
        self.alpha_share.insert(key, id);
        let effects = self.alpha(id).effects;
        self.dispatch_mut(template).add(dispatch, id, effects);
        b.alphas.push(id);
        id
    }

    fn alpha_index(&mut self, a: AlphaId, spec: Vec<SlotId>) -> usize {
        let mem = self.alpha_mut(a);
        if let Some(i) = mem.indices.iter().position(|i| i.spec == spec) {
            mem.indices[i].refs += 1;
            return i;
        }
        mem.indices.push(Index::new(spec, 1, true));
        mem.indices.len() - 1
    }

    fn beta_index(&mut self, n: NodeId, spec: Vec<KeyPart>) -> usize {
        let mem = &mut self.node_mut(n).memory;
        if let Some(i) = mem.indices.iter().position(|i| i.spec == spec) {
            mem.indices[i].refs += 1;
            return i;
        }
        mem.indices.push(Index::new(spec, 1, false));
        mem.indices.len() - 1
    }

    fn release_alpha_index(&mut self, a: AlphaId, i: usize) {
        let idx = &mut self.alpha_mut(a).indices[i];
        idx.refs = idx.refs.saturating_sub(1);
        if idx.refs == 0 {
            idx.map.clear();
        }
    }

    fn release_beta_index(&mut self, n: NodeId, i: usize) {
        let idx = &mut self.node_mut(n).memory.indices[i];
        idx.refs = idx.refs.saturating_sub(1);
        if idx.refs == 0 {
            idx.map.clear();
            idx.filled = false;
        }
    }

    /// Fills index `i` of node `n`'s memory from the memory's tokens, if it has a reader and is
    /// not filled yet (see `Index::filled`). In the memory's order: a bucket lists its tokens as
    /// it would have had it been kept from the start, unless tokens left in between.
    fn fill_beta_index(&mut self, n: NodeId, i: usize, facts: &FactStore) {
        let memory = &mut self.nodes[n.0 as usize].as_mut().expect("live node id").memory;
        let idx = &mut memory.indices[i];
        if idx.filled || !idx.maintained() || memory.tokens.is_empty() {
            return;
        }
        for &t in &memory.tokens {
            let hash = Probe::Tok(&idx.spec, &self.toks.get(t).facts, facts).hash();
            let b = beta_index_insert(idx, hash, t, &self.toks, facts);
            set_bucket(&mut self.toks.get_mut(t).buckets, i, b);
        }
        idx.filled = true;
    }

    /// Fills the index of `n`'s parent that `n` (a join, `not` or `exists`) looks its left
    /// bucket up in.
    fn fill_left_index(&mut self, n: NodeId, facts: &FactStore) {
        let Some(j) = self.join_data(n) else { return };
        let (parent, i) = (self.node(n).parent.expect("join has a parent"), j.left_index);
        self.fill_beta_index(parent, i, facts);
    }

    /// Fills alpha indices that have a reader but no content yet (new, or revived after
    /// release). Beta indices fill themselves when first read.
    fn fill_alpha_indices(&mut self, facts: &FactStore) {
        for a in 0..self.alphas.len() {
            let Some(mem) = self.alphas[a].as_mut() else { continue };
            for idx in &mut mem.indices {
                if idx.maintained() && idx.map.is_empty() {
                    let Index { spec, map, .. } = idx;
                    for &f in mem.facts.as_slice() {
                        if let Some(fact) = facts.fact(f) {
                            let probe = Probe::Fact(spec, fact);
                            map.insert(probe.hash(), |&rep| fact_has_key(&probe, spec, facts, rep), f);
                        }
                    }
                }
            }
        }
    }

    fn new_node(
        &mut self,
        b: &mut Build,
        parent: NodeId,
        kind: Kind,
        share_key: Option<String>,
        rule: RuleId,
    ) -> NodeId {
        if let Some(key) = &share_key
            && let Some(&n) = self.share.get(key)
        {
            self.node_mut(n).refs += 1;
            b.nodes.push(n);
            return n;
        }
        let p = self.node(parent);
        let mut depth = p.depth + 1;
        let len = match &kind {
            Kind::Join(_) => p.len + 1,
            _ => p.len,
        };
        if let Kind::Ncc { partner, .. } = &kind {
            depth = depth.max(self.node(*partner).depth + 1);
        }
        let id = NodeId(self.nodes.len() as u32);
        let (alpha, partner) = (kind.alpha(), kind.partner());
        self.nodes.push(Some(Node {
            parent: Some(parent),
            kind,
            depth,
            len,
            memory: new_memory(),
            all_children: Vec::new(),
            children: SortedSet::default(),
            ncc_partners: 0,
            reads: [None; 2],
            pure_below: false,
            share_key: share_key.clone(),
            refs: 1,
            rule,
            tie: id,
        }));
        let parent_nonempty = !self.node(parent).memory.tokens.is_empty();
        let left_linked = match &self.node(id).kind {
            Kind::Join(j) => !self.alpha(j.alpha).facts.is_empty(),
            _ => true,
        };
        let pn = self.node_mut(parent);
        pn.all_children.push(id);
        if left_linked {
            pn.children.insert(id);
        }
        if let Some(a) = alpha {
            let mem = self.alpha_mut(a);
            mem.successors.push(id);
            if parent_nonempty {
                mem.linked.insert((Reverse(depth), id));
            }
        }
        if let Some(partner) = partner {
            let pn = self.node_mut(partner);
            pn.all_children.push(id);
            pn.children.insert(id);
            pn.ncc_partners += 1;
        }
        if let Some(key) = share_key {
            self.share.insert(key, id);
        }
        b.nodes.push(id);
        b.new_nodes.push(id);
        id
    }

    /// Feeds new nodes the tokens of their (old) parents; new descendants get theirs by
    /// propagation. Nodes were created parents first, NCC subnetworks before their NCC node.
    fn prime(&mut self, new_nodes: &[NodeId], ctx: &Ctx) {
        self.fill_alpha_indices(ctx.facts);
        let is_new: BTreeSet<NodeId> = new_nodes.iter().copied().collect();
        for &n in new_nodes {
            let parent = self.node(n).parent.expect("non-root");
            if is_new.contains(&parent) {
                continue;
            }
            let toks = self.node(parent).memory.tokens.as_slice().to_vec();
            for t in toks {
                self.left_activate(n, t, &[], ctx);
            }
        }
    }

    /// Removes a rule: its activations leave the agenda (and stop supporting logical facts),
    /// and the nodes and alpha memories no other rule uses are deleted.
    pub fn remove_rule(&mut self, rn: &RuleNet, facts: &FactStore) {
        self.fill_agenda_keys(facts);
        self.tie_plans.clear();
        self.alpha_ranks_ready = false;
        for &n in rn.nodes.iter().rev() {
            let node = self.node_mut(n);
            node.refs -= 1;
            if node.refs > 0 {
                continue;
            }
            let node = self.nodes[n.0 as usize].take().expect("live node");
            // The node's tokens: its memory, and the records whose condition does not hold.
            let mut toks = node.memory.tokens.clone();
            if let Kind::Neg { recs, .. } | Kind::Ncc { recs, .. } = &node.kind {
                toks.extend(recs.values().copied().filter(|&r| self.toks.get(r).mem_pos == NIL));
            }
            if let Kind::Terminal { rule, .. } = &node.kind {
                // In the order they were made, as the activations' support goes.
                toks.sort_by_key(|&t| self.toks.get(t).serial);
                for &t in &toks {
                    self.drop_activation(*rule, t, facts);
                }
            }
            let is_join = matches!(node.kind, Kind::Join(_));
            if !matches!(node.kind, Kind::Terminal { .. }) {
                for &t in &toks {
                    self.drop_support(t, self.toks.get(t).serial, facts);
                }
            }
            for t in toks {
                self.free_quietly(t, is_join);
            }
            if let Some(key) = &node.share_key {
                self.share.remove(key);
                self.tie_twins.retain(|_, t| *t != n);
            }
            if let Some(p) = node.parent {
                let pn = self.node_mut(p);
                pn.all_children.retain(|&c| c != n);
                pn.children.remove(&n);
            }
            match &node.kind {
                Kind::Join(j) | Kind::Neg { join: j, .. } => {
                    let mem = self.alpha_mut(j.alpha);
                    mem.successors.retain(|&c| c != n);
                    mem.linked.remove(&(Reverse(node.depth), n));
                    self.release_alpha_index(j.alpha, j.right_index);
                    if let Some(p) = node.parent {
                        self.release_beta_index(p, j.left_index);
                    }
                }
                Kind::Ncc { partner, partner_index, .. } => {
                    if let Some(pn) = self.nodes[partner.0 as usize].as_mut() {
                        pn.all_children.retain(|&c| c != n);
                        pn.children.remove(&n);
                        pn.ncc_partners -= 1;
                    }
                    if self.nodes[partner.0 as usize].is_some() {
                        self.release_beta_index(*partner, *partner_index);
                    }
                }
                _ => {}
            }
        }
        for &a in rn.alphas.iter().rev() {
            let mem = self.alpha_mut(a);
            mem.refs -= 1;
            if mem.refs > 0 {
                continue;
            }
            let mem = self.alphas[a.0 as usize].take().expect("live alpha");
            self.alpha_share.remove(&mem.share_key);
            for f in mem.facts.as_slice() {
                self.fact_alphas.slot(*f).retain(|x| *x != a);
            }
            let effects = mem.effects;
            self.dispatch_mut(mem.template).remove(&mem.dispatch, a, effects);
        }
        self.refresh_reads();
    }

    /// Empties every memory, then lets the root token flow again (rules without patterns
    /// activate, `not`s over empty memories hold).
    /// Deletes the partial matches the root token makes on its own (a rule's leading `not` /
    /// `exists`, a rule without patterns), with their activations: CLIPS 6.30's first step of a
    /// reset, before the facts go (so that those rules do not activate while they go). The
    /// matches of facts stay, to go with their facts; `clear` makes the root's again.
    pub fn unroot(&mut self, ctx: &Ctx) {
        let mut own = Vec::new();
        let mut next = self.toks.first_child(ROOT_TOKEN);
        while let Some(c) = next {
            next = match self.toks.get(c).next_sibling {
                NIL => None,
                s => Some(TokenId(s)),
            };
            // A leading `exists` goes with the facts it counts, as in CLIPS.
            let kind = &self.node(self.toks.get(c).node).kind;
            let exists = matches!(kind, Kind::Neg { exists: true, .. } | Kind::Ncc { exists: true, .. });
            if !matches!(kind, Kind::Join(_)) && !exists {
                own.push(c);
            }
        }
        // In CLIPS's order: by join as a reset makes them (`root_prime_rank`), and in the join
        // the rules without patterns share, the activation made last first: the newest change's
        // (rules defined one after the other), and of one change's (a reset's) the oldest rule's.
        // Changes and nodes say it however the tokens were made (built, loaded from an image).
        own.sort_by_key(|&c| {
            let tok = self.toks.get(c);
            (self.root_prime_rank(tok.node), Reverse(tok.stamp), tok.node)
        });
        for c in own {
            self.delete_token(c, ctx);
        }
    }

    pub fn clear(&mut self, ctx: &Ctx) {
        for mem in self.alphas.iter_mut().flatten() {
            mem.facts.clear();
            mem.linked.clear();
            for idx in &mut mem.indices {
                idx.map.clear();
            }
        }
        let joins: BTreeSet<NodeId> = (0..self.nodes.len())
            .filter(|&i| matches!(self.nodes[i].as_ref().map(|n| &n.kind), Some(Kind::Join(_))))
            .map(|i| NodeId(i as u32))
            .collect();
        for node in self.nodes.iter_mut() {
            let Some(node) = node else { continue };
            node.memory.tokens.clear();
            for idx in &mut node.memory.indices {
                idx.map.clear();
                idx.filled = false;
            }
            if let Kind::Neg { recs, .. } | Kind::Ncc { recs, .. } = &mut node.kind {
                recs.clear();
            }
            // Every alpha memory is empty: every join is left-unlinked.
            node.children.0.retain(|c| !joins.contains(c));
        }
        // Only the root token is left.
        self.toks = Arena::new();
        self.parked.clear();
        self.parked_error = false;
        self.toks.get_mut(ROOT_TOKEN).mem_pos = 0;
        self.node_mut(ROOT).memory.tokens.push(ROOT_TOKEN);
        for agenda in &mut self.agendas {
            agenda.clear();
        }
        self.supports.clear();
        self.lost_support.clear();
        self.fact_alphas.clear();
        // Refill the root's indices, relink its children, let the root token flow.
        self.fill_alpha_indices(ctx.facts);
        self.relink_right(ROOT, true);
        // In the order CLIPS makes the root's matches at a reset (its watch log shows it).
        let mut children = Nodes::from_slice(&self.node(ROOT).children.0);
        children.sort_by_key(|&c| (self.root_prime_rank(c), Reverse(c)));
        for &c in &children {
            self.left_activate(c, ROOT_TOKEN, &[], ctx);
        }
    }

    /// The join CLIPS 6.30 makes the root's child `c` part of, in the order a reset primes
    /// them (ascending: first): the joins entered from the left first (a leading `test`'s; the
    /// one all rules without patterns share, made by the oldest of them), then those entered
    /// from the right (a leading `not` / `exists`), each kind newest first (see
    /// `TiePlan::root_key`); joins of patterns, which make nothing from the root alone, last.
    fn root_prime_rank(&self, c: NodeId) -> (u8, Reverse<NodeId>) {
        let node = self.node(c);
        match node.kind {
            // The oldest rule without patterns made the join they share.
            Kind::Terminal { .. } => {
                let children = self.node(ROOT).all_children.iter().map(|&c| self.node(c));
                let shared =
                    children.filter(|c| matches!(c.kind, Kind::Terminal { .. })).map(|c| c.tie).min();
                (0, Reverse(shared.unwrap_or(node.tie)))
            }
            Kind::Neg { .. } | Kind::Ncc { .. } => (1, Reverse(node.tie)),
            Kind::Join(_) => (2, Reverse(node.tie)),
            _ => (0, Reverse(node.tie)),
        }
    }

    // ---------------------------------------------------------------- alpha side

    fn alpha_tests_pass(&self, mem: &AlphaMem, slots: SlotValues, ctx: &Ctx) -> bool {
        mem.tests.iter().all(|t| matches!(alpha_test(t, slots, ctx), Some(Ok(true))))
    }

    fn alpha_errors(&mut self, a: AlphaId, slots: SlotValues, ctx: &Ctx) {
        // Re-run the tests to report the first error (only on the slow path where one failed).
        let mem = self.alpha(a);
        for t in &mem.tests {
            let Some(result) = alpha_test(t, slots, ctx) else { continue };
            match result {
                Ok(true) => {}
                Ok(false) => return,
                Err(error) => {
                    self.errors.push(MatchingError { rule: mem.rule, join_of_pattern: None, error });
                    return;
                }
            }
        }
    }

    /// The alpha memories `fact` belongs in, and the candidates whose tests it failed where an
    /// evaluation error may be to report.
    fn alpha_memberships(
        &self,
        template: TemplateId,
        slots: SlotValues,
        ctx: &Ctx,
    ) -> (AlphaList, AlphaList) {
        let (mut mems, mut failed) = (AlphaList::new(), AlphaList::new());
        let Some(d) = self.dispatch.get(template.index()) else { return (mems, failed) };
        let mut visit = |list: &[AlphaId]| {
            for &a in list {
                match alpha_outcome(self.alpha(a), slots, ctx) {
                    AlphaOutcome::Pass => mems.push(a),
                    AlphaOutcome::Fail => {}
                    AlphaOutcome::Recheck => failed.push(a),
                }
            }
        };
        visit(&d.unindexed);
        for (slot, by_value) in &d.indexed {
            if let Some(list) = slots.get(*slot).and_then(|v| by_value.get(v)) {
                visit(list);
            }
        }
        (mems, failed)
    }

    pub fn add_fact(&mut self, id: FactId, ctx: &Ctx) {
        let Some(fact) = ctx.facts.fact(id) else { return };
        let found = self.alpha_memberships(fact.template, SlotValues::of(fact), ctx);
        self.add_fact_to(id, found, ctx);
    }

    /// `add_fact` with the fact's alpha memberships (and the failed memories to re-check for
    /// errors) already worked out, by [`Network::modify_in_place`].
    pub fn add_fact_to(&mut self, id: FactId, (mems, failed): (AlphaList, AlphaList), ctx: &Ctx) {
        self.unshut_idle(ctx);
        let Some(fact) = ctx.facts.fact(id) else { return };
        for a in failed {
            self.alpha_errors(a, SlotValues::of(fact), ctx);
        }
        // One alpha memory at a time, each one's successors deepest first: a node is right-
        // activated before the fact can reach it from the left, so no match is made twice.
        // Newest memory first, as CLIPS visits its alpha nodes: a fact that both joins a group's
        // first pattern and blocks the group's inner `not` (an older pattern, a newer `not`) is
        // in the `not`'s memory when the group's new partial match looks there, so the rule's
        // activation does not go and come back (which would reorder the agenda).
        for &a in mems.iter().rev() {
            self.alpha_insert(a, id, fact, ctx);
        }
        *self.fact_alphas.slot(id) = mems;
    }

    fn alpha_insert(&mut self, a: AlphaId, id: FactId, fact: &Fact, ctx: &Ctx) {
        let hashes = alpha_hashes(self.alpha(a), fact);
        let mem = self.alpha_mut(a);
        let was_empty = mem.facts.is_empty();
        mem.facts.insert(id);
        for (idx, h) in mem.indices.iter_mut().zip(&hashes) {
            if let Some(h) = *h {
                let Index { spec, map, .. } = idx;
                let probe = Probe::Fact(spec, fact);
                map.insert(h, |&rep| fact_has_key(&probe, spec, ctx.facts, rep), id);
            }
        }
        if was_empty {
            self.relink_left(a, true);
        }
        let succ: Nodes = self.alpha(a).linked.0.iter().map(|&(_, n)| n).collect();
        for n in succ {
            self.entry = Some(n);
            self.right_activate(n, id, fact, &hashes, ctx);
        }
        self.entry = None;
    }

    /// Left unlinking: a join whose alpha memory is empty is not told about new tokens.
    fn relink_left(&mut self, a: AlphaId, link: bool) {
        // By index: the loop changes parents' child sets, never this list.
        for i in 0..self.alpha(a).successors.len() {
            let s = self.alpha(a).successors[i];
            if let Kind::Join(_) = self.node(s).kind {
                let p = self.node(s).parent.expect("join has a parent");
                let pn = self.node_mut(p);
                if link {
                    pn.children.insert(s);
                } else {
                    pn.children.remove(&s);
                }
            }
        }
    }

    /// Right unlinking: a node whose left memory is empty is not told about new facts.
    fn relink_right(&mut self, n: NodeId, link: bool) {
        // By index: the loop changes alpha memories' successor links, never this list.
        for i in 0..self.node(n).all_children.len() {
            let c = self.node(n).all_children[i];
            let child = self.node(c);
            if child.parent != Some(n) {
                continue;
            }
            if let Kind::Join(j) | Kind::Neg { join: j, .. } = &child.kind {
                let (a, depth) = (j.alpha, child.depth);
                let mem = self.alpha_mut(a);
                if link {
                    mem.linked.insert((Reverse(depth), c));
                } else {
                    mem.linked.remove(&(Reverse(depth), c));
                }
            }
        }
    }

    /// Whether modifying fact `id` to `slots` can skip rematching: true when the result is
    /// exactly what retracting and asserting it would give, because nothing the network keeps
    /// depends on the slots that change. Then the fact is in the same alpha memories with the
    /// same index keys, every join that takes it has no tests and no node below reads those
    /// slots, so the retract would delete tokens that the assert rebuilds the same, and only
    /// its activations change (new serials, stamp and tags: refraction restarts). Not taken
    /// when it could show: with `watch activations` (the log's order), logical support (the
    /// order support goes), a `not` / `exists` or NCC on the way (records that would briefly
    /// change), or tests below (errors they would report again). On true, the alpha tests'
    /// errors are recorded as the assert would record them; the caller updates the store, then
    /// calls [`Network::reissue_activations`].
    ///
    /// Otherwise the caller retracts and asserts; unless a test of the template may have an
    /// effect, the memberships found here are what the assert would find (they depend on the
    /// slots and the globals, which the retract does not change) and come back for
    /// [`Network::add_fact_to`]: the tests are not run twice.
    pub fn modify_in_place(&mut self, id: FactId, slots: &[Value], ctx: &Ctx) -> ModifyPath {
        use ModifyPath::Rematch;
        if self.watch_activations || !self.supports.is_empty() {
            return Rematch(None);
        }
        let Some(old) = ctx.facts.fact(id) else { return Rematch(None) };
        // Views (parts of multifields) change with their slots: such facts take the usual path.
        if old.slots.len() != slots.len() || slots.len() > 64 || !old.views.is_empty() {
            return Rematch(None);
        }
        let new = SlotValues { slots, views: &[] };
        let changed = old.slots.iter().zip(slots).enumerate().filter(|(_, (a, b))| a != b);
        let changed: u64 = changed.fold(0, |m, (i, _)| m | 1 << i);
        let (mems, failed) = self.alpha_memberships(old.template, new, ctx);
        if !self.stays_in_place(id, &mems, changed) {
            let reusable = self.dispatch.get(old.template.index()).is_some_and(|d| d.effectful == 0);
            return Rematch(reusable.then_some((mems, failed)));
        }
        for a in failed {
            self.alpha_errors(a, new, ctx);
        }
        ModifyPath::InPlace
    }

    /// The checks of `modify_in_place` on the new memberships `mems` and the changed slots.
    fn stays_in_place(&self, id: FactId, mems: &AlphaList, changed: u64) -> bool {
        let current = self.fact_alphas.0.get(id.index() as usize);
        if current.is_none_or(|c| c != mems) {
            return false;
        }
        for &a in mems {
            let mem = self.alpha(a);
            let keyed =
                mem.indices.iter().any(|idx| idx.spec.iter().any(|s| changed & (1 << s.index()) != 0));
            if keyed {
                return false;
            }
            for &j in &mem.successors {
                if !matches!(self.node(j).kind, Kind::Join(_)) {
                    return false;
                }
                if self.node(j).reads[0].is_none_or(|reads| reads & changed != 0) {
                    return false;
                }
            }
        }
        true
    }

    /// Works out every join's `reads` and every `not` / `exists`'s `pure_below` (after the
    /// network changed shape).
    fn refresh_reads(&mut self) {
        for i in 0..self.nodes.len() {
            let n = NodeId(i as u32);
            let Some(node) = &self.nodes[i] else { continue };
            match node.kind {
                Kind::Join(_) => {
                    let pos = node.len - 1;
                    let reads = [self.reads_below(n, pos, false), self.reads_below(n, pos, true)];
                    self.node_mut(n).reads = reads;
                }
                Kind::Neg { .. } => {
                    let pure = node.ncc_partners == 0 && self.pure_below(n);
                    self.node_mut(n).pure_below = pure;
                }
                _ => {}
            }
        }
    }

    /// Whether every node below `n` evaluates only expressions of values (`Node::pure_below`).
    fn pure_below(&self, n: NodeId) -> bool {
        let mut stack: Nodes = Nodes::from_slice(&self.node(n).all_children);
        while let Some(d) = stack.pop() {
            let node = self.node(d);
            let pure = node.ncc_partners == 0
                && match &node.kind {
                    Kind::Join(j) | Kind::Neg { join: j, .. } => {
                        j.tests.iter().all(|t| t.rhs.exprs().iter().all(Expr::reads_only_vars))
                    }
                    Kind::Test { expr, .. } => expr.reads_only_vars(),
                    Kind::Terminal { .. } | Kind::Never => true,
                    Kind::Root | Kind::Ncc { .. } => false,
                };
            if !pure {
                return false;
            }
            stack.extend(node.all_children.iter().copied());
        }
        true
    }

    /// The slots of position `pos` of the tokens that node `n` and the nodes below it read
    /// (a mask), or `None` if any of them tests anything beyond hashed keys (with
    /// `infallible_tests`: anything but join tests that cannot fail to evaluate, below `n`; their
    /// reads of `pos` count too), is a `not` / `exists` over a group or belongs to one, or reads
    /// a slot past the 64th.
    fn reads_below(&self, n: NodeId, pos: u32, infallible_tests: bool) -> Option<u64> {
        let mut reads = 0u64;
        let mut stack: Nodes = smallvec::smallvec![n];
        while let Some(d) = stack.pop() {
            let node = self.node(d);
            if node.ncc_partners > 0 {
                return None;
            }
            match &node.kind {
                Kind::Join(j) | Kind::Neg { join: j, .. } => {
                    if !j.tests.is_empty() && (d == n || !infallible_tests) {
                        return None;
                    }
                    if !j.tests.iter().all(|t| t.infallible) {
                        return None;
                    }
                    for loc in j.locs.iter().filter(|l| l.pos == pos) {
                        reads |= 1u64.checked_shl(loc.slot?.0)?;
                    }
                    if d != n {
                        let parent = self.node(node.parent?);
                        for part in &parent.memory.indices[j.left_index].spec {
                            match *part {
                                KeyPart::Slot(p, s) if p == pos => {
                                    reads |= 1u64.checked_shl(s.0)?;
                                }
                                KeyPart::Slot(..) => {}
                                KeyPart::Fact(_) => return None,
                            }
                        }
                    }
                }
                Kind::Terminal { .. } | Kind::Never => {}
                Kind::Root | Kind::Ncc { .. } | Kind::Test { .. } => return None,
            }
            stack.extend(node.all_children.iter().copied());
        }
        Some(reads)
    }

    /// After an in-place modify of fact `id` (the store updated): every activation with the
    /// fact is made again, as the rebuilt terminal tokens would be (new serial, this change's
    /// stamp, the new time tag, on the agenda even if it had fired). Parked subtrees stay as
    /// they are.
    pub fn reissue_activations(&mut self, id: FactId, ctx: &Ctx) {
        let mut roots: SmallVec<[TokenId; 8]> = SmallVec::new();
        let mut cur = self.toks.first_of_fact(id);
        while let Some(t) = cur {
            if !self.toks.get(t).parked {
                roots.push(t);
            }
            let next = self.toks.get(t).next_of_fact;
            cur = (next != NIL).then_some(TokenId(next));
        }
        for t in roots {
            self.reissue_below(t, false, ctx);
        }
    }

    /// Walks token `t`'s subtree, marking it `parked` (or not), and makes every activation in
    /// it again (`parked` false: new serial, this change's stamp, current tags, on the agenda)
    /// or withdraws it (`parked`: off the agenda, its support gone, no serial).
    fn reissue_below(&mut self, top: TokenId, parked: bool, ctx: &Ctx) {
        // What is made again (records blocked again, activations queued) is made in the order
        // rebuilding would make it: children oldest first (a join walks its alpha memory oldest
        // fact first), which is what tells apart what the creation keys do not. The walk goes
        // newest first (the links' order: no pass to find the oldest); for tokens of one node,
        // none above another, the reverse of that pre-order is the oldest-first one.
        let mut remade = std::mem::take(&mut self.remade);
        // Pre-order over the child and sibling links, back up by the parent links: no stack.
        let mut t = top;
        loop {
            // The token is read once per visit: most of a subtree's tokens are not terminals
            // (Miss Manners visits six for each activation it makes again).
            let tok = self.toks.get_mut(t);
            // A shut record inside stays parked, its subtree with it (`Network::shut`).
            let shut_inside = tok.shut && t != top;
            tok.parked = parked || shut_inside;
            let (node, serial, first_child) = (tok.node, tok.serial, tok.first_child);
            // A blocked record is blocked again, as a rematch would make it and block it; not
            // `top`, whose own blocking is its caller's (an `exists` record that opens).
            if !parked && tok.blocker.is_some() && t != top {
                remade.push((t, None));
            }
            let tok = self.toks.get(t);
            if !tok.terminal {
                if serial != 0 {
                    // A supporting partial match whose fact changed: CLIPS's modify retracts it.
                    self.toks.get_mut(t).serial = 0;
                    self.drop_support(t, serial, ctx.facts);
                }
            } else if let Kind::Terminal { rule, salience } = self.node(node).kind {
                self.drop_activation(rule, t, ctx.facts);
                if parked {
                    self.toks.get_mut(t).serial = 0;
                } else {
                    remade.push((t, Some((rule, salience))));
                }
            }
            if first_child != NIL && !shut_inside {
                t = TokenId(first_child);
                continue;
            }
            // The next sibling of the nearest token on the way up that has one.
            loop {
                if t == top {
                    for &(t, terminal) in remade.iter().rev() {
                        match terminal {
                            Some((rule, salience)) => self.queue(t, rule, salience, ctx),
                            None => {
                                let seq = self.next_block_seq();
                                self.toks.get_mut(t).stamp = seq;
                                self.note_block(t, None);
                            }
                        }
                    }
                    remade.clear();
                    self.remade = remade;
                    return;
                }
                let tok = self.toks.get(t);
                if tok.next_sibling != NIL {
                    t = TokenId(tok.next_sibling);
                    break;
                }
                t = TokenId(tok.parent);
            }
        }
    }

    /// Whether the tokens of join `j` may be parked when their fact leaves `j`'s alpha memory
    /// in a modify, instead of being deleted with their subtrees: `j` joins from the root (one
    /// parent token, never deleted) with no key and no tests, and nothing below reads the
    /// fact's slots or tests anything that could fail to evaluate, so the subtree depends on
    /// the fact's identity only and is exactly what asserting the fact into the memory again
    /// would rebuild. Not with `watch activations` (the log's order) or logical support (the
    /// order support goes).
    ///
    /// Miss Manners' `context` is this: each state change deleted and rebuilt all of
    /// `find_seating`'s partial matches.
    fn parkable(&self, j: NodeId) -> bool {
        let node = self.node(j);
        !self.watch_activations
            && self.supports.is_empty()
            && node.parent == Some(ROOT)
            && matches!(&node.kind, Kind::Join(jd) if jd.tests.is_empty())
            && node.reads[1] == Some(0)
    }

    /// Parks join token `t` (its fact is leaving the join's alpha memory in a modify): the
    /// subtree stays, maintained as facts come and go like any other, but its activations are
    /// withdrawn and none are made in it until the fact comes back (`unpark`) or goes.
    fn park(&mut self, n: NodeId, t: TokenId, ctx: &Ctx) {
        self.reissue_below(t, true, ctx);
        self.parked.push((n, t));
    }

    /// Join `n`'s parked token of fact `f`, taken off the parked list.
    fn take_parked(&mut self, n: NodeId, f: FactId) -> Option<TokenId> {
        let toks = &self.toks;
        let i = self.parked.iter().position(|&(m, t)| {
            let tok = toks.get(t);
            m == n && tok.parked && tok.node == n && tok.facts.last() == Some(&f)
        })?;
        Some(self.parked.swap_remove(i).1)
    }

    /// Deletes every parked subtree (before the network changes shape: a rule added below a
    /// parked token would be primed under it, maybe with tests that can fail, or with effects).
    /// A shut record leaves its memory, as CLIPS's does.
    fn discard_parked(&mut self, ctx: &Ctx) {
        while let Some((n, t)) = self.parked.pop() {
            let tok = self.toks.get(t);
            if tok.parked && tok.node == n && tok.mem_pos != NIL {
                self.delete_token(t, ctx);
            }
        }
        self.unshut_all(ctx);
    }

    /// Shut records stop being shut when keeping their subtrees up to date costs more than
    /// rebuilding them would: when more tokens were made in parked subtrees since a shut record
    /// last opened than there were tokens then (at least 4,096). A `not` blocked for good above
    /// a growing join, where CLIPS keeps nothing, is then kept up to date only that long. Not
    /// in the middle of a modify that parked tokens (`parked` not empty).
    fn unshut_idle(&mut self, ctx: &Ctx) {
        if self.toks.parked_made > self.toks.live_then.max(4096) && self.parked.is_empty() {
            self.unshut_all(ctx);
            self.toks.mark_parked_made();
        }
    }

    /// Every shut record leaves its memory with its subtree, as CLIPS's blocked records are.
    fn unshut_all(&mut self, ctx: &Ctx) {
        let mut shut = Vec::new();
        for (i, node) in self.nodes.iter().enumerate() {
            if let Some(node @ Node { kind: Kind::Neg { .. }, .. }) = node {
                let n = NodeId(i as u32);
                shut.extend(node.memory.tokens.iter().filter(|&&t| self.toks.get(t).shut).map(|&t| (n, t)));
            }
        }
        for (n, rec) in shut {
            // Deleting one shut record's subtree may have freed another.
            let tok = self.toks.get(rec);
            if tok.shut && tok.node == n && tok.mem_pos != NIL {
                let parent_parked = self.toks.get(TokenId(tok.parent)).parked;
                self.toks.get_mut(rec).shut = false;
                self.remove_mem(n, rec, ctx);
                self.toks.get_mut(rec).parked = parent_parked;
            }
        }
    }

    pub fn remove_fact(&mut self, id: FactId, ctx: &Ctx) {
        self.remove_fact_as(id, ctx, false);
    }

    /// The retract half of a modify: tokens of joins that allow it are parked, not deleted.
    pub fn remove_for_modify(&mut self, id: FactId, ctx: &Ctx) {
        self.remove_fact_as(id, ctx, true);
    }

    fn remove_fact_as(&mut self, id: FactId, ctx: &Ctx, modifying: bool) {
        let Some(fact) = ctx.facts.fact(id) else { return };
        let mems = self.fact_alphas.take(id);
        for a in mems {
            let hashes = alpha_hashes(self.alpha(a), fact);
            // Shallowest first, the fact still in the memory: a join's tokens ending with the
            // fact go (with their subtrees) before deeper nodes are told, and a `not` / `exists`
            // below counts the fact until its turn. The set is walked with a cursor, not
            // snapshotted: a `not` that starts to hold during this removal links deeper
            // successors, whose tokens made meanwhile with this fact must go too.
            let mut cursor: Option<(Reverse<u32>, NodeId)> = None;
            while let Some(next) = self.alpha(a).linked.last_below(cursor) {
                cursor = Some(next);
                self.entry = Some(next.1);
                self.right_remove(next.1, id, modifying, ctx);
                self.entry = None;
            }
            let (whole_in_order, buckets_in_order) = self.kept_in_order(a);
            let mem = self.alpha_mut(a);
            match whole_in_order {
                true => mem.facts.remove_ordered(&id),
                false => mem.facts.remove(&id),
            };
            for (k, (idx, h)) in mem.indices.iter_mut().zip(&hashes).enumerate() {
                if let Some(h) = *h {
                    let Index { spec, map, .. } = idx;
                    let probe = Probe::Fact(spec, fact);
                    let keep_order = buckets_in_order & (1 << k.min(63)) != 0;
                    map.remove(h, |&rep| fact_has_key(&probe, spec, ctx.facts, rep), &id, keep_order);
                }
            }
            if mem.facts.is_empty() {
                self.relink_left(a, false);
            }
        }
        // Tokens a join made with the fact while unlinked from its memory's list (none are
        // expected; the fact is out of every memory now, so nothing makes new ones), and on a
        // retract, its parked tokens.
        if !modifying {
            while let Some(t) = self.toks.first_of_fact(id) {
                self.delete_token(t, ctx);
            }
        } else {
            while let Some(t) = self.fact_token_at(id, None) {
                self.delete_token(t, ctx);
            }
        }
        debug_assert!(self.toks.first_blocked(id).is_none(), "a fact gone still blocks a record");
    }

    /// Which parts of alpha memory `a` keep their facts in the order they entered (time-tag
    /// order: a fact of a memory with a `not` / `exists` below is never modified in place), as
    /// CLIPS's alpha memories do: the whole memory, and the buckets of its indices (a mask).
    /// Only a `not` / `exists` sees the order: its record's blocker is the first fact that
    /// matches, of the whole memory or of its key's bucket, and which fact that is decides when
    /// the record is unblocked again, and so the order of what that makes. The rest take the
    /// removal that moves the last fact into the gap, O(1) where keeping the order is O(n).
    fn kept_in_order(&self, a: AlphaId) -> (bool, u64) {
        let mem = self.alpha(a);
        let (mut whole, mut buckets) = (false, 0u64);
        for &n in &mem.successors {
            if let Kind::Neg { join, .. } = &self.node(n).kind {
                match mem.indices[join.right_index].keyed {
                    true => buckets |= 1 << join.right_index.min(63),
                    false => whole = true,
                }
            }
        }
        (whole, buckets)
    }

    // ---------------------------------------------------------------- beta side

    fn join_data(&self, n: NodeId) -> Option<&JoinData> {
        match &self.node(n).kind {
            Kind::Join(j) | Kind::Neg { join: j, .. } => Some(j),
            _ => None,
        }
    }

    /// The join tests of `n` between a token and a fact.
    fn beta_tests(&self, n: NodeId, tok: &[FactId], fact: FactId, ctx: &Ctx) -> Result<bool, EvalError> {
        self.beta_tests_with(n, None, tok, fact, ctx)
    }

    /// `beta_tests` with the token's side read beforehand (`token_side`).
    fn beta_tests_with(
        &self,
        n: NodeId,
        side: Option<&[Option<&Value>]>,
        tok: &[FactId],
        fact: FactId,
        ctx: &Ctx,
    ) -> Result<bool, EvalError> {
        match self.join_data(n) {
            Some(j) => run_beta_tests(j, side, tok, fact, ctx),
            None => Ok(true),
        }
    }

    /// The token's side of join `n`'s tests for token `t` (see [`TokenSide`]).
    fn token_side<'c>(&self, n: NodeId, t: TokenId, ctx: &Ctx<'c>) -> TokenSide<'c> {
        match self.join_data(n) {
            Some(j) => token_side(j, &self.toks.get(t).facts, ctx),
            None => [None; 4],
        }
    }

    /// Whether a test of node `n` for left token `left` passed; an error is recorded, but for a
    /// parked token (CLIPS would not have evaluated the test now), and counts as
    /// `passed_on_error`.
    fn passed(&mut self, n: NodeId, left: TokenId, outcome: Result<bool, EvalError>) -> bool {
        match outcome {
            Ok(pass) => pass,
            Err(e) => {
                self.matching_error(n, left, e);
                self.passed_on_error(n)
            }
        }
    }

    /// What a test of node `n` that fails to evaluate counts as: the condition does not hold,
    /// as in CLIPS. For a `not` the fact matches (it blocks the record); for a join or an
    /// `exists` it does not.
    fn passed_on_error(&self, n: NodeId) -> bool {
        matches!(self.node(n).kind, Kind::Neg { exists: false, .. })
    }

    /// Records error `e` of a test of node `n` for left token `left` (see `passed`).
    fn matching_error(&mut self, n: NodeId, left: TokenId, e: EvalError) {
        if self.toks.get(left).parked {
            self.parked_error = true;
        } else {
            let rule = self.node(n).rule;
            // The patterns (joins, `not`s, `exists`) down to `n`: a test is its pattern's.
            let mut patterns = 0;
            let mut at = Some(n);
            while let Some(node) = at.map(|a| self.node(a)) {
                patterns += matches!(node.kind, Kind::Join(_) | Kind::Neg { .. } | Kind::Ncc { .. }) as u32;
                at = node.parent;
            }
            self.errors.push(MatchingError { rule, join_of_pattern: Some(patterns), error: e });
        }
    }

    /// The tokens of `n`'s parent that share `fact`'s join key (`hashes`: the fact's keys'
    /// hashes in the alpha memory's indices, if known).
    fn left_bucket(&self, n: NodeId, fact: &Fact, hashes: &[Option<u64>], ctx: &Ctx) -> Candidates<NodeId> {
        let node = self.node(n);
        let Some(j) = self.join_data(n) else { return Candidates::None };
        let parent_id = node.parent.expect("join has a parent");
        let left = &self.node(parent_id).memory.indices[j.left_index];
        if !left.keyed {
            return Candidates::Whole(parent_id);
        }
        let right_spec = &self.alpha(j.alpha).indices[j.right_index].spec;
        let probe = Probe::Fact(right_spec, fact);
        let hash = hash_of(hashes, j.right_index, &probe);
        match left.map.find(hash, |&rep| tok_has_key(&probe, &left.spec, &self.toks, ctx.facts, rep)) {
            Some(b) => Candidates::Bucket(parent_id, j.left_index, b),
            None => Candidates::None,
        }
    }

    /// The facts of `n`'s alpha memory that share `tok`'s join key (`hashes`: the token's keys'
    /// hashes in its memory's indices, if known).
    fn right_bucket(
        &self,
        n: NodeId,
        tok: &[FactId],
        hashes: &[Option<u64>],
        ctx: &Ctx,
    ) -> Candidates<AlphaId> {
        let node = self.node(n);
        let Some(j) = self.join_data(n) else { return Candidates::None };
        let parent = self.node(node.parent.expect("join has a parent"));
        let right = &self.alpha(j.alpha).indices[j.right_index];
        if !right.keyed {
            return Candidates::Whole(j.alpha);
        }
        let probe = Probe::Tok(&parent.memory.indices[j.left_index].spec, tok, ctx.facts);
        let hash = hash_of(hashes, j.left_index, &probe);
        match right.map.find(hash, |&rep| fact_has_key(&probe, &right.spec, ctx.facts, rep)) {
            Some(b) => Candidates::Bucket(j.alpha, j.right_index, b),
            None => Candidates::None,
        }
    }

    fn tok_at(&self, c: &Candidates<NodeId>, i: usize) -> Option<TokenId> {
        let mem = |n: &NodeId| &self.node(*n).memory;
        match c {
            Candidates::Whole(n) => mem(n).tokens.get(i).copied(),
            Candidates::Bucket(n, k, b) => mem(n).indices[*k].map.bucket(*b).get(i).copied(),
            Candidates::None => None,
        }
    }

    fn fact_at(&self, c: &Candidates<AlphaId>, i: usize) -> Option<FactId> {
        match c {
            Candidates::Whole(a) => self.alpha(*a).facts.as_slice().get(i).copied(),
            Candidates::Bucket(a, k, b) => self.alpha(*a).indices[*k].map.bucket(*b).get(i).copied(),
            Candidates::None => None,
        }
    }

    fn right_activate(&mut self, n: NodeId, id: FactId, fact: &Fact, hashes: &[Option<u64>], ctx: &Ctx) {
        self.visits += 1;
        // The fact is back in the memory it left in a modify: its parked token is what the
        // join would make again (it joins the root token alone, with no key or test).
        if !self.parked.is_empty()
            && let Some(t) = self.take_parked(n, id)
        {
            if self.parkable(n) {
                self.reissue_below(t, false, ctx);
                return;
            }
            self.delete_token(t, ctx);
        }
        self.fill_left_index(n, ctx.facts);
        let toks = self.left_bucket(n, fact, hashes, ctx);
        if matches!(self.node(n).kind, Kind::Join(_)) {
            let mut i = 0;
            while let Some(t) = self.tok_at(&toks, i) {
                i += 1;
                let outcome = self.beta_tests(n, &self.toks.get(t).facts, id, ctx);
                if self.passed(n, t, outcome) {
                    self.join_token(n, t, id, ctx);
                }
            }
            return;
        }
        // A `not` / `exists` record that has a blocker keeps it: only the others are tested,
        // newest first, as CLIPS walks its left memory (the order the fact blocks them in).
        let mut open: SmallVec<[(TokenId, bool); 8]> = SmallVec::new();
        let mut i = 0;
        while let Some(t) = self.tok_at(&toks, i) {
            i += 1;
            if let Some((rec, exists)) = self.record(n, t)
                && self.toks.get(rec).blocker.is_none()
            {
                open.push((rec, exists));
            }
        }
        for (rec, exists) in open.into_iter().rev() {
            let parent = TokenId(self.toks.get(rec).parent);
            let outcome = self.beta_tests(n, &self.toks.get(parent).facts, id, ctx);
            if self.passed(n, parent, outcome) {
                self.block(rec, id);
                self.note_block(rec, Some(n));
                self.record_changed(n, rec, true, exists, ctx);
            }
        }
    }

    fn right_remove(&mut self, n: NodeId, id: FactId, modifying: bool, ctx: &Ctx) {
        if matches!(self.node(n).kind, Kind::Join(_)) {
            // The fact's own tokens at this join, each with its subtree: no token recomputed.
            if modifying && self.parkable(n) {
                while let Some(t) = self.fact_token_at(id, Some(n)) {
                    self.park(n, t, ctx);
                }
            }
            while let Some(t) = self.fact_token_at(id, Some(n)) {
                self.delete_token(t, ctx);
            }
            return;
        }
        // Only the records the fact blocks here change, each if it finds no other blocker. They
        // are taken the last blocked first, as CLIPS takes them from its fact's list: the order
        // in which they pass on, or stop, is the order the activations below are made or go.
        let Kind::Neg { exists, .. } = self.node(n).kind else { return };
        let mut blocked: SmallVec<[TokenId; 8]> = SmallVec::new();
        let mut cur = self.toks.first_blocked(id);
        while let Some(rec) = cur {
            let tok = self.toks.get(rec);
            if tok.node == n {
                blocked.push(rec);
            }
            cur = (tok.next_of_fact != NIL).then_some(TokenId(tok.next_of_fact));
        }
        if blocked.is_empty() {
            return;
        }
        // The list's order is the engine's; the block numbers are CLIPS's (`settle_blocks`).
        self.settle_blocks(&blocked, ctx.facts);
        blocked.sort_unstable_by_key(|&rec| std::cmp::Reverse(self.toks.get(rec).stamp));
        // Every record the fact blocks has the fact's join key: one bucket on the right holds
        // the candidates of them all.
        let facts = self.right_bucket(n, &self.toks.get(blocked[0]).facts, &[], ctx);
        for rec in blocked {
            self.toks.unblock(rec);
            match self.find_blocker(n, rec, &facts, Some(id), ctx) {
                Some(other) => self.block(rec, other),
                None => {
                    self.unblocking = self.toks.get(rec).stamp;
                    self.record_changed(n, rec, false, exists, ctx)
                }
            }
        }
    }

    /// The next block number: the change's stamp in the high bits (`BLOCK_CHANGE_SHIFT`), so
    /// that a number tells which change blocked the record (`TiePlan::creation_key_on`).
    fn next_block_seq(&mut self) -> u64 {
        self.block_seq = self.block_seq.max(self.stamp << BLOCK_CHANGE_SHIFT) + 1;
        self.block_seq
    }

    /// Fact `f` blocks record `rec`, with the next block number.
    fn block(&mut self, rec: TokenId, f: FactId) {
        let seq = self.next_block_seq();
        self.toks.block(rec, f, seq);
    }

    /// The first fact among `facts` (but `skip`) that matches the pattern of `not` / `exists`
    /// node `n` for its record `rec` (whose tuple is its parent's).
    fn find_blocker(
        &mut self,
        n: NodeId,
        rec: TokenId,
        facts: &Candidates<AlphaId>,
        skip: Option<FactId>,
        ctx: &Ctx,
    ) -> Option<FactId> {
        // One tight loop over the candidates' slice (this scan is most of a negation-heavy
        // program's time): errors are kept aside and recorded after it, in the order met.
        let j = self.join_data(n)?;
        let tok = &self.toks.get(rec).facts;
        let side = token_side(j, tok, ctx);
        let mut errors = Vec::new();
        let on_error = self.passed_on_error(n);
        let found = self.fact_slice(facts).iter().copied().find(|&f| {
            Some(f) != skip
                && run_beta_tests(j, Some(&side), tok, f, ctx).unwrap_or_else(|e| {
                    errors.push(e);
                    on_error
                })
        });
        let parent = TokenId(self.toks.get(rec).parent);
        for e in errors {
            self.matching_error(n, parent, e);
        }
        found
    }

    /// The facts of candidates `c`, in place.
    fn fact_slice(&self, c: &Candidates<AlphaId>) -> &[FactId] {
        match c {
            Candidates::Whole(a) => self.alpha(*a).facts.as_slice(),
            Candidates::Bucket(a, k, b) => self.alpha(*a).indices[*k].map.bucket(*b),
            Candidates::None => &[],
        }
    }

    /// The first token of join `n` (of any join with `None`) that ends with fact `f`, other
    /// than the fact's parked tokens (a parked subtree's own tokens of `f` are found: they go
    /// as any other).
    fn fact_token_at(&self, f: FactId, n: Option<NodeId>) -> Option<TokenId> {
        let mut cur = self.toks.first_of_fact(f);
        while let Some(t) = cur {
            let tok = self.toks.get(t);
            let parked_here = tok.parked && tok.parent == ROOT_TOKEN.0;
            if n.is_none_or(|n| tok.node == n) && !parked_here {
                return Some(t);
            }
            cur = (tok.next_of_fact != NIL).then_some(TokenId(tok.next_of_fact));
        }
        None
    }

    /// `n`'s record of parent token `t` (a `not` / `exists` / NCC node) and whether the node is
    /// an `exists`.
    fn record(&self, n: NodeId, t: TokenId) -> Option<(TokenId, bool)> {
        match &self.node(n).kind {
            Kind::Neg { recs, exists, .. } | Kind::Ncc { recs, exists, .. } => {
                recs.get(&t).map(|&r| (r, *exists))
            }
            _ => None,
        }
    }

    /// Join `n`'s token for parent token `t` extended by fact `f`, into `n`'s memory.
    fn join_token(&mut self, n: NodeId, t: TokenId, f: FactId, ctx: &Ctx) {
        let child = self.toks.alloc(n, t.0, Some(f));
        self.insert_mem(n, child, ctx);
    }

    /// A `not` / `exists` / NCC node's record of parent token `t`, filed in the node's `recs`;
    /// the caller gives it its blocker or count, then puts it in the memory if the condition
    /// holds.
    fn new_record(&mut self, n: NodeId, t: TokenId) -> TokenId {
        let rec = self.toks.alloc(n, t.0, None);
        if let Kind::Neg { recs, .. } | Kind::Ncc { recs, .. } = &mut self.node_mut(n).kind {
            recs.insert(t, rec);
        }
        rec
    }

    /// `hashes`: token `t`'s keys' hashes in its memory's indices, where known.
    fn left_activate(&mut self, n: NodeId, t: TokenId, hashes: &[Option<u64>], ctx: &Ctx) {
        self.visits += 1;
        enum Step {
            Nothing,
            Join,
            Neg(bool),
            Ncc(bool, u32),
            Test(Result<bool, EvalError>),
            Terminal,
        }
        if let Kind::Ncc { partner, partner_index, .. } = &self.node(n).kind {
            let (partner, i) = (*partner, *partner_index);
            self.fill_beta_index(partner, i, ctx.facts);
        }
        let node = self.node(n);
        let tok = self.toks.get(t);
        // Only a live token of the parent's memory propagates.
        if tok.mem_pos == NIL || node.parent != Some(tok.node) {
            return;
        }
        let step = match &node.kind {
            Kind::Root | Kind::Never => Step::Nothing,
            Kind::Join(_) => Step::Join,
            Kind::Neg { exists, .. } => Step::Neg(*exists),
            Kind::Ncc { partner, partner_index, exists, .. } => {
                let partner_mem = &self.node(*partner).memory;
                let pm = &partner_mem.indices[*partner_index];
                let count = if pm.keyed {
                    let probe = Probe::Tok(&pm.spec, &tok.facts, ctx.facts);
                    pm.map
                        .find(probe.hash(), |&rep| tok_has_key(&probe, &pm.spec, &self.toks, ctx.facts, rep))
                        .map_or(0, |b| pm.map.bucket(b).len())
                } else {
                    partner_mem.tokens.len()
                };
                Step::Ncc(*exists, count as u32)
            }
            Kind::Test { expr, locs } => {
                Step::Test(eval::eval_bool(expr, &MatchEnv { ctx, tok: &tok.facts, extra: None, locs }))
            }
            Kind::Terminal { .. } => Step::Terminal,
        };
        match step {
            Step::Nothing => {}
            Step::Join => {
                let facts = self.right_bucket(n, &self.toks.get(t).facts, hashes, ctx);
                let side = self.token_side(n, t, ctx);
                let mut i = 0;
                while let Some(f) = self.fact_at(&facts, i) {
                    i += 1;
                    let outcome = self.beta_tests_with(n, Some(&side), &self.toks.get(t).facts, f, ctx);
                    if self.passed(n, t, outcome) {
                        self.join_token(n, t, f, ctx);
                    }
                }
            }
            Step::Neg(exists) => {
                // The first matching fact decides; the others are not looked at until it goes.
                let facts = self.right_bucket(n, &self.toks.get(t).facts, hashes, ctx);
                let rec = self.new_record(n, t);
                let blocker = self.find_blocker(n, rec, &facts, None, ctx);
                if let Some(f) = blocker {
                    self.block(rec, f);
                    self.note_block(rec, None);
                }
                if blocker.is_some() == exists {
                    self.insert_mem(n, rec, ctx);
                }
            }
            Step::Ncc(exists, count) => {
                let rec = self.new_record(n, t);
                self.toks.get_mut(rec).count = count;
                if (count > 0) == exists {
                    self.insert_mem(n, rec, ctx);
                }
            }
            Step::Test(Ok(true)) => {
                let child = self.toks.alloc(n, t.0, None);
                self.insert_mem(n, child, ctx);
            }
            Step::Test(Ok(false)) => {}
            Step::Test(Err(e)) => self.matching_error(n, t, e),
            Step::Terminal => self.activate(n, t, ctx),
        }
    }

    /// The token of `t`'s ancestry (itself included) that is at node `at`.
    fn ancestor_at(&self, mut t: TokenId, at: NodeId) -> Option<TokenId> {
        loop {
            let tok = self.toks.get(t);
            if tok.node == at {
                return Some(t);
            }
            if tok.parent == NIL {
                return None;
            }
            t = TokenId(tok.parent);
        }
    }

    /// The NCC `n`'s record of the owner of subnetwork result `sub`, unless the owner's
    /// subtree is being deleted (then its results going or coming change nothing).
    fn ncc_record(&self, n: NodeId, sub: TokenId) -> Option<(TokenId, bool)> {
        let owner = self.ancestor_at(sub, self.node(n).parent?)?;
        if self.toks.get(owner).dying {
            return None;
        }
        self.record(n, owner)
    }

    fn ncc_partner_added(&mut self, n: NodeId, sub: TokenId, ctx: &Ctx) {
        if let Some((rec, exists)) = self.ncc_record(n, sub) {
            self.count_up(n, rec, exists, ctx);
        }
    }

    fn ncc_partner_removed(&mut self, n: NodeId, sub: TokenId, ctx: &Ctx) {
        if let Some((rec, exists)) = self.ncc_record(n, sub) {
            self.count_down(n, rec, exists, ctx);
        }
    }

    /// One more subnetwork result for the record `rec` of NCC `n`.
    fn count_up(&mut self, n: NodeId, rec: TokenId, exists: bool, ctx: &Ctx) {
        let count = &mut self.toks.get_mut(rec).count;
        *count += 1;
        if *count == 1 {
            self.record_changed(n, rec, true, exists, ctx);
        }
    }

    /// One subnetwork result fewer for the record `rec` of NCC `n`.
    fn count_down(&mut self, n: NodeId, rec: TokenId, exists: bool, ctx: &Ctx) {
        let count = &mut self.toks.get_mut(rec).count;
        if *count == 0 {
            return;
        }
        *count -= 1;
        if *count == 0 {
            self.record_changed(n, rec, false, exists, ctx);
        }
    }

    /// The record `rec` of a `not` / `exists` / NCC node `n` found its first match (`matched`)
    /// or lost its last one: a match lets an `exists` token through and stops a `not` token;
    /// losing it does the opposite.
    fn record_changed(&mut self, n: NodeId, rec: TokenId, matched: bool, exists: bool, ctx: &Ctx) {
        let holds = matched == exists;
        if self.toks.get(rec).shut {
            debug_assert!(holds, "a shut record can only start to hold");
            self.open(n, rec, ctx);
        } else if holds {
            self.insert_mem(n, rec, ctx);
        } else if self.parks_records(n) {
            self.shut(n, rec, ctx);
        } else {
            self.remove_mem(n, rec, ctx);
        }
    }

    /// Whether a record of `not` / `exists` node `n` whose condition stops holding may be shut
    /// (`Network::shut`), and a shut one opened by unparking its subtree. Not with `watch
    /// activations` or logical support (as `parkable`), nor after a test in a parked subtree
    /// failed to evaluate.
    fn parks_records(&self, n: NodeId) -> bool {
        !self.watch_activations && self.supports.is_empty() && !self.parked_error && self.node(n).pure_below
    }

    /// Record `rec` of node `n` stops holding (a `not` blocked, an `exists` without a fact).
    /// CLIPS deletes its subtree and makes it again when the record holds again; when nothing
    /// below can tell (`Node::pure_below`), the record stays in the memory instead, its
    /// subtree parked: kept up to date as facts come and go, but invisible, its activations
    /// withdrawn, until the record holds again (`open`) or goes. A control fact that comes and
    /// goes, `(not (phase ...))`, no longer rebuilds all that is below it each time.
    fn shut(&mut self, n: NodeId, rec: TokenId, ctx: &Ctx) {
        debug_assert!(matches!(self.node(n).kind, Kind::Neg { .. }));
        let parent = TokenId(self.toks.get(rec).parent);
        // Below a parked token, the subtree is parked already.
        if !self.toks.get(parent).parked {
            self.reissue_below(rec, true, ctx);
        }
        self.toks.get_mut(rec).shut = true;
    }

    /// Shut record `rec` of node `n` holds again: its subtree's activations are made again,
    /// as rebuilding it would make them (`reissue_below`), or, if shutting is no longer sound
    /// (`parks_records`), the subtree is rebuilt.
    fn open(&mut self, n: NodeId, rec: TokenId, ctx: &Ctx) {
        self.toks.get_mut(rec).shut = false;
        self.toks.mark_parked_made();
        let parent_parked = self.toks.get(TokenId(self.toks.get(rec).parent)).parked;
        if !self.parks_records(n) {
            self.remove_mem(n, rec, ctx);
            self.toks.get_mut(rec).parked = parent_parked;
            self.insert_mem(n, rec, ctx);
        } else if !parent_parked {
            self.reissue_below(rec, false, ctx);
        }
    }

    fn is_partner_of(&self, child: NodeId, n: NodeId) -> bool {
        matches!(self.node(child).kind, Kind::Ncc { partner, .. } if partner == n)
    }

    /// Puts token `t` (of node `n`) into `n`'s memory and indices and passes it to the children.
    fn insert_mem(&mut self, n: NodeId, t: TokenId, ctx: &Ctx) {
        let node = self.nodes[n.0 as usize].as_mut().expect("live node id");
        if self.toks.get(t).mem_pos != NIL {
            return;
        }
        self.toks.get_mut(t).mem_pos = node.memory.tokens.len() as u32;
        node.memory.tokens.push(t);
        // Each key hashed once: for the index, and for the children's lookups by it.
        let mut hashes = Hashes::new();
        let mut buckets = [NIL; BUCKET_IDS];
        for (i, idx) in node.memory.indices.iter_mut().enumerate() {
            if idx.maintained() {
                let hash = Probe::Tok(&idx.spec, &self.toks.get(t).facts, ctx.facts).hash();
                if idx.filled {
                    let b = beta_index_insert(idx, hash, t, &self.toks, ctx.facts);
                    set_bucket(&mut buckets, i, b);
                }
                hashes.push(Some(hash));
            } else {
                hashes.push(None);
            }
        }
        self.toks.get_mut(t).buckets = buckets;
        let became_nonempty = node.memory.tokens.len() == 1;
        let children = Nodes::from_slice(&node.children.0);
        if became_nonempty {
            self.relink_right(n, true);
        }
        // Children in creation order: an NCC's subnetwork sees the token before the NCC does.
        for c in children {
            if self.is_partner_of(c, n) {
                self.ncc_partner_added(c, t, ctx);
            } else {
                self.left_activate(c, t, &hashes, ctx);
            }
        }
    }

    /// Takes token `t` out of node `n`'s memory and indices (it stays in the arena: a record
    /// whose condition stopped holding) and deletes its children.
    fn remove_mem(&mut self, n: NodeId, t: TokenId, ctx: &Ctx) {
        let pos = self.toks.get(t).mem_pos;
        if pos == NIL {
            return;
        }
        // A partial match of `logical` CEs that stops holding (a `not` now blocked, an
        // `exists` that lost its last fact) takes its support away, as if it had gone.
        let (serial, terminal) = (self.toks.get(t).serial, self.toks.get(t).terminal);
        if serial != 0 && !terminal {
            self.drop_support(t, serial, ctx.facts);
            self.toks.get_mut(t).serial = 0;
        }
        let node = self.nodes[n.0 as usize].as_mut().expect("live node id");
        node.memory.tokens.swap_remove(pos as usize);
        if let Some(&moved) = node.memory.tokens.get(pos as usize) {
            self.toks.get_mut(moved).mem_pos = pos;
        }
        let tok = self.toks.get_mut(t);
        tok.mem_pos = NIL;
        // While its children go, the token counts as dying: an NCC it owns must not react.
        let was_dying = std::mem::replace(&mut tok.dying, true);
        let tok = self.toks.get(t);
        let now_empty = node.memory.tokens.is_empty();
        for (i, idx) in node.memory.indices.iter_mut().enumerate() {
            if !idx.maintained() || !idx.filled {
                continue;
            }
            // The last token goes: the index is filled again when next read.
            if now_empty {
                idx.map.clear();
                idx.filled = false;
                continue;
            }
            match tok.buckets.get(i) {
                Some(&NIL) => {}
                Some(&b) => idx.map.remove_from(b, &t),
                None => {
                    let Index { spec, map, .. } = idx;
                    let probe = Probe::Tok(spec, &tok.facts, ctx.facts);
                    map.remove(
                        probe.hash(),
                        |&rep| tok_has_key(&probe, spec, &self.toks, ctx.facts, rep),
                        &t,
                        false,
                    );
                }
            }
        }
        let partners = if node.ncc_partners > 0 { node.children.0.len() } else { 0 };
        // By index, newest first: links change only when an alpha memory does, never while a
        // token goes.
        for i in (0..partners).rev() {
            let Some(&c) = self.node(n).children.0.get(i) else { continue };
            if self.is_partner_of(c, n) {
                self.ncc_partner_removed(c, t, ctx);
            }
        }
        self.delete_children(t, ctx);
        self.toks.get_mut(t).dying = was_dying;
        if now_empty {
            self.relink_right(n, false);
        }
    }

    fn delete_children(&mut self, t: TokenId, ctx: &Ctx) {
        while let Some(c) = self.toks.first_child(t) {
            self.delete_token(c, ctx);
        }
    }

    /// Deletes token `t` and its subtree: out of its memory, off the agenda (terminal), out of
    /// its node's records, unlinked and freed.
    fn delete_token(&mut self, t: TokenId, ctx: &Ctx) {
        let tok = self.toks.get_mut(t);
        tok.dying = true;
        let (n, parent) = (tok.node, tok.parent);
        let (mut is_join, mut is_terminal) = (false, false);
        match &mut self.node_mut(n).kind {
            Kind::Join(_) => is_join = true,
            Kind::Neg { recs, .. } | Kind::Ncc { recs, .. } => {
                recs.remove(&TokenId(parent));
            }
            Kind::Terminal { rule, .. } => {
                let rule = *rule;
                is_terminal = true;
                self.drop_activation(rule, t, ctx.facts);
            }
            _ => {}
        }
        // A partial match of `logical` CEs that supports facts.
        if !is_terminal && self.toks.get(t).serial != 0 {
            self.drop_support(t, self.toks.get(t).serial, ctx.facts);
        }
        if self.toks.get(t).mem_pos != NIL {
            self.remove_mem(n, t, ctx);
        } else {
            self.delete_children(t, ctx);
        }
        self.toks.release(t, is_join);
    }

    /// Frees token `t` and whatever is left of its subtree without telling anything (its node
    /// is being removed with its rule).
    fn free_quietly(&mut self, t: TokenId, is_join: bool) {
        while let Some(c) = self.toks.first_child(t) {
            let node = self.toks.get(c).node;
            let child_is_join = self
                .nodes
                .get(node.0 as usize)
                .and_then(Option::as_ref)
                .is_some_and(|n| matches!(n.kind, Kind::Join(_)));
            self.free_quietly(c, child_is_join);
        }
        self.toks.release(t, is_join);
    }

    // ---------------------------------------------------------------- agenda

    /// Where CLIPS 6.30 would create the activation of terminal `node` with time tags `tags`
    /// among the activations of one change, as a key (ascending: created earlier), into `out`
    /// (cleared first); returns the entry node used (`entry` if it is on the rule's path).
    ///
    /// CLIPS propagates a change depth first: a fact's alpha nodes in the order of its pattern
    /// tree (an alpha node is an alpha memory with one join hashing; the newest first but for
    /// one pattern's tests being the start of another's: `alpha_rank`, `pattern_tree`), each
    /// one's joins newest first;
    /// a join entered from the right walks its left memory newest token first, and each match
    /// goes on to the join's children newest first, a child join walking its alpha memory
    /// oldest fact first. A left token was made by the change of its newest fact, in that
    /// change's order, so the left memory's order is the reverse of the same key for the
    /// token's own path (a change's tokens are the newest). Node ids stand for creation order.
    fn creation_key(
        plan: &TiePlan,
        tags: &[u64],
        entry: Option<NodeId>,
        by_retract: Option<u64>,
        order: Order,
        out: &mut Vec<u64>,
    ) -> Option<NodeId> {
        out.clear();
        // A join's fact is in the token: the join of its newest fact's first position is the
        // entry however the engine propagated (a modify in place, one fact in two patterns).
        // Only a `not` / `exists` entered by a fact needs telling.
        let negated = entry.and_then(|e| plan.steps.iter().position(|s| s.node == e && !s.join));
        // A change that entered an NCC's subnetwork reaches the path at the NCC, from there.
        let inner = match negated {
            None => entry.and_then(|e| plan.subnets.iter().find(|(_, s)| s.node == e)),
            Some(_) => None,
        };
        if let Some((ncc, at)) = inner {
            plan.creation_key_on(plan.steps.len(), tags, Some(*ncc), Some(at), false, None, order, out);
            return Some(at.node);
        }
        let entry = negated.or_else(|| plan.newest_join(tags).map(|(e, _)| e));
        if entry.is_none() {
            // Made by the root token alone.
            out.extend_from_slice(&plan.root_key);
            return None;
        }
        // A retract unblocks the `not`s its fact blocked last blocked first (CLIPS's fact lists
        // what it blocks so): the entry's alpha node the other way, then the block's change,
        // node and number (`creation_key_on`).
        let unblocked = negated.and(by_retract);
        plan.creation_key_on(plan.steps.len(), tags, entry, None, false, unblocked, order, out);
        entry.map(|e| plan.steps[e].node)
    }

    /// The plan of terminal `node`'s path, from the cache when the network has not changed
    /// since it was made.
    fn tie_plan(&mut self, node: NodeId) -> Rc<TiePlan> {
        self.cache_tie_plan(node);
        self.tie_plans[node.0 as usize].clone().expect("plan cached")
    }

    /// Makes sure the plan of terminal `node` is in the cache.
    fn cache_tie_plan(&mut self, node: NodeId) {
        let i = node.0 as usize;
        if matches!(self.tie_plans.get(i), Some(Some(_))) {
            return;
        }
        if !self.alpha_ranks_ready {
            self.rank_alpha_nodes();
        }
        let plan = Rc::new(self.make_tie_plan(node));
        if self.tie_plans.len() <= i {
            self.tie_plans.resize(i + 1, None);
        }
        self.tie_plans[i] = Some(plan);
    }

    fn make_tie_plan(&self, node: NodeId) -> TiePlan {
        let mut steps = Vec::new();
        let mut cur = Some(node);
        while let Some(n) = cur.filter(|&n| n != ROOT) {
            steps.push(self.tie_step(n));
            cur = self.node(n).parent;
        }
        steps.reverse();
        // CLIPS makes the tests right after a pattern tests of its join: a join of its own, made
        // with them, which rules without all of them do not share. Here the join is shared and
        // the tests follow it: the join takes the place of the newest node from its tests to
        // the node after them (the first a rule without the same tests cannot share).
        let is_test = |s: &TieStep| matches!(self.node(s.node).kind, Kind::Test { .. });
        for j in 0..steps.len() {
            let chain = steps[j + 1..].iter().take_while(|s| is_test(s)).count();
            if steps[j].join && chain > 0 {
                let newest = steps[j + 1..].iter().take(chain + 1).map(|s| s.tie).max();
                steps[j].tie = newest.map_or(steps[j].tie, |t| t.max(steps[j].tie));
            }
        }
        let joins: SmallVec<[usize; 8]> =
            steps.iter().enumerate().filter(|(_, s)| s.join).map(|(i, _)| i).collect();
        let root_key = match steps.first() {
            Some(first) if joins.is_empty() => {
                let (kind, Reverse(join)) = self.root_prime_rank(first.node);
                // A rule without patterns: its terminal is below the join they share.
                let below = if steps.len() == 1 { &steps[..] } else { &steps[1..] };
                let newest_first = |n: NodeId| u64::MAX - u64::from(n.0);
                [u64::from(kind), newest_first(join)]
                    .into_iter()
                    .chain(below.iter().map(|s| newest_first(s.tie)))
                    .collect()
            }
            _ => Vec::new(),
        };
        let mut subnets = Vec::new();
        for (i, step) in steps.iter().enumerate() {
            if let Kind::Ncc { partner, .. } = self.node(step.node).kind {
                let top = self.node(step.node).parent;
                let mut at = Some(partner);
                while let Some(m) = at.filter(|&m| Some(m) != top && m != ROOT) {
                    subnets.push((i, self.tie_step(m)));
                    at = self.node(m).parent;
                }
            }
        }
        TiePlan { steps: steps.into(), joins, root_key, subnets }
    }

    /// What a creation key needs of node `n` (`TiePlan`).
    fn tie_step(&self, n: NodeId) -> TieStep {
        let node = self.node(n);
        TieStep {
            node: n,
            tie: node.tie,
            rank: self.alpha_rank(n),
            join: matches!(node.kind, Kind::Join(_)),
            negated: matches!(node.kind, Kind::Neg { .. } | Kind::Ncc { .. }),
        }
    }

    /// Puts terminal token `t` on its module's agenda as a new activation (a new serial, this
    /// change's stamp), focusing the module for an `auto-focus` rule; leaves the tags in
    /// `tag_buf` (with `watch activations`, lex and mea). The activation is filed under its
    /// group only: the token keeps what the rest of its key is made of (`activation_key`),
    /// which is made only if the key is compared (`Agenda`, Lazy keys).
    fn queue(&mut self, t: TokenId, rule: RuleId, salience: i32, ctx: &Ctx) {
        // The tags: for lex and mea, and for the log of `watch activations`.
        self.tag_buf.clear();
        if self.watch_activations || matches!(self.strategy, Strategy::Lex | Strategy::Mea) {
            self.tag_buf.extend(self.toks.get(t).facts.iter().map(|&f| ctx.facts.tag(f)));
        }
        // The plan is made now, while the network's shape is the one the activation is made
        // in: rules that come or go make the waiting keys first (`fill_agenda_keys`).
        let node = self.toks.get(t).node;
        self.cache_tie_plan(node);
        // Only lex and mea read the tags.
        let condition_tags = match (self.strategy, &self.tie_plans[node.0 as usize]) {
            (Strategy::Lex | Strategy::Mea, Some(plan)) => plan.condition_tags(&self.tag_buf),
            _ => ActTags::new(),
        };
        // `creation_key` finds a join entry from the tags: only a `not` / `exists` entered
        // needs looking up on the path (most activations are made by joins).
        let entry = self.entry.filter(|&e| !matches!(self.node(e).kind, Kind::Join(_)));
        let by_retract = (!self.log_in_creation_order).then_some(self.unblocking);
        let tok = self.toks.get_mut(t);
        tok.entry = entry.map_or(NIL, |n| n.0);
        tok.by_retract = by_retract;
        let specificity = self.rule_specificity.get(rule.index()).copied().unwrap_or(0);
        let group = agenda_group(
            self.strategy,
            salience,
            specificity,
            self.stamp,
            &condition_tags,
            &mut self.key_buf,
        );
        // CLIPS draws a number from the generator of `random` for every activation it makes
        // (for its random strategy): a program's random numbers depend on it.
        ctx.fns.skip_random();
        self.next_serial += 1;
        let tok = self.toks.get_mut(t);
        tok.serial = self.next_serial;
        tok.stamp = self.stamp;
        tok.queued = true;
        let (module, auto_focus) = self.module_of(rule);
        let toks = &self.toks;
        self.agendas[module.index()]
            .insert_lazy(group, (t, self.next_serial), |(t, serial)| toks.queued(t, serial));
        if auto_focus {
            ctx.fns.push_focus(module);
        }
    }

    /// Activation `t`'s whole agenda key into `out` and its creation key into `tie`
    /// (`creation_key`), from what `queue` kept in its token (its change's stamp, the `not` it
    /// entered at, the block number it was unblocked by) and its facts' time tags, which stay
    /// as they are while it waits. Nothing for a token that is no activation.
    fn activation_key(&self, t: TokenId, facts: &FactStore, tie: &mut Vec<u64>, out: &mut Vec<u64>) {
        out.clear();
        let tok = self.toks.get(t);
        let Some(&Kind::Terminal { rule, salience }) =
            self.nodes[tok.node.0 as usize].as_ref().map(|n| &n.kind)
        else {
            return;
        };
        let tie_tags: ActTags = tok.facts.iter().map(|&f| facts.tie_tag(f, facts.tag(f))).collect();
        let made;
        let plan = match self.tie_plans.get(tok.node.0 as usize).and_then(Option::as_ref) {
            Some(plan) => &**plan,
            None => {
                made = self.make_tie_plan(tok.node);
                &made
            }
        };
        let entry = (tok.entry != NIL).then_some(NodeId(tok.entry));
        Self::creation_key(plan, &tie_tags, entry, tok.by_retract, Order::Made, tie);
        // Only lex and mea read the tags.
        let condition_tags = match self.strategy {
            Strategy::Lex | Strategy::Mea => {
                let tags: ActTags = tok.facts.iter().map(|&f| facts.tag(f)).collect();
                plan.condition_tags(&tags)
            }
            _ => ActTags::new(),
        };
        let specificity = self.rule_specificity.get(rule.index()).copied().unwrap_or(0);
        agenda_key_into(
            self.strategy,
            salience,
            specificity,
            rule,
            tok.stamp,
            &condition_tags,
            &tie_tags,
            tie,
            out,
        );
    }

    /// Makes the keys of the waiting activations that have none, before the network's shape
    /// (their plans) changes.
    fn fill_agenda_keys(&mut self, facts: &FactStore) {
        let mut agendas = std::mem::take(&mut self.agendas);
        let mut tie = Vec::new();
        for agenda in &mut agendas {
            agenda.fill_keys(
                |(t, serial)| self.toks.queued(t, serial),
                |(t, _), out| self.activation_key(t, facts, &mut tie, out),
            );
        }
        self.agendas = agendas;
    }

    fn activate(&mut self, n: NodeId, t: TokenId, ctx: &Ctx) {
        let Kind::Terminal { rule, salience } = self.node(n).kind else { return };
        let a = self.toks.alloc(n, t.0, None);
        let memory = &mut self.nodes[n.0 as usize].as_mut().expect("live node id").memory;
        let tok = self.toks.get_mut(a);
        tok.mem_pos = memory.tokens.len() as u32;
        tok.terminal = true;
        memory.tokens.push(a);
        // A match in a parked subtree: its activation is made when the subtree comes back.
        if self.toks.get(a).parked {
            return;
        }
        self.queue(a, rule, salience, ctx);
        if self.watch_activations {
            self.log_activation(true, rule, a, self.tag_buf.clone(), ctx.facts);
        }
    }

    /// Notes that an assert blocked record `rec` (just given its block number), met by a fact
    /// entering its node (`entry`) or made new (`None`); its number is settled later
    /// (`settle_blocks`).
    fn note_block(&mut self, rec: TokenId, entry: Option<NodeId>) {
        let phase = self.log_phase as u32;
        let tok = self.toks.get_mut(rec);
        tok.pending = true;
        tok.entry = phase;
        tok.count = entry.map_or(NIL, |n| n.0);
    }

    /// Before `blocked` (records of one node, one blocker) are unblocked: the ones an assert
    /// blocked get the block numbers CLIPS's order of blocking them gives. The records one
    /// part of a change blocked share out the numbers they were given as they were met, in the
    /// order of their creation keys (a new fact visits a node's left memory newest first; new
    /// records come in the order CLIPS makes their tokens).
    fn settle_blocks(&mut self, blocked: &[TokenId], facts: &FactStore) {
        let mut noted: SmallVec<[(u32, u64, TokenId); 8]> = SmallVec::new();
        for &rec in blocked {
            let tok = self.toks.get_mut(rec);
            if std::mem::replace(&mut tok.pending, false) {
                noted.push((tok.entry, tok.stamp, rec));
            }
        }
        if noted.len() < 2 {
            return;
        }
        noted.sort_unstable();
        for group in noted.chunk_by(|a, b| a.0 == b.0).filter(|g| g.len() > 1) {
            let mut keyed: Vec<(Vec<u64>, TokenId)> = group
                .iter()
                .map(|&(_, _, rec)| {
                    let entry = self.toks.get(rec).count;
                    (self.record_key(rec, (entry != NIL).then_some(NodeId(entry)), facts), rec)
                })
                .collect();
            // Stable: records the keys do not tell apart keep the order they were met in.
            keyed.sort_by(|a, b| a.0.cmp(&b.0));
            for ((_, rec), &(_, seq, _)) in keyed.into_iter().zip(group) {
                self.toks.get_mut(rec).stamp = seq;
            }
        }
    }

    /// The creation key of record `rec` as made by the change of its newest fact, or as met by
    /// a fact entering its node (`entry`).
    fn record_key(&mut self, rec: TokenId, entry: Option<NodeId>, facts: &FactStore) -> Vec<u64> {
        let plan = self.tie_plan(self.toks.get(rec).node);
        let tie_tags: Vec<u64> =
            self.toks.get(rec).facts.iter().map(|&f| facts.tie_tag(f, facts.tag(f))).collect();
        let mut key = Vec::new();
        Self::creation_key(&plan, &tie_tags, entry, None, Order::Made, &mut key);
        key
    }

    /// Starts a part of a change: an assert (`creation_order`: its log is put in CLIPS's
    /// order of the nodes it visits), or a retract.
    pub fn begin_log_phase(&mut self, creation_order: bool) -> u64 {
        self.log_phase += 1;
        self.log_in_creation_order = creation_order;
        self.log_phase
    }

    /// Logs an activation made (just `queue`d) or withdrawn,
    /// for `watch activations`.
    fn log_activation(&mut self, added: bool, rule: RuleId, t: TokenId, tags: Vec<u64>, store: &FactStore) {
        if !self.alpha_ranks_ready {
            self.rank_alpha_nodes();
        }
        let order = match (self.log_in_creation_order, added, self.entry) {
            (true, true, _) => {
                let (mut tie, mut key) = (Vec::new(), Vec::new());
                self.activation_key(t, store, &mut tie, &mut key);
                tie
            }
            // A `not` the new fact blocks: where the change would make the activation at that
            // node (its left memory walked newest first), the tokens below it going newest
            // first.
            (true, false, Some(e)) => {
                let plan = self.tie_plan(self.toks.get(t).node);
                let facts = self.toks.get(t).facts.iter();
                let tie_tags: Vec<u64> = facts.zip(&tags).map(|(&f, &tag)| store.tie_tag(f, tag)).collect();
                let mut key = Vec::new();
                Self::creation_key(&plan, &tie_tags, Some(e), None, Order::Deleted, &mut key);
                key
            }
            // A retract visits the fact's alpha nodes in the reverse of the order its assert did
            // (CLIPS's fact lists its alpha matches last made first), at each the partial
            // matches with the fact first, then the `not`s it blocked (`NetworkRetract`).
            // The `not`s it unblocked, in the order it blocked them (their nodes oldest first).
            (false, true, Some(e)) if !matches!(self.node(e).kind, Kind::Join(_)) => {
                let mut key = vec![
                    self.alpha_rank(e).own as u64,
                    1,
                    self.node(e).tie.0 as u64,
                    u64::MAX - self.unblocking,
                ];
                let plan = self.tie_plan(self.toks.get(t).node);
                let facts = self.toks.get(t).facts.iter();
                let tie_tags: Vec<u64> = facts.zip(&tags).map(|(&f, &tag)| store.tie_tag(f, tag)).collect();
                let mut below = Vec::new();
                Self::creation_key(&plan, &tie_tags, Some(e), None, Order::Made, &mut below);
                key.extend(below);
                key
            }
            (false, _, Some(e)) => {
                let negated = !matches!(self.node(e).kind, Kind::Join(_));
                vec![self.alpha_rank(e).own as u64, u64::from(negated)]
            }
            (_, _, None) => Vec::new(),
        };
        let facts = self.toks.get(t).facts.to_vec();
        self.activation_log.push(ActivationChange { added, rule, facts, tags, phase: self.log_phase, order });
    }

    /// The ancestor of token `t` at node `at` (a partial match of CLIPS `logical` CEs), with
    /// the serial keying the support it gives, given one at first use. Such a token's support
    /// goes when it is deleted or its facts change (`reissue_below`), as an activation's does.
    pub fn support_serial(&mut self, t: TokenId, at: NodeId) -> Option<(TokenId, u64)> {
        let a = self.ancestor_at(t, at)?;
        if self.toks.get(a).serial == 0 {
            self.next_serial += 1;
            self.toks.get_mut(a).serial = self.next_serial;
        }
        Some((a, self.toks.get(a).serial))
    }

    /// The facts the support `serial` held lose it.
    /// Partial match `t`'s support `serial` goes: its facts lose it, after the change, in the
    /// order CLIPS takes supports away: of the partial match made first (its newest fact the
    /// oldest) first.
    fn drop_support(&mut self, t: TokenId, serial: u64, facts: &FactStore) {
        if !self.supports.is_empty()
            && let Some(supported) = self.supports.remove(&serial)
        {
            let made = self.toks.get(t).facts.iter().map(|&f| facts.tag(f)).max().unwrap_or(0);
            self.lost_support.extend(supported.into_iter().map(|f| (made, f)));
        }
    }

    /// The activation of terminal token `t` leaves the agenda (if still on it) and stops
    /// supporting its logical facts.
    fn drop_activation(&mut self, rule: RuleId, t: TokenId, facts: &FactStore) {
        let tok = self.toks.get_mut(t);
        let serial = tok.serial;
        if std::mem::replace(&mut tok.queued, false) {
            let toks = &self.toks;
            let module = self.rule_modules.get(rule.index()).map_or(ModuleId::MAIN, |m| m.0);
            self.agendas[module.index()].remove(|(t, serial)| toks.queued(t, serial));
            if self.watch_activations {
                let tags = self.toks.get(t).facts.iter().map(|&f| facts.tag(f)).collect();
                self.log_activation(false, rule, t, tags, facts);
            }
        }
        self.drop_support(t, serial, facts);
    }

    /// Takes the next activation off `module`'s agenda, leaving it in its terminal
    /// (refraction). Returns the rule, the token and the activation's serial (its TMS
    /// identity).
    pub fn pop(&mut self, module: ModuleId, facts: &FactStore) -> Option<(RuleId, TokenId, u64)> {
        // The agendas are taken out for `activation_key` to read the network: a move of the
        // vector, not of an agenda.
        let mut agendas = std::mem::take(&mut self.agendas);
        let mut tie = Vec::new();
        let popped = agendas.get_mut(module.index()).and_then(|agenda| {
            agenda.pop(
                |(t, serial)| self.toks.queued(t, serial),
                |(t, _), out| self.activation_key(t, facts, &mut tie, out),
            )
        });
        self.agendas = agendas;
        let (t, _) = popped?;
        let tok = self.toks.get_mut(t);
        tok.queued = false;
        let Kind::Terminal { rule, .. } = self.nodes[tok.node.0 as usize].as_ref()?.kind else {
            return None;
        };
        Some((rule, t, tok.serial))
    }

    /// A live token's facts, in pattern order.
    pub fn token_facts(&self, t: TokenId) -> &[FactId] {
        &self.toks.get(t).facts
    }

    /// Activations on every module's agenda.
    pub fn agenda_len(&self) -> usize {
        self.agendas.iter().map(Agenda::len).sum()
    }

    pub fn module_agenda_len(&self, module: ModuleId) -> usize {
        self.agendas.get(module.index()).map_or(0, Agenda::len)
    }

    /// Whether the activation `serial` (held by token `t`) still exists.
    pub fn activation_alive(&self, t: TokenId, serial: u64) -> bool {
        serial != 0 && self.toks.toks.get(t.0 as usize).is_some_and(|tok| tok.serial == serial)
    }

    /// The agendas, module by module, each in firing order: rule, salience, token.
    pub fn agenda_entries(&self, facts: &FactStore) -> Vec<(RuleId, i32, Tok)> {
        self.agenda_tokens(facts)
            .into_iter()
            .map(|(t, rule, salience)| (rule, salience, self.toks.get(t).facts.clone()))
            .collect()
    }

    /// `agenda_entries`, by terminal token.
    fn agenda_tokens(&self, facts: &FactStore) -> Vec<(TokenId, RuleId, i32)> {
        let mut tie = Vec::new();
        self.agendas
            .iter()
            .flat_map(|agenda| {
                agenda.sorted(
                    |(t, serial)| self.toks.queued(t, serial),
                    |(t, _), out| self.activation_key(t, facts, &mut tie, out),
                )
            })
            .filter_map(|(t, _)| match &self.node(self.toks.get(t).node).kind {
                Kind::Terminal { rule, salience } => Some((t, *rule, *salience)),
                _ => None,
            })
            .collect()
    }

    /// Where each activation on the agenda stands among the others: its rule, its token's
    /// facts and its place (what a session built again can take over: `place_activations`).
    pub fn activation_places(&self, facts: &FactStore) -> Vec<(RuleId, Tok, Place)> {
        self.agenda_tokens(facts)
            .into_iter()
            .map(|(t, rule, _)| {
                let tok = self.toks.get(t);
                let entry_step = (tok.entry != NIL).then(|| {
                    let plan = self.make_tie_plan(tok.node);
                    plan.steps.iter().position(|s| s.node.0 == tok.entry)
                });
                let place =
                    Place { stamp: tok.stamp, entry_step: entry_step.flatten(), by_retract: tok.by_retract };
                (rule, tok.facts.clone(), place)
            })
            .collect()
    }

    /// Gives each activation the place `place` finds for it (from another network's
    /// `activation_places`, whose changes are numbered below `stamps_before`); the others, and
    /// every change from now on, come after all of those (their change numbers moved past
    /// `stamps_before`). The others are the rules' defined since: CLIPS makes a rule's
    /// activations when it is defined, a change of its own, so each rule's come after those of
    /// the rules defined before it (in their own order). Then the agenda is put in order again.
    pub fn place_activations(
        &mut self,
        place: impl Fn(RuleId, &[FactId]) -> Option<Place>,
        stamps_before: u64,
        facts: &FactStore,
    ) {
        let unplaced: BTreeSet<RuleId> = self
            .agenda_tokens(facts)
            .into_iter()
            .filter(|&(t, rule, _)| place(rule, &self.toks.get(t).facts).is_none())
            .map(|(_, rule, _)| rule)
            .collect();
        // A rule's changes take `span` numbers: its activations' stamps are below it.
        let span = self.stamp + 1;
        let definition_change = |rule: RuleId| unplaced.range(..rule).count() as u64 * span;
        for (t, rule, _) in self.agenda_tokens(facts) {
            let Some(p) = place(rule, &self.toks.get(t).facts) else {
                self.toks.get_mut(t).stamp += stamps_before + definition_change(rule);
                continue;
            };
            let node = self.toks.get(t).node;
            let entry = p.entry_step.and_then(|i| self.make_tie_plan(node).steps.get(i).map(|s| s.node.0));
            let tok = self.toks.get_mut(t);
            tok.stamp = p.stamp;
            tok.entry = entry.unwrap_or(NIL);
            tok.by_retract = p.by_retract;
        }
        self.stamp += stamps_before + unplaced.len().saturating_sub(1) as u64 * span;
        self.set_strategy(self.strategy, facts);
    }

    /// Takes the activations for which `fired` holds off the agenda as if they had fired
    /// (refraction; they keep supporting their logical facts). `fired` sees the rule and the
    /// token's facts.
    pub fn refract_where(&mut self, facts: &FactStore, fired: impl Fn(RuleId, &[FactId]) -> bool) {
        for (t, rule, _) in self.agenda_tokens(facts) {
            if !fired(rule, &self.toks.get(t).facts) {
                continue;
            }
            self.toks.get_mut(t).queued = false;
            let (module, _) = self.module_of(rule);
            let toks = &self.toks;
            self.agendas[module.index()].remove(|(t, serial)| toks.queued(t, serial));
        }
    }

    /// Puts the activations of `terminal` that fired back on the agenda, as new activations
    /// of the current change (CLIPS `refresh`).
    pub fn refresh(&mut self, terminal: NodeId, ctx: &Ctx) {
        let Some(&Kind::Terminal { rule, salience }) =
            self.nodes.get(terminal.0 as usize).and_then(Option::as_ref).map(|n| &n.kind)
        else {
            return;
        };
        let fired: Vec<TokenId> = self
            .node(terminal)
            .memory
            .tokens
            .iter()
            .copied()
            .filter(|&t| {
                let tok = self.toks.get(t);
                !tok.queued && !tok.parked
            })
            .collect();
        for t in fired {
            self.queue(t, rule, salience, ctx);
            if self.watch_activations {
                self.log_activation(true, rule, t, self.tag_buf.clone(), ctx.facts);
            }
        }
    }

    pub fn set_strategy(&mut self, strategy: Strategy, facts: &FactStore) {
        self.strategy = strategy;
        let mut agendas = std::mem::take(&mut self.agendas);
        let mut tie = Vec::new();
        for agenda in &mut agendas {
            agenda.rekey(|(t, serial)| {
                if !self.toks.queued(t, serial) {
                    return None;
                }
                let mut key = Vec::new();
                self.activation_key(t, facts, &mut tie, &mut key);
                (!key.is_empty()).then_some(AgendaKey(key))
            });
        }
        self.agendas = agendas;
    }

    // ---------------------------------------------------------------- inspection

    pub fn alpha_facts(&self, a: AlphaId) -> Vec<FactId> {
        self.alphas
            .get(a.0 as usize)
            .and_then(Option::as_ref)
            .map(|m| m.facts.as_slice().to_vec())
            .unwrap_or_default()
    }

    /// The facts of the tokens in node `n`'s memory that satisfy `keep`.
    fn memory_tokens(&self, n: NodeId, keep: impl Fn(&Token) -> bool) -> Vec<Tok> {
        self.nodes
            .get(n.0 as usize)
            .and_then(Option::as_ref)
            .map(|node| {
                node.memory
                    .tokens
                    .iter()
                    .map(|&t| self.toks.get(t))
                    .filter(|tok| !tok.parked && keep(tok))
                    .map(|tok| tok.facts.clone())
                    .collect()
            })
            .unwrap_or_default()
    }

    pub fn node_tokens(&self, n: NodeId) -> Vec<Tok> {
        self.memory_tokens(n, |_| true)
    }

    /// The tokens of a terminal that are on the agenda.
    pub fn pending(&self, terminal: NodeId) -> Vec<Tok> {
        self.memory_tokens(terminal, |tok| tok.queued)
    }

    /// Every token a terminal holds (fired or not): the conflict set with refraction ignored.
    pub fn terminal_tokens(&self, terminal: NodeId) -> Vec<Tok> {
        self.memory_tokens(terminal, |_| true)
    }

    /// The network as plain data: live alpha memories in id order, then live beta nodes in id
    /// order, numbered densely in that order.
    pub fn describe(&self, program: &Program, rule_name: &dyn Fn(RuleId) -> String) -> NetworkDescription {
        let template_name = |t: TemplateId| program.templates.get(t.index()).map_or("?", |d| d.name.as_str());
        let slot_name = |t: TemplateId, s: SlotId| {
            program.templates.get(t.index()).map_or_else(|| "?".to_string(), |d| d.slot_label(s))
        };
        let mut nodes = Vec::new();
        let mut alpha_ids = FxMap::default();
        for (i, mem) in self.alphas.iter().enumerate() {
            let Some(mem) = mem else { continue };
            let tests: Vec<String> = mem
                .tests
                .iter()
                .map(|t| {
                    let rhs = match &t.rhs {
                        AlphaRhs::Const(v) => v.display(program).to_string(),
                        AlphaRhs::Intra(_) => "(expression)".to_string(),
                        AlphaRhs::Pred(_) => return "(test)".to_string(),
                    };
                    format!("{} {} {rhs}", slot_name(mem.template, t.slot), t.op.symbol())
                })
                .collect();
            let mut label = template_name(mem.template).to_string();
            if !tests.is_empty() {
                label = format!("{label}: {}", tests.join(", "));
            }
            alpha_ids.insert(i, nodes.len() as u32);
            nodes.push(NodeDescription { id: nodes.len() as u32, kind: NodeKind::Alpha, label });
        }
        let mut node_ids = FxMap::default();
        for (i, node) in self.nodes.iter().enumerate() {
            let Some(node) = node else { continue };
            let join_label = |j: &JoinData| {
                let template = self.alpha(j.alpha).template;
                let left =
                    &self.node(node.parent.expect("join has a parent")).memory.indices[j.left_index].spec;
                let right = &self.alpha(j.alpha).indices[j.right_index].spec;
                let positions = self.token_templates(node.parent.expect("join has a parent"));
                let keys: Vec<String> = left
                    .iter()
                    .zip(right)
                    .map(|(l, r)| match *l {
                        KeyPart::Slot(pos, slot) => {
                            let t = positions.get(pos as usize).copied();
                            let name = t.map_or("?", template_name);
                            let slot = t.map_or_else(|| "?".to_string(), |t| slot_name(t, slot));
                            format!("{} == {name}[{pos}].{slot}", slot_name(template, *r))
                        }
                        KeyPart::Fact(pos) => format!("fact [{pos}]"),
                    })
                    .collect();
                let mut label = template_name(template).to_string();
                if !keys.is_empty() {
                    label = format!("{label}: {}", keys.join(", "));
                }
                match j.tests.len() {
                    0 => label,
                    1 => format!("{label}; 1 test"),
                    n => format!("{label}; {n} tests"),
                }
            };
            let (kind, label) = match &node.kind {
                Kind::Root => (NodeKind::Root, "root".to_string()),
                Kind::Join(j) => (NodeKind::Join, join_label(j)),
                Kind::Neg { join, exists: false, .. } => (NodeKind::Not, join_label(join)),
                Kind::Neg { join, exists: true, .. } => (NodeKind::Exists, join_label(join)),
                Kind::Ncc { exists, .. } => {
                    (NodeKind::Ncc, if *exists { "exists (group)" } else { "not (group)" }.to_string())
                }
                Kind::Test { .. } => (NodeKind::Test, "test".to_string()),
                Kind::Never => (NodeKind::Never, "never".to_string()),
                Kind::Terminal { rule, salience, .. } => {
                    let name = rule_name(*rule);
                    let label = if *salience == 0 { name } else { format!("{name} (salience {salience})") };
                    (NodeKind::Terminal, label)
                }
            };
            node_ids.insert(i, nodes.len() as u32);
            nodes.push(NodeDescription { id: nodes.len() as u32, kind, label });
        }
        let mut edges = Vec::new();
        for (i, node) in self.nodes.iter().enumerate() {
            let Some(node) = node else { continue };
            let to = node_ids[&i];
            if let Some(p) = node.parent {
                edges.push((node_ids[&(p.0 as usize)], to));
            }
            match &node.kind {
                Kind::Join(j) | Kind::Neg { join: j, .. } => {
                    edges.push((alpha_ids[&(j.alpha.0 as usize)], to))
                }
                Kind::Ncc { partner, .. } => edges.push((node_ids[&(partner.0 as usize)], to)),
                _ => {}
            }
        }
        edges.sort_unstable();
        NetworkDescription { nodes, edges }
    }

    /// The template of each position of the tokens `n` outputs (its join ancestors' patterns).
    fn token_templates(&self, n: NodeId) -> Vec<TemplateId> {
        let mut out = Vec::new();
        let mut cur = Some(n);
        while let Some(c) = cur {
            let node = self.node(c);
            if let Kind::Join(j) = &node.kind {
                out.push(self.alpha(j.alpha).template);
            }
            cur = node.parent;
        }
        out.reverse();
        out
    }

    pub fn node_count(&self) -> usize {
        self.nodes.iter().flatten().count()
    }

    pub fn alpha_count(&self) -> usize {
        self.alphas.iter().flatten().count()
    }
}
