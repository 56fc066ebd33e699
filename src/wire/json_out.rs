//! Compact JSON text of the service's answers, equal byte for byte to `serde_json::to_vec`'s.
//!
//! Why not serde_json itself: a solve answer is about 200 named numbers, and serde_json
//! writes every struct field name as an arbitrary string: a scan of each byte for escapes and
//! five buffered writes per name (opening quote, text, closing quote, `,` and `:`). In the
//! callgrind profile of an uncached `/v1/solve` that was 43 000 instructions of a request's
//! 349 000, more than the answer's numbers. Field names here are the derive's `&'static str`
//! identifiers, which never need escaping (`tests/openapi.rs` checks every property name of
//! the document), so this writer copies them as they are. sonic-rs, measured on the same
//! kind of answer, was no faster than serde_json (0.98–1.16×). Everything else is written as
//! serde_json writes it: numbers by `itoa` and `zmij` (serde_json's own formatters), strings
//! by serde_json's escaping, non-finite floats as `null`. Any shape this writer does not take
//! (maps with non-string keys, enum variants with data, bytes, chars) is an error, and
//! [`to_vec`] then gives serde_json's text instead, so the output never depends on which of
//! the two wrote it (the tests below hold the two equal).

use serde::ser::{self, Impossible, Serialize};

/// The JSON text of `value` (serde_json's compact form), written into a buffer of `capacity`.
pub fn to_vec<T: Serialize + ?Sized>(
    value: &T,
    capacity: usize,
) -> Result<Vec<u8>, serde_json::Error> {
    let mut out = Vec::with_capacity(capacity);
    extend(&mut out, value)?;
    Ok(out)
}

/// Appends the JSON text of `value` to `out`.
pub fn extend<T: Serialize + ?Sized>(
    out: &mut Vec<u8>,
    value: &T,
) -> Result<(), serde_json::Error> {
    let start = out.len();
    match value.serialize(&mut Writer { out: &mut *out }) {
        Ok(()) => Ok(()),
        Err(Unsupported) => {
            out.truncate(start);
            serde_json::to_writer(&mut *out, value)
        }
    }
}

/// A shape that `Writer` leaves to serde_json.
#[derive(Debug)]
pub struct Unsupported;

impl std::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("shape left to serde_json")
    }
}

impl std::error::Error for Unsupported {}

impl ser::Error for Unsupported {
    fn custom<T: std::fmt::Display>(_msg: T) -> Self {
        Unsupported
    }
}

/// serde's serializer over a byte buffer.
struct Writer<'a> {
    out: &'a mut Vec<u8>,
}

impl Writer<'_> {
    fn string(&mut self, s: &str) -> Result<(), Unsupported> {
        // Values are few (names of statuses, tracks, contacts); serde_json escapes them.
        serde_json::to_writer(&mut *self.out, s).map_err(|_| Unsupported)
    }

    fn float(&mut self, x: f64) {
        if x.is_finite() {
            self.out
                .extend_from_slice(zmij::Buffer::new().format_finite(x).as_bytes());
        } else {
            self.out.extend_from_slice(b"null");
        }
    }

    fn integer<I: itoa::Integer>(&mut self, i: I) {
        self.out
            .extend_from_slice(itoa::Buffer::new().format(i).as_bytes());
    }
}

/// An array or object being written: whether an element was written yet.
struct Compound<'w, 'a> {
    w: &'w mut Writer<'a>,
    first: bool,
}

impl Compound<'_, '_> {
    fn comma(&mut self) {
        if !std::mem::take(&mut self.first) {
            self.w.out.push(b',');
        }
    }

    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Unsupported> {
        self.comma();
        value.serialize(&mut *self.w)
    }

    /// A field name that needs no escaping, then its value.
    fn field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), Unsupported> {
        debug_assert!(
            key.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'),
            "field name {key:?} would need escaping"
        );
        self.comma();
        let out = &mut *self.w.out;
        out.reserve(key.len() + 3);
        out.push(b'"');
        out.extend_from_slice(key.as_bytes());
        out.extend_from_slice(b"\":");
        value.serialize(&mut *self.w)
    }
}

/// The integer methods of [`ser::Serializer`], each written by `itoa`.
macro_rules! integers {
    ($($method:ident: $t:ty),* $(,)?) => {
        $(fn $method(self, v: $t) -> Result<(), Unsupported> {
            self.integer(v);
            Ok(())
        })*
    };
}

impl<'w, 'a> ser::Serializer for &'w mut Writer<'a> {
    type Ok = ();
    type Error = Unsupported;
    type SerializeSeq = Compound<'w, 'a>;
    type SerializeTuple = Compound<'w, 'a>;
    type SerializeTupleStruct = Compound<'w, 'a>;
    type SerializeTupleVariant = Impossible<(), Unsupported>;
    type SerializeMap = Compound<'w, 'a>;
    type SerializeStruct = Compound<'w, 'a>;
    type SerializeStructVariant = Impossible<(), Unsupported>;

    fn serialize_bool(self, v: bool) -> Result<(), Unsupported> {
        self.out
            .extend_from_slice(if v { b"true" } else { b"false" });
        Ok(())
    }
    integers!(
        serialize_i8: i8,
        serialize_i16: i16,
        serialize_i32: i32,
        serialize_i64: i64,
        serialize_u8: u8,
        serialize_u16: u16,
        serialize_u32: u32,
        serialize_u64: u64,
    );
    fn serialize_f32(self, _v: f32) -> Result<(), Unsupported> {
        // serde_json writes an f32 by its own shortest digits; no answer has one.
        Err(Unsupported)
    }
    fn serialize_f64(self, v: f64) -> Result<(), Unsupported> {
        self.float(v);
        Ok(())
    }
    fn serialize_char(self, _v: char) -> Result<(), Unsupported> {
        Err(Unsupported)
    }
    fn serialize_str(self, v: &str) -> Result<(), Unsupported> {
        self.string(v)
    }
    fn serialize_bytes(self, _v: &[u8]) -> Result<(), Unsupported> {
        Err(Unsupported)
    }
    fn serialize_none(self) -> Result<(), Unsupported> {
        self.out.extend_from_slice(b"null");
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Unsupported> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Unsupported> {
        self.serialize_none()
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), Unsupported> {
        self.serialize_none()
    }
    fn serialize_unit_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
    ) -> Result<(), Unsupported> {
        self.string(variant)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<(), Unsupported> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _value: &T,
    ) -> Result<(), Unsupported> {
        Err(Unsupported)
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<Compound<'w, 'a>, Unsupported> {
        self.out.push(b'[');
        Ok(Compound {
            w: self,
            first: true,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Compound<'w, 'a>, Unsupported> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(
        self,
        _name: &'static str,
        len: usize,
    ) -> Result<Compound<'w, 'a>, Unsupported> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeTupleVariant, Unsupported> {
        Err(Unsupported)
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Compound<'w, 'a>, Unsupported> {
        self.out.push(b'{');
        Ok(Compound {
            w: self,
            first: true,
        })
    }
    fn serialize_struct(
        self,
        _name: &'static str,
        len: usize,
    ) -> Result<Compound<'w, 'a>, Unsupported> {
        self.serialize_map(Some(len))
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeStructVariant, Unsupported> {
        Err(Unsupported)
    }
}

impl ser::SerializeSeq for Compound<'_, '_> {
    type Ok = ();
    type Error = Unsupported;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Unsupported> {
        self.element(value)
    }
    fn end(self) -> Result<(), Unsupported> {
        self.w.out.push(b']');
        Ok(())
    }
}

impl ser::SerializeTuple for Compound<'_, '_> {
    type Ok = ();
    type Error = Unsupported;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Unsupported> {
        self.element(value)
    }
    fn end(self) -> Result<(), Unsupported> {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeTupleStruct for Compound<'_, '_> {
    type Ok = ();
    type Error = Unsupported;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Unsupported> {
        self.element(value)
    }
    fn end(self) -> Result<(), Unsupported> {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeMap for Compound<'_, '_> {
    type Ok = ();
    type Error = Unsupported;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Unsupported> {
        // A map's keys are data. A string key is written as serde_json writes a string value
        // (escaped); any other key (serde_json quotes numbers and booleans, and refuses the
        // rest) is left to serde_json.
        self.comma();
        let at = self.w.out.len();
        key.serialize(&mut *self.w)?;
        if self.w.out.get(at) != Some(&b'"') {
            return Err(Unsupported);
        }
        self.w.out.push(b':');
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Unsupported> {
        value.serialize(&mut *self.w)
    }
    fn end(self) -> Result<(), Unsupported> {
        self.w.out.push(b'}');
        Ok(())
    }
}

impl ser::SerializeStruct for Compound<'_, '_> {
    type Ok = ();
    type Error = Unsupported;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), Unsupported> {
        self.field(key, value)
    }
    fn end(self) -> Result<(), Unsupported> {
        ser::SerializeMap::end(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;
    use std::collections::BTreeMap;

    fn same<T: Serialize>(v: &T) {
        let ours = to_vec(v, 0).expect("writes");
        let theirs = serde_json::to_vec(v).expect("writes");
        // Appended after other text, a fallback must not leave a partial value behind.
        let mut after = b"[1,".to_vec();
        extend(&mut after, v).expect("writes");
        assert_eq!(after[3..], theirs[..]);
        assert_eq!(
            String::from_utf8_lossy(&ours),
            String::from_utf8_lossy(&theirs)
        );
    }

    #[derive(Serialize)]
    struct Shapes {
        a: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        skipped: Option<f64>,
        none: Option<f64>,
        ints: (u8, i16, u32, i64, u64, usize),
        floats: Vec<f64>,
        text: &'static str,
        nested: Vec<Inner>,
        empty: Vec<Inner>,
        map: BTreeMap<String, u32>,
        flag: bool,
        unit: (),
        kind: Kind,
        arr: [f64; 3],
    }

    #[derive(Serialize)]
    struct Inner {
        x: f64,
    }

    #[derive(Serialize, PartialEq, Eq, PartialOrd, Ord)]
    #[serde(rename_all = "snake_case")]
    enum Kind {
        FrontLeft,
    }

    #[test]
    fn equals_serde_json_on_every_shape_it_writes() {
        let floats = vec![
            0.0,
            -0.0,
            1.0,
            -1.5,
            1e-7,
            1e20,
            1e21,
            123456789.123,
            f64::MIN_POSITIVE,
            f64::MAX,
            5e-324,
            0.1 + 0.2,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut map = BTreeMap::new();
        map.insert("a\"b\\c\n\u{1}é".to_string(), 7);
        map.insert("plain".to_string(), 8);
        same(&Shapes {
            a: 2.5,
            skipped: None,
            none: None,
            ints: (255, -32768, u32::MAX, i64::MIN, u64::MAX, 12),
            floats,
            text: "quote \" backslash \\ tab \t control \u{7f}\u{1f} unicode ∂",
            nested: vec![Inner { x: 1.0 }, Inner { x: -2.0 }],
            empty: vec![],
            map,
            flag: true,
            unit: (),
            kind: Kind::FrontLeft,
            arr: [1.0, 2.0, 3.0],
        });
    }

    #[derive(Serialize)]
    enum WithData {
        Pair(f64, f64),
    }

    #[test]
    fn shapes_it_does_not_write_are_serde_jsons() {
        // Each of these makes the writer give up part-way; the text must still be complete.
        let mut by_int = BTreeMap::new();
        by_int.insert(3u32, 1.0);
        let mut by_bool = BTreeMap::new();
        by_bool.insert(true, 1.0);
        same(&by_bool);
        let mut by_kind = BTreeMap::new();
        by_kind.insert(Kind::FrontLeft, 1.0);
        same(&by_kind);
        same(&vec![Some(1.0), None]);
        same(&(1.0f32, 2.0f64));
        same(&('c', 1));
        same(&by_int);
        same(&WithData::Pair(1.0, 2.0));
        same(&serde_json::json!({"value": [1, 2.5, "x", null, {"k": true}]}));
    }

    #[test]
    fn solve_answers_equal_serde_jsons() {
        // Both vehicles and models, every soil, slopes up to 30°, eight headings, both turns:
        // feasible answers and infeasible ones (slides, tip-overs), each with its own fields.
        use crate::model::{Turn, presets};
        let mut statuses = std::collections::BTreeSet::new();
        let mut answers = 0;
        for (k, soil) in presets::soil_names().into_iter().enumerate() {
            for (vehicle, model) in [("bv206_class", "paper"), ("compact", "physical")] {
                for slope in [0.0f64, 12.0, 30.0] {
                    for h in 0..8 {
                        let mut p = presets::reference_problem(slope, 45.0 * h as f64, 20.0);
                        p.vehicle = presets::vehicle(vehicle).expect("vehicle preset");
                        p.model = presets::model(model).expect("model preset");
                        p.terrain.soil = presets::soil(soil).expect("soil preset");
                        if (h + k) % 2 == 1 {
                            p.operating_point.turn = Turn::Right;
                        }
                        let Ok(sol) = crate::model::solve(&p) else {
                            continue;
                        };
                        statuses.insert(sol.status.name());
                        same(&crate::wire::response::SolveResponse::from(&sol));
                        answers += 1;
                    }
                }
            }
        }
        assert!(answers >= 200, "{answers} answers compared");
        assert!(statuses.len() >= 2, "only {statuses:?}");
    }
}
