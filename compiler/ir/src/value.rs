//! Types and values of slots, fields, variables and expressions.

use std::collections::HashMap;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::sync::{Arc, Mutex, OnceLock};

use serde::{Deserialize, Serialize};

use crate::EnumId;

/// The type of a slot, field, variable or expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Type {
    Int,
    Float,
    Bool,
    Str,
    Symbol,
    Enum(EnumId),
    Vec3,
    /// Any single value: a CLIPS slot without a type facet. Never a multifield.
    Any,
    /// A multifield: a sequence of single values (a CLIPS multislot or `$?x`).
    Multi,
    /// A fact's address (CLIPS's `?f` as a value).
    Fact,
}

impl Type {
    /// Whether a value may be stored where this type is declared.
    pub fn admits(self, v: &Value) -> bool {
        match self {
            Type::Any => !matches!(v, Value::Multi(_)),
            ty => v.ty() == ty,
        }
    }
}

/// An interned symbol: an index into [`Symbols`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Symbol(pub u32);

/// The symbol table. Symbols compare by identity, so that joins on symbol slots hash an integer.
///
/// The table only grows, and it grows through `&self`: consumers intern symbols at run time
/// (facts read from files, CLIPS's `sym-cat` and `gensym`) into the program they share behind
/// an `Arc`. Names live in an append-only vector, so a `&str` handed out stays valid.
#[derive(Default)]
pub struct Symbols {
    names: boxcar::Vec<Arc<str>>,
    index: Mutex<HashMap<Arc<str>, Symbol>>,
    truth: OnceLock<[Symbol; 2]>,
}

impl Clone for Symbols {
    fn clone(&self) -> Symbols {
        let copy = Symbols::default();
        for (_, name) in self.names.iter() {
            copy.intern(name);
        }
        copy
    }
}

impl fmt::Debug for Symbols {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names.iter().map(|(_, n)| n)).finish()
    }
}

impl PartialEq for Symbols {
    fn eq(&self, other: &Symbols) -> bool {
        self.len() == other.len() && self.names.iter().zip(other.names.iter()).all(|((_, a), (_, b))| a == b)
    }
}

impl Serialize for Symbols {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.names.iter().map(|(_, n)| &**n).collect::<Vec<&str>>())
    }
}

impl<'de> Deserialize<'de> for Symbols {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Symbols, D::Error> {
        let names = Vec::<String>::deserialize(d)?;
        let symbols = Symbols::default();
        for name in &names {
            symbols.intern(name);
        }
        if symbols.len() != names.len() {
            return Err(serde::de::Error::custom("a symbol is listed twice"));
        }
        Ok(symbols)
    }
}

impl Symbols {
    pub fn intern(&self, name: &str) -> Symbol {
        let mut index = self.index.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(&sym) = index.get(name) {
            return sym;
        }
        let name: Arc<str> = Arc::from(name);
        let sym = Symbol(self.names.push(name.clone()) as u32);
        index.insert(name, sym);
        sym
    }

    /// The symbol of `name` if it was interned.
    pub fn get(&self, name: &str) -> Option<Symbol> {
        self.index.lock().unwrap_or_else(|e| e.into_inner()).get(name).copied()
    }

    pub fn name(&self, sym: Symbol) -> &str {
        self.names.get(sym.0 as usize).map_or("<unknown symbol>", |n| n)
    }

    pub fn len(&self) -> usize {
        self.names.count()
    }

    pub fn is_empty(&self) -> bool {
        self.names.count() == 0
    }

    /// CLIPS's booleans, the symbols `TRUE` and `FALSE`, interned once.
    pub fn truth(&self, b: bool) -> Symbol {
        self.truth.get_or_init(|| [self.intern("FALSE"), self.intern("TRUE")])[b as usize]
    }

    /// CLIPS's truth: every value but the symbol `FALSE` (and the IR's `false`) is true.
    pub fn truthy(&self, v: &Value) -> bool {
        match v {
            Value::Bool(b) => *b,
            Value::Symbol(s) => *s != self.truth(false),
            _ => true,
        }
    }
}

/// A value. Equality, hashing and ordering are total: floats compare by their IEEE total order
/// (so `NaN == NaN` and `-0.0 != 0.0`), which makes values usable as hash-join keys.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Value {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(Arc<str>),
    Symbol(Symbol),
    /// A variant of an enum: the enum and the variant's index.
    Enum(EnumId, u16),
    Vec3([f64; 3]),
    /// A multifield (CLIPS): a sequence of single values.
    Multi(Arc<[Value]>),
    /// A fact's address: the engine's opaque handle and the fact's time tag when it was taken.
    Fact(u64, u64),
}

impl Value {
    /// The zero value of a type: what a slot holds when its template gives no default.
    pub fn zero(ty: Type, symbols: &Symbols) -> Value {
        match ty {
            Type::Int => Value::Int(0),
            Type::Float => Value::Float(0.0),
            Type::Bool => Value::Bool(false),
            Type::Str => Value::Str(Arc::from("")),
            Type::Symbol => Value::Symbol(symbols.intern("nil")),
            Type::Enum(e) => Value::Enum(e, 0),
            Type::Vec3 => Value::Vec3([0.0; 3]),
            Type::Any => Value::Symbol(symbols.intern("nil")),
            Type::Multi | Type::Fact => Value::Multi(Arc::from([])),
        }
    }

    /// The value's type.
    pub fn ty(&self) -> Type {
        match self {
            Value::Int(_) => Type::Int,
            Value::Float(_) => Type::Float,
            Value::Bool(_) => Type::Bool,
            Value::Str(_) => Type::Str,
            Value::Symbol(_) => Type::Symbol,
            Value::Enum(e, _) => Type::Enum(*e),
            Value::Vec3(_) => Type::Vec3,
            Value::Multi(_) => Type::Multi,
            Value::Fact(..) => Type::Fact,
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// Ints and floats as a float; `None` for anything else.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            _ => None,
        }
    }

    fn rank(&self) -> u8 {
        match self {
            Value::Int(_) => 0,
            Value::Float(_) => 1,
            Value::Bool(_) => 2,
            Value::Str(_) => 3,
            Value::Symbol(_) => 4,
            Value::Enum(..) => 5,
            Value::Vec3(_) => 6,
            Value::Multi(_) => 7,
            Value::Fact(..) => 8,
        }
    }

    /// Renders the value as the language writes it, naming symbols and enum variants.
    pub fn display<'a>(&'a self, names: &'a dyn ValueNames) -> DisplayValue<'a> {
        DisplayValue { value: self, names }
    }
}

impl PartialEq for Value {
    #[inline]
    fn eq(&self, other: &Value) -> bool {
        // The common cases without the call into `cmp` (same answers: `cmp` compares these
        // as plain integers).
        match (self, other) {
            (Value::Int(a), Value::Int(b)) => a == b,
            (Value::Symbol(a), Value::Symbol(b)) => a == b,
            _ => self.cmp(other) == std::cmp::Ordering::Equal,
        }
    }
}

impl Eq for Value {}

impl PartialOrd for Value {
    fn partial_cmp(&self, other: &Value) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Value {
    /// Values of one type in their natural order (floats by IEEE total order, symbols by
    /// interning order); values of different types by type.
    fn cmp(&self, other: &Value) -> std::cmp::Ordering {
        use Value::*;
        match (self, other) {
            (Int(a), Int(b)) => a.cmp(b),
            (Float(a), Float(b)) => a.total_cmp(b),
            (Bool(a), Bool(b)) => a.cmp(b),
            (Str(a), Str(b)) => a.cmp(b),
            (Symbol(a), Symbol(b)) => a.cmp(b),
            (Enum(e, a), Enum(f, b)) => (e, a).cmp(&(f, b)),
            (Vec3(a), Vec3(b)) => a
                .iter()
                .zip(b)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal),
            (Multi(a), Multi(b)) => a.cmp(b),
            (Fact(a, _), Fact(b, _)) => a.cmp(b),
            _ => self.rank().cmp(&other.rank()),
        }
    }
}

impl Hash for Value {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.rank().hash(state);
        match self {
            Value::Int(i) => i.hash(state),
            Value::Float(f) => f.to_bits().hash(state),
            Value::Bool(b) => b.hash(state),
            Value::Str(s) => s.hash(state),
            Value::Symbol(s) => s.hash(state),
            Value::Enum(e, v) => (e, v).hash(state),
            Value::Vec3(v) => v.iter().for_each(|c| c.to_bits().hash(state)),
            Value::Multi(items) => items.hash(state),
            Value::Fact(id, _) => id.hash(state),
        }
    }
}

/// What rendering a value needs to know: the names of symbols and enum variants.
pub trait ValueNames {
    fn symbol_name(&self, sym: Symbol) -> &str;
    fn variant_name(&self, e: EnumId, variant: u16) -> &str;
}

impl ValueNames for crate::Program {
    fn symbol_name(&self, sym: Symbol) -> &str {
        self.symbols.name(sym)
    }
    fn variant_name(&self, e: EnumId, variant: u16) -> &str {
        &self.enums[e.index()].variants[variant as usize]
    }
}

pub struct DisplayValue<'a> {
    value: &'a Value,
    names: &'a dyn ValueNames,
}

impl fmt::Display for DisplayValue<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.value {
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x:?}"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Str(s) => write!(f, "{s:?}"),
            Value::Symbol(s) => f.write_str(self.names.symbol_name(*s)),
            Value::Enum(e, v) => f.write_str(self.names.variant_name(*e, *v)),
            Value::Vec3([x, y, z]) => write!(f, "vec({x:?}, {y:?}, {z:?})"),
            Value::Fact(_, tag) => write!(f, "<f-{tag}>"),
            Value::Multi(items) => {
                f.write_str("(")?;
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(" ")?;
                    }
                    write!(f, "{}", item.display(self.names))?;
                }
                f.write_str(")")
            }
        }
    }
}
