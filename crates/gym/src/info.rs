//! Gymnasium's `info` dict as a typed, ordered map.

use std::collections::BTreeMap;

/// One value of an [`Info`] map.
#[derive(Debug, Clone, PartialEq)]
pub enum InfoValue {
    /// A flag.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A real number.
    Float(f64),
    /// A text.
    Text(String),
    /// A real vector.
    Vector(Vec<f64>),
}

/// Auxiliary diagnostics returned by `reset` and `step` (Gymnasium's `info` dict). Ordered by key
/// so that printing and hashing are deterministic.
pub type Info = BTreeMap<String, InfoValue>;

impl From<bool> for InfoValue {
    fn from(v: bool) -> Self {
        InfoValue::Bool(v)
    }
}
impl From<i64> for InfoValue {
    fn from(v: i64) -> Self {
        InfoValue::Int(v)
    }
}
impl From<f64> for InfoValue {
    fn from(v: f64) -> Self {
        InfoValue::Float(v)
    }
}
impl From<&str> for InfoValue {
    fn from(v: &str) -> Self {
        InfoValue::Text(v.to_owned())
    }
}
impl From<String> for InfoValue {
    fn from(v: String) -> Self {
        InfoValue::Text(v)
    }
}
impl From<Vec<f64>> for InfoValue {
    fn from(v: Vec<f64>) -> Self {
        InfoValue::Vector(v)
    }
}

impl InfoValue {
    /// The flag, if this is a [`InfoValue::Bool`].
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            InfoValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
    /// The number, if this is a [`InfoValue::Float`] or [`InfoValue::Int`].
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            InfoValue::Float(v) => Some(*v),
            InfoValue::Int(v) => Some(*v as f64),
            _ => None,
        }
    }
}
