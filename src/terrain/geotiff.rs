//! GeoTIFF elevation models in (terrain §2): one band of int16, uint16, int32, float32 or
//! float64, stripped or tiled, uncompressed, LZW or Deflate (the `tiff` crate decodes them);
//! georeferencing from ModelPixelScale + ModelTiepoint or a ModelTransformation without
//! rotation, the CRS from the GeoKeyDirectory, no data from GDAL_NODATA. Anything else is an
//! error naming the part, never a panic.
//!
//! The GeoTIFF tags are read here by hand: they are a handful of numbers, and the GeoTIFF
//! crates on crates.io either pull `ndarray` and memory maps for it or do not decode tiles.

use std::io::Cursor;

use thiserror::Error;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;

use super::grid::{Grid, GridError, Units};

/// Why a GeoTIFF cannot be used; each message starts with the part's name.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeoTiffError {
    /// Not a TIFF at all (a PNG, a JPEG, text), or a file that ends early or is corrupt.
    #[error("{part}: not a readable TIFF ({why})")]
    Unreadable {
        /// The multipart part or file.
        part: String,
        /// The decoder's words.
        why: String,
    },
    /// A TIFF of a kind a DEM cannot be (several bands, an unsupported sample type).
    #[error("{part}: {why}")]
    Unsupported {
        /// The multipart part or file.
        part: String,
        /// What is wrong.
        why: String,
    },
    /// No georeferencing, a rotated grid, or a CRS that is neither projected in metres nor
    /// geographic in degrees.
    #[error("{part}: {why}")]
    Georeferencing {
        /// The multipart part or file.
        part: String,
        /// What is wrong.
        why: String,
    },
    /// The grid itself (too small).
    #[error("{0}")]
    Grid(#[from] GridError),
}

// GeoKey ids and values (OGC GeoTIFF 1.1, §7), shared with `geotiff_out`.
pub(super) const GT_MODEL_TYPE: u16 = 1024;
pub(super) const GT_RASTER_TYPE: u16 = 1025;
pub(super) const RASTER_PIXEL_IS_AREA: u16 = 1;
const RASTER_PIXEL_IS_POINT: u16 = 2;
/// "User-defined" in GeoKeys.
const USER_DEFINED: u16 = 32767;

/// How a CRS of each kind is told in GeoKeys: the model type, the key holding the EPSG code,
/// and the units key with the one unit code we take (metres, degrees).
pub(super) struct CrsKeys {
    pub(super) units: Units,
    pub(super) model_type: u16,
    pub(super) code_key: u16,
    pub(super) units_key: u16,
    pub(super) unit_code: u16,
    unit_error: &'static str,
}

/// Projected in metres (ProjectedCSType, ProjLinearUnits = 9001) and geographic in degrees
/// (GeographicType, GeogAngularUnits = 9102).
pub(super) const CRS_KEYS: [CrsKeys; 2] = [
    CrsKeys {
        units: Units::Metres,
        model_type: 1,
        code_key: 3072,
        units_key: 3076,
        unit_code: 9001,
        unit_error: "projected CRS with linear units code {code}; only metres (9001)",
    },
    CrsKeys {
        units: Units::Degrees,
        model_type: 2,
        code_key: 2048,
        units_key: 2054,
        unit_code: 9102,
        unit_error: "geographic CRS with angular units code {code}; only degrees (9102)",
    },
];

/// The short GeoKeys of a GeoKeyDirectory (`[version, revision, minor, count, (id, location,
/// count, value)…]`, values stored in the directory itself).
fn geokeys(dir: &[u16]) -> Vec<(u16, u16)> {
    let n = dir.get(3).copied().unwrap_or(0) as usize;
    (0..n)
        .filter_map(|k| {
            let e = dir.get(4 + 4 * k..8 + 4 * k)?;
            (e[1] == 0).then_some((e[0], e[3]))
        })
        .collect()
}

fn key(keys: &[(u16, u16)], id: u16) -> Option<u16> {
    keys.iter().find(|(k, _)| *k == id).map(|(_, v)| *v)
}

/// What a raster holds: its values as `f64` from the sample types it may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Raster {
    /// Elevations: int16, uint16, int32, float32 or float64.
    Dem,
    /// Soil classes: uint8 (terrain §3).
    SoilClasses,
}

/// Decodes a GeoTIFF DEM; `part` names it in errors (`dem`, a file name). `max_cells` bounds
/// the raster before it is decoded.
pub fn decode(bytes: &[u8], part: &str, max_cells: usize) -> Result<Grid, GeoTiffError> {
    decode_raster(bytes, part, max_cells, Raster::Dem)
}

/// Decodes a GeoTIFF soil-class map (terrain §3): one band of uint8 classes, georeferenced
/// like a DEM. The grid's values are the classes (`None` where the GDAL_NODATA value is).
pub fn decode_soil_classes(
    bytes: &[u8],
    part: &str,
    max_cells: usize,
) -> Result<Grid, GeoTiffError> {
    decode_raster(bytes, part, max_cells, Raster::SoilClasses)
}

/// The raster's `(rows, cols)` from its header alone, without decoding a sample (for admission
/// before the decode); `None` where the file is no readable TIFF.
pub fn dimensions(bytes: &[u8]) -> Option<(usize, usize)> {
    let mut dec = Decoder::new(Cursor::new(bytes)).ok()?;
    let (cols, rows) = dec.dimensions().ok()?;
    Some((rows as usize, cols as usize))
}

fn decode_raster(
    bytes: &[u8],
    part: &str,
    max_cells: usize,
    raster: Raster,
) -> Result<Grid, GeoTiffError> {
    let unreadable = |e: tiff::TiffError| GeoTiffError::Unreadable {
        part: part.into(),
        why: e.to_string(),
    };
    let unsupported = |why: String| GeoTiffError::Unsupported {
        part: part.into(),
        why,
    };
    let georef = |why: &str| GeoTiffError::Georeferencing {
        part: part.into(),
        why: why.into(),
    };
    let mut limits = Limits::default();
    limits.decoding_buffer_size = max_cells.saturating_mul(8).max(1 << 16);
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(unreadable)?
        .with_limits(limits);
    let (cols, rows) = dec.dimensions().map_err(unreadable)?;
    let (rows, cols) = (rows as usize, cols as usize);
    if rows.saturating_mul(cols) > max_cells {
        return Err(unsupported(format!(
            "{rows} × {cols} cells, at most {max_cells}"
        )));
    }
    let bands = dec
        .find_tag_unsigned::<u16>(Tag::SamplesPerPixel)
        .map_err(unreadable)?
        .unwrap_or(1);
    if bands != 1 {
        return Err(unsupported(format!(
            "{bands} bands; a DEM (or soil map) has one band"
        )));
    }
    // Georeferencing: pixel (col, row) corner → model (x, y).
    let mut doubles = |tag: Tag| -> Result<Option<Vec<f64>>, GeoTiffError> {
        dec.find_tag(tag)
            .map_err(unreadable)?
            .map(|v| v.into_f64_vec())
            .transpose()
            .map_err(unreadable)
    };
    let scale = doubles(Tag::ModelPixelScaleTag)?;
    let tie = doubles(Tag::ModelTiepointTag)?;
    let transform = doubles(Tag::ModelTransformationTag)?;
    let (cell, mut origin) = match (scale, tie, transform) {
        (Some(s), Some(t), _) if s.len() >= 2 && t.len() >= 6 => {
            if t.len() > 6 {
                return Err(georef(
                    "several tie points (a warped grid); give one tie point and a pixel scale",
                ));
            }
            ([s[0], s[1]], [t[3] - t[0] * s[0], t[4] + t[1] * s[1]])
        }
        (_, _, Some(m)) if m.len() == 16 => {
            // x = m0 col + m1 row + m3, y = m4 col + m5 row + m7.
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err(georef(
                    "the grid is rotated (ModelTransformation has shear terms); resample it north-up (gdalwarp)",
                ));
            }
            if !(m[0] > 0.0 && m[5] < 0.0) {
                return Err(georef(
                    "the grid is not north-up, west to east; resample it (gdalwarp)",
                ));
            }
            ([m[0], -m[5]], [m[3], m[7]])
        }
        _ => {
            return Err(georef(
                "no georeferencing: ModelPixelScale and ModelTiepoint, or ModelTransformation, are required",
            ));
        }
    };
    let dir = dec
        .find_tag(Tag::GeoKeyDirectoryTag)
        .map_err(unreadable)?
        .map(|v| v.into_u16_vec())
        .transpose()
        .map_err(unreadable)?
        .ok_or_else(|| georef("no GeoKeyDirectory: the CRS is unknown"))?;
    let keys = geokeys(&dir);
    let model = key(&keys, GT_MODEL_TYPE);
    let kind = CRS_KEYS
        .iter()
        .find(|k| Some(k.model_type) == model)
        .ok_or_else(|| {
            georef(&format!(
                "model type {model:?}: the CRS must be projected (1) or geographic (2)"
            ))
        })?;
    let unit = key(&keys, kind.units_key).unwrap_or(kind.unit_code);
    if unit != kind.unit_code {
        return Err(georef(&format!(
            "{} are supported",
            kind.unit_error.replace("{code}", &unit.to_string())
        )));
    }
    let code = key(&keys, kind.code_key).filter(|c| *c != USER_DEFINED);
    let (units, crs) = (kind.units, code.map(|c| format!("EPSG:{c}")));
    if key(&keys, GT_RASTER_TYPE) == Some(RASTER_PIXEL_IS_POINT) {
        // The tie point is a pixel's centre: the grid's corner is half a cell further out.
        origin = [origin[0] - cell[0] / 2.0, origin[1] + cell[1] / 2.0];
    }
    let nodata = dec
        .find_tag(Tag::GdalNodata)
        .map_err(unreadable)?
        .map(|v| v.into_string())
        .transpose()
        .map_err(unreadable)?
        .and_then(|s| s.trim_matches(char::from(0)).trim().parse::<f64>().ok());
    let values: Vec<f64> = match (raster, dec.read_image().map_err(unreadable)?) {
        (Raster::Dem, DecodingResult::I16(v)) => v.into_iter().map(f64::from).collect(),
        (Raster::Dem, DecodingResult::U16(v)) => v.into_iter().map(f64::from).collect(),
        (Raster::Dem, DecodingResult::I32(v)) => v.into_iter().map(f64::from).collect(),
        (Raster::Dem, DecodingResult::F32(v)) => v.into_iter().map(f64::from).collect(),
        (Raster::Dem, DecodingResult::F64(v)) => v,
        (Raster::SoilClasses, DecodingResult::U8(v)) => v.into_iter().map(f64::from).collect(),
        (Raster::Dem, other) => {
            return Err(unsupported(format!(
                "sample type {}; a DEM is int16, uint16, int32, float32 or float64",
                sample_name(&other)
            )));
        }
        (Raster::SoilClasses, other) => {
            return Err(unsupported(format!(
                "sample type {}; a soil map is uint8 classes",
                sample_name(&other)
            )));
        }
    };
    if values.len() != rows * cols {
        return Err(GeoTiffError::Unreadable {
            part: part.into(),
            why: format!("{} samples for {rows} × {cols} cells", values.len()),
        });
    }
    let is_nodata = |z: f64| {
        !z.is_finite()
            || nodata.is_some_and(|n| z == n || (n as f32 as f64 == n && z as f32 == n as f32))
    };
    let elevation = values
        .into_iter()
        .map(|z| (!is_nodata(z)).then_some(z))
        .collect();
    Ok(Grid {
        rows,
        cols,
        cell_size: cell,
        origin,
        crs,
        units,
        elevation,
    }
    .checked(match raster {
        Raster::Dem => "dem",
        Raster::SoilClasses => "soil_map",
    })?)
}

fn sample_name(r: &DecodingResult) -> &'static str {
    match r {
        DecodingResult::U8(_) => "uint8",
        DecodingResult::U16(_) => "uint16",
        DecodingResult::U32(_) => "uint32",
        DecodingResult::U64(_) => "uint64",
        DecodingResult::F16(_) => "float16",
        DecodingResult::F32(_) => "float32",
        DecodingResult::F64(_) => "float64",
        DecodingResult::I8(_) => "int8",
        DecodingResult::I16(_) => "int16",
        DecodingResult::I32(_) => "int32",
        DecodingResult::I64(_) => "int64",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiff::encoder::{Compression, DeflateLevel, TiffEncoder, colortype};

    /// GeoKeys of a projected CRS in metres (EPSG:32616, PixelIsArea) or of WGS 84.
    fn keys(geographic: bool) -> Vec<u16> {
        if geographic {
            vec![1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326]
        } else {
            vec![1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32616]
        }
    }

    /// Writes the georeferencing tags: GeoKeyDirectory, pixel scale, tie point.
    fn write_geo<W: std::io::Write + std::io::Seek, K: tiff::encoder::TiffKind>(
        dir: &mut tiff::encoder::DirectoryEncoder<'_, W, K>,
        (keys, scale, tie): &(Vec<u16>, [f64; 3], [f64; 6]),
    ) {
        dir.write_tag(Tag::ModelPixelScaleTag, &scale[..]).unwrap();
        dir.write_tag(Tag::ModelTiepointTag, &tie[..]).unwrap();
        dir.write_tag(Tag::GeoKeyDirectoryTag, &keys[..]).unwrap();
    }

    /// A single-band GeoTIFF written by the `tiff` encoder.
    fn tiff_f32(
        rows: u32,
        cols: u32,
        z: &[f32],
        compression: Compression,
        geo: Option<(Vec<u16>, [f64; 3], [f64; 6])>,
        nodata: Option<&str>,
    ) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut out)
            .unwrap()
            .with_compression(compression);
        let mut img = enc.new_image::<colortype::Gray32Float>(cols, rows).unwrap();
        if let Some(geo) = geo {
            write_geo(img.encoder(), &geo);
        }
        if let Some(n) = nodata {
            img.encoder().write_tag(Tag::GdalNodata, n).unwrap();
        }
        img.write_data(z).unwrap();
        out.into_inner()
    }

    fn ramp(rows: u32, cols: u32) -> Vec<f32> {
        (0..rows * cols).map(|k| 100.0 + k as f32 * 0.5).collect()
    }

    #[test]
    fn projected_float32_every_compression() {
        for c in [
            Compression::Uncompressed,
            Compression::Lzw,
            Compression::Deflate(DeflateLevel::Balanced),
        ] {
            let z = ramp(4, 5);
            let bytes = tiff_f32(
                4,
                5,
                &z,
                c,
                Some((
                    keys(false),
                    [30.0, 25.0, 0.0],
                    [0.0, 0.0, 0.0, 500_000.0, 4_100_000.0, 0.0],
                )),
                None,
            );
            let g = decode(&bytes, "dem", 1 << 20).unwrap();
            assert_eq!((g.rows, g.cols), (4, 5));
            assert_eq!(g.cell_size, [30.0, 25.0]);
            assert_eq!(g.origin, [500_000.0, 4_100_000.0]);
            assert_eq!(g.crs.as_deref(), Some("EPSG:32616"));
            assert_eq!(g.units, Units::Metres);
            assert_eq!(g.at(1, 2), Some(f64::from(z[7])));
        }
    }

    #[test]
    fn no_data_and_geographic() {
        let mut z = ramp(3, 3);
        z[4] = -9999.0;
        z[0] = f32::NAN;
        let bytes = tiff_f32(
            3,
            3,
            &z,
            Compression::Uncompressed,
            Some((
                keys(true),
                [0.001, 0.001, 0.0],
                [0.0, 0.0, 0.0, 10.0, 47.0, 0.0],
            )),
            Some("-9999"),
        );
        let g = decode(&bytes, "dem", 1 << 20).unwrap();
        assert_eq!(g.units, Units::Degrees);
        assert_eq!(g.crs.as_deref(), Some("EPSG:4326"));
        assert_eq!(g.at(1, 1), None, "GDAL_NODATA");
        assert_eq!(g.at(0, 0), None, "NaN");
        assert_eq!(g.at(0, 1), Some(f64::from(z[1])));
    }

    #[test]
    fn what_is_not_a_dem_is_named() {
        let geo = || Some((keys(false), [1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
        let good = tiff_f32(3, 3, &ramp(3, 3), Compression::Uncompressed, geo(), None);
        // A PNG sent as a DEM.
        let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR";
        let e = decode(png, "dem", 1 << 20).unwrap_err();
        assert!(matches!(e, GeoTiffError::Unreadable { .. }), "{e}");
        assert!(e.to_string().starts_with("dem: "), "{e}");
        // A truncated file.
        let e = decode(&good[..good.len() / 2], "dem", 1 << 20).unwrap_err();
        assert!(e.to_string().starts_with("dem: "), "{e}");
        // No georeferencing.
        let bare = tiff_f32(3, 3, &ramp(3, 3), Compression::Uncompressed, None, None);
        let e = decode(&bare, "dem", 1 << 20).unwrap_err();
        assert!(e.to_string().contains("no georeferencing"), "{e}");
        // Too many cells for the limit: refused before decoding.
        let e = decode(&good, "dem", 8).unwrap_err();
        assert!(e.to_string().contains("at most 8"), "{e}");
        // Too small a grid.
        let tiny = tiff_f32(2, 2, &ramp(2, 2), Compression::Uncompressed, geo(), None);
        let e = decode(&tiny, "dem", 1 << 20).unwrap_err();
        assert!(e.to_string().contains("at least 3 × 3"), "{e}");
        // A 3-band image.
        let mut out = Cursor::new(Vec::new());
        TiffEncoder::new(&mut out)
            .unwrap()
            .write_image::<colortype::RGB8>(3, 3, &[7u8; 27])
            .unwrap();
        let e = decode(out.get_ref(), "dem", 1 << 20).unwrap_err();
        assert!(e.to_string().contains("3 bands"), "{e}");
        // A georeferenced uint8 image (a classified raster, not elevations).
        let mut out = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut out).unwrap();
        let mut img = enc.new_image::<colortype::Gray8>(3, 3).unwrap();
        write_geo(img.encoder(), &geo().unwrap());
        img.write_data(&[7u8; 9]).unwrap();
        let e = decode(out.get_ref(), "dem", 1 << 20).unwrap_err();
        assert!(e.to_string().contains("sample type uint8"), "{e}");
    }

    #[test]
    fn rotated_grids_are_refused() {
        let mut out = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut out).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(3, 3).unwrap();
        let m: [f64; 16] = [
            1.0, 0.2, 0.0, 100.0, 0.1, -1.0, 0.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ];
        img.encoder()
            .write_tag(Tag::ModelTransformationTag, &m[..])
            .unwrap();
        img.encoder()
            .write_tag(Tag::GeoKeyDirectoryTag, &keys(false)[..])
            .unwrap();
        img.write_data(&ramp(3, 3)).unwrap();
        let e = decode(out.get_ref(), "dem", 1 << 20).unwrap_err();
        assert!(e.to_string().contains("rotated"), "{e}");
    }

    #[test]
    fn units_other_than_metres_and_degrees_are_refused() {
        // Projected in US survey feet (9003), geographic in radians (9101).
        for (mut k, want) in [(keys(false), "only metres"), (keys(true), "only degrees")] {
            let units_key = if want == "only metres" { 3076 } else { 2054 };
            let code = if want == "only metres" { 9003 } else { 9101 };
            k[3] += 1;
            k.extend_from_slice(&[units_key, 0, 1, code]);
            let bytes = tiff_f32(
                3,
                3,
                &ramp(3, 3),
                Compression::Uncompressed,
                Some((k, [1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0])),
                None,
            );
            let e = decode(&bytes, "dem", 1 << 20).unwrap_err();
            assert!(e.to_string().contains(want), "{e}");
            assert!(e.to_string().contains(&code.to_string()), "{e}");
        }
    }

    /// Damaged files (bytes overwritten, cut short) are errors, never panics or hangs: 3 000
    /// deterministic mutations of a valid LZW GeoTIFF.
    #[test]
    fn damaged_files_never_panic() {
        let z = ramp(16, 16);
        let good = tiff_f32(
            16,
            16,
            &z,
            Compression::Lzw,
            Some((
                keys(false),
                [2.0, 2.0, 0.0],
                [0.0, 0.0, 0.0, 1000.0, 2000.0, 0.0],
            )),
            Some("-9999"),
        );
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let (mut ok, mut refused) = (0, 0);
        for k in 0..3000 {
            let mut b = good.clone();
            for _ in 0..1 + k % 4 {
                let i = (next() % b.len() as u64) as usize;
                b[i] = next() as u8;
            }
            if k % 5 == 0 {
                b.truncate((next() % b.len() as u64) as usize);
            }
            match std::panic::catch_unwind(|| decode(&b, "dem", 1 << 16)) {
                Ok(Ok(g)) => {
                    assert_eq!(g.elevation.len(), g.rows * g.cols);
                    ok += 1;
                }
                Ok(Err(e)) => {
                    assert!(e.to_string().starts_with("dem"), "{e}");
                    refused += 1;
                }
                Err(_) => panic!("mutation {k} panicked the decoder"),
            }
        }
        assert!(ok > 0 && refused > 0, "{ok} decoded, {refused} refused");
    }
}
