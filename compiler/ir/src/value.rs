//! Types and values of slots, fields, variables and expressions.

use std::collections::HashMap;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::sync::Arc;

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
}

/// An interned symbol: an index into [`Symbols`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Symbol(pub u32);

/// The symbol table. Symbols compare by identity, so that joins on symbol slots hash an integer.
/// Consumers may intern more symbols at run time (facts read from files, for example).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Symbols {
    names: Vec<Arc<str>>,
    #[serde(skip)]
    index: HashMap<Arc<str>, Symbol>,
}

impl PartialEq for Symbols {
    fn eq(&self, other: &Symbols) -> bool {
        self.names == other.names
    }
}

impl Symbols {
    pub fn intern(&mut self, name: &str) -> Symbol {
        if self.index.len() != self.names.len() {
            self.rebuild_index();
        }
        if let Some(&sym) = self.index.get(name) {
            return sym;
        }
        let sym = Symbol(self.names.len() as u32);
        let name: Arc<str> = Arc::from(name);
        self.names.push(name.clone());
        self.index.insert(name, sym);
        sym
    }

    /// The symbol of `name` if it was interned.
    pub fn get(&self, name: &str) -> Option<Symbol> {
        match self.index.get(name) {
            Some(&sym) => Some(sym),
            // After deserialization the index is empty until the first intern.
            None if self.index.len() != self.names.len() => {
                self.names.iter().position(|n| &**n == name).map(|i| Symbol(i as u32))
            }
            None => None,
        }
    }

    pub fn name(&self, sym: Symbol) -> &str {
        &self.names[sym.0 as usize]
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    fn rebuild_index(&mut self) {
        self.index = self.names.iter().enumerate().map(|(i, n)| (n.clone(), Symbol(i as u32))).collect();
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
}

impl Value {
    /// The zero value of a type: what a slot holds when its template gives no default.
    pub fn zero(ty: Type, symbols: &mut Symbols) -> Value {
        match ty {
            Type::Int => Value::Int(0),
            Type::Float => Value::Float(0.0),
            Type::Bool => Value::Bool(false),
            Type::Str => Value::Str(Arc::from("")),
            Type::Symbol => Value::Symbol(symbols.intern("nil")),
            Type::Enum(e) => Value::Enum(e, 0),
            Type::Vec3 => Value::Vec3([0.0; 3]),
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
        }
    }

    /// Renders the value as the language writes it, naming symbols and enum variants.
    pub fn display<'a>(&'a self, names: &'a dyn ValueNames) -> DisplayValue<'a> {
        DisplayValue { value: self, names }
    }
}

impl PartialEq for Value {
    fn eq(&self, other: &Value) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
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
        }
    }
}
