//! GeoTIFFs out (terrain.md §4): one band per direction, float32 costs or uint8 status codes,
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
    if n == 0 || n > u16::MAX as usize {
        return Err(format!("{n} bands"));
    }
    if let Some(k) = (0..n).find(|&k| bands.band_len(k) != cells) {
        return Err(format!(
            "band {k} has {} values for {cells} cells",
            bands.band_len(k)
        ));
    }
    let (bits, format): (u16, u16) = match bands {
        Bands::F32(_) => (32, 3),
        Bands::U8(_) => (8, 1),
    };
    let fail = |e: tiff::TiffError| e.to_string();
    let mut out = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).map_err(fail)?;
    let mut dir = enc.image_directory().map_err(fail)?;
    // Pixel-interleaved strips of STRIP_ROWS rows.
    let (mut offsets, mut counts) = (Vec::new(), Vec::new());
    for first in (0..grid.rows).step_by(STRIP_ROWS) {
        let last = (first + STRIP_ROWS).min(grid.rows);
        let range = first * grid.cols..last * grid.cols;
        let offset = match bands {
            Bands::F32(b) => {
                let strip: Vec<f32> = range
                    .flat_map(|i| b.iter().map(move |band| band[i]))
                    .collect();
                counts.push((strip.len() * 4) as u32);
                dir.write_data(&strip[..]).map_err(fail)?
            }
            Bands::U8(b) => {
                let strip: Vec<u8> = range
                    .flat_map(|i| b.iter().map(move |band| band[i]))
                    .collect();
                counts.push(strip.len() as u32);
                dir.write_data(&strip[..]).map_err(fail)?
            }
        };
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
    }
}
