//! The functions of the CLIPS dialect: dynamically typed, variadic where CLIPS's are, with
//! CLIPS 6.30's results (`/` always gives a float; predicates give the symbols `TRUE` and
//! `FALSE`; `str-cat` prints numbers as CLIPS does). The `.rules` language has its own typed
//! operators and builtins; these serve programs lowered from `.clp` files.
//!
//! Functions with side effects on the working memory or the output are actions, not functions:
//! the front end lowers them into [`crate::Action`]s. What is stateful here (`gensym`, `random`)
//! keeps its state in the [`Env`].

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::Value;
use crate::eval::{Env, EvalError, Setting};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Func {
    // arithmetic
    Add,
    Sub,
    Mul,
    Div,
    IntDiv,
    Mod,
    Abs,
    Min,
    Max,
    Integer,
    Float,
    Sqrt,
    Round,
    Pow,
    Exp,
    Log,
    Log10,
    Sin,
    Cos,
    Tan,
    Pi,
    Atan,
    Asin,
    Acos,
    DegRad,
    RadDeg,
    // comparison
    NumEq,
    NumNe,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Neq,
    // logic (`and`, `or` evaluate their arguments lazily)
    And,
    Or,
    Not,
    /// The IR's bool of a CLIPS truth value: `FALSE` is false, everything else true.
    Truth,
    /// `(if c then a else b)` as a value: evaluates only the branch taken.
    If,
    // type predicates
    NumberP,
    IntegerP,
    FloatP,
    SymbolP,
    StringP,
    LexemeP,
    MultifieldP,
    EvenP,
    OddP,
    // strings and symbols
    StrCat,
    SymCat,
    SubString,
    StrLength,
    StrIndex,
    StrCompare,
    Upcase,
    Lowcase,
    // multifields
    Nth,
    Length,
    Member,
    Subsetp,
    Create,
    /// `(expand$ m)`: as an argument of a call, the elements of multifield `m`, each an
    /// argument of its own (see `Spread`); anywhere else, `m` itself.
    Expand,
    /// A call with `expand$` arguments: `args[0]` is the function's place in [`Func::ALL`] (an
    /// int), the rest its arguments, an `Expand` one standing for its elements. Made by the
    /// front end; not a CLIPS function.
    Spread,
    Explode,
    Implode,
    Subseq,
    Rest,
    First,
    InsertAt,
    DeleteRange,
    ReplaceRange,
    /// `(delete-member$ list v...)`: the list without any of the values.
    DeleteMember,
    /// `(replace-member$ list new v...)`: each of the values in the list replaced by `new`.
    ReplaceMember,
    /// `(format nil control args...)`: the text of C's `printf` directives as CLIPS reads them
    /// (`%d %f %e %g %s %n %r %%`, with flags, width and precision). The front end prints it
    /// when the router is not `nil`.
    Format,
    // stateful
    /// `(fact-index ?f)`: the fact's CLIPS index.
    FactIndex,
    Gensym,
    GensymStar,
    SetGen,
    /// The first field read from a string, as `explode$` reads fields.
    StringToField,
    Random,
    Seed,
    // the focus stack (CLIPS modules): arguments of `focus` are module ids (`Value::Int`)
    /// `(focus M1 M2)`: pushes M2, then M1 (M1 on top); a module already on top is not pushed
    /// again. Gives `TRUE`.
    Focus,
    /// `(pop-focus)`: the module taken off the top, by name, or `FALSE`.
    PopFocus,
    /// `(get-focus-stack)`: the modules' names, top first.
    GetFocusStack,
    /// `(get-focus)`: the module on top of the focus stack, by name, or `FALSE`.
    GetFocus,
    /// `(get-fact-duplication)`: whether equal facts may be asserted.
    GetFactDuplication,
    /// `(set-fact-duplication BOOL)`: sets it (anything but `FALSE` is on); gives the old
    /// setting.
    SetFactDuplication,
    /// `(get-reset-globals)`: whether a reset gives the globals their initial values.
    GetResetGlobals,
    /// `(set-reset-globals BOOL)`: sets it, as `set-fact-duplication` does its own.
    SetResetGlobals,
    /// `(get-strategy)`: the conflict-resolution strategy's name (`depth`, ...).
    GetStrategy,
    /// `(type v)`: the value's CLIPS type, as a symbol (`INTEGER`, `MULTIFIELD`, ...).
    Type,
    // CLIPS's extended math (emathfun.c), computed as it computes them
    Cosh,
    Sinh,
    Tanh,
    Acosh,
    Asinh,
    Atanh,
    Sec,
    Csc,
    Cot,
    Sech,
    Csch,
    Coth,
    Asec,
    Acsc,
    Acot,
    Asech,
    Acsch,
    Acoth,
    DegGrad,
    GradDeg,
    /// `(clear-focus-stack)`: every module off the focus stack.
    ClearFocusStack,
}

impl Func {
    /// Every function with its CLIPS name.
    pub const ALL: &'static [(&'static str, Func)] = &[
        ("+", Func::Add),
        ("-", Func::Sub),
        ("*", Func::Mul),
        ("/", Func::Div),
        ("div", Func::IntDiv),
        ("mod", Func::Mod),
        ("abs", Func::Abs),
        ("min", Func::Min),
        ("max", Func::Max),
        ("integer", Func::Integer),
        ("float", Func::Float),
        ("sqrt", Func::Sqrt),
        ("round", Func::Round),
        ("**", Func::Pow),
        ("exp", Func::Exp),
        ("log", Func::Log),
        ("log10", Func::Log10),
        ("sin", Func::Sin),
        ("cos", Func::Cos),
        ("tan", Func::Tan),
        ("pi", Func::Pi),
        ("atan", Func::Atan),
        ("asin", Func::Asin),
        ("acos", Func::Acos),
        ("deg-rad", Func::DegRad),
        ("rad-deg", Func::RadDeg),
        ("string-to-field", Func::StringToField),
        ("setgen", Func::SetGen),
        ("=", Func::NumEq),
        ("<>", Func::NumNe),
        ("<", Func::Lt),
        ("<=", Func::Le),
        (">", Func::Gt),
        (">=", Func::Ge),
        ("eq", Func::Eq),
        ("neq", Func::Neq),
        ("and", Func::And),
        ("or", Func::Or),
        ("not", Func::Not),
        ("numberp", Func::NumberP),
        ("integerp", Func::IntegerP),
        ("floatp", Func::FloatP),
        ("symbolp", Func::SymbolP),
        ("stringp", Func::StringP),
        ("lexemep", Func::LexemeP),
        ("multifieldp", Func::MultifieldP),
        ("evenp", Func::EvenP),
        ("oddp", Func::OddP),
        ("str-cat", Func::StrCat),
        ("sym-cat", Func::SymCat),
        ("sub-string", Func::SubString),
        ("str-length", Func::StrLength),
        ("str-index", Func::StrIndex),
        ("str-compare", Func::StrCompare),
        ("upcase", Func::Upcase),
        ("lowcase", Func::Lowcase),
        ("nth$", Func::Nth),
        ("length$", Func::Length),
        ("length", Func::Length),
        ("member$", Func::Member),
        ("subsetp", Func::Subsetp),
        ("create$", Func::Create),
        ("mv-append", Func::Create),
        ("expand$", Func::Expand),
        ("explode$", Func::Explode),
        ("implode$", Func::Implode),
        ("subseq$", Func::Subseq),
        ("rest$", Func::Rest),
        ("first$", Func::First),
        ("insert$", Func::InsertAt),
        ("delete$", Func::DeleteRange),
        ("replace$", Func::ReplaceRange),
        ("delete-member$", Func::DeleteMember),
        ("replace-member$", Func::ReplaceMember),
        ("format", Func::Format),
        ("fact-index", Func::FactIndex),
        ("gensym", Func::Gensym),
        ("gensym*", Func::GensymStar),
        ("random", Func::Random),
        ("seed", Func::Seed),
        ("focus", Func::Focus),
        ("pop-focus", Func::PopFocus),
        ("get-focus-stack", Func::GetFocusStack),
        ("get-focus", Func::GetFocus),
        ("get-fact-duplication", Func::GetFactDuplication),
        ("set-fact-duplication", Func::SetFactDuplication),
        ("get-reset-globals", Func::GetResetGlobals),
        ("set-reset-globals", Func::SetResetGlobals),
        ("get-strategy", Func::GetStrategy),
        ("type", Func::Type),
        ("cosh", Func::Cosh),
        ("sinh", Func::Sinh),
        ("tanh", Func::Tanh),
        ("acosh", Func::Acosh),
        ("asinh", Func::Asinh),
        ("atanh", Func::Atanh),
        ("sec", Func::Sec),
        ("csc", Func::Csc),
        ("cot", Func::Cot),
        ("sech", Func::Sech),
        ("csch", Func::Csch),
        ("coth", Func::Coth),
        ("asec", Func::Asec),
        ("acsc", Func::Acsc),
        ("acot", Func::Acot),
        ("asech", Func::Asech),
        ("acsch", Func::Acsch),
        ("acoth", Func::Acoth),
        ("deg-grad", Func::DegGrad),
        ("grad-deg", Func::GradDeg),
        ("clear-focus-stack", Func::ClearFocusStack),
        // Older names CLIPS 6.30 still takes, after the names errors give.
        ("!=", Func::NumNe),
        ("member", Func::Member),
        ("nth", Func::Nth),
        ("str-explode", Func::Explode),
        ("str-implode", Func::Implode),
    ];

    pub fn by_name(name: &str) -> Option<Func> {
        Func::ALL.iter().find(|(n, _)| *n == name).map(|&(_, f)| f)
    }

    pub fn name(self) -> &'static str {
        Func::ALL.iter().find(|(_, f)| *f == self).map_or("?", |(n, _)| n)
    }

    /// Whether a call's value depends on more than its arguments: it has effects, or reads the
    /// session's state (the focus stack, the strategy, a setting).
    pub fn reads_session(self) -> bool {
        use Func::*;
        self.has_effects()
            || matches!(self, GetFocusStack | GetFocus | GetFactDuplication | GetResetGlobals | GetStrategy)
    }

    /// Whether calling the function has an effect (a generator advances, the focus stack or a
    /// setting changes): evaluating such a call twice is not evaluating it once.
    pub fn has_effects(self) -> bool {
        use Func::*;
        matches!(
            self,
            Gensym
                | GensymStar
                | SetGen
                | Random
                | Seed
                | Focus
                | PopFocus
                | ClearFocusStack
                | SetFactDuplication
                | SetResetGlobals
        )
    }

    /// The fewest and most arguments the function takes (`None`: no upper bound).
    pub fn arity(self) -> (usize, Option<usize>) {
        use Func::*;
        match self {
            // As CLIPS 6.30 counts them (`(+ 1)` and `(- 1)` are errors there).
            Create => (0, None),
            Spread => (1, None),
            StrCat | SymCat => (1, None),
            Add | Mul | Sub | Div | IntDiv | And | Or | Min | Max => (2, None),
            NumEq | NumNe | Lt | Le | Gt | Ge | Eq | Neq => (2, None),
            Mod | StrIndex | Nth | Member | Subsetp => (2, Some(2)),
            StrCompare => (2, Some(3)),
            SubString | Subseq | DeleteRange => (3, Some(3)),
            InsertAt => (3, None),
            ReplaceRange => (4, None),
            DeleteMember => (2, None),
            // The control string and its arguments (the router is the front end's).
            Format => (1, None),
            ReplaceMember => (3, None),
            Gensym | GensymStar | Pi | PopFocus | GetFocusStack | GetFocus | GetFactDuplication
            | GetResetGlobals | GetStrategy | ClearFocusStack => (0, Some(0)),
            Focus => (1, None),
            If => (3, Some(3)),
            Pow => (2, Some(2)),
            Random => (0, Some(2)),
            _ => (1, Some(1)),
        }
    }
}

type Res = Result<Value, EvalError>;

/// The setting a `get-` / `set-` function reads or changes.
fn setting_of(f: Func) -> Setting {
    match f {
        Func::GetResetGlobals | Func::SetResetGlobals => Setting::ResetGlobals,
        _ => Setting::FactDuplication,
    }
}

fn num(v: &Value) -> Result<f64, EvalError> {
    v.as_f64().ok_or(ArgKind::Number.mismatch())
}

fn int(v: &Value) -> Result<i64, EvalError> {
    match v {
        Value::Int(i) => Ok(*i),
        Value::Float(f) if f.is_finite() => Ok(*f as i64),
        _ => Err(ArgKind::Int.mismatch()),
    }
}

fn text(v: &Value) -> Result<&str, EvalError> {
    match v {
        Value::Str(s) => Ok(s),
        _ => Err(ArgKind::Str.mismatch()),
    }
}

fn multi(v: &Value) -> Result<&[Value], EvalError> {
    match v {
        Value::Multi(items) => Ok(items),
        _ => Err(ArgKind::Multi.mismatch()),
    }
}

/// The text of a symbol or string argument (CLIPS's "lexeme").
fn lexeme<'a>(v: &'a Value, env: &'a dyn Env) -> Result<&'a str, EvalError> {
    match v {
        Value::Str(s) => Ok(s),
        Value::Symbol(s) => Ok(env.symbols()?.name(*s)),
        _ => Err(ArgKind::Lexeme.mismatch()),
    }
}

fn truth(b: bool, env: &dyn Env) -> Res {
    Ok(Value::Symbol(env.symbols()?.truth(b)))
}

/// Sums, differences and products: an int while every operand is one, a float after.
/// CLIPS's `+`, `-`, `*` over all their arguments: ints while both sides are (wrapping around,
/// as C's `long long` does), floats from the first float on.
fn fold_arith(args: &[Value], op: fn(i64, i64) -> i64, fop: fn(f64, f64) -> f64) -> Res {
    let mut acc = args.first().cloned().ok_or(EvalError::Type("no operands"))?;
    for v in &args[1..] {
        acc = match (&acc, v) {
            (Value::Int(a), Value::Int(b)) => Value::Int(op(*a, *b)),
            _ => Value::Float(fop(num(&acc)?, num(v)?)),
        };
    }
    num(&acc)?;
    Ok(acc)
}

/// `x` if `inside` holds for it, else CLIPS's domain error of function `f`.
fn in_domain(f: &'static str, x: f64, inside: impl Fn(f64) -> bool) -> Result<f64, EvalError> {
    if inside(x) { Ok(x) } else { Err(EvalError::Domain(f)) }
}

/// A divisor of a trigonometric function: CLIPS refuses one within 1e-15 of 0, the function's
/// asymptote.
fn away_from_zero(f: &'static str, x: f64) -> Result<f64, EvalError> {
    if x.abs() < 1e-15 { Err(EvalError::Singularity(f)) } else { Ok(x) }
}

/// CLIPS's extended math functions of one number, with its domains and formulas (emathfun.c):
/// the same results to the last digit.
fn extended_math(f: Func, x: f64) -> Result<f64, EvalError> {
    use Func::*;
    let name = f.name();
    let domain = |inside: bool| if inside { Ok(()) } else { Err(EvalError::Domain(name)) };
    let singular = |at: bool| if at { Err(EvalError::Singularity(name)) } else { Ok(()) };
    Ok(match f {
        Cosh => x.cosh(),
        Sinh => x.sinh(),
        Tanh => x.tanh(),
        Sec => 1.0 / away_from_zero("sec", x.cos())?,
        Csc => 1.0 / away_from_zero("csc", x.sin())?,
        Cot => x.cos() / away_from_zero("cot", x.sin())?,
        Sech => 1.0 / x.cosh(),
        Csch => {
            singular(x == 0.0)?;
            1.0 / x.sinh()
        }
        Coth => {
            singular(x == 0.0)?;
            1.0 / x.tanh()
        }
        Acosh => {
            domain(x >= 1.0)?;
            (x + (x * x - 1.0).sqrt()).ln()
        }
        Asinh => (x + (x * x + 1.0).sqrt()).ln(),
        Atanh => {
            domain(x < 1.0 && x > -1.0)?;
            ((1.0 + x) / (1.0 - x)).ln() / 2.0
        }
        Asec => {
            domain(x >= 1.0 || x <= -1.0)?;
            (1.0 / x).acos()
        }
        Acsc => {
            domain(x >= 1.0 || x <= -1.0)?;
            (1.0 / x).asin()
        }
        Acot if x.abs() < 1e-15 => std::f64::consts::FRAC_PI_2,
        Acot => (1.0 / x).atan(),
        Asech => {
            domain(x <= 1.0 && x > 0.0)?;
            let y = 1.0 / x;
            (y + (y * y - 1.0).sqrt()).ln()
        }
        Acsch => {
            domain(x != 0.0)?;
            let y = 1.0 / x;
            (y + (y * y + 1.0).sqrt()).ln()
        }
        Acoth => {
            domain(!(-1.0..=1.0).contains(&x))?;
            let y = 1.0 / x;
            ((1.0 + y) / (1.0 - y)).ln() / 2.0
        }
        DegGrad => x / 0.9,
        GradDeg => x * 0.9,
        _ => return Err(EvalError::Type("not an extended math function")),
    })
}

/// A logarithm's argument: CLIPS refuses 0 (an overflow) and negative numbers (the domain).
fn logarithm(f: &'static str, x: f64) -> Result<f64, EvalError> {
    match x {
        0.0 => Err(EvalError::ArgumentOverflow(f)),
        x if x < 0.0 => Err(EvalError::Domain(f)),
        x => Ok(x),
    }
}

/// How two numbers compare, as C compares them: `-0.0` equals `0`, and a NaN is unordered
/// (`None`: every comparison but `<>` is false).
fn numeric_order(a: &Value, b: &Value) -> Result<Option<std::cmp::Ordering>, EvalError> {
    Ok(match (a, b) {
        (Value::Int(x), Value::Int(y)) => Some(x.cmp(y)),
        _ => num(a)?.partial_cmp(&num(b)?),
    })
}

fn slice_range(items: &[Value], start: i64, end: i64) -> Value {
    let n = items.len() as i64;
    let (s, e) = (start.max(1), end.min(n));
    if s > e { Value::Multi(Arc::from([])) } else { Value::Multi(items[(s - 1) as usize..e as usize].into()) }
}

/// [`call`] of `f` on one argument, for CLIPS's truth (every test) and `not`: the same result
/// without the general dispatch. `None` for the other functions.
#[inline]
pub fn call1(f: Func, a: &Value, env: &dyn Env) -> Option<Res> {
    match f {
        Func::Truth => Some(env.symbols().map(|s| Value::Bool(s.truthy(a)))),
        Func::Not => Some(env.symbols().and_then(|s| truth(!s.truthy(a), env))),
        _ => None,
    }
}

/// [`call`] of `f` on two arguments, for `eq`, `neq`, `nth$` and (on ints) the arithmetic and
/// comparisons rules use most: the same result without the general dispatch (arity check,
/// folds over a slice). `None` for the other functions and arguments.
#[inline]
pub fn call2(f: Func, a: &Value, b: &Value, env: &dyn Env) -> Option<Res> {
    if let (Value::Int(x), Value::Int(y)) = (a, b)
        && let Some(result) = arith_ints(f, *x, *y)
    {
        return Some(result);
    }
    if let Some(t) = test2(f, a, b) {
        return Some(truth(t, env));
    }
    // Read in place: the general call would need the list in an argument array (a clone).
    (f == Func::Nth).then(|| nth(a, b, env).map_err(|e| argument_error(f, &[a, b], e)))
}

/// The truth of a two-argument predicate that [`call2`] takes a fast path for (`eq`, `neq`, and
/// on two ints `= <> < <= > >=`), as a `bool`: what a test wants, without making the symbol
/// `TRUE` or `FALSE` and reading it back. `None` for the other functions and arguments.
#[inline]
pub fn test2(f: Func, a: &Value, b: &Value) -> Option<bool> {
    use Func::*;
    match (a, b) {
        (Value::Int(x), Value::Int(y)) => Some(match f {
            Lt => x < y,
            Le => x <= y,
            Gt => x > y,
            Ge => x >= y,
            NumEq | Eq => x == y,
            NumNe | Neq => x != y,
            _ => return None,
        }),
        _ => match f {
            Eq => Some(a == b),
            Neq => Some(a != b),
            _ => None,
        },
    }
}

/// `(nth$ index list)`.
fn nth(index: &Value, list: &Value, env: &dyn Env) -> Res {
    let i = int(index)?;
    let items = multi(list)?;
    // CLIPS answers an index past either end with `nil`, not an error.
    match usize::try_from(i).ok().and_then(|i| i.checked_sub(1)).and_then(|i| items.get(i)) {
        Some(v) => Ok(v.clone()),
        None => Ok(Value::Symbol(env.symbols()?.intern("nil"))),
    }
}

/// [`call2`]'s arithmetic on two ints.
#[inline]
fn arith_ints(f: Func, a: i64, b: i64) -> Option<Res> {
    use Func::*;
    let int = |r: Option<i64>| Some(r.map(Value::Int).ok_or(EvalError::Overflow));
    match f {
        // CLIPS's integers wrap around (C's `long long` arithmetic).
        Add => Some(Ok(Value::Int(a.wrapping_add(b)))),
        Sub => Some(Ok(Value::Int(a.wrapping_sub(b)))),
        Mul => Some(Ok(Value::Int(a.wrapping_mul(b)))),
        IntDiv if b == 0 => Some(Err(EvalError::DivisionByZero("div"))),
        Mod if b == 0 => Some(Err(EvalError::DivisionByZero("mod"))),
        IntDiv => int(a.checked_div(b)),
        Mod => int(a.checked_rem(b)),
        _ => None,
    }
}

/// What an argument of a function must be (for a type error's message).
#[derive(Clone, Copy, Debug, PartialEq)]
enum ArgKind {
    Any,
    Number,
    Int,
    Lexeme,
    Str,
    Multi,
}

impl ArgKind {
    /// The type error of an argument that is not of this kind (what `num`, `int`, ... give).
    fn mismatch(self) -> EvalError {
        EvalError::Type(match self {
            ArgKind::Any => "expected a value",
            ArgKind::Number => "expected a number",
            ArgKind::Int => "expected an integer",
            ArgKind::Lexeme => "expected a symbol or a string",
            ArgKind::Str => "expected a string",
            ArgKind::Multi => "expected a multifield",
        })
    }

    /// The kind a type error of the helpers above is about.
    fn of_error(error: &EvalError) -> Option<ArgKind> {
        use ArgKind::*;
        [Number, Int, Lexeme, Str, Multi].into_iter().find(|k| k.mismatch() == *error)
    }

    /// Whether `v` is of the kind, as the helpers above take it (`int` takes a finite float).
    fn admits(self, v: &Value) -> bool {
        match self {
            ArgKind::Any => true,
            ArgKind::Number => v.as_f64().is_some(),
            ArgKind::Int => matches!(v, Value::Int(_)) || matches!(v, Value::Float(f) if f.is_finite()),
            ArgKind::Lexeme => matches!(v, Value::Str(_) | Value::Symbol(_)),
            ArgKind::Str => matches!(v, Value::Str(_)),
            ArgKind::Multi => matches!(v, Value::Multi(_)),
        }
    }

    /// As CLIPS names it in `[ARGACCES5]`.
    fn clips_name(self) -> &'static str {
        match self {
            ArgKind::Any => "any value",
            ArgKind::Number => "integer or float",
            ArgKind::Int => "integer",
            ArgKind::Lexeme => "symbol or string",
            ArgKind::Str => "string",
            ArgKind::Multi => "multifield",
        }
    }
}

impl Func {
    /// The kinds of the function's arguments, the last one's for any further ones; empty for
    /// the functions whose type errors are not told by argument.
    fn arg_kinds(self) -> &'static [ArgKind] {
        use ArgKind::{Any, Int, Lexeme, Multi, Number, Str};
        use Func::*;
        match self {
            Add | Sub | Mul | Div | IntDiv | Mod | Abs | Min | Max | Integer | Float | Sqrt | Round | Pow
            | Exp | Log | Log10 | Sin | Cos | Tan | Atan | Asin | Acos | DegRad | RadDeg | NumEq | NumNe
            | Lt | Le | Gt | Ge | Cosh | Sinh | Tanh | Acosh | Asinh | Atanh | Sec | Csc | Cot | Sech
            | Csch | Coth | Asec | Acsc | Acot | Asech | Acsch | Acoth | DegGrad | GradDeg => &[Number],
            EvenP | OddP | SetGen | Seed | Random => &[Int],
            SubString => &[Int, Int, Lexeme],
            StrLength | Upcase | Lowcase | StrIndex | StringToField => &[Lexeme],
            StrCompare => &[Lexeme, Lexeme, Int],
            Nth => &[Int, Multi],
            Subsetp | Implode | Rest | First => &[Multi],
            Member => &[Any, Multi],
            Explode => &[Str],
            Subseq | DeleteRange => &[Multi, Int, Int],
            InsertAt => &[Multi, Int, Any],
            ReplaceRange => &[Multi, Int, Int, Any],
            DeleteMember | ReplaceMember => &[Multi, Any],
            _ => &[],
        }
    }
}

/// What CLIPS says argument number `position` (from 0) of `f` must be, when a literal `v`
/// written there is not of that kind: CLIPS refuses such a call when it reads it.
pub fn literal_refusal(f: Func, position: usize, v: &Value) -> Option<&'static str> {
    let kinds = f.arg_kinds();
    let kind = kinds.get(position).or(kinds.last())?;
    // As written, `1.0` is no integer (running, `int` would take it).
    let admitted = kind.admits(v) && !(*kind == ArgKind::Int && matches!(v, Value::Float(_)));
    match admitted {
        true => None,
        // Read, not run: CLIPS names the instance names it would also take.
        false if *kind == ArgKind::Lexeme => Some("symbol, string, or instance name"),
        false => Some(kind.clips_name()),
    }
}

/// A type error of `f` on `args` told as CLIPS tells it: which argument is not of the kind
/// the error is about (the first such argument, where the function takes that kind).
fn argument_error(f: Func, args: &[&Value], error: EvalError) -> EvalError {
    let (Some(kind), kinds) = (ArgKind::of_error(&error), f.arg_kinds()) else { return error };
    let kind_at = |i: usize| kinds.get(i).or(kinds.last()).copied();
    match args.iter().enumerate().position(|(i, v)| kind_at(i) == Some(kind) && !kind.admits(v)) {
        Some(i) => EvalError::Argument { func: f, position: i as u32 + 1, expected: kind.clips_name() },
        None => error,
    }
}

/// Calls a function on evaluated arguments. `and` and `or` reach here only with every
/// argument evaluated; `crate::eval` short-circuits them before.
pub fn call(f: Func, args: &[Value], env: &dyn Env) -> Res {
    call_unchecked(f, args, env).map_err(|e| argument_error(f, &args.iter().collect::<Vec<_>>(), e))
}

fn call_unchecked(f: Func, args: &[Value], env: &dyn Env) -> Res {
    use Func::*;
    let (min, max) = f.arity();
    if args.len() < min || max.is_some_and(|m| args.len() > m) {
        return Err(EvalError::Type("wrong number of arguments"));
    }
    let arg = |i: usize| &args[i];
    match f {
        Add => {
            if args.is_empty() {
                return Ok(Value::Int(0));
            }
            fold_arith(args, i64::wrapping_add, |a, b| a + b)
        }
        Mul => {
            if args.is_empty() {
                return Ok(Value::Int(1));
            }
            fold_arith(args, i64::wrapping_mul, |a, b| a * b)
        }
        Sub => fold_arith(args, i64::wrapping_sub, |a, b| a - b),
        Div => {
            let mut acc = num(arg(0))?;
            for v in &args[1..] {
                let d = num(v)?;
                if d == 0.0 {
                    return Err(EvalError::DivisionByZero("/"));
                }
                acc /= d;
            }
            Ok(Value::Float(acc))
        }
        IntDiv => {
            let mut acc = int(arg(0))?;
            for v in &args[1..] {
                let d = int(v)?;
                if d == 0 {
                    return Err(EvalError::DivisionByZero("div"));
                }
                acc = acc.checked_div(d).ok_or(EvalError::Overflow)?;
            }
            Ok(Value::Int(acc))
        }
        Mod => match (arg(0), arg(1)) {
            (Value::Int(_), Value::Int(0)) => Err(EvalError::DivisionByZero("mod")),
            (Value::Int(a), Value::Int(b)) => a.checked_rem(*b).map(Value::Int).ok_or(EvalError::Overflow),
            (a, b) => {
                let (a, b) = (num(a)?, num(b)?);
                if b == 0.0 {
                    return Err(EvalError::DivisionByZero("mod"));
                }
                Ok(Value::Float(a - b * (a / b).trunc()))
            }
        },
        Abs => match arg(0) {
            Value::Int(i) => i.checked_abs().map(Value::Int).ok_or(EvalError::Overflow),
            // Negated only below zero, as CLIPS does: `(abs -0.0)` is `-0.0`.
            v => Ok(Value::Float(match num(v)? {
                x if x < 0.0 => -x,
                x => x,
            })),
        },
        Min | Max => {
            let mut best = arg(0);
            num(best)?;
            for v in &args[1..] {
                // Ties keep the first: `(max -0.0 0)` is `-0.0`.
                let o = numeric_order(v, best)?;
                if (f == Min && o.is_some_and(|o| o.is_lt())) || (f == Max && o.is_some_and(|o| o.is_gt())) {
                    best = v;
                }
            }
            Ok(best.clone())
        }
        Integer => match arg(0) {
            Value::Int(i) => Ok(Value::Int(*i)),
            v => {
                let x = num(v)?;
                if x.is_finite() && x.abs() < 9.2e18 {
                    Ok(Value::Int(x as i64))
                } else {
                    Err(EvalError::Overflow)
                }
            }
        },
        Float => Ok(Value::Float(num(arg(0))?)),
        Sqrt => Ok(Value::Float(in_domain("sqrt", num(arg(0))?, |x| x >= 0.0)?.sqrt())),
        // CLIPS 6.30 rounds a half down: (round 2.5) is 2, (round -2.5) is -3.
        Round => match arg(0) {
            Value::Int(i) => Ok(Value::Int(*i)),
            v => Ok(Value::Int((num(v)? - 0.5).ceil() as i64)),
        },
        Pow => {
            let (x, y) = (num(arg(0))?, num(arg(1))?);
            // CLIPS's domain: no zero to a power not positive, no negative base to a fraction.
            if (x == 0.0 && y <= 0.0) || (x < 0.0 && y.trunc() != y) {
                return Err(EvalError::Domain("**"));
            }
            Ok(Value::Float(x.powf(y)))
        }
        Exp => Ok(Value::Float(num(arg(0))?.exp())),
        Log => Ok(Value::Float(logarithm("log", num(arg(0))?)?.ln())),
        Log10 => Ok(Value::Float(logarithm("log10", num(arg(0))?)?.log10())),
        Sin => Ok(Value::Float(num(arg(0))?.sin())),
        // As CLIPS computes them (`to_degrees` rounds differently in the last digit).
        DegRad => Ok(Value::Float(num(arg(0))? * std::f64::consts::PI / 180.0)),
        RadDeg => Ok(Value::Float(num(arg(0))? * 180.0 / std::f64::consts::PI)),
        Cos => Ok(Value::Float(num(arg(0))?.cos())),
        Tan => Ok(Value::Float(num(arg(0))?.sin() / away_from_zero("tan", num(arg(0))?.cos())?)),
        Pi => Ok(Value::Float(std::f64::consts::PI)),
        Atan => Ok(Value::Float(num(arg(0))?.atan())),
        Asin => Ok(Value::Float(in_domain("asin", num(arg(0))?, |x| (-1.0..=1.0).contains(&x))?.asin())),
        Acos => Ok(Value::Float(in_domain("acos", num(arg(0))?, |x| (-1.0..=1.0).contains(&x))?.acos())),
        Type => {
            let name = match arg(0) {
                Value::Int(_) => "INTEGER",
                Value::Float(_) => "FLOAT",
                Value::Str(_) => "STRING",
                Value::Multi(_) => "MULTIFIELD",
                Value::Fact(..) => "FACT-ADDRESS",
                Value::Symbol(_) | Value::Bool(_) | Value::Enum(..) | Value::Vec3(_) => "SYMBOL",
            };
            Ok(Value::Symbol(env.symbols()?.intern(name)))
        }
        Cosh | Sinh | Tanh | Acosh | Asinh | Atanh | Sec | Csc | Cot | Sech | Csch | Coth | Asec | Acsc
        | Acot | Asech | Acsch | Acoth | DegGrad | GradDeg => {
            extended_math(f, num(arg(0))?).map(Value::Float)
        }
        StringToField => {
            let s = env.symbols()?;
            Ok(explode(text(arg(0))?, s).into_iter().next().unwrap_or_else(|| Value::Symbol(s.intern("EOF"))))
        }
        SetGen => {
            let n = int(arg(0))?;
            env.set_gensym(n.max(1) as u64)?;
            Ok(Value::Int(n))
        }
        NumEq | NumNe => {
            let first = arg(0);
            let mut all = true;
            for v in &args[1..] {
                let eq = numeric_order(first, v)? == Some(std::cmp::Ordering::Equal);
                all &= if f == NumEq { eq } else { !eq };
            }
            truth(all, env)
        }
        Lt | Le | Gt | Ge => {
            let mut ok = true;
            for w in args.windows(2) {
                let o = numeric_order(&w[0], &w[1])?;
                ok &= o.is_some_and(|o| match f {
                    Lt => o.is_lt(),
                    Le => o.is_le(),
                    Gt => o.is_gt(),
                    _ => o.is_ge(),
                });
            }
            truth(ok, env)
        }
        Eq => truth(args[1..].iter().all(|v| v == arg(0)), env),
        Neq => truth(args[1..].iter().all(|v| v != arg(0)), env),
        And => {
            let s = env.symbols()?;
            truth(args.iter().all(|v| s.truthy(v)), env)
        }
        Or => {
            let s = env.symbols()?;
            truth(args.iter().any(|v| s.truthy(v)), env)
        }
        Not => {
            let t = env.symbols()?.truthy(arg(0));
            truth(!t, env)
        }
        Truth => Ok(Value::Bool(env.symbols()?.truthy(arg(0)))),
        If => Ok(if env.symbols()?.truthy(arg(0)) { arg(1).clone() } else { arg(2).clone() }),
        NumberP => truth(matches!(arg(0), Value::Int(_) | Value::Float(_)), env),
        IntegerP => truth(matches!(arg(0), Value::Int(_)), env),
        FloatP => truth(matches!(arg(0), Value::Float(_)), env),
        SymbolP => truth(matches!(arg(0), Value::Symbol(_)), env),
        StringP => truth(matches!(arg(0), Value::Str(_)), env),
        LexemeP => truth(matches!(arg(0), Value::Symbol(_) | Value::Str(_)), env),
        MultifieldP => truth(matches!(arg(0), Value::Multi(_)), env),
        EvenP | OddP => {
            let i = match arg(0) {
                Value::Int(i) => *i,
                _ => return Err(ArgKind::Int.mismatch()),
            };
            truth((i % 2 == 0) == (f == EvenP), env)
        }
        StrCat | SymCat => {
            // Single values only, as CLIPS takes them.
            if let Some(i) = args.iter().position(|v| matches!(v, Value::Multi(_))) {
                let expected = "string, instance name, symbol, float, or integer";
                return Err(EvalError::Argument { func: f, position: i as u32 + 1, expected });
            }
            let s = env.symbols()?;
            let mut out = String::new();
            for v in args {
                write_value(&mut out, v, s, false);
            }
            if f == StrCat { Ok(Value::Str(Arc::from(out))) } else { Ok(Value::Symbol(s.intern(&out))) }
        }
        SubString => {
            let (start, end) = (int(arg(0))?, int(arg(1))?);
            let chars: Vec<char> = lexeme(arg(2), env)?.chars().collect();
            let n = chars.len() as i64;
            let (s, e) = (start.max(1), end.min(n));
            let out: String =
                if s > e { String::new() } else { chars[(s - 1) as usize..e as usize].iter().collect() };
            Ok(Value::Str(Arc::from(out)))
        }
        StrLength => Ok(Value::Int(lexeme(arg(0), env)?.chars().count() as i64)),
        StrIndex => {
            let (needle, hay) = (lexeme(arg(0), env)?, lexeme(arg(1), env)?);
            // CLIPS finds the empty string just past the end.
            if needle.is_empty() {
                return Ok(Value::Int(hay.chars().count() as i64 + 1));
            }
            match hay.find(needle) {
                Some(i) => Ok(Value::Int(hay[..i].chars().count() as i64 + 1)),
                None => truth(false, env),
            }
        }
        StrCompare => {
            let (a, b) = (lexeme(arg(0), env)?, lexeme(arg(1), env)?);
            // `(str-compare a b n)`: the first n bytes alone, as C's `strncmp`.
            let (a, b) = match args.get(2) {
                Some(n) => {
                    let n = int(n)?.max(0) as usize;
                    (&a.as_bytes()[..n.min(a.len())], &b.as_bytes()[..n.min(b.len())])
                }
                None => (a.as_bytes(), b.as_bytes()),
            };
            Ok(Value::Int(a.cmp(b) as i64))
        }
        Upcase | Lowcase => {
            let t = lexeme(arg(0), env)?;
            // ASCII letters only, as CLIPS's `toupper` / `tolower` of each byte: `é` stays.
            let out = if f == Upcase { t.to_ascii_uppercase() } else { t.to_ascii_lowercase() };
            match arg(0) {
                Value::Symbol(_) => Ok(Value::Symbol(env.symbols()?.intern(&out))),
                _ => Ok(Value::Str(Arc::from(out))),
            }
        }
        Nth => nth(arg(0), arg(1), env),
        Length => match arg(0) {
            Value::Multi(items) => Ok(Value::Int(items.len() as i64)),
            v => Ok(Value::Int(lexeme(v, env)?.chars().count() as i64)),
        },
        Member => {
            let items = multi(arg(1))?;
            match arg(0) {
                // A multifield is looked for as a run of elements: its first and last positions.
                Value::Multi(run) if !run.is_empty() => {
                    match items.windows(run.len()).position(|w| w == &run[..]) {
                        Some(i) => Ok(Value::Multi(Arc::from([
                            Value::Int(i as i64 + 1),
                            Value::Int((i + run.len()) as i64),
                        ]))),
                        None => truth(false, env),
                    }
                }
                v => match items.iter().position(|x| x == v) {
                    Some(i) => Ok(Value::Int(i as i64 + 1)),
                    None => truth(false, env),
                },
            }
        }
        DeleteMember | ReplaceMember => {
            let items = multi(arg(0))?;
            let (new, gone) =
                if f == ReplaceMember { (Some(arg(1)), &args[2..]) } else { (None, &args[1..]) };
            // A multifield among the values stands for a run of elements, as in `member$`.
            let mut out = Vec::with_capacity(items.len());
            let mut i = 0;
            while i < items.len() {
                let run = gone.iter().find_map(|g| match g {
                    Value::Multi(run) if !run.is_empty() && items[i..].starts_with(run) => Some(run.len()),
                    Value::Multi(_) => None,
                    v => (items[i] == *v).then_some(1),
                });
                match run {
                    // A multifield replacement is spliced in: `(replace-member$ (a b) (x y) b)`
                    // is `(a x y)`.
                    Some(n) => {
                        match new {
                            Some(Value::Multi(items)) => out.extend(items.iter().cloned()),
                            new => out.extend(new.cloned()),
                        }
                        i += n;
                    }
                    None => {
                        out.push(items[i].clone());
                        i += 1;
                    }
                }
            }
            Ok(Value::Multi(out.into()))
        }
        Format => Ok(Value::Str(Arc::from(format_text(lexeme(arg(0), env)?, &args[1..], env)?))),
        Subsetp => {
            let (sub, all) = (multi(arg(0))?, multi(arg(1))?);
            truth(sub.iter().all(|v| all.contains(v)), env)
        }
        Create => {
            // With no multifield to splice (an ordered fact's fields, most often), the values
            // go into the multifield's buffer at once: one allocation, no growing vector.
            if !args.iter().any(|v| matches!(v, Value::Multi(_))) {
                return Ok(Value::Multi(args.iter().cloned().collect()));
            }
            let mut out = Vec::new();
            for v in args {
                match v {
                    Value::Multi(items) => out.extend(items.iter().cloned()),
                    v => out.push(v.clone()),
                }
            }
            Ok(Value::Multi(out.into()))
        }
        // Outside a call's arguments, the multifield itself (`crate::eval` spreads it there).
        Expand => Ok(arg(0).clone()),
        // `crate::eval` calls the function; reached only with the place not an int.
        Spread => Err(EvalError::Type("a spread call of no function")),
        Explode => Ok(Value::Multi(explode(text(arg(0))?, env.symbols()?).into())),
        Implode => {
            let s = env.symbols()?;
            let mut out = String::new();
            for (i, v) in multi(arg(0))?.iter().enumerate() {
                if i > 0 {
                    out.push(' ');
                }
                match v {
                    // Strings are written as CLIPS would read them back: escaped.
                    Value::Str(text) => {
                        out.push('"');
                        for c in text.chars() {
                            if c == '"' || c == '\\' {
                                out.push('\\');
                            }
                            out.push(c);
                        }
                        out.push('"');
                    }
                    v => write_value(&mut out, v, s, true),
                }
            }
            Ok(Value::Str(Arc::from(out)))
        }
        Subseq => Ok(slice_range(multi(arg(0))?, int(arg(1))?, int(arg(2))?)),
        Rest => {
            let items = multi(arg(0))?;
            Ok(Value::Multi(items.get(1..).unwrap_or(&[]).into()))
        }
        First => {
            let items = multi(arg(0))?;
            Ok(Value::Multi(items.get(..1).unwrap_or(&[]).into()))
        }
        InsertAt | ReplaceRange | DeleteRange => {
            let items = multi(arg(0))?;
            let n = items.len() as i64;
            let (from, to, rest) = match f {
                InsertAt => {
                    // Past the end appends, as in CLIPS.
                    let at = int(arg(1))?;
                    if at < 1 {
                        return Err(EvalError::Type("insert$ position out of range"));
                    }
                    let at = at.min(n + 1);
                    (at, at - 1, &args[2..])
                }
                _ => {
                    let (a, b) = (int(arg(1))?, int(arg(2))?);
                    if a < 1 || b > n || a > b {
                        return Err(EvalError::Type("range out of bounds"));
                    }
                    (a, b, if f == ReplaceRange { &args[3..] } else { &[][..] })
                }
            };
            let mut out: Vec<Value> = items[..(from - 1) as usize].to_vec();
            for v in rest {
                match v {
                    Value::Multi(more) => out.extend(more.iter().cloned()),
                    v => out.push(v.clone()),
                }
            }
            out.extend(items[to as usize..].iter().cloned());
            Ok(Value::Multi(out.into()))
        }
        FactIndex => match arg(0) {
            Value::Fact(_, tag) => Ok(Value::Int(*tag as i64 - 1)),
            _ => Err(EvalError::Type("expected a fact address")),
        },
        Gensym => Ok(Value::Symbol(env.symbols()?.intern(&format!("gen{}", env.gensym()?)))),
        GensymStar => {
            let s = env.symbols()?;
            loop {
                let name = format!("gen{}", env.gensym()?);
                if s.get(&name).is_none() {
                    return Ok(Value::Symbol(s.intern(&name)));
                }
            }
        }
        Focus => {
            for m in args.iter().rev() {
                env.focus(crate::ModuleId(int(m)? as u32))?;
            }
            Ok(Value::Symbol(env.symbols()?.truth(true)))
        }
        ClearFocusStack => {
            while env.pop_focus()?.is_some() {}
            Ok(Value::Symbol(env.symbols()?.truth(false)))
        }
        PopFocus => match env.pop_focus()? {
            Some(name) => Ok(Value::Symbol(env.symbols()?.intern(&name))),
            None => Ok(Value::Symbol(env.symbols()?.truth(false))),
        },
        GetFactDuplication | GetResetGlobals => truth(env.setting(setting_of(f), None)?, env),
        SetFactDuplication | SetResetGlobals => {
            let on = !matches!(arg(0), Value::Symbol(s) if *s == env.symbols()?.truth(false));
            truth(env.setting(setting_of(f), Some(on))?, env)
        }
        GetStrategy => Ok(Value::Symbol(env.symbols()?.intern(env.strategy()?))),
        GetFocusStack => {
            let s = env.symbols()?;
            Ok(Value::Multi(env.focus_stack()?.iter().map(|n| Value::Symbol(s.intern(n))).collect()))
        }
        GetFocus => {
            let s = env.symbols()?;
            Ok(Value::Symbol(match env.focus_stack()?.first() {
                Some(name) => s.intern(name),
                None => s.truth(false),
            }))
        }
        Random => {
            let r = env.random()?;
            match args {
                [] => Ok(Value::Int(r)),
                [a, b] => {
                    let (a, b) = (int(a)?, int(b)?);
                    if b < a {
                        return Err(EvalError::Type("random: the end is below the start"));
                    }
                    Ok(Value::Int(a + r % (b - a + 1)))
                }
                _ => Err(EvalError::Type("random takes no arguments or two")),
            }
        }
        Seed => {
            env.seed(int(arg(0))?)?;
            truth(false, env)
        }
    }
}

/// Splits text into values the way CLIPS's `explode$` reads it: its scanner's tokens, one after
/// the other (see [`read_token`]).
fn explode(text: &str, symbols: &crate::Symbols) -> Vec<Value> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some((value, end)) = read_token(rest, symbols) {
        out.push(value);
        rest = &rest[end..];
    }
    out
}

/// The first token of `text` as CLIPS's scanner reads it (for `explode$` and `read`), and the
/// byte offset just past it; `None` when only white space and comments are left. Numbers,
/// strings and symbols read as themselves; any other token (a variable, a wildcard, a global,
/// a parenthesis, `&`, `|`, `~`) as a string of its text. A `;` starts a comment to the line's
/// end; a string runs to its closing quote, across lines, or to the end of the text.
pub fn read_token(text: &str, symbols: &crate::Symbols) -> Option<(Value, usize)> {
    let mut chars = text.char_indices().peekable();
    while let Some(&(start, c)) = chars.peek() {
        match c {
            c if c.is_whitespace() => {
                chars.next();
            }
            ';' => while chars.next_if(|&(_, c)| c != '\n').is_some() {},
            '"' => {
                chars.next();
                let mut s = String::new();
                while let Some((_, c)) = chars.next() {
                    match c {
                        '"' => break,
                        '\\' => {
                            if let Some((_, e)) = chars.next() {
                                s.push(e);
                            }
                        }
                        c => s.push(c),
                    }
                }
                let end = chars.peek().map_or(text.len(), |&(i, _)| i);
                return Some((Value::Str(Arc::from(s)), end));
            }
            '(' | ')' | '&' | '|' | '~' => return Some((Value::Str(Arc::from(c.to_string())), start + 1)),
            _ => {
                let end = text[start..].find(|c: char| c.is_whitespace() || "\"()&|~;".contains(c));
                let end = end.map_or(text.len(), |e| start + e);
                let word = &text[start..end];
                let value = match word.starts_with('?') || word.starts_with("$?") {
                    true => Value::Str(Arc::from(word)),
                    false => atom(word, symbols),
                };
                return Some((value, end));
            }
        }
    }
    None
}

/// A number if the word reads as one, else a symbol.
pub fn atom(word: &str, symbols: &crate::Symbols) -> Value {
    if let Ok(i) = word.parse::<i64>() {
        return Value::Int(i);
    }
    let numeric = word.bytes().any(|b| b.is_ascii_digit())
        && word.bytes().all(|b| b.is_ascii_digit() || b"+-.eE".contains(&b));
    match word.parse::<f64>() {
        Ok(f) if numeric => Value::Float(f),
        _ => Value::Symbol(symbols.intern(word)),
    }
}

/// Writes a value as CLIPS prints it. `quote`: strings in double quotes (how `printout` shows
/// them inside a multifield, and `implode$` joins them); bare otherwise.
/// `format`'s text: each `%[flags][width][.precision]conversion` of `control` takes the next
/// argument, as C's `printf` (which CLIPS calls) writes it.
fn format_text(control: &str, args: &[Value], env: &dyn Env) -> Result<String, EvalError> {
    let mut out = String::new();
    let mut next = args.iter();
    let mut chars = control.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '%' {
            out.push(c);
            continue;
        }
        let mut flags = String::new();
        while let Some(&f) = chars.peek().filter(|f| "-+ 0#".contains(**f)) {
            if !"-0".contains(f) {
                return Err(EvalError::FormatFlag(f));
            }
            flags.push(f);
            chars.next();
        }
        let number = |chars: &mut std::iter::Peekable<std::str::Chars>| {
            let mut n = String::new();
            while let Some(&d) = chars.peek().filter(|d| d.is_ascii_digit()) {
                n.push(d);
                chars.next();
            }
            n.parse::<usize>().ok()
        };
        let width = number(&mut chars);
        let precision = if chars.peek() == Some(&'.') {
            chars.next();
            Some(number(&mut chars).unwrap_or(0))
        } else {
            None
        };
        let conversion = chars.next().ok_or(EvalError::Type("`format`: a directive without a conversion"))?;
        let mut arg = || next.next().ok_or(EvalError::Type("`format`: too few arguments"));
        let body = match conversion {
            'n' => {
                out.push('\n');
                continue;
            }
            'r' => {
                out.push('\r');
                continue;
            }
            '%' => {
                out.push('%');
                continue;
            }
            'd' | 'i' => {
                let v = int(arg()?)?;
                signed(v < 0, min_digits(v.unsigned_abs().to_string(), precision))
            }
            'f' | 'e' | 'g' => {
                let v = num(arg()?)?;
                let p = precision.unwrap_or(6);
                let digits = match conversion {
                    'f' => format!("{:.p$}", v.abs()),
                    'e' => c_exponent(v.abs(), p),
                    _ => c_general(v.abs(), p),
                };
                signed(v.is_sign_negative() && v != 0.0, digits)
            }
            'x' | 'o' => {
                // C's: the 64-bit two's complement of a negative number.
                let v = int(arg()?)?;
                min_digits(if conversion == 'x' { format!("{v:x}") } else { format!("{v:o}") }, precision)
            }
            'c' => match arg()? {
                Value::Int(code) => u32::try_from(*code)
                    .ok()
                    .and_then(char::from_u32)
                    .ok_or(EvalError::Type("`format`: `%c` of a number that is no character"))?
                    .to_string(),
                other => {
                    let mut text = String::new();
                    write_value(&mut text, other, env.symbols()?, false);
                    text.chars().take(1).collect()
                }
            },
            's' => {
                let mut text = String::new();
                write_value(&mut text, arg()?, env.symbols()?, false);
                match precision {
                    Some(p) => text.chars().take(p).collect(),
                    None => text,
                }
            }
            _ => return Err(EvalError::Type("`format`: an unknown conversion")),
        };
        let pad = width.unwrap_or(0).saturating_sub(body.chars().count());
        if flags.contains('-') {
            out.push_str(&body);
            out.extend(std::iter::repeat_n(' ', pad));
        } else if flags.contains('0') && matches!(conversion, 'd' | 'i' | 'f' | 'e' | 'g' | 'x' | 'o') {
            // Zeros go after the sign.
            let (sign, rest) = body.split_at(body.starts_with(['-', '+', ' ']) as usize);
            out.push_str(sign);
            out.extend(std::iter::repeat_n('0', pad));
            out.push_str(rest);
        } else {
            out.extend(std::iter::repeat_n(' ', pad));
            out.push_str(&body);
        }
    }
    Ok(out)
}

/// An integer's digits, zeros in front up to `precision` digits (C's `%.5d`).
fn min_digits(digits: String, precision: Option<usize>) -> String {
    match precision {
        Some(p) if digits.len() < p => format!("{}{digits}", "0".repeat(p - digits.len())),
        _ => digits,
    }
}

/// A number's digits with its sign.
fn signed(negative: bool, digits: String) -> String {
    if negative { format!("-{digits}") } else { digits }
}

/// C's `%.pe` of a non-negative number: `d.ddde+XX`, at least two exponent digits.
fn c_exponent(v: f64, p: usize) -> String {
    let text = format!("{v:.p$e}");
    let (mantissa, exp) = text.split_once('e').unwrap_or((&text, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    format!("{mantissa}e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs())
}

/// C's `%.pg`: `%e` when the exponent is below -4 or at least the precision, else `%f`; with
/// trailing zeros removed.
fn c_general(v: f64, p: usize) -> String {
    let p = p.max(1);
    let exp = if v == 0.0 {
        0
    } else {
        let e = format!("{v:.*e}", p - 1);
        e.split_once('e').and_then(|(_, x)| x.parse::<i32>().ok()).unwrap_or(0)
    };
    let text = if exp < -4 || exp >= p as i32 {
        c_exponent(v, p - 1)
    } else {
        format!("{v:.*}", (p as i32 - 1 - exp).max(0) as usize)
    };
    if !text.contains('.') {
        return text;
    }
    let (number, exponent) = match text.find('e') {
        Some(i) => text.split_at(i),
        None => (text.as_str(), ""),
    };
    format!("{}{exponent}", number.trim_end_matches('0').trim_end_matches('.'))
}

pub fn write_value(out: &mut String, v: &Value, symbols: &crate::Symbols, quote: bool) {
    use std::fmt::Write;
    match v {
        Value::Int(i) => {
            let _ = write!(out, "{i}");
        }
        Value::Float(x) => out.push_str(&format_float(*x)),
        Value::Bool(b) => out.push_str(if *b { "TRUE" } else { "FALSE" }),
        // CLIPS 6.30 quotes strings inside multifields and facts without escaping them again.
        Value::Str(s) if quote => {
            out.push('"');
            out.push_str(s);
            out.push('"');
        }
        Value::Str(s) => out.push_str(s),
        Value::Symbol(s) => out.push_str(symbols.name(*s)),
        Value::Enum(_, v) => {
            let _ = write!(out, "#{v}");
        }
        Value::Vec3([x, y, z]) => {
            let _ = write!(out, "({} {} {})", format_float(*x), format_float(*y), format_float(*z));
        }
        // CLIPS numbers facts from 0 (`initial-fact`); the engine's time tags start at 1.
        Value::Fact(_, tag) => {
            let _ = write!(out, "<Fact-{}>", tag.saturating_sub(1));
        }
        Value::Multi(items) => {
            out.push('(');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(' ');
                }
                write_value(out, item, symbols, true);
            }
            out.push(')');
        }
    }
}

/// A float as CLIPS 6.30 prints it: C's `%.15g`, with `.0` added when that looks like an
/// integer.
pub fn format_float(x: f64) -> String {
    // C prints `inf`, `-inf` and `nan`, to which CLIPS adds its `.0` as to any other.
    let mut s = match x {
        x if x.is_nan() => "nan".to_string(),
        x if x.is_infinite() => if x > 0.0 { "inf" } else { "-inf" }.to_string(),
        x => g15(x),
    };
    if !s.contains(['.', 'e']) {
        s.push_str(".0");
    }
    s
}

/// C's `%.15g`.
fn g15(x: f64) -> String {
    const P: i32 = 15;
    if x == 0.0 {
        return if x.is_sign_negative() { "-0".into() } else { "0".into() };
    }
    // The exponent after rounding to P significant digits.
    let sci = format!("{:.*e}", (P - 1) as usize, x);
    let (mantissa, exp) = sci.split_once('e').expect("an exponent");
    let exp: i32 = exp.parse().expect("an integer exponent");
    if !(-4..P).contains(&exp) {
        let m = trim_zeros(mantissa);
        format!("{m}e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs())
    } else {
        let fixed = format!("{:.*}", (P - 1 - exp).max(0) as usize, x);
        trim_zeros(&fixed).to_string()
    }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { s }
}

/// glibc's `random()` (the TYPE_3 additive feedback generator), which CLIPS's `random` calls:
/// the same seed gives the same numbers as CLIPS on Linux.
#[derive(Clone, Debug)]
pub struct GlibcRandom {
    r: Vec<i32>,
}

impl GlibcRandom {
    pub fn new(seed: u32) -> GlibcRandom {
        let seed = if seed == 0 { 1 } else { seed };
        let mut r = vec![0i32; 34];
        r[0] = seed as i32;
        for i in 1..31 {
            let hi = r[i - 1] as i64 / 127773;
            let lo = r[i - 1] as i64 % 127773;
            let mut word = 16807 * lo - 2836 * hi;
            if word < 0 {
                word += 2147483647;
            }
            r[i] = word as i32;
        }
        for i in 31..34 {
            r[i] = r[i - 31];
        }
        let mut g = GlibcRandom { r };
        for _ in 0..310 {
            g.step();
        }
        g
    }

    fn step(&mut self) -> i32 {
        let n = self.r.len();
        let v = self.r[n - 31].wrapping_add(self.r[n - 3]);
        self.r.push(v);
        if self.r.len() > 1024 {
            self.r.drain(..self.r.len() - 34);
        }
        v
    }

    /// The next number, 0 ..= 2^31 - 1.
    pub fn next_number(&mut self) -> i64 {
        ((self.step() as u32) >> 1) as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_print_as_clips() {
        assert_eq!(format_float(32.0), "32.0");
        assert_eq!(format_float(1e20), "1e+20");
        assert_eq!(format_float(0.1), "0.1");
        assert_eq!(format_float(1.0 / 3.0), "0.333333333333333");
        assert_eq!(format_float(32.0 / 3.0), "10.6666666666667");
        assert_eq!(format_float(-2.5), "-2.5");
        assert_eq!(format_float(1e-5), "1e-05");
        assert_eq!(format_float(123456789012345678.0), "1.23456789012346e+17");
    }

    #[test]
    fn the_fast_paths_agree_with_call() {
        struct Syms(crate::Symbols);
        impl Env for Syms {
            fn var(&self, _: crate::VarId) -> Result<Value, EvalError> {
                Err(EvalError::Unavailable("variables"))
            }
            fn symbols(&self) -> Result<&crate::Symbols, EvalError> {
                Ok(&self.0)
            }
        }
        let env = Syms(crate::Symbols::default());
        let mut values: Vec<Value> = [i64::MIN, -7, -1, 0, 1, 2, 7, i64::MAX].map(Value::Int).to_vec();
        values.extend([Value::Float(1.0), Value::Float(-0.5), Value::Symbol(env.0.intern("x"))]);
        values.extend([
            Value::Symbol(env.0.truth(false)),
            Value::Symbol(env.0.truth(true)),
            Value::Bool(false),
            Value::Multi(Arc::from([Value::Int(3), Value::Symbol(env.0.intern("y"))])),
        ]);
        for &(_, f) in Func::ALL {
            for a in &values {
                if let Some(fast) = call1(f, a, &env) {
                    assert_eq!(fast, call(f, std::slice::from_ref(a), &env), "{f:?} {a:?}");
                }
                for b in &values {
                    if let Some(fast) = call2(f, a, b, &env) {
                        assert_eq!(fast, call(f, &[a.clone(), b.clone()], &env), "{f:?} {a:?} {b:?}");
                    }
                    if let Some(t) = test2(f, a, b) {
                        let slow = call(f, &[a.clone(), b.clone()], &env).map(|v| env.0.truthy(&v));
                        assert_eq!(Ok(t), slow, "{f:?} {a:?} {b:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn glibc_random_matches_the_c_library() {
        // glibc: srandom(1); random() x3
        let mut g = GlibcRandom::new(1);
        assert_eq!([g.next_number(), g.next_number(), g.next_number()], [1804289383, 846930886, 1681692777]);
    }
}
