//! Expressions: precedence climbing over the flat parse tree, name resolution, type checking,
//! numeric widening and constant folding.

use std::collections::HashMap;
use std::sync::Arc;

use prodc_ir::{BinOp, Builtin, CmpOp, Expr, SignalId, Span, TaskId, Type, UnOp, Value, VarDef, VarId};

use super::Lowerer;
use crate::diag::{Diagnostic, did_you_mean};
use crate::parse::{Node, Rule};

/// What names an expression can see.
pub(crate) struct Scope {
    /// The variables of the rule being lowered, if any.
    pub rule: Option<RuleVars>,
    /// The task whose variables `self.name` reads.
    pub task: Option<TaskId>,
    /// The signals whose fields `data.name` reads (every one must have the field).
    pub data: Result<Vec<SignalId>, &'static str>,
    /// Only constants: defaults, initial values, facts.
    pub constant: bool,
}

impl Scope {
    pub fn constant() -> Scope {
        Scope { rule: None, task: None, data: Err("in a constant"), constant: true }
    }
    pub fn rule(task: Option<TaskId>) -> Scope {
        Scope { rule: Some(RuleVars::default()), task, data: Err("in a rule"), constant: false }
    }
    pub fn task(task: TaskId, data: Result<Vec<SignalId>, &'static str>) -> Scope {
        Scope { rule: None, task: Some(task), data, constant: false }
    }
}

/// The variables of a rule and where each is visible.
#[derive(Default)]
pub(crate) struct RuleVars {
    pub defs: Vec<VarDef>,
    /// The fact variables and the template of the fact each binds.
    pub facts: Vec<(VarId, prodc_ir::TemplateId)>,
    names: HashMap<String, VarState>,
}

#[derive(Clone, Copy)]
enum VarState {
    Visible(VarId),
    /// Bound inside a `not` or `exists` that has been left.
    Local(VarId),
}

pub(crate) enum Lookup {
    Bound(VarId, Option<Type>),
    Unbound,
    /// First bound inside a `not`/`exists`, at this span.
    LocalTo(Span),
}

impl RuleVars {
    pub fn bind(&mut self, name: &str, ty: Option<Type>, span: Span) -> VarId {
        let id = VarId(self.defs.len() as u32);
        self.defs.push(VarDef { name: name.to_string(), ty, span });
        self.names.insert(name.to_string(), VarState::Visible(id));
        id
    }

    pub fn lookup(&self, name: &str) -> Lookup {
        match self.names.get(name) {
            Some(VarState::Visible(id)) => Lookup::Bound(*id, self.defs[id.index()].ty),
            Some(VarState::Local(id)) => Lookup::LocalTo(self.defs[id.index()].span),
            None => Lookup::Unbound,
        }
    }

    /// A mark to pass to [`RuleVars::close`] when leaving a `not` or `exists`.
    pub fn open(&self) -> usize {
        self.defs.len()
    }

    /// Makes the variables bound since `mark` local to the group being left.
    pub fn close(&mut self, mark: usize) {
        for (i, def) in self.defs.iter().enumerate().skip(mark) {
            self.names.insert(def.name.clone(), VarState::Local(VarId(i as u32)));
        }
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.names.iter().filter(|(_, s)| matches!(s, VarState::Visible(_))).map(|(n, _)| n.as_str())
    }
}

/// A checked expression.
pub(crate) struct Typed {
    pub expr: Expr,
    pub ty: Type,
    pub span: Span,
}

/// An expression's shape before type checking.
enum Syn<'i> {
    Atom(Node<'i>),
    Unary(UnOp, Box<Syn<'i>>, Span),
    Binary(BinOp, Box<Syn<'i>>, Box<Syn<'i>>, Span),
    Component(Box<Syn<'i>>, Node<'i>, Span),
}

fn binary_op(rule: Rule) -> Option<(BinOp, u8)> {
    Some(match rule {
        Rule::op_or => (BinOp::Or, 1),
        Rule::op_and => (BinOp::And, 2),
        Rule::op_eq => (BinOp::Cmp(CmpOp::Eq), 3),
        Rule::op_ne => (BinOp::Cmp(CmpOp::Ne), 3),
        Rule::op_lt => (BinOp::Cmp(CmpOp::Lt), 4),
        Rule::op_le => (BinOp::Cmp(CmpOp::Le), 4),
        Rule::op_gt => (BinOp::Cmp(CmpOp::Gt), 4),
        Rule::op_ge => (BinOp::Cmp(CmpOp::Ge), 4),
        Rule::op_add => (BinOp::Add, 5),
        Rule::op_sub => (BinOp::Sub, 5),
        Rule::op_mul => (BinOp::Mul, 6),
        Rule::op_div => (BinOp::Div, 6),
        Rule::op_rem => (BinOp::Rem, 6),
        _ => return None,
    })
}

impl Lowerer<'_> {
    pub(crate) fn type_name(&self, ty: Type) -> String {
        match ty {
            Type::Int => "int".into(),
            Type::Float => "float".into(),
            Type::Bool => "bool".into(),
            Type::Str => "string".into(),
            Type::Symbol => "symbol".into(),
            Type::Vec3 => "vec3".into(),
            Type::Enum(e) => format!("enum {}", self.program.enums[e.index()].name),
            Type::Any => "any".into(),
            Type::Multi => "multifield".into(),
            Type::Fact => "fact address".into(),
        }
    }

    /// A constant of type `ty` (slot defaults, initial values).
    pub(crate) fn const_expr(&mut self, node: Node<'_>, ty: Type) -> Option<Value> {
        match self.expr(node, &mut Scope::constant(), Some(ty))?.expr {
            Expr::Const(v) => Some(v),
            _ => unreachable!("a constant scope yields constants"),
        }
    }

    /// Lowers and checks an `expr` node; with `expected`, converts it to that type or reports why not.
    pub(crate) fn expr(
        &mut self,
        node: Node<'_>,
        scope: &mut Scope,
        expected: Option<Type>,
    ) -> Option<Typed> {
        let syn = self.syn(node);
        let typed = self.check(&syn, scope, expected)?;
        match expected {
            Some(ty) => self.coerce(typed, ty),
            None => Some(typed),
        }
    }

    fn syn<'i>(&self, node: Node<'i>) -> Syn<'i> {
        let tokens: Vec<Node<'i>> = node.into_inner().collect();
        let mut pos = 0;
        self.climb(&tokens, &mut pos, 0)
    }

    fn climb<'i>(&self, tokens: &[Node<'i>], pos: &mut usize, min_prec: u8) -> Syn<'i> {
        let mut lhs = self.operand(tokens, pos);
        while let Some((op, prec)) = tokens.get(*pos).and_then(|t| binary_op(t.as_rule())) {
            if prec < min_prec {
                break;
            }
            *pos += 1;
            let rhs = self.climb(tokens, pos, prec + 1);
            let span = self.join(self.syn_span(&lhs), self.syn_span(&rhs));
            lhs = Syn::Binary(op, Box::new(lhs), Box::new(rhs), span);
        }
        lhs
    }

    fn operand<'i>(&self, tokens: &[Node<'i>], pos: &mut usize) -> Syn<'i> {
        let mut prefixes = Vec::new();
        while let Some(t) = tokens.get(*pos) {
            match t.as_rule() {
                Rule::op_neg => prefixes.push((UnOp::Neg, self.span(t))),
                Rule::op_not => prefixes.push((UnOp::Not, self.span(t))),
                _ => break,
            }
            *pos += 1;
        }
        let primary = tokens[*pos].clone();
        *pos += 1;
        let mut syn = if primary.as_rule() == Rule::expr { self.syn(primary) } else { Syn::Atom(primary) };
        while let Some(t) = tokens.get(*pos).filter(|t| t.as_rule() == Rule::component) {
            let name = t.clone().into_inner().next().expect("grammar: component name");
            let span = self.join(self.syn_span(&syn), self.span(t));
            syn = Syn::Component(Box::new(syn), name, span);
            *pos += 1;
        }
        for (op, start) in prefixes.into_iter().rev() {
            let span = self.join(start, self.syn_span(&syn));
            syn = Syn::Unary(op, Box::new(syn), span);
        }
        syn
    }

    fn syn_span(&self, syn: &Syn<'_>) -> Span {
        match syn {
            Syn::Atom(n) => self.span(n),
            Syn::Unary(_, _, s) | Syn::Binary(_, _, _, s) | Syn::Component(_, _, s) => *s,
        }
    }

    fn join(&self, a: Span, b: Span) -> Span {
        Span { file: a.file, start: a.start.min(b.start), end: a.end.max(b.end) }
    }

    fn mismatch(&mut self, span: Span, expected: &str, found: Type) {
        let found = self.type_name(found);
        self.error(
            Diagnostic::error("P0301", format!("type mismatch: expected {expected}, found `{found}`"))
                .primary(span, format!("this is `{found}`")),
        );
    }

    /// Converts `typed` to `ty`: ints widen to floats; anything else must already match.
    pub(crate) fn coerce(&mut self, typed: Typed, ty: Type) -> Option<Typed> {
        if typed.ty == ty {
            return Some(typed);
        }
        if ty == Type::Float && typed.ty == Type::Int {
            return Some(widen(typed));
        }
        let name = self.type_name(ty);
        self.mismatch(typed.span, &format!("`{name}`"), typed.ty);
        None
    }

    fn check(&mut self, syn: &Syn<'_>, scope: &mut Scope, expected: Option<Type>) -> Option<Typed> {
        match syn {
            Syn::Atom(node) => self.atom(node.clone(), scope, expected),
            Syn::Component(inner, name, span) => {
                let v = self.check(inner, scope, Some(Type::Vec3))?;
                let v = self.coerce(v, Type::Vec3)?;
                let index = match name.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    other => {
                        let nspan = self.span(name);
                        self.error(
                            Diagnostic::error("P0203", format!("a vector has no component `{other}`"))
                                .primary(nspan, "not a component")
                                .help("the components of a `vec3` are `x`, `y` and `z`"),
                        );
                        return None;
                    }
                };
                self.fold(Expr::Component(Box::new(v.expr), index), Type::Float, *span)
            }
            Syn::Unary(op, inner, span) => {
                let v = self.check(inner, scope, expected)?;
                let ok = match op {
                    UnOp::Neg => matches!(v.ty, Type::Int | Type::Float | Type::Vec3),
                    UnOp::Not => v.ty == Type::Bool,
                };
                if !ok {
                    let what = if *op == UnOp::Neg { "a number or a vector" } else { "`bool`" };
                    self.mismatch(v.span, what, v.ty);
                    return None;
                }
                self.fold(Expr::Unary(*op, Box::new(v.expr)), v.ty, *span)
            }
            Syn::Binary(op, a, b, span) => self.binary(*op, a, b, *span, scope),
        }
    }

    fn binary(
        &mut self,
        op: BinOp,
        a: &Syn<'_>,
        b: &Syn<'_>,
        span: Span,
        scope: &mut Scope,
    ) -> Option<Typed> {
        // A bare name on one side of a comparison reads as the other side's enum or symbol.
        let bare = |s: &Syn<'_>| matches!(s, Syn::Atom(n) if n.as_rule() == Rule::symbol_ref);
        let (x, y) = if bare(a) && !bare(b) {
            let y = self.check(b, scope, None)?;
            (self.check(a, scope, Some(y.ty))?, y)
        } else {
            let x = self.check(a, scope, None)?;
            let hint = match op {
                BinOp::Cmp(_) => Some(x.ty),
                _ => None,
            };
            (x, self.check(b, scope, hint)?)
        };
        let numeric = |t: Type| matches!(t, Type::Int | Type::Float);
        let (x, y, ty) = match op {
            BinOp::And | BinOp::Or => {
                for v in [&x, &y] {
                    if v.ty != Type::Bool {
                        self.mismatch(v.span, "`bool`", v.ty);
                        return None;
                    }
                }
                (x, y, Type::Bool)
            }
            BinOp::Cmp(c) => {
                let ordered = !matches!(c, CmpOp::Eq | CmpOp::Ne);
                if numeric(x.ty) && numeric(y.ty) {
                    let (x, y, _) = unify_numbers(x, y);
                    (x, y, Type::Bool)
                } else if x.ty == y.ty && (!ordered || x.ty == Type::Str) {
                    (x, y, Type::Bool)
                } else {
                    let (xn, yn) = (self.type_name(x.ty), self.type_name(y.ty));
                    let why = if x.ty == y.ty {
                        format!("`{xn}` values can be compared only with `==` and `!=`")
                    } else {
                        format!("`{xn}` and `{yn}` cannot be compared")
                    };
                    self.error(
                        Diagnostic::error("P0301", format!("type mismatch: {why}"))
                            .primary(span, "in this comparison")
                            .secondary(x.span, format!("`{xn}`"))
                            .secondary(y.span, format!("`{yn}`")),
                    );
                    return None;
                }
            }
            _ => {
                let vec_scale = matches!(op, BinOp::Mul | BinOp::Div)
                    && ((x.ty == Type::Vec3 && numeric(y.ty))
                        || (op == BinOp::Mul && numeric(x.ty) && y.ty == Type::Vec3));
                let vec_sum =
                    x.ty == Type::Vec3 && y.ty == Type::Vec3 && matches!(op, BinOp::Add | BinOp::Sub);
                if numeric(x.ty) && numeric(y.ty) {
                    unify_numbers(x, y)
                } else if vec_sum || vec_scale {
                    (x, y, Type::Vec3)
                } else {
                    let (xn, yn) = (self.type_name(x.ty), self.type_name(y.ty));
                    self.error(
                        Diagnostic::error(
                            "P0301",
                            format!("type mismatch: no arithmetic on `{xn}` and `{yn}`"),
                        )
                        .primary(span, "in this expression")
                        .secondary(x.span, format!("`{xn}`"))
                        .secondary(y.span, format!("`{yn}`"))
                        .help("arithmetic works on numbers; vectors add, subtract and scale"),
                    );
                    return None;
                }
            }
        };
        self.fold(Expr::Binary(op, Box::new(x.expr), Box::new(y.expr)), ty, span)
    }

    /// Folds an expression whose operands are all constants.
    fn fold(&mut self, expr: Expr, ty: Type, span: Span) -> Option<Typed> {
        let constant = match &expr {
            Expr::Component(e, _) | Expr::Unary(_, e) => matches!(**e, Expr::Const(_)),
            Expr::Binary(_, a, b) => matches!((&**a, &**b), (Expr::Const(_), Expr::Const(_))),
            Expr::Builtin(_, args) => args.iter().all(|a| matches!(a, Expr::Const(_))),
            _ => false,
        };
        if !constant {
            return Some(Typed { expr, ty, span });
        }
        struct NoEnv;
        impl prodc_ir::eval::Env for NoEnv {
            fn var(&self, _: VarId) -> Result<Value, prodc_ir::eval::EvalError> {
                Err(prodc_ir::eval::EvalError::Unavailable("variables"))
            }
        }
        match prodc_ir::eval::eval(&expr, &NoEnv) {
            Ok(v) => Some(Typed { expr: Expr::Const(v), ty, span }),
            Err(e) => {
                self.error(
                    Diagnostic::error("P0305", format!("this constant expression cannot be evaluated: {e}"))
                        .primary(span, e.to_string()),
                );
                None
            }
        }
    }

    fn atom(&mut self, node: Node<'_>, scope: &mut Scope, expected: Option<Type>) -> Option<Typed> {
        let span = self.span(&node);
        let typed = |expr, ty| Some(Typed { expr, ty, span });
        match node.as_rule() {
            Rule::int => match node.as_str().parse::<i64>() {
                Ok(i) if expected == Some(Type::Float) => {
                    typed(Expr::Const(Value::Float(i as f64)), Type::Float)
                }
                Ok(i) => typed(Expr::Const(Value::Int(i)), Type::Int),
                Err(_) => {
                    self.error(
                        Diagnostic::error("P0102", format!("the integer `{}` is too large", node.as_str()))
                            .primary(span, "integers are 64-bit")
                            .help("write it as a float, like `1e20`"),
                    );
                    None
                }
            },
            Rule::float => match node.as_str().parse::<f64>() {
                Ok(f) if f.is_finite() => typed(Expr::Const(Value::Float(f)), Type::Float),
                _ => {
                    self.error(
                        Diagnostic::error("P0102", format!("the number `{}` is out of range", node.as_str()))
                            .primary(span, "not a finite float"),
                    );
                    None
                }
            },
            Rule::boolean => typed(Expr::Const(Value::Bool(node.as_str() == "true")), Type::Bool),
            Rule::string => {
                let text = self.unescape(node)?;
                typed(Expr::Const(Value::Str(Arc::from(text))), Type::Str)
            }
            Rule::variable => self.variable(&node, scope),
            Rule::data_ref => self.data_ref(node, scope),
            Rule::self_ref => self.self_ref(node, scope),
            Rule::call => self.call(node, scope),
            Rule::qualified => {
                let mut inner = node.into_inner();
                let (ename, vname) = (inner.next().expect("enum"), inner.next().expect("variant"));
                let Some(e) = self.enums.get(ename.as_str()).map(|d| d.id) else {
                    let espan = self.span(&ename);
                    let known: Vec<String> = self.enums.keys().cloned().collect();
                    self.unknown("P0202", "enum", ename.as_str(), espan, known.iter().map(String::as_str));
                    return None;
                };
                let v = self.variant(e, &vname)?;
                typed(Expr::Const(Value::Enum(e, v)), Type::Enum(e))
            }
            Rule::symbol_ref => self.bare_name(node, expected),
            other => unreachable!("grammar: {other:?} is not an expression atom"),
        }
    }

    fn variant(&mut self, e: prodc_ir::EnumId, node: &Node<'_>) -> Option<u16> {
        let def = &self.program.enums[e.index()];
        match def.variants.iter().position(|v| v == node.as_str()) {
            Some(i) => Some(i as u16),
            None => {
                let span = self.span(node);
                let ename = def.name.clone();
                let variants = def.variants.clone();
                let mut diag = Diagnostic::error(
                    "P0204",
                    format!("`{}` is not a variant of enum `{ename}`", node.as_str()),
                )
                .primary(span, format!("not in `{ename}`"))
                .secondary(def.span, format!("`{ename}` is declared here"));
                diag = match did_you_mean(node.as_str(), variants.iter().map(String::as_str)) {
                    Some(best) => diag.help(format!("did you mean `{best}`?")),
                    None => diag.help(format!("the variants are: {}", variants.join(", "))),
                };
                self.error(diag);
                None
            }
        }
    }

    /// A bare name in an expression: a variant of the expected enum, or a symbol.
    fn bare_name(&mut self, node: Node<'_>, expected: Option<Type>) -> Option<Typed> {
        let span = self.span(&node);
        let name = node.as_str();
        match expected {
            Some(Type::Enum(e)) => {
                let v = self.variant(e, &node)?;
                Some(Typed { expr: Expr::Const(Value::Enum(e, v)), ty: Type::Enum(e), span })
            }
            Some(Type::Symbol) | None if expected.is_some() || self.enum_with_variant(name).is_none() => {
                if expected.is_none() {
                    self.error(
                        Diagnostic::error("P0214", format!("cannot tell what `{name}` is"))
                            .primary(span, "a symbol or an enum variant?")
                            .help("compare it with a slot or variable, or write `Enum::variant`"),
                    );
                    return None;
                }
                let sym = self.program.symbols.intern(name);
                Some(Typed { expr: Expr::Const(Value::Symbol(sym)), ty: Type::Symbol, span })
            }
            None => {
                let e = self.enum_with_variant(name).expect("checked by the guard above");
                let v = self.variant(e, &node)?;
                Some(Typed { expr: Expr::Const(Value::Enum(e, v)), ty: Type::Enum(e), span })
            }
            Some(ty) => {
                let tname = self.type_name(ty);
                let mut diag = Diagnostic::error(
                    "P0301",
                    format!("type mismatch: expected `{tname}`, found the name `{name}`"),
                )
                .primary(span, format!("expected `{tname}`"));
                if let Some(e) = self.enum_with_variant(name) {
                    diag = diag.note(format!(
                        "`{name}` is a variant of enum `{}`",
                        self.program.enums[e.index()].name
                    ));
                }
                self.error(diag);
                None
            }
        }
    }

    /// The enum that has `name` as a variant, if exactly one has.
    fn enum_with_variant(&self, name: &str) -> Option<prodc_ir::EnumId> {
        let mut found =
            self.program.enums.iter().enumerate().filter(|(_, e)| e.variants.iter().any(|v| v == name));
        match (found.next(), found.next()) {
            (Some((i, _)), None) => Some(prodc_ir::EnumId(i as u32)),
            _ => None,
        }
    }

    fn unescape(&mut self, node: Node<'_>) -> Option<String> {
        let inner = node.into_inner().next().expect("grammar: string_inner");
        let base = self.offset + inner.as_span().start();
        let mut out = String::new();
        let mut chars = inner.as_str().char_indices();
        while let Some((_, c)) = chars.next() {
            if c != '\\' {
                out.push(c);
                continue;
            }
            match chars.next() {
                Some((_, 'n')) => out.push('\n'),
                Some((_, 't')) => out.push('\t'),
                Some((_, 'r')) => out.push('\r'),
                Some((_, '"')) => out.push('"'),
                Some((_, '\\')) => out.push('\\'),
                Some((i, other)) => {
                    let span = Span::new(self.file, base + i - 1, base + i + other.len_utf8());
                    self.error(
                        Diagnostic::error("P0102", format!("unknown escape `\\{other}` in a string"))
                            .primary(span, "not an escape")
                            .help("the escapes are \\n, \\t, \\r, \\\" and \\\\"),
                    );
                    return None;
                }
                None => out.push('\\'),
            }
        }
        Some(out)
    }

    fn variable(&mut self, node: &Node<'_>, scope: &mut Scope) -> Option<Typed> {
        let span = self.span(node);
        let name = &node.as_str()[1..];
        let Some(vars) = scope.rule.as_ref() else {
            self.error(
                Diagnostic::error("P0302", format!("variables such as `?{name}` exist only in rules"))
                    .primary(span, "not in a rule")
                    .help("in a task, use `data.field` or `self.var`"),
            );
            return None;
        };
        match vars.lookup(name) {
            Lookup::Bound(id, Some(ty)) => Some(Typed { expr: Expr::Var(id), ty, span }),
            Lookup::Bound(id, None) => {
                let def = vars.defs[id.index()].span;
                self.error(
                    Diagnostic::error("P0304", format!("`?{name}` is a fact, not a value"))
                        .primary(span, "used as a value here")
                        .secondary(def, "bound to a whole fact here")
                        .help(format!("bind a slot instead, like `slot: ?x`, or use `?{name}` with `modify` or `retract`")),
                );
                None
            }
            Lookup::LocalTo(def) => {
                self.error(
                    Diagnostic::error("P0303", format!("`?{name}` is bound only inside a `not` or `exists`"))
                        .primary(span, "used outside it here")
                        .secondary(def, "first bound here, inside the group")
                        .help("bind the variable in a positive pattern before the group"),
                );
                None
            }
            Lookup::Unbound => {
                let known: Vec<String> = vars.names().map(|n| format!("?{n}")).collect();
                let mut diag = Diagnostic::error("P0302", format!("unbound variable `?{name}`"))
                    .primary(span, "not bound by any earlier pattern")
                    .help(format!("bind it in a pattern first, like `slot: ?{name}`"));
                if let Some(best) = did_you_mean(&format!("?{name}"), known.iter().map(String::as_str)) {
                    diag = diag.help(format!("did you mean `{best}`?"));
                }
                self.error(diag);
                None
            }
        }
    }

    fn data_ref(&mut self, node: Node<'_>, scope: &mut Scope) -> Option<Typed> {
        let span = self.span(&node);
        let field = node.into_inner().find(|p| p.as_rule() == Rule::name).expect("grammar: data field");
        let fname = field.as_str();
        let signals = match &scope.data {
            Ok(s) if !s.is_empty() => s.clone(),
            Ok(_) | Err(_) => {
                let why = scope.data.as_ref().err().copied().unwrap_or("here: no signal leads to this point");
                self.error(
                    Diagnostic::error("P0213", format!("`data` is not available {why}"))
                        .primary(span, "no triggering signal here")
                        .help("`data.field` reads the event, ack or message that triggered a transition, handler or state"),
                );
                return None;
            }
        };
        let mut found: Option<(prodc_ir::FieldId, Type)> = None;
        for s in &signals {
            let sig = &self.program.signals[s.index()];
            match sig.field_by_name(fname) {
                Some(f) => {
                    let ty = sig.fields[f.index()].ty;
                    match found {
                        Some((g, t)) if g != f || t != ty => {
                            let sname = sig.name.clone();
                            self.error(
                                Diagnostic::error(
                                    "P0213",
                                    format!("`data.{fname}` differs between the signals that lead here"),
                                )
                                .primary(
                                    span,
                                    format!("`{sname}` has it at another position or with another type"),
                                ),
                            );
                            return None;
                        }
                        _ => found = Some((f, ty)),
                    }
                }
                None => {
                    let sname = sig.name.clone();
                    let known: Vec<String> = sig.fields.iter().map(|f| f.name.clone()).collect();
                    let mut diag = Diagnostic::error("P0213", format!("`{sname}` has no field `{fname}`"))
                        .primary(span, format!("`{sname}` can trigger this and has no `{fname}`"))
                        .secondary(sig.span, format!("`{sname}` is declared here"));
                    if let Some(best) = did_you_mean(fname, known.iter().map(String::as_str)) {
                        diag = diag.help(format!("did you mean `{best}`?"));
                    }
                    self.error(diag);
                    return None;
                }
            }
        }
        let (f, ty) = found.expect("at least one signal");
        Some(Typed { expr: Expr::Data(f), ty, span })
    }

    fn self_ref(&mut self, node: Node<'_>, scope: &mut Scope) -> Option<Typed> {
        let span = self.span(&node);
        let name = node.into_inner().find(|p| p.as_rule() == Rule::name).expect("grammar: self var");
        let (id, ty) = self.task_var(&name, scope.task, span)?;
        Some(Typed { expr: Expr::TaskVar(id), ty, span })
    }

    pub(crate) fn task_var(
        &mut self,
        name: &Node<'_>,
        task: Option<TaskId>,
        span: Span,
    ) -> Option<(prodc_ir::TaskVarId, Type)> {
        let Some(task) = task else {
            self.error(
                Diagnostic::error("P0212", "`self` is available only inside a task")
                    .primary(span, "not in a task"),
            );
            return None;
        };
        let t = &self.program.tasks[task.index()];
        match t.vars.iter().position(|v| v.name == name.as_str()) {
            Some(i) => Some((prodc_ir::TaskVarId(i as u32), t.vars[i].ty)),
            None => {
                let tname = t.name.clone();
                let known: Vec<String> = t.vars.iter().map(|v| v.name.clone()).collect();
                let nspan = self.span(name);
                self.unknown_in(
                    "P0212",
                    "variable",
                    Some(&tname),
                    name.as_str(),
                    nspan,
                    known.iter().map(String::as_str),
                );
                None
            }
        }
    }

    fn call(&mut self, node: Node<'_>, scope: &mut Scope) -> Option<Typed> {
        let span = self.span(&node);
        let mut inner = node.into_inner();
        let fname = inner.next().expect("grammar: function name");
        let args: Vec<Node<'_>> = inner.collect();
        if let Some(b) = prodc_ir::Builtin::ALL.iter().copied().find(|b| b.name() == fname.as_str()) {
            return self.builtin(b, args, scope, span);
        }
        let Some(f) = self.functions.get(fname.as_str()).map(|d| d.id) else {
            let fspan = self.span(&fname);
            let known: Vec<String> = self
                .functions
                .keys()
                .cloned()
                .chain(prodc_ir::Builtin::ALL.iter().map(|b| b.name().to_string()))
                .collect();
            self.unknown("P0210", "function", fname.as_str(), fspan, known.iter().map(String::as_str));
            return None;
        };
        let def = self.program.functions[f.index()].clone();
        if scope.constant {
            self.error(
                Diagnostic::error(
                    "P0305",
                    format!("the host function `{}` cannot be called in a constant", def.name),
                )
                .primary(span, "not a constant"),
            );
            return None;
        }
        let Some(ret) = def.ret else {
            self.error(
                Diagnostic::error("P0301", format!("`{}` returns no value", def.name))
                    .primary(span, "used as a value here")
                    .secondary(def.span, "declared without `-> type`")
                    .help(format!("call it for its effect with `call {}(...);`", def.name)),
            );
            return None;
        };
        let args = self.call_args(&def, args, scope, span)?;
        Some(Typed { expr: Expr::Call(f, args), ty: ret, span })
    }

    /// Checks a call's arguments against a host function's parameters.
    pub(crate) fn call_args(
        &mut self,
        def: &prodc_ir::HostFn,
        args: Vec<Node<'_>>,
        scope: &mut Scope,
        span: Span,
    ) -> Option<Vec<Expr>> {
        if args.len() != def.params.len() {
            self.error(
                Diagnostic::error(
                    "P0306",
                    format!(
                        "`{}` takes {} argument(s), but {} were given",
                        def.name,
                        def.params.len(),
                        args.len()
                    ),
                )
                .primary(span, "in this call")
                .secondary(def.span, "declared here"),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        for (arg, (_, ty)) in args.into_iter().zip(&def.params) {
            match self.expr(arg, scope, Some(*ty)) {
                Some(t) => out.push(t.expr),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn builtin(&mut self, b: Builtin, args: Vec<Node<'_>>, scope: &mut Scope, span: Span) -> Option<Typed> {
        let arity = match b {
            Builtin::Vec3 => 3,
            Builtin::Min | Builtin::Max | Builtin::Dist => 2,
            _ => 1,
        };
        if args.len() != arity {
            self.error(
                Diagnostic::error(
                    "P0306",
                    format!("`{}` takes {arity} argument(s), but {} were given", b.name(), args.len()),
                )
                .primary(span, "in this call"),
            );
            return None;
        }
        let mut typed = Vec::new();
        for a in args {
            typed.push(self.expr(a, scope, None)?);
        }
        let numeric = |t: &Typed| matches!(t.ty, Type::Int | Type::Float);
        for t in &typed {
            let want_vec = matches!(b, Builtin::Norm | Builtin::Dist);
            let ok = if want_vec { t.ty == Type::Vec3 } else { numeric(t) };
            if !ok {
                let what = if want_vec { "`vec3`" } else { "a number" };
                self.mismatch(t.span, what, t.ty);
                return None;
            }
        }
        let all_int = typed.iter().all(|t| t.ty == Type::Int);
        let (args, ty) = match b {
            Builtin::Vec3 => (typed.into_iter().map(|t| widen(t).expr).collect(), Type::Vec3),
            Builtin::Abs => {
                (typed.into_iter().map(|t| t.expr).collect(), if all_int { Type::Int } else { Type::Float })
            }
            Builtin::Min | Builtin::Max if all_int => {
                (typed.into_iter().map(|t| t.expr).collect(), Type::Int)
            }
            Builtin::Int => (typed.into_iter().map(|t| t.expr).collect(), Type::Int),
            Builtin::Norm | Builtin::Dist => (typed.into_iter().map(|t| t.expr).collect(), Type::Float),
            _ => (typed.into_iter().map(|t| widen(t).expr).collect(), Type::Float),
        };
        self.fold(Expr::Builtin(b, args), ty, span)
    }
}

/// An int as a float; anything else unchanged.
fn widen(t: Typed) -> Typed {
    if t.ty != Type::Int {
        return t;
    }
    let expr = match t.expr {
        Expr::Const(Value::Int(i)) => Expr::Const(Value::Float(i as f64)),
        e => Expr::Builtin(Builtin::Float, vec![e]),
    };
    Typed { expr, ty: Type::Float, span: t.span }
}

/// Two numbers of one type: an int meeting a float widens.
fn unify_numbers(x: Typed, y: Typed) -> (Typed, Typed, Type) {
    if x.ty == y.ty {
        let ty = x.ty;
        (x, y, ty)
    } else {
        (widen(x), widen(y), Type::Float)
    }
}
