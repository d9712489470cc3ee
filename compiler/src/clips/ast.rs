//! The parsed form of a CLIPS program: constructs as written, before any name is resolved.
//! Statement bodies (rule actions, function bodies, facet values, module specifications) are
//! s-expressions, given meaning when lowered; rule left-hand sides are parsed in full.

use prodc_ir::Span;

/// One top-level form of a `.clp` or `.bat` file.
#[derive(Clone, Debug, PartialEq)]
pub struct Form {
    pub kind: FormKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FormKind {
    Deftemplate(Deftemplate),
    Deffacts {
        name: Name,
        facts: Vec<Sexpr>,
    },
    Defrule(Defrule),
    Defglobal {
        module: Option<Name>,
        globals: Vec<(Name, Sexpr)>,
    },
    Deffunction {
        name: Name,
        params: Vec<Param>,
        body: Vec<Sexpr>,
    },
    Defmodule {
        name: Name,
        specs: Vec<Sexpr>,
    },
    /// A construct prodc does not run (COOL's `defclass`, generic functions): named so that
    /// the diagnostic can say which.
    Unsupported {
        keyword: Name,
    },
    /// A command (`reset`, `run`, `load` ...): what batch files hold.
    Command(Call),
}

/// A name as written, with where.
#[derive(Clone, Debug, PartialEq)]
pub struct Name {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Deftemplate {
    pub name: Name,
    pub slots: Vec<SlotSpec>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SlotSpec {
    pub name: Name,
    pub multi: bool,
    /// `(type INTEGER)`, `(default 0)`, `(allowed-values a b)` ...: facet name and values.
    pub facets: Vec<(Name, Vec<Sexpr>)>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Defrule {
    pub name: Name,
    pub salience: Option<Sexpr>,
    pub auto_focus: Option<Name>,
    pub lhs: Vec<Ce>,
    pub rhs: Vec<Sexpr>,
}

/// A conditional element.
#[derive(Clone, Debug, PartialEq)]
pub enum Ce {
    /// A pattern, with the fact-address variable of `?f <- (...)`.
    Pattern {
        binding: Option<Name>,
        pattern: Pattern,
        span: Span,
    },
    Not(Box<Ce>, Span),
    Exists(Vec<Ce>, Span),
    Forall(Vec<Ce>, Span),
    And(Vec<Ce>, Span),
    Or(Vec<Ce>, Span),
    Logical(Vec<Ce>, Span),
    Test(Sexpr, Span),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Pattern {
    /// `(guest (name ?n) (sex ~?s))`: constraints by slot.
    Template { relation: Name, slots: Vec<(Name, Vec<Constraint>)> },
    /// `(point 1 ?y $?)`: constraints by position.
    Ordered { relation: Name, fields: Vec<Constraint> },
}

/// Terms joined by connectives, in order: `terms[0] connectives[0] terms[1] ...`.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    pub terms: Vec<Term>,
    pub connectives: Vec<Connective>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Connective {
    And,
    Or,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Term {
    /// `~`
    pub negated: bool,
    pub kind: TermKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TermKind {
    Constant(Atom),
    Variable(String),
    MultiVariable(String),
    SingleWildcard,
    MultiWildcard,
    /// `:(pred ...)`
    Predicate(Sexpr),
    /// `=(f ...)`
    ReturnValue(Sexpr),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Param {
    Single(Name),
    /// `$?rest`: the remaining arguments as a multifield.
    Rest(Name),
}

/// A function call `(f arg ...)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Call {
    pub function: Name,
    pub args: Vec<Sexpr>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Sexpr {
    Atom(Atom, Span),
    Call(Call),
}

impl Sexpr {
    pub fn span(&self) -> Span {
        match self {
            Sexpr::Atom(_, span) => *span,
            Sexpr::Call(call) => call.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Atom {
    Symbol(String),
    Str(String),
    Int(i64),
    Float(f64),
    Variable(String),
    MultiVariable(String),
    Global(String),
    SingleWildcard,
    MultiWildcard,
}
