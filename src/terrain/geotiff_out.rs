//! GeoTIFFs out (terrain §4): one band per direction, float32 costs or uint8 status codes,
//! with the input grid's georeferencing, CRS keys and a GDAL_NODATA tag, so that `gdalinfo`
//! and QGIS read them as they read the DEM.
//!
//! Written through the `tiff` crate's low-level directory encoder: its image encoder fixes the
//! band count at compile time, and a map has as many bands as the request has directions.

use std::io::Cursor;

use tiff::encoder::TiffEncoder;
use tiff::tags::Tag;

use super::geotiff::{CRS_KEYS, GT_MODEL_TYPE, GT_RASTER_TYPE, RASTER_PIXEL_IS_AREA};
use super::grid::Grid;

/// The bands of one GeoTIFF, each `rows × cols`, row-major, north row first.
#[derive(Debug, Clone, Copy)]
pub enum Bands<'a> {
    /// float32 values (costs; no data as the given value).
    F32(&'a [Vec<f32>]),
    /// uint8 values (status codes).
    U8(&'a [Vec<u8>]),
}

impl Bands<'_> {
    fn count(&self) -> usize {
        match self {
            Bands::F32(b) => b.len(),
            Bands::U8(b) => b.len(),
        }
    }

    fn band_len(&self, k: usize) -> usize {
        match self {
            Bands::F32(b) => b[k].len(),
            Bands::U8(b) => b[k].len(),
        }
    }
}

/// A GeoTIFF's pixels as pixel-interleaved strips of `STRIP_ROWS` rows (the last one
/// shorter), each `rows × cols × bands` values, as [`strips_of`] builds them.
#[derive(Debug, Clone)]
pub enum Strips {
    /// float32 values.
    F32(Vec<Vec<f32>>),
    /// uint8 values.
    U8(Vec<Vec<u8>>),
}

/// The strips of `bands` bands over `grid` whose value in band `k` at cell `i` (row-major) is
/// `value(k, i)`, built on the rayon pool strip by strip (each strip is the same whatever the
/// order of work).
pub fn strips_of<T: Copy + Send>(
    grid: &Grid,
    bands: usize,
    value: impl Fn(usize, usize) -> T + Sync,
) -> Vec<Vec<T>> {
    use rayon::prelude::*;
    (0..grid.rows.div_ceil(STRIP_ROWS))
        .into_par_iter()
        .map(|s| {
            let cells = strip_cells(grid, s);
            let mut strip = Vec::with_capacity(cells.len() * bands);
            for i in cells {
                strip.extend((0..bands).map(|k| value(k, i)));
            }
            strip
        })
        .collect()
}

/// The cells (row-major indices) of strip `s`: rows `s·STRIP_ROWS` up to the next strip or
/// the last row.
fn strip_cells(grid: &Grid, s: usize) -> std::ops::Range<usize> {
    s * STRIP_ROWS * grid.cols..((s + 1) * STRIP_ROWS).min(grid.rows) * grid.cols
}

/// Rows per strip (GDAL's default block height for stripped files is one row; larger strips
/// read faster and still stream).
const STRIP_ROWS: usize = 16;

/// The GeoKeyDirectory of `grid`'s CRS: model type, PixelIsArea, the EPSG code when the CRS is
/// `EPSG:<code>`, and the units.
fn geokeys(grid: &Grid) -> Vec<u16> {
    let code = grid
        .crs
        .as_deref()
        .and_then(|c| c.get(5..).filter(|_| c[..5].eq_ignore_ascii_case("EPSG:")))
        .and_then(|n| n.parse::<u16>().ok());
    let kind = CRS_KEYS
        .iter()
        .find(|k| k.units == grid.units)
        .expect("a kind for every unit");
    let mut keys: Vec<[u16; 4]> = vec![
        [GT_MODEL_TYPE, 0, 1, kind.model_type],
        [GT_RASTER_TYPE, 0, 1, RASTER_PIXEL_IS_AREA],
    ];
    if let Some(c) = code {
        keys.push([kind.code_key, 0, 1, c]);
    }
    keys.push([kind.units_key, 0, 1, kind.unit_code]);
    let mut out = vec![1, 1, 0, keys.len() as u16];
    for k in keys {
        out.extend_from_slice(&k);
    }
    out
}

/// Encodes `bands` on `grid`'s georeferencing (its elevations are not written), with
/// `nodata` in the GDAL_NODATA tag. Every band must hold `rows × cols` values.
pub fn encode(grid: &Grid, bands: Bands<'_>, nodata: Option<f64>) -> Result<Vec<u8>, String> {
    let n = bands.count();
    let cells = grid.rows * grid.cols;
    if let Some(k) = (0..n).find(|&k| bands.band_len(k) != cells) {
        return Err(format!(
            "band {k} has {} values for {cells} cells",
            bands.band_len(k)
        ));
    }
    let strips = match bands {
        Bands::F32(b) => Strips::F32(strips_of(grid, n, |k, i| b[k][i])),
        Bands::U8(b) => Strips::U8(strips_of(grid, n, |k, i| b[k][i])),
    };
    encode_strips(grid, n, &strips, nodata)
}

/// The GeoTIFF of `bands` bands over `grid` from its pixel-interleaved `strips`
/// ([`strips_of`]), with `grid`'s georeferencing and, when given, a GDAL_NODATA tag.
pub fn encode_strips(
    grid: &Grid,
    n: usize,
    strips: &Strips,
    nodata: Option<f64>,
) -> Result<Vec<u8>, String> {
    if n == 0 || n > u16::MAX as usize {
        return Err(format!("{n} bands"));
    }
    let (bits, format, lens, bytes): (u16, u16, Vec<usize>, usize) = match strips {
        Strips::F32(s) => (32, 3, s.iter().map(Vec::len).collect(), 4),
        Strips::U8(s) => (8, 1, s.iter().map(Vec::len).collect(), 1),
    };
    let want: Vec<usize> = (0..grid.rows.div_ceil(STRIP_ROWS))
        .map(|s| strip_cells(grid, s).len() * n)
        .collect();
    if lens != want {
        return Err(format!(
            "{} strips do not hold {} rows × {} columns × {n} bands",
            lens.len(),
            grid.rows,
            grid.cols
        ));
    }
    let fail = |e: tiff::TiffError| e.to_string();
    // The pixels and room for the directory: no copy of the whole file as the vector grows.
    let data = lens.iter().sum::<usize>() * bytes;
    let mut out = Cursor::new(Vec::with_capacity(data + (1 << 16)));
    let mut enc = TiffEncoder::new(&mut out).map_err(fail)?;
    let mut dir = enc.image_directory().map_err(fail)?;
    let (mut offsets, mut counts) = (Vec::new(), Vec::new());
    for k in 0..lens.len() {
        let offset = match strips {
            Strips::F32(s) => dir.write_data(&s[k][..]).map_err(fail)?,
            Strips::U8(s) => dir.write_data(&s[k][..]).map_err(fail)?,
        };
        counts.push((lens[k] * bytes) as u32);
        offsets.push(u32::try_from(offset).map_err(|_| "file over 4 GiB".to_string())?);
    }
    dir.write_tag(Tag::ImageWidth, grid.cols as u32)
        .map_err(fail)?;
    dir.write_tag(Tag::ImageLength, grid.rows as u32)
        .map_err(fail)?;
    dir.write_tag(Tag::BitsPerSample, &vec![bits; n][..])
        .map_err(fail)?;
    dir.write_tag(Tag::Compression, 1u16).map_err(fail)?;
    dir.write_tag(Tag::PhotometricInterpretation, 1u16)
        .map_err(fail)?;
    dir.write_tag(Tag::StripOffsets, &offsets[..])
        .map_err(fail)?;
    dir.write_tag(Tag::SamplesPerPixel, n as u16)
        .map_err(fail)?;
    dir.write_tag(Tag::RowsPerStrip, STRIP_ROWS as u32)
        .map_err(fail)?;
    dir.write_tag(Tag::StripByteCounts, &counts[..])
        .map_err(fail)?;
    dir.write_tag(Tag::PlanarConfiguration, 1u16)
        .map_err(fail)?;
    if n > 1 {
        // The bands past the first are data, not alpha (0 = unspecified).
        dir.write_tag(Tag::ExtraSamples, &vec![0u16; n - 1][..])
            .map_err(fail)?;
    }
    dir.write_tag(Tag::SampleFormat, &vec![format; n][..])
        .map_err(fail)?;
    let scale = [grid.cell_size[0], grid.cell_size[1], 0.0];
    let tie = [0.0, 0.0, 0.0, grid.origin[0], grid.origin[1], 0.0];
    dir.write_tag(Tag::ModelPixelScaleTag, &scale[..])
        .map_err(fail)?;
    dir.write_tag(Tag::ModelTiepointTag, &tie[..])
        .map_err(fail)?;
    dir.write_tag(Tag::GeoKeyDirectoryTag, &geokeys(grid)[..])
        .map_err(fail)?;
    if let Some(v) = nodata {
        dir.write_tag(Tag::GdalNodata, &*format!("{v}"))
            .map_err(fail)?;
    }
    dir.finish().map_err(fail)?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::super::geotiff::decode;
    use super::super::grid::Units;
    use super::*;

    fn grid(rows: usize, cols: usize, units: Units, crs: &str) -> Grid {
        Grid {
            rows,
            cols,
            cell_size: [5.0, 4.0],
            origin: [600_000.0, 5_000_000.0],
            crs: Some(crs.into()),
            units,
            elevation: vec![Some(0.0); rows * cols],
        }
    }

    /// One band reads back through our decoder with the same values, georeferencing, CRS and
    /// no data (multi-band files are checked with gdalinfo in tests/terrain_gdal.rs).
    #[test]
    fn one_band_round_trips() {
        let g = grid(37, 5, Units::Metres, "EPSG:32633");
        let mut band: Vec<f32> = (0..37 * 5).map(|k| k as f32 * 0.25).collect();
        band[7] = -9999.0;
        let bytes = encode(&g, Bands::F32(&[band.clone()]), Some(-9999.0)).unwrap();
        let back = decode(&bytes, "out", 1 << 20).unwrap();
        assert_eq!((back.rows, back.cols), (37, 5));
        assert_eq!(back.cell_size, g.cell_size);
        assert_eq!(back.origin, g.origin);
        assert_eq!(back.crs.as_deref(), Some("EPSG:32633"));
        for (k, z) in band.iter().enumerate() {
            let want = (k != 7).then_some(f64::from(*z));
            assert_eq!(back.elevation[k], want, "cell {k}");
        }
    }

    #[test]
    fn bad_band_shapes_are_errors() {
        let g = grid(3, 3, Units::Degrees, "EPSG:4326");
        assert!(encode(&g, Bands::U8(&[]), None).is_err());
        assert!(encode(&g, Bands::U8(&[vec![0; 8]]), None).is_err());
        assert!(encode(&g, Bands::U8(&[vec![0; 9], vec![1; 9]]), Some(255.0)).is_ok());
        // Strips of the wrong shape: one value short, or a strip missing.
        let ok = strips_of(&g, 2, |k, i| (k * 9 + i) as u8);
        assert!(encode_strips(&g, 2, &Strips::U8(ok.clone()), None).is_ok());
        let mut short = ok.clone();
        short[0].pop();
        assert!(encode_strips(&g, 2, &Strips::U8(short), None).is_err());
        assert!(encode_strips(&g, 2, &Strips::U8(Vec::new()), None).is_err());
        assert!(encode_strips(&g, 3, &Strips::U8(ok), None).is_err());
    }

    /// Strips interleave the bands pixel by pixel, north row first, in strips of
    /// [`STRIP_ROWS`] rows with a short last one.
    #[test]
    fn strips_interleave_bands_by_pixel() {
        let g = grid(37, 5, Units::Metres, "EPSG:32633");
        let s = strips_of(&g, 3, |k, i| 1000 * k + i);
        let lens: Vec<usize> = s.iter().map(Vec::len).collect();
        assert_eq!(lens, vec![16 * 5 * 3, 16 * 5 * 3, 5 * 5 * 3]);
        let flat: Vec<usize> = s.concat();
        let want: Vec<usize> = (0..37 * 5)
            .flat_map(|i| (0..3).map(move |k| 1000 * k + i))
            .collect();
        assert_eq!(flat, want);
    }
}
