//! Evaluation of IR expressions: the one interpreter of [`Expr`] that the engine (rule tests and
//! actions) and the runtime (task actions and guards) share.
//!
//! Expressions of a checked program are well-typed, so most errors here cannot happen for them;
//! the ones that can are arithmetic (division by zero, overflow) and host-function failures.
//! They are returned, never panicked on.

use std::borrow::Cow;
use std::fmt;

use crate::{
    BinOp, Builtin, CmpOp, Expr, FieldId, FnId, Func, GlobalId, SignalId, Symbols, TaskId, TaskVarId, UnOp,
    Value, VarId, funcs,
};

/// Where an expression finds the values its leaves name. Everything but variables may come
/// from an [`outer`](Env::outer) environment: a rule's bindings over the session's functions,
/// globals and symbols, say.
pub trait Env {
    /// The value of a rule variable. Fact variables have no value: the engine never asks.
    fn var(&self, var: VarId) -> Result<Value, EvalError>;
    /// The value of a rule variable, borrowed, when the environment holds it (a fact's slot, a
    /// bound variable): the interpreter then reads a function's arguments in place instead of
    /// cloning them (and dropping the clones). `None` sends it to [`var`](Env::var).
    fn var_ref(&self, _var: VarId) -> Option<&Value> {
        None
    }
    /// Where the other leaves are looked up when this environment has none of its own.
    fn outer(&self) -> Option<&dyn Env> {
        None
    }
    /// The value of a task variable.
    fn task_var(&self, var: TaskVarId) -> Result<Value, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("task variables"))?.task_var(var)
    }
    /// A field of the triggering event, ack or message.
    fn data(&self, field: FieldId) -> Result<Value, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("`data` fields"))?.data(field)
    }
    /// Calls a declared host function.
    fn call(&self, func: FnId, args: &[Value]) -> Result<Value, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("host functions"))?.call(func, args)
    }
    /// The symbol table, for functions that make symbols (and CLIPS's `TRUE` and `FALSE`).
    fn symbols(&self) -> Result<&Symbols, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("symbols"))?.symbols()
    }
    /// A global variable's value.
    fn global(&self, global: GlobalId) -> Result<Value, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("global variables"))?.global(global)
    }
    /// The next `gensym` number (1, 2, ...).
    fn gensym(&self) -> Result<u64, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("gensym"))?.gensym()
    }
    /// The next number of the seeded random generator.
    fn random(&self) -> Result<i64, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("random numbers"))?.random()
    }
    fn seed(&self, seed: i64) -> Result<(), EvalError> {
        self.outer().ok_or(EvalError::Unavailable("random numbers"))?.seed(seed)
    }
    /// Sets the number the next `gensym` starts from.
    fn set_gensym(&self, next: u64) -> Result<(), EvalError> {
        self.outer().ok_or(EvalError::Unavailable("gensym"))?.set_gensym(next)
    }
    /// Pushes a module onto the focus stack, unless it is already on top.
    fn focus(&self, module: crate::ModuleId) -> Result<(), EvalError> {
        self.outer().ok_or(EvalError::Unavailable("the focus stack"))?.focus(module)
    }
    /// Takes the top module off the focus stack: its name, `None` when the stack is empty.
    fn pop_focus(&self) -> Result<Option<String>, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("the focus stack"))?.pop_focus()
    }
    /// A setting of the session (CLIPS's `get-` and `set-fact-duplication`, `-reset-globals`);
    /// with `Some`, sets it. Gives the setting before.
    fn setting(&self, setting: Setting, set: Option<bool>) -> Result<bool, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("settings"))?.setting(setting, set)
    }
    /// The focus stack's modules by name, top first.
    fn focus_stack(&self) -> Result<Vec<String>, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("the focus stack"))?.focus_stack()
    }
    /// The conflict-resolution strategy's name (`get-strategy`).
    fn strategy(&self) -> Result<&'static str, EvalError> {
        self.outer().ok_or(EvalError::Unavailable("the strategy"))?.strategy()
    }
}

/// A setting of the session that CLIPS's functions read and change ([`Env::setting`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// Whether a fact equal to a live one is asserted again (`set-fact-duplication`; off).
    FactDuplication,
    /// Whether a reset gives the globals their initial values (`set-reset-globals`; on).
    ResetGlobals,
}

#[derive(Clone, Debug, PartialEq)]
pub enum EvalError {
    /// By the function named (`/`, `div`, `mod`, `%`).
    DivisionByZero(&'static str),
    Overflow,
    /// An argument outside a CLIPS math function's domain (`sqrt` of a negative number): the
    /// function's name.
    Domain(&'static str),
    /// A CLIPS math function's argument that overflows it (`log` of 0).
    ArgumentOverflow(&'static str),
    /// A CLIPS trigonometric function's argument at an asymptote (`cot` of 0).
    Singularity(&'static str),
    /// A value of the wrong type reached an operator (only in an unchecked program).
    Type(&'static str),
    /// The environment cannot supply this kind of leaf (a task variable in a rule, say).
    Unavailable(&'static str),
    /// A host function reported an error.
    Host(String),
    /// A `format` directive with a flag CLIPS does not take (`+`, ` `, `#`: only `-` and `0`).
    FormatFlag(char),
    /// Argument number `position` (from 1) of `func` is not of the kind `expected` (as CLIPS
    /// names it: `integer or float`, `multifield`, ...). Small fields: every `eval` returns
    /// this type, and a larger one is copied through memory.
    Argument {
        func: Func,
        position: u32,
        expected: &'static str,
    },
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EvalError::DivisionByZero(_) => f.write_str("division by zero"),
            EvalError::Overflow => f.write_str("integer overflow"),
            EvalError::Domain(func) => write!(f, "argument outside the domain of `{func}`"),
            EvalError::ArgumentOverflow(func) => write!(f, "argument overflow for `{func}`"),
            EvalError::Singularity(func) => write!(f, "`{func}` at an asymptote"),
            EvalError::Type(what) => write!(f, "type error: {what}"),
            EvalError::Unavailable(what) => write!(f, "{what} are not available here"),
            EvalError::Host(msg) => write!(f, "host function failed: {msg}"),
            EvalError::FormatFlag(c) => write!(f, "`format`: no flag `{c}`"),
            EvalError::Argument { func, position, expected } => {
                write!(f, "`{}` expected argument #{position} to be of type {expected}", func.name())
            }
        }
    }
}

impl std::error::Error for EvalError {}

/// A host call's arguments: inline for up to two (the common case: a rule's `call` then
/// allocates nothing); a slice to read, `into_vec` to keep.
pub type CallArgs = smallvec::SmallVec<[Value; 2]>;

/// An evaluated action that leaves the working memory: what the engine hands its host (the
/// runtime, or a test) when a rule fires, and what the runtime's task actions produce.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// `send Event {..} to TASK`: every field's value, defaults filled in, in field order.
    Send { signal: SignalId, to: TaskId, args: Vec<Value> },
    /// `ack Ack {..}`: to the sender of the event being handled.
    Ack { signal: SignalId, args: Vec<Value> },
    /// `post Message {..}`: to the Post-office.
    Post { signal: SignalId, args: Vec<Value> },
    /// `set self.var = e`
    Set { var: TaskVarId, value: Value },
    /// `call f(args)`
    Call { func: FnId, args: CallArgs },
    /// `print ...`: the parts rendered and joined.
    Print(String),
    /// `(printout router ...)`: the values, for the host to render and route.
    Write { router: String, parts: Vec<Value> },
}

/// The functions [`int_call`] computes on ints; a macro, to be a pattern.
macro_rules! INT_ARITH {
    () => {
        Func::Add | Func::Sub | Func::Mul | Func::Mod | Func::IntDiv
    };
}

/// Evaluates `expr` in `env`.
///
/// Integer arithmetic (most of what rules compute: `(+ ?n 1)`, `(mod ?n 10)`) is tried first
/// as `i64`s ([`int_call`]), without entering the general interpreter, whose frame is large
/// and whose dispatch is long. Nothing else here: a larger `eval` is no longer inlined where
/// it is called (`Session::changes`), which costs more than reading a variable or a global
/// here saves.
#[inline]
pub fn eval(expr: &Expr, env: &dyn Env) -> Result<Value, EvalError> {
    if let Expr::Fn(f @ INT_ARITH!(), args) = expr
        && let Some(i) = int_call(*f, args, env)
    {
        return Ok(Value::Int(i));
    }
    eval_any(expr, env)
}

/// The value of `expr` when it is an int had without the interpreter: an int constant, a
/// variable or global that holds one, or integer arithmetic on such ints ([`int_call`]).
/// `None` for anything else, which has then been evaluated in part for nothing: nothing it
/// reads has an effect, so the caller evaluates it again in full. Inline: a call per leaf
/// costs more than the leaf.
#[inline(always)]
fn int_value(expr: &Expr, env: &dyn Env) -> Option<i64> {
    match expr {
        Expr::Const(Value::Int(i)) => Some(*i),
        Expr::Var(v) => match env.var_ref(*v)? {
            Value::Int(i) => Some(*i),
            _ => None,
        },
        Expr::Global(g) => match env.global(*g) {
            Ok(Value::Int(i)) => Some(i),
            _ => None,
        },
        Expr::Fn(f @ INT_ARITH!(), args) => int_call(*f, args, env),
        _ => None,
    }
}

/// `f` on `args` when every argument is an int ([`int_value`]) and the result is one: CLIPS's
/// `+ - *` over ints (wrapping around, as `funcs::call` folds them), `div` and `mod` of two
/// (`None` for a zero divisor or an overflow: the interpreter gives the error).
fn int_call(f: Func, args: &[Expr], env: &dyn Env) -> Option<i64> {
    match (f, args) {
        (Func::Mod | Func::IntDiv, [a, b]) => {
            let (x, y) = (int_value(a, env)?, int_value(b, env)?);
            if f == Func::Mod { x.checked_rem(y) } else { x.checked_div(y) }
        }
        (Func::Add | Func::Sub | Func::Mul, [first, rest @ ..]) if !rest.is_empty() => {
            let op = match f {
                Func::Add => i64::wrapping_add,
                Func::Sub => i64::wrapping_sub,
                _ => i64::wrapping_mul,
            };
            let mut acc = int_value(first, env)?;
            for a in rest {
                acc = op(acc, int_value(a, env)?);
            }
            Some(acc)
        }
        _ => None,
    }
}

/// The interpreter: every expression (see [`eval`]).
fn eval_any(expr: &Expr, env: &dyn Env) -> Result<Value, EvalError> {
    match expr {
        Expr::Const(v) => Ok(v.clone()),
        Expr::Var(v) => env.var(*v),
        Expr::TaskVar(v) => env.task_var(*v),
        Expr::Data(f) => env.data(*f),
        Expr::Component(e, i) => match eval(e, env)? {
            Value::Vec3(v) => Ok(Value::Float(v[(*i as usize).min(2)])),
            _ => Err(EvalError::Type("component of a non-vector")),
        },
        Expr::Unary(op, e) => unary(*op, eval(e, env)?),
        Expr::Binary(BinOp::And, a, b) => Ok(Value::Bool(truth(&eval(a, env)?)? && truth(&eval(b, env)?)?)),
        Expr::Binary(BinOp::Or, a, b) => Ok(Value::Bool(truth(&eval(a, env)?)? || truth(&eval(b, env)?)?)),
        Expr::Binary(op, a, b) => binary(*op, &eval(a, env)?, &eval(b, env)?),
        Expr::Builtin(f, args) => builtin(*f, &eval_args(args, env)?),
        Expr::Call(f, args) => env.call(*f, &eval_args(args, env)?),
        Expr::Global(g) => env.global(*g),
        Expr::Fn(f, args) => match (f, args.as_slice()) {
            // Every CLIPS test is wrapped in `Truth`: its argument's truth is worked out as a
            // `bool` (see `test`), not as the symbol `TRUE` or `FALSE` read back.
            (Func::Truth, [a]) => test(a, env).map(Value::Bool),
            (Func::And | Func::Or | Func::If | Func::Spread, _) => control(*f, args, env),
            // One and two arguments (most calls, and a rule's tests make many) read in place
            // (`operand`) or kept on the stack: no vector to set up, grow or move.
            (_, [a]) => {
                let a = operand(a, env)?;
                // A `match`, not `unwrap_or_else`: a closure holding the value costs a drop of its own.
                match funcs::call1(*f, &a, env) {
                    Some(result) => result,
                    None => funcs::call(*f, std::slice::from_ref(&*a), env),
                }
            }
            (_, [a, b]) => call_two(*f, operand(a, env)?, operand(b, env)?, env),
            _ => funcs::call(*f, &eval_args(args, env)?, env),
        },
    }
}

/// An argument's value: borrowed where it is ([`in_place`]), else evaluated. Most arguments
/// of CLIPS functions are leaves, so most calls clone and drop no argument.
#[inline]
fn operand<'e>(expr: &'e Expr, env: &'e dyn Env) -> Result<Cow<'e, Value>, EvalError> {
    if let Some(value) = in_place(expr, env) {
        return Ok(Cow::Borrowed(value));
    }
    match expr {
        Expr::Var(v) => env.var(*v).map(Cow::Owned),
        // Straight to the environment, not through the interpreter.
        Expr::Global(g) => env.global(*g).map(Cow::Owned),
        Expr::Fn(Func::If, args) if let [c, then, otherwise] = args.as_slice() => {
            branch(c, then, otherwise, env)
        }
        _ => eval(expr, env).map(Cow::Owned),
    }
}

/// The value of `(if c then otherwise)` as an argument: the branch taken, read as an argument
/// (in place when it can be: an inlined deffunction's `(if (eq ?l L) then R else ?l)`), not
/// evaluated into a value of its own. Out of line: `operand` is inlined, and this recurses.
#[inline(never)]
fn branch<'e>(
    c: &'e Expr,
    then: &'e Expr,
    otherwise: &'e Expr,
    env: &'e dyn Env,
) -> Result<Cow<'e, Value>, EvalError> {
    operand(if test(c, env)? { then } else { otherwise }, env)
}

/// The value of `expr` where it already is, borrowed: a constant, a variable's value the
/// environment holds, or an element of such a multifield (`(nth$ ?k ?list)`, a rule's tests
/// read many): no clone, no `Result`, no interpreter. `None` for anything else (an index out
/// of range too: its `nil` is made by the interpreter), which the caller evaluates: nothing
/// read here has an effect.
fn in_place<'e>(expr: &'e Expr, env: &'e dyn Env) -> Option<&'e Value> {
    match expr {
        Expr::Const(v) => Some(v),
        Expr::Var(v) => env.var_ref(*v),
        Expr::Fn(Func::Nth, args) => match args.as_slice() {
            [index, list] => {
                let i = int_value(index, env)?;
                let Value::Multi(items) = in_place(list, env)? else { return None };
                items.get(usize::try_from(i).ok()?.checked_sub(1)?)
            }
            _ => None,
        },
        _ => None,
    }
}

/// `f` on two evaluated arguments: the fast path (`funcs::call2`) or the general call.
#[inline]
fn call_two(f: Func, a: Cow<'_, Value>, b: Cow<'_, Value>, env: &dyn Env) -> Result<Value, EvalError> {
    match funcs::call2(f, &a, &b, env) {
        Some(result) => result,
        None => funcs::call(f, &[a.into_owned(), b.into_owned()], env),
    }
}

/// CLIPS's truth of `expr`'s value (every value but the symbol `FALSE`; see
/// [`Symbols::truthy`]). For the predicates `funcs::test2` knows, and for `and`, `or` and `not`
/// over them, the `bool` is had directly: a test's comparison makes no symbol, and needs no
/// symbol table, to be read back.
fn test(expr: &Expr, env: &dyn Env) -> Result<bool, EvalError> {
    if let Expr::Fn(f, args) = expr {
        match (f, args.as_slice()) {
            // Stops at the first argument that decides, as `control` does.
            (Func::And | Func::Or, _) => {
                let want = *f == Func::Or;
                for a in args {
                    if test(a, env)? == want {
                        return Ok(want);
                    }
                }
                return Ok(!want);
            }
            (Func::Not, [a]) => return test(a, env).map(|t| !t),
            // A comparison of ints (`(< ?n ?*limit*)`, `(= (mod ?n 10) 0)`) from `i64`s: no
            // `Result`, no `Cow`, no interpreter for the arguments. Else as below.
            (Func::NumEq | Func::NumNe | Func::Lt | Func::Le | Func::Gt | Func::Ge, [a, b])
                if let Some(x) = int_value(a, env)
                    && let Some(y) = int_value(b, env)
                    && let Some(t) = funcs::test2(*f, &Value::Int(x), &Value::Int(y)) =>
            {
                return Ok(t);
            }
            (_, [a, b]) => {
                let (a, b) = (operand(a, env)?, operand(b, env)?);
                if let Some(t) = funcs::test2(*f, &a, &b) {
                    return Ok(t);
                }
                let value = call_two(*f, a, b, env)?;
                return Ok(env.symbols()?.truthy(&value));
            }
            _ => {}
        }
    }
    let value = eval(expr, env)?;
    Ok(env.symbols()?.truthy(&value))
}

/// CLIPS's `and`, `or` (which stop at the first argument that decides) and `if` (which
/// evaluates only the branch taken). Out of line: they are rarer than plain calls, and their
/// locals would enlarge every (recursive) `eval`'s frame.
#[inline(never)]
fn control(f: Func, args: &[Expr], env: &dyn Env) -> Result<Value, EvalError> {
    match (f, args) {
        (Func::And | Func::Or, _) => {
            let symbols = env.symbols()?;
            let want = f == Func::Or;
            for a in args {
                if symbols.truthy(&eval(a, env)?) == want {
                    return Ok(Value::Symbol(symbols.truth(want)));
                }
            }
            Ok(Value::Symbol(symbols.truth(!want)))
        }
        (Func::If, [c, then, otherwise]) => eval(if test(c, env)? { then } else { otherwise }, env),
        (Func::Spread, [Expr::Const(Value::Int(i)), args @ ..]) => match Func::ALL.get(*i as usize) {
            Some(&(_, f)) => funcs::call(f, &spread_args(args, env)?, env),
            None => Err(EvalError::Type("a spread call of no function")),
        },
        _ => funcs::call(f, &eval_args(args, env)?, env),
    }
}

/// Evaluates a call's arguments, an `expand$` one giving its elements as arguments of their
/// own (CLIPS's `(f a (expand$ ?m) b)`).
pub fn spread_args(args: &[Expr], env: &dyn Env) -> Result<Vec<Value>, EvalError> {
    let mut values = Vec::with_capacity(args.len());
    for a in args {
        push_argument(&mut values, a, eval(a, env)?);
    }
    Ok(values)
}

/// Adds argument `arg`'s `value` to a call's arguments: an `expand$` one's elements each.
pub fn push_argument(values: &mut Vec<Value>, arg: &Expr, value: Value) {
    match (arg, value) {
        (Expr::Fn(Func::Expand, _), Value::Multi(items)) => values.extend(items.iter().cloned()),
        (_, v) => values.push(v),
    }
}

/// Evaluates arguments in order, inline for up to four. A loop, not `collect` into a
/// `Result`: that goes through an adapter and moves the finished vector (a `memcpy`), which
/// costs more than evaluating a few arguments. Not inlined: its vector would enlarge the stack
/// frame of every (recursive) `eval`.
#[inline(never)]
fn eval_args(args: &[Expr], env: &dyn Env) -> Result<smallvec::SmallVec<[Value; 4]>, EvalError> {
    let mut values = smallvec::SmallVec::new();
    for a in args {
        values.push(eval(a, env)?);
    }
    Ok(values)
}

/// Evaluates a condition: `Ok(true)` only for `Value::Bool(true)`.
pub fn eval_bool(expr: &Expr, env: &dyn Env) -> Result<bool, EvalError> {
    match expr {
        // A CLIPS test: its truth without the `Value::Bool` in between.
        Expr::Fn(Func::Truth, args) if args.len() == 1 => test(&args[0], env),
        _ => truth(&eval(expr, env)?),
    }
}

fn truth(v: &Value) -> Result<bool, EvalError> {
    v.as_bool().ok_or(EvalError::Type("expected a bool"))
}

fn unary(op: UnOp, v: Value) -> Result<Value, EvalError> {
    match (op, v) {
        (UnOp::Neg, Value::Int(i)) => i.checked_neg().map(Value::Int).ok_or(EvalError::Overflow),
        (UnOp::Neg, Value::Float(f)) => Ok(Value::Float(-f)),
        (UnOp::Neg, Value::Vec3([x, y, z])) => Ok(Value::Vec3([-x, -y, -z])),
        (UnOp::Not, Value::Bool(b)) => Ok(Value::Bool(!b)),
        _ => Err(EvalError::Type("bad operand of a unary operator")),
    }
}

/// Applies a binary operator to two values (`And`/`Or` included, without short-circuit).
pub fn binary(op: BinOp, a: &Value, b: &Value) -> Result<Value, EvalError> {
    use Value::*;
    match op {
        BinOp::Cmp(c) => compare(c, a, b).map(Bool),
        BinOp::And => Ok(Bool(truth(a)? && truth(b)?)),
        BinOp::Or => Ok(Bool(truth(a)? || truth(b)?)),
        _ => match (a, b) {
            (Int(x), Int(y)) => int_arith(op, *x, *y).map(Int),
            (Vec3(x), Vec3(y)) => match op {
                BinOp::Add => Ok(Vec3([x[0] + y[0], x[1] + y[1], x[2] + y[2]])),
                BinOp::Sub => Ok(Vec3([x[0] - y[0], x[1] - y[1], x[2] - y[2]])),
                _ => Err(EvalError::Type("vectors only add and subtract")),
            },
            (Vec3(v), s) | (s, Vec3(v)) if op == BinOp::Mul => {
                let k = s.as_f64().ok_or(EvalError::Type("vector times a non-number"))?;
                Ok(Vec3([v[0] * k, v[1] * k, v[2] * k]))
            }
            (Vec3(v), s) if op == BinOp::Div => {
                let k = s.as_f64().ok_or(EvalError::Type("vector over a non-number"))?;
                Ok(Vec3([v[0] / k, v[1] / k, v[2] / k]))
            }
            _ => {
                let x = a.as_f64().ok_or(EvalError::Type("arithmetic on a non-number"))?;
                let y = b.as_f64().ok_or(EvalError::Type("arithmetic on a non-number"))?;
                Ok(Float(match op {
                    BinOp::Add => x + y,
                    BinOp::Sub => x - y,
                    BinOp::Mul => x * y,
                    BinOp::Div => x / y,
                    BinOp::Rem => x % y,
                    _ => unreachable!("logical and comparison operators are handled above"),
                }))
            }
        },
    }
}

fn int_arith(op: BinOp, x: i64, y: i64) -> Result<i64, EvalError> {
    let r = match op {
        BinOp::Add => x.checked_add(y),
        BinOp::Sub => x.checked_sub(y),
        BinOp::Mul => x.checked_mul(y),
        BinOp::Div if y == 0 => return Err(EvalError::DivisionByZero("/")),
        BinOp::Rem if y == 0 => return Err(EvalError::DivisionByZero("%")),
        BinOp::Div => x.checked_div(y),
        BinOp::Rem => x.checked_rem(y),
        _ => return Err(EvalError::Type("not an arithmetic operator")),
    };
    r.ok_or(EvalError::Overflow)
}

/// Compares two values. Ints and floats compare numerically with each other; other values
/// compare only with values of their own type (ordering by [`Value`]'s total order).
// Inline: the engine's alpha tests call it once per fact and test, across the crate boundary.
#[inline]
pub fn compare(op: CmpOp, a: &Value, b: &Value) -> Result<bool, EvalError> {
    let ord = match (a, b) {
        // The common case first: no type check, no call into `Value::cmp`.
        (Value::Int(x), Value::Int(y)) => x.cmp(y),
        (Value::Int(x), Value::Float(y)) => (*x as f64).total_cmp(y),
        (Value::Float(x), Value::Int(y)) => x.total_cmp(&(*y as f64)),
        _ if a.ty() == b.ty() => a.cmp(b),
        // Values of different types are simply unequal (untyped CLIPS slots hold any value);
        // only ordering them is an error.
        _ if matches!(op, CmpOp::Eq | CmpOp::Ne) => return Ok(op == CmpOp::Ne),
        _ => return Err(EvalError::Type("comparison of values of different types")),
    };
    Ok(match op {
        CmpOp::Eq => ord.is_eq(),
        CmpOp::Ne => ord.is_ne(),
        CmpOp::Lt => ord.is_lt(),
        CmpOp::Le => ord.is_le(),
        CmpOp::Gt => ord.is_gt(),
        CmpOp::Ge => ord.is_ge(),
    })
}

fn builtin(f: Builtin, args: &[Value]) -> Result<Value, EvalError> {
    use Value::*;
    let num = |i: usize| args.get(i).and_then(Value::as_f64).ok_or(EvalError::Type("expected a number"));
    let vec = |i: usize| match args.get(i) {
        Some(Vec3(v)) => Ok(*v),
        _ => Err(EvalError::Type("expected a vector")),
    };
    match f {
        Builtin::Vec3 => Ok(Vec3([num(0)?, num(1)?, num(2)?])),
        Builtin::Abs => match args.first() {
            Some(Int(i)) => i.checked_abs().map(Int).ok_or(EvalError::Overflow),
            _ => Ok(Float(num(0)?.abs())),
        },
        Builtin::Min | Builtin::Max => match (args.first(), args.get(1)) {
            (Some(Int(a)), Some(Int(b))) => Ok(Int(if f == Builtin::Min { *a.min(b) } else { *a.max(b) })),
            _ => Ok(Float(if f == Builtin::Min { num(0)?.min(num(1)?) } else { num(0)?.max(num(1)?) })),
        },
        Builtin::Sqrt => Ok(Float(num(0)?.sqrt())),
        Builtin::Norm => {
            let v = vec(0)?;
            Ok(Float((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()))
        }
        Builtin::Dist => {
            let (a, b) = (vec(0)?, vec(1)?);
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            Ok(Float((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()))
        }
        Builtin::Int => match args.first() {
            Some(Int(i)) => Ok(Int(*i)),
            _ => {
                let x = num(0)?;
                if x.is_finite() && x.abs() < 9.2e18 { Ok(Int(x as i64)) } else { Err(EvalError::Overflow) }
            }
        },
        Builtin::Float => Ok(Float(num(0)?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct NoVars;
    impl Env for NoVars {
        fn var(&self, _: VarId) -> Result<Value, EvalError> {
            Err(EvalError::Unavailable("variables"))
        }
    }

    fn c(v: Value) -> Box<Expr> {
        Box::new(Expr::Const(v))
    }

    #[test]
    fn arithmetic_widens_and_checks() {
        let e = Expr::Binary(BinOp::Add, c(Value::Int(1)), c(Value::Float(0.5)));
        assert_eq!(eval(&e, &NoVars), Ok(Value::Float(1.5)));
        let e = Expr::Binary(BinOp::Div, c(Value::Int(7)), c(Value::Int(2)));
        assert_eq!(eval(&e, &NoVars), Ok(Value::Int(3)));
        let e = Expr::Binary(BinOp::Div, c(Value::Int(7)), c(Value::Int(0)));
        assert_eq!(eval(&e, &NoVars), Err(EvalError::DivisionByZero("/")));
        let e = Expr::Binary(BinOp::Add, c(Value::Int(i64::MAX)), c(Value::Int(1)));
        assert_eq!(eval(&e, &NoVars), Err(EvalError::Overflow));
    }

    /// Every `eval` returns `Result<Value, EvalError>`: an error larger than a value makes
    /// that result larger, and it is then copied through memory on every call.
    #[test]
    fn errors_are_no_larger_than_values() {
        assert!(std::mem::size_of::<EvalError>() <= std::mem::size_of::<Value>());
        assert!(std::mem::size_of::<Result<Value, EvalError>>() <= std::mem::size_of::<Value>() + 8);
    }

    #[test]
    fn comparisons_mix_numbers_only() {
        assert_eq!(compare(CmpOp::Lt, &Value::Int(1), &Value::Float(1.5)), Ok(true));
        assert_eq!(compare(CmpOp::Eq, &Value::Int(1), &Value::Bool(true)), Ok(false));
        assert!(compare(CmpOp::Lt, &Value::Int(1), &Value::Bool(true)).is_err());
        let d = Expr::Builtin(
            Builtin::Dist,
            vec![Expr::Const(Value::Vec3([0.0, 3.0, 0.0])), Expr::Const(Value::Vec3([4.0, 0.0, 0.0]))],
        );
        assert_eq!(eval(&d, &NoVars), Ok(Value::Float(5.0)));
    }
}
