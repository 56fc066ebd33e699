//! Shared builders for the model tests: the model §8.2 reference settings.
#![allow(dead_code)]

use slopesteer::model::solver::single_unit;
use slopesteer::model::*;

pub mod domain;
pub mod server;
pub mod tls;

/// Elevations of a bumpy slope of `rows × cols` cells of 10 m, row-major: slopes to about
/// 30°, so that straight travel's map of it takes seconds of solves (a deadline's test ground).
pub fn bumpy_elevations(rows: usize, cols: usize) -> Vec<f64> {
    let mut z = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = (10.0 * c as f64, 10.0 * r as f64);
            z.push(500.0 + 40.0 * (x / 37.0).sin() * (y / 29.0).cos() + 0.3 * x);
        }
    }
    z
}

/// A folder under the system's temporary directory, removed when dropped.
pub struct TempDir(pub std::path::PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fresh `slopesteer-{suite}-{name}-{pid}` folder (emptied if a crashed run left it).
pub fn temp(suite: &str, name: &str) -> TempDir {
    let d = std::env::temp_dir().join(format!("slopesteer-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("a temporary folder");
    TempDir(d)
}

/// Proposed vehicle, dry sand, `paper` preset (LOCK), v = 2 m/s, a = 0 (model §8.2 settings).
pub fn reference(slope_deg: f64, heading_deg: f64, beta_deg: f64) -> Problem {
    presets::reference_problem(slope_deg, heading_deg, beta_deg)
}

/// Solves and insists on an answer (not an input error).
pub fn solved(p: &Problem) -> Solution {
    solve(p).expect("valid input")
}

/// Tractive forces F_T,1…4 of a converged answer.
pub fn tractive(s: &Solution) -> [f64; 4] {
    let mut out = [0.0; 4];
    for (i, t) in s.tracks.iter().enumerate() {
        out[i] = t.forces.expect("solved").tractive_force;
    }
    out
}

/// Spec §8.2 tolerance: 0.5 % relative or an absolute floor, whichever is larger.
pub fn close(got: f64, want: f64, floor: f64) -> bool {
    (got - want).abs() <= (0.005 * want.abs()).max(floor)
}

/// Asserts [`close`] with a message naming the quantity.
#[track_caller]
pub fn assert_close(got: f64, want: f64, floor: f64, what: &str) {
    assert!(
        close(got, want, floor),
        "{what}: got {got}, want {want} (±max(0.5%, {floor}))"
    );
}

/// Max − min.
pub fn amplitude(v: &[f64]) -> f64 {
    v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
}

/// Headings 0, step, … < 360.
pub fn headings(step: f64) -> Vec<f64> {
    (0..((360.0 / step) as usize))
        .map(|k| k as f64 * step)
        .collect()
}

/// Single unit of the spec's validation cases: W = 20 kN, L = 1.9 m, level, Coulomb-ready.
pub fn single_unit(gauge: f64, width: f64, radius: f64, law: ShearLaw) -> single_unit::SingleUnit {
    single_unit::SingleUnit {
        mass: 20_000.0 / 9.8,
        yaw_inertia: 2000.0,
        cg_height: 0.9,
        length: 1.9,
        width,
        gauge,
        mu2: 0.0,
        soil: presets::soil("dry_sand").unwrap(),
        slope: 0.0,
        heading: 0.0,
        radius,
        speed: 2.0,
        shear_law: law,
        bulldozing: false,
        compaction: false,
        centripetal: false,
        quadrature: None,
    }
}

/// A TIFF header that claims a `rows × cols` float32 Deflate raster with 16 bytes of strip: what
/// a decompression bomb's header says (its strip never gets decoded here).
pub fn bomb_header(rows: u32, cols: u32) -> Vec<u8> {
    let mut t = b"II*\0".to_vec();
    t.extend_from_slice(&8u32.to_le_bytes());
    // (tag, type, value): type 3 SHORT, 4 LONG; one value each.
    let entries: [(u16, u16, u32); 10] = [
        (256, 4, cols),
        (257, 4, rows),
        (258, 3, 32),
        (259, 3, 8),
        (262, 3, 1),
        (273, 4, 8 + 2 + 10 * 12 + 4),
        (277, 3, 1),
        (278, 4, rows),
        (279, 4, 16),
        (339, 3, 3),
    ];
    t.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, ty, v) in entries {
        t.extend_from_slice(&tag.to_le_bytes());
        t.extend_from_slice(&ty.to_le_bytes());
        t.extend_from_slice(&1u32.to_le_bytes());
        if ty == 3 {
            t.extend_from_slice(&(v as u16).to_le_bytes());
            t.extend_from_slice(&[0, 0]);
        } else {
            t.extend_from_slice(&v.to_le_bytes());
        }
    }
    t.extend_from_slice(&0u32.to_le_bytes());
    t.extend_from_slice(&[0x78, 0x9c, 0x63, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0]);
    t
}
