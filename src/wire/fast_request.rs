//! The typed fast path of a SolveRequest: JSON text straight into the request DTO,
//! without the `serde_json::Value` tree, the copy of each preset's tree and the merge patch.
//!
//! It takes the two shapes planners send: a section (`vehicle`, `terrain.soil`, `model`) that is
//! `{ "preset": name }` alone, which is the preset's DTO itself, or a section with every field
//! and no preset. Anything else (a preset with overrides, a `null`, an unknown preset, any
//! error at all) is not decided here: the caller falls back to the general path
//! ([`super::solve::parse_solve_request`]), which gives the merge-patch semantics and the
//! canonical error. So the fast path can only accept what the general path accepts, with the
//! same DTO (tests pin both: every preset and a fuzzed set of bodies).
//!
//! Duplicate keys need no pass of their own here: serde's derived struct visitors refuse a
//! repeated field, and a section visitor refuses anything after its preset.

use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, DeserializeOwned, IntoDeserializer, MapAccess, Visitor};

use super::request::{
    ModelDto, OperatingPointDto, SoilDto, SolveRequestDto, TerrainDto, VehicleDto,
};
use crate::model::presets;

/// A preset-able section: the preset's name alone, or every field.
enum Section<T> {
    Preset(String),
    Full(T),
}

impl<'de, T: DeserializeOwned> Deserialize<'de> for Section<T> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(SectionVisitor(PhantomData))
    }
}

struct SectionVisitor<T>(PhantomData<T>);

impl<'de, T: DeserializeOwned> Visitor<'de> for SectionVisitor<T> {
    type Value = Section<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a section object")
    }

    fn visit_map<M: MapAccess<'de>>(self, mut map: M) -> Result<Self::Value, M::Error> {
        let Some(first) = map.next_key::<String>()? else {
            return T::deserialize(de::value::MapAccessDeserializer::new(map)).map(Section::Full);
        };
        if first == "preset" {
            let name: String = map.next_value()?;
            if map.next_key::<de::IgnoredAny>()?.is_some() {
                return Err(de::Error::custom("a preset with overrides"));
            }
            return Ok(Section::Preset(name));
        }
        let replay = Replay {
            first: Some(first),
            rest: map,
        };
        T::deserialize(de::value::MapAccessDeserializer::new(replay)).map(Section::Full)
    }
}

/// A map whose first key was already read: hands it out again, then the rest.
struct Replay<M> {
    first: Option<String>,
    rest: M,
}

impl<'de, M: MapAccess<'de>> MapAccess<'de> for Replay<M> {
    type Error = M::Error;

    fn next_key_seed<K: de::DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Self::Error> {
        match self.first.take() {
            Some(k) => seed.deserialize(k.into_deserializer()).map(Some),
            None => self.rest.next_key_seed(seed),
        }
    }

    fn next_value_seed<V: de::DeserializeSeed<'de>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, Self::Error> {
        self.rest.next_value_seed(seed)
    }
}

/// The request with its sections as given (the fields of [`SolveRequestDto`]).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FastRequest {
    vehicle: Section<VehicleDto>,
    terrain: FastTerrain,
    operating_point: OperatingPointDto,
    model: Section<ModelDto>,
}

/// [`TerrainDto`] with its soil as given.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FastTerrain {
    // `null` is refused as by the general path.
    #[serde(default, deserialize_with = "crate::wire::input::present")]
    slope_deg: Option<f64>,
    soil: Section<SoilDto>,
}

/// The typed presets, built once per process (the same DTOs the general path serialises into
/// its preset trees).
struct Presets {
    vehicle: Vec<(&'static str, VehicleDto)>,
    soil: Vec<(&'static str, SoilDto)>,
    model: Vec<(&'static str, ModelDto)>,
}

fn presets() -> &'static Presets {
    static ALL: std::sync::OnceLock<Presets> = std::sync::OnceLock::new();
    ALL.get_or_init(|| Presets {
        vehicle: presets::VEHICLE_PRESETS
            .iter()
            .filter_map(|n| Some((*n, VehicleDto::from(&presets::vehicle(n)?))))
            .collect(),
        soil: presets::soil_names()
            .into_iter()
            .filter_map(|n| Some((n, SoilDto::from(&presets::soil(n)?))))
            .collect(),
        model: presets::MODEL_PRESETS
            .iter()
            .filter_map(|n| Some((*n, ModelDto::from(&presets::model(n)?))))
            .collect(),
    })
}

fn find<T: Copy>(table: &[(&'static str, T)], name: &str) -> Option<T> {
    table.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

fn resolve<T: Copy>(s: Section<T>, table: &[(&'static str, T)]) -> Option<T> {
    match s {
        Section::Full(t) => Some(t),
        Section::Preset(name) => find(table, &name),
    }
}

/// The vehicle preset's DTO (what the general path merges a `{ "preset": name }` into).
pub fn vehicle_preset(name: &str) -> Option<VehicleDto> {
    find(&presets().vehicle, name)
}

/// The soil preset's DTO.
pub fn soil_preset(name: &str) -> Option<SoilDto> {
    find(&presets().soil, name)
}

/// The model preset's DTO.
pub fn model_preset(name: &str) -> Option<ModelDto> {
    find(&presets().model, name)
}

/// The request DTO when the body has one of the fast path's shapes; `None` means "take the
/// general path" (never "invalid").
pub fn solve_request_dto(text: &[u8]) -> Option<SolveRequestDto> {
    let mut de = serde_json::Deserializer::from_slice(text);
    let r = FastRequest::deserialize(&mut de).ok()?;
    de.end().ok()?;
    let p = presets();
    Some(SolveRequestDto {
        vehicle: resolve(r.vehicle, &p.vehicle)?,
        terrain: TerrainDto {
            slope_deg: r.terrain.slope_deg,
            soil: resolve(r.terrain.soil, &p.soil)?,
        },
        operating_point: r.operating_point,
        model: resolve(r.model, &p.model)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::request::{SolveRequestDto, parse_json};
    use serde_json::{Value, json};

    fn general(text: &[u8]) -> Option<SolveRequestDto> {
        SolveRequestDto::from_value(parse_json(text).ok()?).ok()
    }

    /// Every preset of every kind, alone, is the general path's merged DTO.
    #[test]
    fn presets_alone_are_the_merged_presets() {
        let p = presets();
        assert!(!p.vehicle.is_empty() && !p.soil.is_empty() && !p.model.is_empty());
        for (v, _) in &p.vehicle {
            for (s, _) in &p.soil {
                for (m, _) in &p.model {
                    let body = json!({
                        "vehicle": { "preset": v },
                        "terrain": { "slope_deg": 12.5, "soil": { "preset": s } },
                        "operating_point": { "heading_deg": 30, "articulation_deg": 20 },
                        "model": { "preset": m },
                    })
                    .to_string();
                    let fast = solve_request_dto(body.as_bytes());
                    assert!(fast.is_some(), "{v}/{s}/{m} takes the fast path");
                    assert_eq!(fast, general(body.as_bytes()), "{v}/{s}/{m}");
                }
            }
        }
    }

    /// Full sections without a preset are taken as they are, in any key order.
    #[test]
    fn full_sections_are_taken_as_given() {
        let mut v = serde_json::to_value(general(
            json!({
                "vehicle": { "preset": "bv206_class" },
                "terrain": { "slope_deg": 12.5, "soil": { "preset": "dry_sand" } },
                "operating_point": { "heading_deg": 30, "radius_m": 20 },
                "model": { "preset": "physical" },
            })
            .to_string()
            .as_bytes(),
        ))
        .unwrap();
        v["vehicle"]["front"]["mass_kg"] = json!(3100.0);
        let body = v.to_string();
        let fast = solve_request_dto(body.as_bytes()).expect("full sections take the fast path");
        assert_eq!(fast.vehicle.front.mass_kg, 3100.0);
        assert_eq!(Some(fast), general(body.as_bytes()));
    }

    /// Shapes the fast path leaves to the general path: overrides, nulls, unknown presets,
    /// duplicate keys (also inside a preset section), trailing text, syntax errors.
    #[test]
    fn other_shapes_take_the_general_path() {
        let base = json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "slope_deg": 12.5, "soil": { "preset": "dry_sand" } },
            "operating_point": { "heading_deg": 30, "articulation_deg": 20 },
            "model": { "preset": "paper" },
        });
        let with = |f: fn(&mut Value)| {
            let mut v = base.clone();
            f(&mut v);
            v.to_string()
        };
        let bodies = [
            with(|v| v["vehicle"]["front"] = json!({ "mass_kg": 3100 })),
            with(|v| v["model"]["sinkage_mode"] = Value::Null),
            with(|v| v["model"]["preset"] = json!("nope")),
            with(|v| v["terrain"]["soil"]["preset"] = json!(5)),
            r#"{"vehicle":{"preset":"bv206_class","preset":"bv206_class"},"terrain":{"slope_deg":5,"soil":{"preset":"dry_sand"}},"operating_point":{"heading_deg":30,"articulation_deg":20},"model":{"preset":"paper"}}"#.to_string(),
            r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":5,"slope_deg":50,"soil":{"preset":"dry_sand"}},"operating_point":{"heading_deg":30,"articulation_deg":20},"model":{"preset":"paper"}}"#.to_string(),
            format!("{} x", base),
            "{".to_string(),
        ];
        for b in &bodies {
            assert_eq!(solve_request_dto(b.as_bytes()), None, "{b}");
        }
        // The first three are valid requests: the general path answers them.
        assert!(general(bodies[0].as_bytes()).is_some());
        assert!(general(bodies[1].as_bytes()).is_some());
    }

    /// Whatever the body, the fast path never accepts what the general path refuses and never
    /// gives another DTO: bodies made by mutating a valid one (deleted, retyped, nulled and
    /// duplicated fields, renamed keys), 4 000 of them.
    #[test]
    fn fast_path_agrees_with_the_general_path_on_mutated_bodies() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        let full = serde_json::to_value(general(
            json!({
                "vehicle": { "preset": "bv206_class" },
                "terrain": { "slope_deg": 12.5, "soil": { "preset": "dry_sand" } },
                "operating_point": { "heading_deg": 30, "articulation_deg": 20 },
                "model": { "preset": "physical" },
            })
            .to_string()
            .as_bytes(),
        ))
        .unwrap();
        let short = json!({
            "vehicle": { "preset": "bv206_class" },
            "terrain": { "slope_deg": 12.5, "soil": { "preset": "dry_sand" } },
            "operating_point": { "heading_deg": 30, "articulation_deg": 20 },
            "model": { "preset": "paper" },
        });
        let (mut fast_taken, mut checked) = (0, 0);
        for i in 0..4000 {
            let mut v = if i % 2 == 0 {
                full.clone()
            } else {
                short.clone()
            };
            let n = rng.random_range(0..3);
            for _ in 0..n {
                mutate(&mut v, &mut rng);
            }
            let text = v.to_string();
            let fast = solve_request_dto(text.as_bytes());
            if fast.is_some() {
                fast_taken += 1;
                assert_eq!(fast, general(text.as_bytes()), "{text}");
            }
            checked += 1;
        }
        assert_eq!(checked, 4000);
        assert!(
            fast_taken > 500,
            "the fast path was taken {fast_taken} times"
        );
    }

    fn mutate(v: &mut Value, rng: &mut rand::rngs::StdRng) {
        use rand::Rng;
        // Walk to a random object.
        let mut cur = v;
        loop {
            let Value::Object(m) = cur else { return };
            let keys: Vec<String> = m.keys().cloned().collect();
            if keys.is_empty() {
                return;
            }
            let k = keys[rng.random_range(0..keys.len())].clone();
            let child_is_obj = m[&k].is_object();
            if child_is_obj && rng.random_bool(0.6) {
                cur = m.get_mut(&k).unwrap();
                continue;
            }
            match rng.random_range(0..6) {
                0 => {
                    m.remove(&k);
                }
                1 => {
                    m.insert(k, Value::Null);
                }
                2 => {
                    m.insert(k, json!("text"));
                }
                3 => {
                    m.insert(format!("{k}_x"), json!(1));
                }
                4 => {
                    m.insert("preset".into(), json!("bv206_class"));
                }
                _ => {
                    m.insert(k, json!(rng.random_range(-5.0..5.0)));
                }
            }
            return;
        }
    }
}
