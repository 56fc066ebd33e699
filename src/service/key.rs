//! The cache key of a validated problem: every input's bits, in a fixed order.
//!
//! Two problems share a key exactly when they are the same input (with −0 and +0 one heading),
//! so a key names one cold solve. Written by hand because no crate writes the bits of plain
//! `f64` structs without serde on the core's types; every struct is destructured without `..`,
//! so a field added to the core without a place here does not compile.

use crate::model::{
    Closure, Cylinder, JointParams, ModelOptions, OperatingPoint, Problem, Soil, Steer,
    SteeringParams, Terrain, TrackParams, UnitParams, Vehicle,
};

/// Number of 64-bit words of a key.
const WORDS: usize = 49;

/// A problem's key: the bit patterns of all its inputs, and a 64-bit digest of them that is
/// all a hasher sees (a cache hashes a key several times per lookup, and 392 bytes each time
/// was a twentieth of an uncached request; equality still compares every word).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProblemKey {
    words: [u64; WORDS],
    digest: u64,
}

impl std::hash::Hash for ProblemKey {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        state.write_u64(self.digest);
    }
}

/// The fast hasher of the service's caches: keys are the server's own (bits of validated
/// inputs, request bytes behind a size limit), and SipHash's protection against chosen
/// collisions costs more than the rest of a cache lookup (a profile).
pub type FastHash = foldhash::fast::RandomState;

struct Words {
    w: [u64; WORDS],
    n: usize,
}

impl Words {
    fn f(&mut self, x: f64) {
        self.w[self.n] = x.to_bits();
        self.n += 1;
    }
    fn u(&mut self, x: u64) {
        self.w[self.n] = x;
        self.n += 1;
    }
}

/// Destructures `$value` into every field of `$ty` (without `..`: a field added to the core
/// is a compile error here) and writes the fields before the `;` as floats; those after it are
/// bound for the caller.
macro_rules! floats {
    ($k:ident, $ty:ident { $($f:ident),* $(; $($rest:ident),*)? } = $value:expr) => {
        let $ty { $($f,)* $($($rest,)*)? } = $value;
        $( $k.f($f); )*
    };
}

impl ProblemKey {
    /// The key of `p`.
    pub fn of(p: &Problem) -> ProblemKey {
        let mut k = Words {
            w: [0; WORDS],
            n: 0,
        };
        let Problem {
            vehicle,
            terrain,
            operating_point,
            model,
        } = p;
        let Vehicle {
            front,
            rear,
            track,
            joint,
            steering,
        } = vehicle;
        for u in [front, rear] {
            floats!(
                k,
                UnitParams {
                    mass,
                    yaw_inertia,
                    cg_height,
                    cg_lateral_offset,
                    cg_longitudinal_offset,
                    joint_distance
                } = *u
            );
        }
        floats!(
            k,
            TrackParams {
                contact_length,
                width,
                gauge,
                sprocket_radius,
                internal_resistance
            } = *track
        );
        let JointParams {
            height,
            max_articulation,
        } = *joint;
        k.f(height);
        k.f(max_articulation);
        let SteeringParams {
            left,
            right,
            max_pressure,
            anchor_lateral,
            anchor_front,
            anchor_rear,
        } = *steering;
        for c in [left, right] {
            let Cylinder { bore, rod } = c;
            k.f(bore);
            k.f(rod);
        }
        for x in [max_pressure, anchor_lateral, anchor_front, anchor_rear] {
            k.f(x);
        }
        let Terrain { slope, soil } = *terrain;
        k.f(slope);
        floats!(k, Soil { n, kc, kphi, cohesion, friction_angle, shear_modulus, unit_weight,
                          shoe_friction_angle, track_friction; rigid } = soil);
        k.u(u64::from(rigid));
        let OperatingPoint {
            heading,
            steer,
            speed,
            acceleration,
            turn,
        } = *operating_point;
        // −0 and +0 mean the same heading.
        k.f(heading + 0.0);
        let (tag, value) = match steer {
            Steer::Articulation(b) => (0, b),
            Steer::Radius(r) => (1, r),
            Steer::Curvature(c) => (2, c),
        };
        k.u(tag);
        k.f(value);
        k.f(speed);
        k.f(acceleration);
        k.u(turn as u64);
        let ModelOptions {
            closure,
            shear_law,
            bulldozing,
            compaction,
            centripetal,
            joint_load_transfer,
            azimuth_mode,
            sinkage_mode,
        } = *model;
        let (tag, ratios) = match closure {
            Closure::Lock => (0, [0.0; 3]),
            Closure::Diff => (1, [0.0; 3]),
            Closure::Slip => (2, [0.0; 3]),
            Closure::Prescribed(r) => (3, r),
        };
        k.u(tag);
        for x in ratios {
            k.f(x);
        }
        k.u(shear_law as u64
            | u64::from(bulldozing) << 8
            | u64::from(compaction) << 9
            | u64::from(centripetal) << 10
            | u64::from(joint_load_transfer) << 11
            | (azimuth_mode as u64) << 12
            | (sinkage_mode as u64) << 16);
        debug_assert_eq!(k.n, WORDS, "every word of the key is written");
        let mut key = ProblemKey {
            words: k.w,
            digest: 0,
        };
        key.digest = xxhash_rust::xxh3::xxh3_64(&key.bytes());
        key
    }

    /// The key's bytes (for a digest).
    pub fn bytes(&self) -> [u8; WORDS * 8] {
        let mut b = [0u8; WORDS * 8];
        for (chunk, w) in b.chunks_exact_mut(8).zip(self.words) {
            chunk.copy_from_slice(&w.to_le_bytes());
        }
        b
    }

    /// Approximate in-memory size of a key, bytes.
    pub const SIZE: u32 = (WORDS * 8 + 8) as u32;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{AzimuthMode, ShearLaw, SinkageMode, Turn, presets};

    /// Every input moves the key, equal inputs share it, and ±0 headings are one.
    #[test]
    fn every_input_changes_the_key() {
        let p = presets::reference_problem(10.0, 30.0, 20.0);
        let k = ProblemKey::of(&p);
        assert_eq!(ProblemKey::of(&p.clone()), k);
        let mut z = p;
        z.operating_point.heading = 0.0;
        let mut mz = p;
        mz.operating_point.heading = -0.0;
        assert_eq!(ProblemKey::of(&z), ProblemKey::of(&mz));
        let changes: Vec<fn(&mut Problem)> = vec![
            |q| q.vehicle.front.mass += 1.0,
            |q| q.vehicle.front.yaw_inertia += 1.0,
            |q| q.vehicle.front.cg_height += 0.01,
            |q| q.vehicle.front.cg_lateral_offset += 0.01,
            |q| q.vehicle.front.cg_longitudinal_offset += 0.01,
            |q| q.vehicle.front.joint_distance += 0.01,
            |q| q.vehicle.rear.mass += 1.0,
            |q| q.vehicle.rear.yaw_inertia += 1.0,
            |q| q.vehicle.rear.cg_height += 0.01,
            |q| q.vehicle.rear.cg_lateral_offset += 0.01,
            |q| q.vehicle.rear.cg_longitudinal_offset += 0.01,
            |q| q.vehicle.rear.joint_distance += 0.01,
            |q| q.vehicle.track.contact_length += 0.01,
            |q| q.vehicle.track.width += 0.01,
            |q| q.vehicle.track.gauge += 0.01,
            |q| q.vehicle.track.sprocket_radius += 0.01,
            |q| q.vehicle.track.internal_resistance += 0.01,
            |q| q.vehicle.joint.height += 0.01,
            |q| q.vehicle.joint.max_articulation += 0.01,
            |q| q.vehicle.steering.left.bore += 0.001,
            |q| q.vehicle.steering.left.rod += 0.001,
            |q| q.vehicle.steering.right.bore += 0.001,
            |q| q.vehicle.steering.right.rod += 0.001,
            |q| q.vehicle.steering.max_pressure += 1.0,
            |q| q.vehicle.steering.anchor_lateral += 0.01,
            |q| q.vehicle.steering.anchor_front += 0.01,
            |q| q.vehicle.steering.anchor_rear += 0.01,
            |q| q.terrain.slope += 1e-12,
            |q| q.terrain.soil.n += 0.01,
            |q| q.terrain.soil.kc += 1.0,
            |q| q.terrain.soil.kphi += 1.0,
            |q| q.terrain.soil.cohesion += 1.0,
            |q| q.terrain.soil.friction_angle += 0.01,
            |q| q.terrain.soil.shear_modulus += 0.001,
            |q| q.terrain.soil.unit_weight += 1.0,
            |q| q.terrain.soil.shoe_friction_angle += 0.01,
            |q| q.terrain.soil.track_friction += 0.01,
            |q| q.terrain.soil.rigid = !q.terrain.soil.rigid,
            |q| q.operating_point.heading += 1e-12,
            |q| q.operating_point.steer = Steer::Radius(20.0f64.to_radians()),
            |q| q.operating_point.steer = Steer::Curvature(20.0f64.to_radians()),
            |q| q.operating_point.steer = Steer::Articulation(0.3),
            |q| q.operating_point.speed += 0.1,
            |q| q.operating_point.acceleration += 0.1,
            |q| q.operating_point.turn = Turn::Right,
            |q| q.model.closure = Closure::Diff,
            |q| q.model.closure = Closure::Slip,
            |q| q.model.closure = Closure::Prescribed([1.0, 1.0, 1.0]),
            |q| q.model.shear_law = ShearLaw::Fjh,
            |q| q.model.shear_law = ShearLaw::Mcjh,
            |q| q.model.bulldozing = !q.model.bulldozing,
            |q| q.model.compaction = !q.model.compaction,
            |q| q.model.centripetal = !q.model.centripetal,
            |q| q.model.joint_load_transfer = !q.model.joint_load_transfer,
            |q| q.model.azimuth_mode = AzimuthMode::Paper,
            |q| q.model.sinkage_mode = SinkageMode::Local,
        ];
        let mut seen = std::collections::HashSet::new();
        seen.insert(k);
        for (i, change) in changes.iter().enumerate() {
            let mut q = p;
            change(&mut q);
            assert_ne!(q, p, "change {i} changes the problem");
            assert!(
                seen.insert(ProblemKey::of(&q)),
                "change {i} has its own key"
            );
        }
        // Prescribed ratios are in the key.
        let mut a = p;
        a.model.closure = Closure::Prescribed([1.0, 1.0, 1.0]);
        let mut b = p;
        b.model.closure = Closure::Prescribed([1.0, 1.0, 1.01]);
        assert_ne!(ProblemKey::of(&a), ProblemKey::of(&b));
    }
}
