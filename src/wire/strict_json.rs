//! JSON text to a `serde_json::Value`, refusing duplicate object keys (issue 10).
//!
//! `serde_json` keeps the last of duplicate keys silently, so `{"slope_deg": 5, "slope_deg": 50}`
//! would answer for 50° while a client (or a proxy that checked the first) meant 5°. RFC 8259
//! leaves duplicates undefined; we refuse them with the path of the object. Written by hand
//! because serde_json has no such switch; it is a `DeserializeSeed` that builds the same `Value`
//! serde_json would, so serde_json's own limits (nesting depth, number syntax) still apply.

use std::collections::HashSet;
use std::fmt;

use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Number, Value};

/// Builds a `Value` at `path` (a dotted JSON path, `$` at the root).
struct Strict(String);

impl Strict {
    fn child(&self, key: &str) -> Strict {
        if self.0.is_empty() {
            Strict(key.to_string())
        } else {
            Strict(format!("{}.{key}", self.0))
        }
    }
}

impl<'de> DeserializeSeed<'de> for Strict {
    type Value = Value;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Strict {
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
            .ok_or_else(|| E::custom(format!("{}: not a finite number", self.0)))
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
        while let Some(v) = seq.next_element_seed(Strict(format!("{}[{}]", self.0, out.len())))? {
            out.push(v);
        }
        Ok(Value::Array(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out = Map::new();
        let mut seen = HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !seen.insert(key.clone()) {
                let at = if self.0.is_empty() {
                    "the top level"
                } else {
                    &self.0
                };
                return Err(de::Error::custom(format!("duplicate key `{key}` in {at}")));
            }
            let v = map.next_value_seed(self.child(&key))?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

/// Parses JSON text into a `Value`, refusing duplicate keys.
pub fn from_slice(text: &[u8]) -> serde_json::Result<Value> {
    let mut d = serde_json::Deserializer::from_slice(text);
    let v = Strict(String::new()).deserialize(&mut d)?;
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
        let e = from_slice(br#"{"a": 1, "a": 1}"#).unwrap_err();
        assert!(e.to_string().contains("the top level"), "{e}");
        assert!(from_slice(b"{} x").is_err(), "trailing characters");
        // serde_json's depth limit still applies.
        let deep = "[".repeat(10_000);
        assert!(from_slice(deep.as_bytes()).is_err());
    }
}
