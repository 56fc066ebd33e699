//! JSON text to a `serde_json::Value`, refusing duplicate object keys.
//!
//! `serde_json` keeps the last of duplicate keys silently, so `{"slope_deg": 5, "slope_deg": 50}`
//! would answer for 50° while a client (or a proxy that checked the first) meant 5°. RFC 8259
//! leaves duplicates undefined; we refuse them with the path of the object. Written by hand
//! because serde_json has no such switch; it is a `DeserializeSeed` that builds the same `Value`
//! serde_json would, so serde_json's own limits (nesting depth, number syntax) still apply. It is
//! on the path of every request, so the path of a value is a chain of borrowed segments, turned
//! into text only for an error.

use std::fmt;

use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Number, Value};

/// Where a value sits: the root, a key of its parent object, or an index of its parent array.
#[derive(Clone, Copy)]
enum Seg<'a> {
    Root,
    Key(&'a str),
    Index(usize),
}

/// Builds a `Value` at a position in the document.
#[derive(Clone, Copy)]
struct Strict<'a> {
    parent: Option<&'a Strict<'a>>,
    seg: Seg<'a>,
}

impl Strict<'_> {
    /// The dotted path (`terrain.soil`, `cells[3]`), empty at the root.
    fn path(&self) -> String {
        let mut out = self.parent.map(Strict::path).unwrap_or_default();
        match self.seg {
            Seg::Root => {}
            Seg::Key(k) if out.is_empty() => out.push_str(k),
            Seg::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
        out
    }
}

impl<'de> DeserializeSeed<'de> for Strict<'_> {
    type Value = Value;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Strict<'_> {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| E::custom(format!("{}: not a finite number", self.path())))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut out = Vec::new();
        loop {
            let child = Strict {
                parent: Some(&self),
                seg: Seg::Index(out.len()),
            };
            match seq.next_element_seed(child)? {
                Some(v) => out.push(v),
                None => return Ok(Value::Array(out)),
            }
        }
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                let at = self.path();
                let at = if at.is_empty() { "the top level" } else { &at };
                return Err(de::Error::custom(format!("duplicate key `{key}` in {at}")));
            }
            let child = Strict {
                parent: Some(&self),
                seg: Seg::Key(&key),
            };
            let v = map.next_value_seed(child)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

/// Parses JSON text into a `Value`, refusing duplicate keys.
pub fn from_slice(text: &[u8]) -> serde_json::Result<Value> {
    let mut d = serde_json::Deserializer::from_slice(text);
    let root = Strict {
        parent: None,
        seg: Seg::Root,
    };
    let v = root.deserialize(&mut d)?;
    d.end()?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_serde_json_without_duplicates_and_refuses_them() {
        let text =
            br#"{"a": [1, -2, 3.5, {"b": null, "c": "x"}], "d": true, "e": 18446744073709551615}"#;
        assert_eq!(
            from_slice(text).unwrap(),
            serde_json::from_slice::<Value>(text).unwrap()
        );
        let e = from_slice(br#"{"terrain": {"slope_deg": 5, "slope_deg": 50}}"#).unwrap_err();
        assert!(
            e.to_string()
                .contains("duplicate key `slope_deg` in terrain"),
            "{e}"
        );
        let e = from_slice(br#"{"cells": [{}, {"a": 1, "a": 2}]}"#).unwrap_err();
        assert!(
            e.to_string().contains("duplicate key `a` in cells[1]"),
            "{e}"
        );
        let e = from_slice(br#"{"a": 1, "a": 1}"#).unwrap_err();
        assert!(e.to_string().contains("the top level"), "{e}");
        assert!(from_slice(b"{} x").is_err(), "trailing characters");
        // serde_json's depth limit still applies.
        let deep = "[".repeat(10_000);
        assert!(from_slice(deep.as_bytes()).is_err());
    }
}
