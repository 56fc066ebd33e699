//! Terrain against a reader and a writer we did not write (terrain §6): GDAL's
//! `gdal_translate` writes DEMs in the layouts planners have (int16 tiled Deflate, float32
//! stripped LZW, float64 uncompressed, geographic) from a grid made here; our decoder reads
//! them to the same values, and our Horn slope and aspect agree with `gdaldem slope` and
//! `gdaldem aspect` to 0.01° (aspect where the slope exceeds 1°).
//!
//! GDAL comes from Debian's `gdal-bin`. These tests are `#[ignore]`d so that `cargo test` runs
//! on a machine without it (they are listed as ignored, never passed by skipping); `.ci/run`
//! installs gdal-bin when it is missing and runs them with `--ignored`, where a missing tool is
//! a failure. Files live in a temporary folder.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use slopesteer::terrain::geometry::horn;
use slopesteer::terrain::geotiff::decode;
use slopesteer::terrain::grid::{Grid, Units};

fn temp(name: &str) -> common::TempDir {
    common::temp("gdal", name)
}

fn gdal(tool: &str, args: &[&str]) {
    let out = Command::new(tool)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{tool} is needed (Debian package gdal-bin): {e}"));
    assert!(
        out.status.success(),
        "{tool} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A hilly 60 × 80 surface (m): two bumps and a tilt, with a few no-data cells.
fn surface(r: usize, c: usize) -> Option<f64> {
    if (r, c) == (30, 40) || (r, c) == (5, 70) {
        return None;
    }
    let (x, y) = (c as f64 * 10.0, r as f64 * 10.0);
    let bump = |x0: f64, y0: f64, h: f64, s: f64| {
        h * (-((x - x0).powi(2) + (y - y0).powi(2)) / (2.0 * s * s)).exp()
    };
    Some(
        300.0 + 0.08 * x - 0.05 * y + bump(250.0, 200.0, 60.0, 90.0)
            - bump(600.0, 450.0, 35.0, 70.0),
    )
}

/// The surface as an Esri ASCII grid (a format GDAL reads), rounded to cm.
fn ascii_grid(dir: &Path, rows: usize, cols: usize) -> PathBuf {
    let mut s = format!(
        "ncols {cols}\nnrows {rows}\nxllcorner 500000\nyllcorner {}\ncellsize 10\nNODATA_value -9999\n",
        4_000_000 - rows * 10
    );
    for r in 0..rows {
        let line: Vec<String> = (0..cols)
            .map(|c| surface(r, c).map_or("-9999".into(), |z| format!("{z:.2}")))
            .collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    let p = dir.join("dem.asc");
    std::fs::write(&p, s).unwrap();
    p
}

/// `gdalinfo -json -stats` of a raster, parsed.
fn gdalinfo(path: &Path) -> serde_json::Value {
    let out = Command::new("gdalinfo")
        .args(["-json", "-stats", path.to_str().unwrap()])
        .output()
        .expect("gdalinfo (Debian package gdal-bin)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn read(path: &Path) -> Grid {
    decode(&std::fs::read(path).unwrap(), "dem", 1 << 22).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
#[ignore = "needs gdal-bin; .ci/run installs it and runs these"]
fn dems_written_by_gdal_are_read_in_every_layout() {
    let d = temp("layouts");
    let (rows, cols) = (60, 80);
    let asc = ascii_grid(&d.0, rows, cols);
    let asc = asc.to_str().unwrap();
    let layouts: [(&str, &[&str]); 5] = [
        (
            "int16_tiled_deflate.tif",
            &[
                "-ot",
                "Int16",
                "-co",
                "TILED=YES",
                "-co",
                "BLOCKXSIZE=16",
                "-co",
                "BLOCKYSIZE=16",
                "-co",
                "COMPRESS=DEFLATE",
            ],
        ),
        (
            "uint16_lzw_pred2.tif",
            &["-ot", "UInt16", "-co", "COMPRESS=LZW", "-co", "PREDICTOR=2"],
        ),
        ("int32.tif", &["-ot", "Int32"]),
        (
            "float32_lzw_pred3.tif",
            &[
                "-ot",
                "Float32",
                "-co",
                "COMPRESS=LZW",
                "-co",
                "PREDICTOR=3",
            ],
        ),
        ("float64_tiled.tif", &["-ot", "Float64", "-co", "TILED=YES"]),
    ];
    for (name, opts) in layouts {
        let out = d.0.join(name);
        let mut args: Vec<&str> = vec!["-q", "-of", "GTiff", "-a_srs", "EPSG:32616"];
        args.extend_from_slice(opts);
        args.extend_from_slice(&[asc, out.to_str().unwrap()]);
        gdal("gdal_translate", &args);
        let g = read(&out);
        assert_eq!((g.rows, g.cols), (rows, cols), "{name}");
        assert_eq!(g.cell_size, [10.0, 10.0], "{name}");
        assert_eq!(g.origin, [500_000.0, 4_000_000.0], "{name}");
        assert_eq!(g.crs.as_deref(), Some("EPSG:32616"), "{name}");
        assert_eq!(g.units, Units::Metres);
        let integer = name.contains("int");
        for r in 0..rows {
            for c in 0..cols {
                let want = surface(r, c).map(|z| (z * 100.0).round() / 100.0);
                let got = g.at(r, c);
                match (want, got) {
                    (None, None) => {}
                    (Some(w), Some(z)) => {
                        let tol = if integer { 0.5 + 1e-9 } else { 1e-4 };
                        assert!((w - z).abs() <= tol, "{name} ({r}, {c}): {z} vs {w}");
                    }
                    _ => panic!("{name} ({r}, {c}): no-data mismatch {got:?} vs {want:?}"),
                }
            }
        }
    }
    // Geographic: the same grid warped to WGS 84 degrees.
    let geo = d.0.join("geographic.tif");
    let src = d.0.join("float32_lzw_pred3.tif");
    gdal(
        "gdalwarp",
        &[
            "-q",
            "-t_srs",
            "EPSG:4326",
            "-r",
            "bilinear",
            src.to_str().unwrap(),
            geo.to_str().unwrap(),
        ],
    );
    let g = read(&geo);
    assert_eq!(g.units, Units::Degrees);
    assert_eq!(g.crs.as_deref(), Some("EPSG:4326"));
    // Cells of about 10 m: between 5 and 20 m in both directions at this latitude.
    let [dx, dy] = g.metric_cell_size(g.rows / 2);
    assert!(
        (5.0..20.0).contains(&dx) && (5.0..20.0).contains(&dy),
        "{dx} × {dy}"
    );
}

#[test]
#[ignore = "needs gdal-bin; .ci/run installs it and runs these"]
fn slope_and_aspect_agree_with_gdaldem() {
    let d = temp("gdaldem");
    let (rows, cols) = (60, 80);
    let asc = ascii_grid(&d.0, rows, cols);
    let dem = d.0.join("dem.tif");
    gdal(
        "gdal_translate",
        &[
            "-q",
            "-of",
            "GTiff",
            "-ot",
            "Float32",
            "-a_srs",
            "EPSG:32616",
            asc.to_str().unwrap(),
            dem.to_str().unwrap(),
        ],
    );
    let slope = d.0.join("slope.tif");
    let aspect = d.0.join("aspect.tif");
    gdal(
        "gdaldem",
        &[
            "slope",
            "-q",
            dem.to_str().unwrap(),
            slope.to_str().unwrap(),
        ],
    );
    gdal(
        "gdaldem",
        &[
            "aspect",
            "-q",
            dem.to_str().unwrap(),
            aspect.to_str().unwrap(),
        ],
    );
    let g = read(&dem);
    let s = read(&slope);
    let a = read(&aspect);
    let (mut compared, mut aspects) = (0, 0);
    for r in 0..rows {
        for c in 0..cols {
            let ours = horn(&g, r, c);
            // GDAL and we both leave edges and windows touching no data without a slope.
            assert_eq!(
                ours.is_some(),
                s.at(r, c).is_some(),
                "({r}, {c}): a slope on one side only"
            );
            let (Some(gs), Some(ours)) = (s.at(r, c), ours) else {
                continue;
            };
            let diff = (ours.slope.to_degrees() - gs).abs();
            assert!(
                diff < 0.01,
                "slope ({r}, {c}): ours {} gdaldem {gs}",
                ours.slope.to_degrees()
            );
            compared += 1;
            if gs > 1.0 {
                let ga = a.at(r, c).expect("aspect where there is a slope");
                let da = (ours.aspect.to_degrees() - ga + 180.0).rem_euclid(360.0) - 180.0;
                assert!(
                    da.abs() < 0.01,
                    "aspect ({r}, {c}): ours {} gdaldem {ga}",
                    ours.aspect.to_degrees()
                );
                aspects += 1;
            }
        }
    }
    // Interior cells less the no-data windows: every one compared.
    assert!(
        compared > (rows - 2) * (cols - 2) - 20,
        "{compared} compared"
    );
    assert!(aspects > compared / 2, "{aspects} aspects of {compared}");
}

/// Our GeoTIFF output (one band per direction) read by `gdalinfo -json -stats`: size, band
/// count and type, georeferencing, CRS, no data, and each band's minimum and maximum.
#[test]
#[ignore = "needs gdal-bin; .ci/run installs it and runs these"]
fn gdalinfo_reads_our_geotiff_bands() {
    use slopesteer::terrain::geotiff_out::{Bands, encode};
    let d = temp("gdalinfo");
    let (rows, cols) = (23, 31);
    let g = Grid {
        rows,
        cols,
        cell_size: [10.0, 10.0],
        origin: [500_000.0, 4_000_000.0],
        crs: Some("EPSG:32616".into()),
        units: Units::Metres,
        elevation: vec![Some(0.0); rows * cols],
    };
    let bands: Vec<Vec<f32>> = (0..4)
        .map(|b| {
            (0..rows * cols)
                .map(|k| {
                    if k % 17 == b {
                        -9999.0
                    } else {
                        (k as f32) * 0.01 + b as f32
                    }
                })
                .collect()
        })
        .collect();
    let status: Vec<Vec<u8>> = (0..2)
        .map(|b| (0..rows * cols).map(|k| ((k + b) % 7) as u8).collect())
        .collect();
    for (name, bytes, count, ty) in [
        (
            "cost.tif",
            encode(&g, Bands::F32(&bands), Some(-9999.0)).unwrap(),
            4,
            "Float32",
        ),
        (
            "status.tif",
            encode(&g, Bands::U8(&status), Some(255.0)).unwrap(),
            2,
            "Byte",
        ),
    ] {
        let path = d.0.join(name);
        std::fs::write(&path, bytes).unwrap();
        let info = gdalinfo(&path);
        assert_eq!(info["size"], serde_json::json!([cols, rows]), "{name}");
        assert_eq!(
            info["geoTransform"],
            serde_json::json!([500000.0, 10.0, 0.0, 4000000.0, 0.0, -10.0]),
            "{name}"
        );
        let wkt = info["coordinateSystem"]["wkt"].as_str().unwrap_or("");
        assert!(wkt.contains("32616"), "{name}: {wkt}");
        let b = info["bands"].as_array().unwrap();
        assert_eq!(b.len(), count, "{name}");
        for (k, band) in b.iter().enumerate() {
            assert_eq!(band["type"], ty, "{name} band {k}");
            let (min, max) = match name {
                "cost.tif" => {
                    assert_eq!(band["noDataValue"], -9999.0);
                    let v = bands[k].iter().filter(|x| **x != -9999.0);
                    (
                        v.clone().cloned().fold(f32::MAX, f32::min) as f64,
                        v.cloned().fold(f32::MIN, f32::max) as f64,
                    )
                }
                _ => {
                    assert_eq!(band["noDataValue"], 255.0);
                    (0.0, 6.0)
                }
            };
            let got_min = band["minimum"].as_f64().unwrap();
            let got_max = band["maximum"].as_f64().unwrap();
            assert!(
                (got_min - min).abs() < 1e-3 && (got_max - max).abs() < 1e-3,
                "{name} band {k}: gdalinfo {got_min}..{got_max}, ours {min}..{max}"
            );
        }
    }
}

/// `slopesteer map` end to end on a DEM that GDAL wrote: the cost and status GeoTIFFs it writes
/// are read by `gdalinfo` with the DEM's size, georeferencing and CRS, one band per direction,
/// the terrain §4 NoData values, and band statistics equal to the JSON answer's layers.
#[test]
#[ignore = "needs gdal-bin; .ci/run installs it and runs these"]
fn the_map_command_writes_geotiffs_that_gdal_reads() {
    let d = temp("map");
    let (rows, cols) = (30, 40);
    let asc = ascii_grid(&d.0, rows, cols);
    let dem = d.0.join("dem.tif");
    gdal(
        "gdal_translate",
        &[
            "-q",
            "-of",
            "GTiff",
            "-a_srs",
            "EPSG:32616",
            "-ot",
            "Float32",
            asc.to_str().unwrap(),
            dem.to_str().unwrap(),
        ],
    );
    let req = d.0.join("req.json");
    std::fs::write(
        &req,
        serde_json::json!({
            "vehicle": { "preset": "bv206_class" },
            "soil": { "preset": "dry_sand" },
            "model": { "preset": "physical", "shear_law": "fjh" },
            "directions": { "count": 4 },
            "motion": { "curvature_per_m": 0 }
        })
        .to_string(),
    )
    .unwrap();
    let run = |out: &Path, format: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_slopesteer"))
            .args([
                "map",
                dem.to_str().unwrap(),
                "--request",
                req.to_str().unwrap(),
            ])
            .args(["--out", out.to_str().unwrap(), "--format", format])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let json_path = d.0.join("map.json");
    run(&json_path, "json");
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(&json_path).unwrap()).unwrap();
    assert_eq!(m["grid"]["rows"], rows);
    for (name, format, ty, nodata) in [
        ("cost.tif", "tiff", "Float32", -9999.0),
        ("status.tif", "status-tiff", "Byte", 255.0),
    ] {
        let path = d.0.join(name);
        let said: serde_json::Value = serde_json::from_str(&run(&path, format)).unwrap();
        assert_eq!(said["stats"]["cells"], rows * cols, "{said}");
        let info = gdalinfo(&path);
        assert_eq!(info["size"], serde_json::json!([cols, rows]), "{name}");
        assert_eq!(
            info["geoTransform"],
            serde_json::json!([500000.0, 10.0, 0.0, 4000000.0, 0.0, -10.0]),
            "{name}"
        );
        assert!(
            info["coordinateSystem"]["wkt"]
                .as_str()
                .unwrap()
                .contains("32616")
        );
        let bands = info["bands"].as_array().unwrap();
        assert_eq!(bands.len(), 4, "{name}: one band per direction");
        for (k, band) in bands.iter().enumerate() {
            assert_eq!(band["type"], ty, "{name} band {k}");
            assert_eq!(band["noDataValue"], nodata, "{name} band {k}");
            let layer = &m["layers"][k];
            let (min, max) = if format == "tiff" {
                let v: Vec<f64> = layer["cost"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter_map(|c| c.as_f64())
                    .map(|c| c as f32 as f64)
                    .collect();
                assert!(!v.is_empty(), "{name} band {k}: some cells are feasible");
                (
                    v.iter().cloned().fold(f64::MAX, f64::min),
                    v.iter().cloned().fold(f64::MIN, f64::max),
                )
            } else {
                let codes: Vec<f64> = layer["status"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|s| !s.is_null())
                    .map(|s| {
                        let names = [
                            "ok",
                            "tip_lateral",
                            "tip_pitch",
                            "slide",
                            "steer_angle_limit",
                            "steer_pressure",
                            "no_convergence",
                        ];
                        names.iter().position(|n| s == n).expect("a status name") as f64
                    })
                    .collect();
                (
                    codes.iter().cloned().fold(f64::MAX, f64::min),
                    codes.iter().cloned().fold(f64::MIN, f64::max),
                )
            };
            // The metadata holds the statistics in full; the band's own `minimum` is rounded.
            let stat = |key: &str| {
                band["metadata"][""][format!("STATISTICS_{}", key.to_uppercase())]
                    .as_str()
                    .and_then(|s| s.parse::<f64>().ok())
                    .unwrap_or_else(|| panic!("{name} band {k}: no {key} in {band}"))
            };
            assert!(
                (stat("minimum") - min).abs() < 1e-6,
                "{name} band {k}: {} vs {min}",
                stat("minimum")
            );
            assert!((stat("maximum") - max).abs() < 1e-6, "{name} band {k}");
        }
    }
}

/// A soil map that `gdal_translate` wrote (Byte, Deflate, NoData 0) over a DEM it wrote from the
/// same grid is read as its classes on the DEM's grid, and a map with it answers each cell as
/// the soil of its class: the status layers equal the single-soil map of that soil, cell by cell.
#[test]
#[ignore = "needs gdal-bin; .ci/run installs it and runs these"]
fn soil_maps_written_by_gdal_are_read_on_the_dem_grid() {
    use slopesteer::model::presets;
    use slopesteer::terrain::geotiff::decode_soil_classes;
    use slopesteer::terrain::map::plan;
    use slopesteer::terrain::soil_map::soil_map;
    let d = temp("soils");
    let (rows, cols) = (60, 80);
    let asc = ascii_grid(&d.0, rows, cols);
    let dem = d.0.join("dem.tif");
    gdal(
        "gdal_translate",
        &[
            "-q",
            "-of",
            "GTiff",
            "-a_srs",
            "EPSG:32616",
            "-ot",
            "Float32",
            asc.to_str().unwrap(),
            dem.to_str().unwrap(),
        ],
    );
    // Classes: 3 west of column 40, 7 east, 0 (no data) in the first row.
    let mut s = format!(
        "ncols {cols}\nnrows {rows}\nxllcorner 500000\nyllcorner {}\ncellsize 10\nNODATA_value 0\n",
        4_000_000 - rows * 10
    );
    for r in 0..rows {
        let line: Vec<&str> = (0..cols)
            .map(|c| {
                if r == 0 {
                    "0"
                } else if c < 40 {
                    "3"
                } else {
                    "7"
                }
            })
            .collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    let asc_soil = d.0.join("soil.asc");
    std::fs::write(&asc_soil, s).unwrap();
    let soil_tif = d.0.join("soil.tif");
    gdal(
        "gdal_translate",
        &[
            "-q",
            "-of",
            "GTiff",
            "-a_srs",
            "EPSG:32616",
            "-ot",
            "Byte",
            "-co",
            "COMPRESS=DEFLATE",
            asc_soil.to_str().unwrap(),
            soil_tif.to_str().unwrap(),
        ],
    );
    let info = gdalinfo(&soil_tif);
    assert_eq!(info["bands"][0]["type"], "Byte");
    let g = read(&dem);
    let classes = decode_soil_classes(&std::fs::read(&soil_tif).unwrap(), "soil_map", 1 << 22)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((classes.rows, classes.cols), (rows, cols));
    assert_eq!(classes.at(0, 5), None, "GDAL's NoData 0");
    assert_eq!(classes.at(10, 5), Some(3.0));
    assert_eq!(classes.at(10, 50), Some(7.0));
    let (sand, clay) = (
        presets::soil("dry_sand").unwrap(),
        presets::soil("lean_clay_22").unwrap(),
    );
    let m = soil_map(&g, &classes, &[(3, sand), (7, clay)]).unwrap_or_else(|e| panic!("{e}"));
    let mut base = presets::reference_problem(0.0, 0.0, 20.0);
    base.model.shear_law = slopesteer::model::ShearLaw::Fjh;
    base.operating_point.steer = slopesteer::model::Steer::Curvature(0.0);
    let az = [0.0, 90f64.to_radians()];
    let lattice = slopesteer::terrain::lattice::Lattice::default_rounded();
    let mixed = plan(&g, Some(&m), &base, &az, lattice);
    let only = |soil| {
        let mut b = base;
        b.terrain.soil = soil;
        plan(&g, None, &b, &az, lattice)
    };
    let (all_sand, all_clay) = (only(sand), only(clay));
    let mut checked = 0;
    for d in 0..az.len() {
        for i in 0..rows * cols {
            let (r, c) = (i / cols, i % cols);
            let got = mixed.lattice.index[d][i].map(|k| mixed.problems[k as usize]);
            let single = if c < 40 { &all_sand } else { &all_clay };
            let want = single.lattice.index[d][i].map(|k| single.problems[k as usize]);
            if r == 0 {
                assert_eq!(got, None, "no-data soil at ({r}, {c})");
            } else {
                assert_eq!(got, want, "({r}, {c}) direction {d}");
                checked += usize::from(got.is_some());
            }
        }
    }
    assert!(checked > 2 * (rows - 3) * (cols - 2) / 2, "{checked}");
}
