//! Frames and steady-turn kinematics (model §2), canonical left turn.

/// 2-D rotation `Rz(β)` applied to `v`: unit-1 components → unit-2 components (model §2.3).
#[inline]
pub fn rot(beta: f64, v: [f64; 2]) -> [f64; 2] {
    rot_by(beta.sin_cos(), v)
}

/// [`rot`] with `(sin β, cos β)` given.
#[inline]
pub fn rot_by((s, c): (f64, f64), v: [f64; 2]) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Turning-centre coordinates in the rear unit from those in the front unit, (G1):
/// `X_2 = X_1 cos β − (Y_1 + l1) sin β`, `Y_2 = l2 + X_1 sin β + (Y_1 + l1) cos β`. m.
#[inline]
pub fn rear_centre(x1: f64, y1: f64, beta: f64, l1: f64, l2: f64) -> (f64, f64) {
    let (s, c) = beta.sin_cos();
    (x1 * c - (y1 + l1) * s, l2 + x1 * s + (y1 + l1) * c)
}

/// Kinematic (no-skid) front-unit radius at articulation `β`, (G2), m.
pub fn kinematic_radius(beta: f64, l1: f64, l2: f64) -> f64 {
    (l1 * beta.cos() + l2) / beta.sin()
}

/// Kinematic rear-unit radius at articulation `β`, (G2), m.
pub fn kinematic_rear_radius(beta: f64, l1: f64, l2: f64) -> f64 {
    (l1 + l2 * beta.cos()) / beta.sin()
}

/// Kinematic articulation angle for front-unit radius `R_1`, (G3), rad. `None` when no no-skid
/// configuration exists: the rear arm `l2` reaches at least as far as the turning centre is
/// from the joint (`l2 ≥ sqrt(R_1² + l1²)`), where (G3) would need `β ≥ 90° + atan(l1/R_1)`.
pub fn kinematic_articulation(r1: f64, l1: f64, l2: f64) -> Option<f64> {
    let s = l2 / (r1 * r1 + l1 * l1).sqrt();
    (s < 1.0).then(|| l1.atan2(r1) + s.asin())
}

/// Headings `(ψ_1, ψ_2)` used for gravity (model §2.1): exact `ψ_2 = θ − β`, or the paper's
/// `ψ_1 = ψ_2 = θ`.
pub fn headings(theta: f64, beta: f64, exact: bool) -> [f64; 2] {
    [theta, if exact { theta - beta } else { theta }]
}

/// Acceleration of the CG of a unit in its own axes (model §2.4):
/// `a_G = (−ε r_Gy − κΩ² r_Gx, ε r_Gx − κΩ² r_Gy)`, `r_G = (c_x0 − X_k, c_y0 − Y_k)`. m/s².
#[inline]
pub fn cg_acceleration(r_g: [f64; 2], omega: f64, eps: f64, centripetal: bool) -> [f64; 2] {
    let k = if centripetal { omega * omega } else { 0.0 };
    [-eps * r_g[1] - k * r_g[0], eps * r_g[0] - k * r_g[1]]
}

/// Velocity of a point at `r` from the turning centre, unit axes: `Ω ẑ × r`. m/s.
#[inline]
pub fn point_velocity(r: [f64; 2], omega: f64) -> [f64; 2] {
    [-omega * r[1], omega * r[0]]
}

/// Velocity of the rear unit's centre `O_2` per unit speed of `O_1`, rear axes, from that of
/// the front unit `(û_1, ŵ_1)` (front axes) on a path of curvature `κ` (1/m): (G1) times `κ`,
/// `û_2 = κ l2 + (û_1 + κ l1) cos β − ŵ_1 sin β`, `ŵ_2 = ŵ_1 cos β + (û_1 + κ l1) sin β`. At
/// `κ = 0` both units translate with one velocity, `Rz(β)(û_1, ŵ_1)` (terrain §1).
#[inline]
pub fn rear_velocity(front: [f64; 2], kappa: f64, beta: f64, l1: f64, l2: f64) -> [f64; 2] {
    rear_velocity_by(front, kappa, beta.sin_cos(), l1, l2)
}

/// [`rear_velocity`] with `(sin β, cos β)` given.
#[inline]
pub fn rear_velocity_by(
    front: [f64; 2],
    kappa: f64,
    (s, c): (f64, f64),
    l1: f64,
    l2: f64,
) -> [f64; 2] {
    let lateral = front[0] + kappa * l1;
    [
        kappa * l2 + lateral * c - front[1] * s,
        front[1] * c + lateral * s,
    ]
}

/// Velocity of a point at `c0` from a unit's centre, unit axes, m/s: `Ω ẑ × (c0 − O_s)` in the
/// form that holds at every curvature, `v (û − κ c0_y, ŵ + κ c0_x)` (model §2.4, terrain §1).
#[inline]
pub fn point_velocity_of(c0: [f64; 2], vel: [f64; 2], kappa: f64, speed: f64) -> [f64; 2] {
    [
        speed * (vel[0] - kappa * c0[1]),
        speed * (vel[1] + kappa * c0[0]),
    ]
}

/// Acceleration of a point at `c0` from a unit's centre (its CG), unit axes, m/s², at every
/// curvature: [`cg_acceleration`] with `Ω = κ v`, `ε = κ a` and the turning centre
/// `(−ŵ, û)/κ` multiplied out, so that `κ = 0` gives the plain `a (û, ŵ)`.
#[inline]
pub fn cg_acceleration_of(
    c0: [f64; 2],
    vel: [f64; 2],
    kappa: f64,
    speed: f64,
    accel: f64,
    centripetal: bool,
) -> [f64; 2] {
    let k = if centripetal {
        speed * speed * kappa
    } else {
        0.0
    };
    // ε r_G = a (κ c0 − (κ X, κ Y)) and Ω² r_G = v² κ (κ c0 − (κ X, κ Y)), κ (X, Y) = (−ŵ, û).
    let r = [kappa * c0[0] + vel[1], kappa * c0[1] - vel[0]];
    [-accel * r[1] - k * r[0], accel * r[0] - k * r[1]]
}

/// Unit-axes in-plane vector → world axes (X contour, Y horizontal up the fall line, Z up):
/// rotate by `ψ` about the slope normal, then by `α` about X (model §2.2, `M_α M_θ`).
pub fn to_world(v: [f64; 2], psi: f64, alpha: f64) -> [f64; 3] {
    let (s, c) = psi.sin_cos();
    let slope = [c * v[0] - s * v[1], s * v[0] + c * v[1]];
    let (sa, ca) = alpha.sin_cos();
    [slope[0], ca * slope[1], sa * slope[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinematic_radius_and_angle_are_inverse() {
        for b in [5f64, 20.0, 35.0, 60.0] {
            let beta = b.to_radians();
            let r = kinematic_radius(beta, 1.8, 1.3);
            assert!((kinematic_articulation(r, 1.8, 1.3).unwrap() - beta).abs() < 1e-12);
            // (G1) with Y1 = 0, X1 = −R_kin puts the rear IC on the rear axle line (Y2 = 0).
            let (x2, y2) = rear_centre(-r, 0.0, beta, 1.8, 1.3);
            assert!(y2.abs() < 1e-12);
            assert!((-x2 - kinematic_rear_radius(beta, 1.8, 1.3)).abs() < 1e-12);
        }
        // A rear arm longer than the joint's distance from the centre: no no-skid pair.
        assert_eq!(kinematic_articulation(1.0, 1.2, 1.7), None);
        assert!(kinematic_articulation(1.0, 1.2, 1.5).unwrap() > 80f64.to_radians());
        // Equal arms: R_kin = l cot(β/2) (model §2.3).
        let beta = 35f64.to_radians();
        assert!((kinematic_radius(beta, 1.8, 1.8) - 1.8 / (beta / 2.0).tan()).abs() < 1e-12);
        assert!((kinematic_radius(beta, 1.8, 1.8) - 5.709).abs() < 1e-3);
    }

    #[test]
    fn joint_is_one_point_in_both_frames() {
        let (x1, y1, beta, l1, l2) = (-11.0, 0.3, 0.4, 1.8, 1.6);
        let (x2, y2) = rear_centre(x1, y1, beta, l1, l2);
        // Joint relative to O_s: frame 1 (−X1, −l1 − Y1); frame 2 (−X2, l2 − Y2) = Rz(β)·frame 1.
        let j2 = rot(beta, [-x1, -l1 - y1]);
        assert!((j2[0] + x2).abs() < 1e-12 && (j2[1] - (l2 - y2)).abs() < 1e-12);
    }

    /// The velocity forms equal the turning-centre forms wherever a centre exists.
    #[test]
    fn velocity_forms_equal_turning_centre_forms() {
        let (x1, y1, beta, l1, l2) = (-14.0f64, 0.6, 0.3, 1.8, 1.6);
        let r1 = x1.hypot(y1);
        let kappa = 1.0 / r1;
        let front = [kappa * y1, -kappa * x1];
        let (x2, y2) = rear_centre(x1, y1, beta, l1, l2);
        let rear = rear_velocity(front, kappa, beta, l1, l2);
        assert!((rear[0] - kappa * y2).abs() < 1e-14 && (rear[1] + kappa * x2).abs() < 1e-14);
        let (v, a) = (3.0, -0.7);
        let (omega, eps) = (v * kappa, a * kappa);
        let c0 = [0.05, -0.2];
        for (c, vel) in [([x1, y1], front), ([x2, y2], rear)] {
            let r_g = [c0[0] - c[0], c0[1] - c[1]];
            for centripetal in [true, false] {
                let old = cg_acceleration(r_g, omega, eps, centripetal);
                let new = cg_acceleration_of(c0, vel, kappa, v, a, centripetal);
                assert!((old[0] - new[0]).abs() < 1e-13 && (old[1] - new[1]).abs() < 1e-13);
            }
            let old = point_velocity(r_g, omega);
            let new = point_velocity_of(c0, vel, kappa, v);
            assert!((old[0] - new[0]).abs() < 1e-13 && (old[1] - new[1]).abs() < 1e-13);
        }
        // Straight: both units move with one world velocity; the CG accelerates along it.
        let front = [0.05f64.sin(), 0.05f64.cos()];
        let rear = rear_velocity(front, 0.0, beta, l1, l2);
        assert_eq!(rear, rot(beta, front));
        let a_g = cg_acceleration_of(c0, front, 0.0, 9.0, 1.5, true);
        assert!((a_g[0] - 1.5 * front[0]).abs() < 1e-15 && (a_g[1] - 1.5 * front[1]).abs() < 1e-15);
    }

    #[test]
    fn world_frame_maps_uphill_heading_to_fall_line() {
        let a = 10f64.to_radians();
        let w = to_world([0.0, 1.0], 0.0, a); // forward, heading up-slope
        assert!((w[1] - a.cos()).abs() < 1e-15 && (w[2] - a.sin()).abs() < 1e-15);
        let w = to_world([0.0, 1.0], std::f64::consts::FRAC_PI_2, a); // along the contour, left turn
        assert!((w[0] + 1.0).abs() < 1e-15 && w[2].abs() < 1e-15);
    }
}
