//! What a request may send for `vehicle`, `terrain.soil` and `model` (docs/api.md "Presets"):
//! the name of a preset and overrides, or every field. The preset is the base and the request's
//! object is an RFC 7396 merge patch over it, here on typed values: each field of an input is
//! absent (keep the base's), `null` (remove it, so a required field is then missing and a
//! defaulted one takes its default) or a value (nested objects merge field by field; a value
//! that is not an object replaces the base's). Without a preset the patch merges onto nothing,
//! so every required field must be given.
//!
//! Both transports build these values: HTTP by deserialising the JSON tree, gRPC from the
//! protobuf messages directly ([`crate::api::grpc`]); the merge and the errors are the same.

use serde::{Deserialize, Deserializer};

use super::error::ServiceError;
use super::fast_request::{model_preset, soil_preset, vehicle_preset};
use super::request::{
    AzimuthDto, ClosureDto, JointDto, ModelDto, ShearLawDto, SinkageDto, SoilDto, SteeringDto,
    TrackDto, UnitDto, VehicleDto, preset_names,
};

/// One field of a merge patch (RFC 7396): absent, `null`, or a value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Patch<T> {
    /// Absent: the base's value stays.
    #[default]
    Keep,
    /// `null`: the base's value is removed.
    Remove,
    /// A value: merged onto the base's (objects) or replacing it (everything else).
    Set(T),
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Patch<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match Option::<T>::deserialize(d)? {
            None => Patch::Remove,
            Some(x) => Patch::Set(x),
        })
    }
}

impl<T> From<Option<T>> for Patch<T> {
    /// A protobuf `optional` field: set, or absent (protobuf has no `null`).
    fn from(x: Option<T>) -> Self {
        x.map_or(Patch::Keep, Patch::Set)
    }
}

/// A member that may be absent (with `#[serde(default)]`: `None`) but not `null`: the preset's
/// name, a given slope. The OpenAPI document says so, and `null` there would mean nothing.
pub(crate) fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

/// A patch that merges onto a value of type `Full`.
pub trait Merge {
    /// What the patch merges onto.
    type Full: Clone;
    /// The patch merged onto `base` (`None`: onto nothing); errors name fields under `at`.
    fn merge(self, base: Option<&Self::Full>, at: &str) -> Result<Self::Full, ServiceError>;
}

impl<T: Merge> Patch<T> {
    /// The merged value, `None` when the field ends up absent.
    pub fn resolve(
        self,
        base: Option<&T::Full>,
        at: &str,
    ) -> Result<Option<T::Full>, ServiceError> {
        match self {
            Patch::Keep => Ok(base.cloned()),
            Patch::Remove => Ok(None),
            Patch::Set(p) => p.merge(base, at).map(Some),
        }
    }
}

/// Values that a patch replaces whole (numbers, flags, names, arrays: RFC 7396).
macro_rules! replaced_whole {
    ($($t:ty),* $(,)?) => {
        $(impl Merge for $t {
            type Full = $t;
            fn merge(self, _: Option<&$t>, _: &str) -> Result<$t, ServiceError> {
                Ok(self)
            }
        })*
    };
}

replaced_whole!(
    f64,
    bool,
    [f64; 3],
    ClosureDto,
    ShearLawDto,
    AzimuthDto,
    SinkageDto
);

fn path(at: &str, field: &str) -> String {
    if at.is_empty() {
        field.to_string()
    } else {
        format!("{at}.{field}")
    }
}

/// The error of a field that is absent after the merge (the same words serde uses).
pub(crate) fn missing(at: &str, field: &str) -> ServiceError {
    ServiceError::field(at, format!("missing field `{field}`"))
}

/// One field of a merged struct: `required` (missing is an error), `defaulted` (missing takes
/// the type's default) or `optional` (the full struct holds an `Option`).
macro_rules! merged {
    (required, $patch:expr, $base:expr, $at:expr, $f:ident) => {
        $patch
            .resolve($base.map(|b| &b.$f), &path($at, stringify!($f)))?
            .ok_or_else(|| missing($at, stringify!($f)))?
    };
    (defaulted, $patch:expr, $base:expr, $at:expr, $f:ident) => {
        $patch
            .resolve($base.map(|b| &b.$f), &path($at, stringify!($f)))?
            .unwrap_or_default()
    };
    (optional, $patch:expr, $base:expr, $at:expr, $f:ident) => {
        $patch.resolve(
            $base.and_then(|b| b.$f.as_ref()),
            &path($at, stringify!($f)),
        )?
    };
}

/// An input struct: every field of `$full` as a [`Patch`] (plus `preset` where the section
/// names one, which the merge does not read), and its [`Merge`] onto `$full`. Fields come in
/// groups of one kind: `required` (missing after the merge is an error), `defaulted` (missing
/// takes the type's default) or `optional` (`$full` holds an `Option`).
macro_rules! input {
    (
        $(#[$meta:meta])*
        $input:ident => $full:ident $(, $preset:ident)? {
            $($how:ident $p:ty : $($f:ident),+ ;)+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Default, PartialEq, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $input {
            $(
                /// The preset to start from; without one every required field is needed.
                #[serde(deserialize_with = "present")]
                pub $preset: Option<String>,
            )?
            $($(
                #[allow(missing_docs)]
                pub $f: Patch<$p>,
            )+)+
        }

        impl Merge for $input {
            type Full = $full;
            fn merge(self, base: Option<&$full>, at: &str) -> Result<$full, ServiceError> {
                Ok($full {
                    $($($f: merged!($how, self.$f, base, at, $f),)+)+
                })
            }
        }
    };
}

input! {
    /// `vehicle.front` / `vehicle.rear` as a request gives it.
    UnitInput => UnitDto {
        required f64: mass_kg, yaw_inertia_kg_m2, cg_height_m, cg_lateral_offset_m,
            cg_longitudinal_offset_m, joint_distance_m;
    }
}

input! {
    /// `vehicle.track` as a request gives it.
    TrackInput => TrackDto {
        required f64: contact_length_m, width_m, gauge_m, sprocket_radius_m,
            internal_resistance_coefficient;
    }
}

input! {
    /// `vehicle.joint` as a request gives it.
    JointInput => JointDto {
        required f64: height_m, max_articulation_deg;
    }
}

input! {
    /// `vehicle.steering` as a request gives it.
    SteeringInput => SteeringDto {
        required f64: bore_m, rod_m, max_pressure_pa, anchor_lateral_m, anchor_front_m,
            anchor_rear_m;
    }
}

input! {
    /// `vehicle` as a request gives it: a preset's name and overrides, or every field.
    VehicleInput => VehicleDto, preset {
        required UnitInput: front, rear;
        required TrackInput: track;
        required JointInput: joint;
        required SteeringInput: steering;
    }
}

input! {
    /// `terrain.soil` (or a map's `soil`) as a request gives it.
    SoilInput => SoilDto, preset {
        required f64: n, kc, kphi, cohesion_pa, friction_angle_deg, shear_modulus_m,
            unit_weight_n_per_m3, shoe_friction_angle_deg, track_friction_coefficient;
        required bool: rigid;
    }
}

input! {
    /// `model` as a request gives it.
    ModelInput => ModelDto, preset {
        required ClosureDto: closure;
        required ShearLawDto: shear_law;
        required bool: bulldozing, compaction, centripetal, joint_load_transfer;
        required AzimuthDto: azimuth_mode;
        defaulted SinkageDto: sinkage_mode;
        optional [f64; 3]: prescribed_ratios;
    }
}

/// The named preset of `kind` at `at.preset`, or the error that lists the known ones.
fn preset<T>(
    kind: &str,
    name: Option<&str>,
    at: &str,
    find: fn(&str) -> Option<T>,
) -> Result<Option<T>, ServiceError> {
    let Some(name) = name else {
        return Ok(None);
    };
    find(name).map(Some).ok_or_else(|| {
        ServiceError::field(
            path(at, "preset"),
            format!(
                "unknown {kind} preset `{name}`; known: {}",
                preset_names(kind).join(", ")
            ),
        )
    })
}

impl VehicleInput {
    /// The vehicle: the preset (if named) with the overrides merged; errors name `at.…`.
    pub fn resolve(self, at: &str) -> Result<VehicleDto, ServiceError> {
        let base = preset("vehicle", self.preset.as_deref(), at, vehicle_preset)?;
        self.merge(base.as_ref(), at)
    }
}

impl SoilInput {
    /// The soil: the preset (if named) with the overrides merged; errors name `at.…`.
    pub fn resolve(self, at: &str) -> Result<SoilDto, ServiceError> {
        let base = preset("soil", self.preset.as_deref(), at, soil_preset)?;
        self.merge(base.as_ref(), at)
    }
}

impl ModelInput {
    /// The model switches: the preset (if named) with the overrides merged; errors name `at.…`.
    pub fn resolve(self, at: &str) -> Result<ModelDto, ServiceError> {
        let base = preset("model", self.preset.as_deref(), at, model_preset)?;
        self.merge(base.as_ref(), at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::request::typed;
    use serde_json::json;

    fn vehicle(v: serde_json::Value) -> Result<VehicleDto, ServiceError> {
        typed::<VehicleInput>(v)?.resolve("vehicle")
    }

    #[test]
    fn a_preset_alone_is_the_preset() {
        for name in preset_names("vehicle") {
            assert_eq!(
                vehicle(json!({ "preset": name })).unwrap(),
                vehicle_preset(name).unwrap()
            );
        }
    }

    #[test]
    fn an_override_changes_that_field_only() {
        let base = vehicle_preset("bv206_class").unwrap();
        let got =
            vehicle(json!({ "preset": "bv206_class", "front": { "mass_kg": 3111.0 } })).unwrap();
        let mut want = base;
        want.front.mass_kg = 3111.0;
        assert_eq!(got, want);
        assert_ne!(base.front.mass_kg, 3111.0);
    }

    #[test]
    fn null_removes_a_field_of_the_preset() {
        let e =
            vehicle(json!({ "preset": "bv206_class", "front": { "mass_kg": null } })).unwrap_err();
        assert_eq!(e.violations[0].field, "vehicle.front");
        assert_eq!(e.violations[0].reason, "missing field `mass_kg`");
        let e = vehicle(json!({ "preset": "bv206_class", "joint": null })).unwrap_err();
        assert_eq!(e.violations[0].field, "vehicle");
        assert_eq!(e.violations[0].reason, "missing field `joint`");
    }

    #[test]
    fn null_restores_a_defaulted_field() {
        let m = typed::<ModelInput>(json!({ "preset": "physical", "sinkage_mode": "local" }))
            .unwrap()
            .resolve("model")
            .unwrap();
        assert_eq!(m.sinkage_mode, SinkageDto::Local);
        let m = typed::<ModelInput>(json!({ "preset": "physical", "sinkage_mode": null }))
            .unwrap()
            .resolve("model")
            .unwrap();
        assert_eq!(m.sinkage_mode, SinkageDto::Mean);
    }

    #[test]
    fn without_a_preset_every_required_field_is_needed() {
        let full = serde_json::to_value(vehicle_preset("bv206_class").unwrap()).unwrap();
        assert_eq!(
            vehicle(full.clone()).unwrap(),
            vehicle_preset("bv206_class").unwrap()
        );
        let mut short = full;
        short["steering"].as_object_mut().unwrap().remove("rod_m");
        let e = vehicle(short).unwrap_err();
        assert_eq!(e.violations[0].field, "vehicle.steering");
        assert_eq!(e.violations[0].reason, "missing field `rod_m`");
    }

    #[test]
    fn unknown_presets_and_fields_are_named() {
        // `null` is not a preset (the document says a string): refused, not "no preset".
        let e = vehicle(json!({ "preset": null, "front": { "mass_kg": 1.0 } })).unwrap_err();
        assert_eq!(e.violations[0].field, "preset");
        let e = vehicle(json!({ "preset": "tank" })).unwrap_err();
        assert_eq!(e.violations[0].field, "vehicle.preset");
        assert!(e.violations[0].reason.contains("bv206_class"), "{e:?}");
        let e = vehicle(json!({ "preset": "bv206_class", "front": { "mass": 1.0 } })).unwrap_err();
        assert_eq!(e.violations[0].field, "front.mass");
        let e = typed::<SoilInput>(json!({ "preset": "dry_sand", "n": "x" })).unwrap_err();
        assert_eq!(e.violations[0].field, "n");
    }

    /// The typed merge is RFC 7396, with json-patch's merge as the reference: 2 100 drawn
    /// patches over every preset of each kind (and, one in six, over nothing: every field
    /// given), with fields changed, set to `null` and nested objects replaced, give the same
    /// merged value, or both fail naming the same field.
    #[test]
    fn the_typed_merge_is_rfc_7396() {
        use rand::{Rng, SeedableRng};
        use serde_json::Value;
        /// Changes some fields of `patch` (a copy of `full`'s shape), at most one of them in a
        /// way that may break the merge (`null`, or an object replaced by a number).
        fn mutate(rng: &mut rand::rngs::StdRng, full: &Value, patch: &mut Value, broke: &mut bool) {
            let (Value::Object(f), Value::Object(p)) = (full, patch) else {
                return;
            };
            for (k, v) in f {
                if rng.random_bool(0.6) {
                    continue;
                }
                match v {
                    Value::Object(_) if rng.random_bool(0.8) => {
                        let mut sub = p.get(k).cloned().unwrap_or_else(|| json!({}));
                        mutate(rng, v, &mut sub, broke);
                        p.insert(k.clone(), sub);
                    }
                    _ if !*broke && rng.random_bool(0.15) => {
                        *broke = true;
                        let x = if v.is_object() && rng.random_bool(0.5) {
                            json!(3)
                        } else {
                            Value::Null
                        };
                        p.insert(k.clone(), x);
                    }
                    Value::Number(n) => {
                        let x = n.as_f64().unwrap_or(1.0) * rng.random_range(0.9..1.1);
                        p.insert(k.clone(), json!(x));
                    }
                    Value::Bool(b) => {
                        p.insert(k.clone(), json!(!b));
                    }
                    Value::Array(a) => {
                        p.insert(k.clone(), Value::Array(a.clone()));
                    }
                    other => {
                        p.insert(k.clone(), other.clone());
                    }
                }
            }
        }
        fn ours(kind: &str, patch: Value) -> Result<Value, String> {
            let field = |e: ServiceError| e.violations[0].field.clone();
            let v = match kind {
                "vehicle" => typed::<VehicleInput>(patch)
                    .and_then(|i| i.resolve(""))
                    .map(|d| serde_json::to_value(d).unwrap()),
                "soil" => typed::<SoilInput>(patch)
                    .and_then(|i| i.resolve(""))
                    .map(|d| serde_json::to_value(d).unwrap()),
                _ => typed::<ModelInput>(patch)
                    .and_then(|i| i.resolve(""))
                    .map(|d| serde_json::to_value(d).unwrap()),
            };
            v.map_err(field)
        }
        fn reference(kind: &str, mut base: Value, mut patch: Value) -> Result<Value, String> {
            patch.as_object_mut().unwrap().remove("preset");
            json_patch::merge(&mut base, &patch);
            let field = |e: ServiceError| e.violations[0].field.clone();
            match kind {
                "vehicle" => typed::<VehicleDto>(base).map(|d| serde_json::to_value(d).unwrap()),
                "soil" => typed::<SoilDto>(base).map(|d| serde_json::to_value(d).unwrap()),
                _ => typed::<ModelDto>(base).map(|d| serde_json::to_value(d).unwrap()),
            }
            .map_err(field)
        }
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let (mut merged, mut refused) = (0, 0);
        for kind in ["vehicle", "soil", "model"] {
            let names = preset_names(kind);
            for _ in 0..700 {
                let name = names[rng.random_range(0..names.len())];
                let full = crate::wire::request::preset_json(kind, name).unwrap();
                let over_preset = rng.random_ratio(5, 6);
                let mut patch = if over_preset {
                    json!({ "preset": name })
                } else {
                    full.clone()
                };
                let mut broke = false;
                mutate(&mut rng, &full, &mut patch, &mut broke);
                let base = if over_preset {
                    full.clone()
                } else {
                    Value::Null
                };
                match (
                    ours(kind, patch.clone()),
                    reference(kind, base, patch.clone()),
                ) {
                    (Ok(a), Ok(b)) => {
                        assert_eq!(a, b, "{kind} {patch}");
                        merged += 1;
                    }
                    (Err(a), Err(b)) => {
                        assert_eq!(a, b, "{kind} {patch}");
                        refused += 1;
                    }
                    (a, b) => panic!("{kind} {patch}: ours {a:?}, reference {b:?}"),
                }
            }
        }
        assert!(
            merged > 1000 && refused > 100,
            "{merged} merged, {refused} refused"
        );
    }
}
