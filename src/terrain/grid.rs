//! An elevation grid (terrain §2): north row first, west column first, with its
//! georeferencing and metric cell sizes. Decoders (the inline JSON grid, GeoTIFF) build it; the
//! geometry of §3 reads it.

use thiserror::Error;

/// Why a grid cannot be used (terrain §2): each names the part or field at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GridError {
    /// Fewer than 3 rows or columns: no interior cell has a 3×3 window.
    #[error("{field}: the grid must be at least 3 × 3 cells, got {rows} × {cols}")]
    TooSmall {
        /// The field or part.
        field: &'static str,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
    },
    /// The elevation count does not match rows × cols.
    #[error("{field}: {got} values for {rows} × {cols} cells")]
    WrongLength {
        /// The field or part.
        field: &'static str,
        /// Values given.
        got: usize,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A cell size that is not a positive finite number.
    #[error("{field}: cell sizes must be positive and finite, got [{dx}, {dy}]")]
    BadCellSize {
        /// The field or part.
        field: &'static str,
        /// East–west size.
        dx: f64,
        /// North–south size.
        dy: f64,
    },
    /// An elevation or origin that is not finite (NaN or infinity; no data is `None`).
    #[error("{field}: must be finite")]
    NotFinite {
        /// The field, with its index.
        field: String,
    },
    /// A geographic grid whose rows reach a pole (metric cell widths vanish).
    #[error("{field}: a geographic grid must stay within ±89.9° latitude")]
    Polar {
        /// The field or part.
        field: &'static str,
    },
}

/// Units of the grid's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// A projected CRS in metres: coordinates and cell sizes are metres.
    Metres,
    /// A geographic CRS: coordinates and cell sizes are degrees of longitude and latitude.
    Degrees,
}

/// An elevation grid and its georeferencing.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Rows (north to south).
    pub rows: usize,
    /// Columns (west to east).
    pub cols: usize,
    /// Cell size `[dx, dy]` in the CRS's units (both positive).
    pub cell_size: [f64; 2],
    /// Coordinates of the grid's north-west corner `[x_west, y_north]`, CRS units.
    pub origin: [f64; 2],
    /// The CRS as given (`EPSG:32616`), if any.
    pub crs: Option<String>,
    /// Coordinate units.
    pub units: Units,
    /// Elevations, m, row-major, north row first; `None` = no data.
    pub elevation: Vec<Option<f64>>,
}

/// Metres per degree of latitude (terrain §2).
pub const M_PER_DEG_LAT: f64 = 110_574.0;
/// Metres per degree of longitude at the equator (terrain §2).
pub const M_PER_DEG_LON: f64 = 111_320.0;

impl Grid {
    /// Checks the shape, the sizes and the values (`field` names the part in errors).
    pub fn checked(self, field: &'static str) -> Result<Grid, GridError> {
        let (rows, cols) = (self.rows, self.cols);
        if rows < 3 || cols < 3 {
            return Err(GridError::TooSmall { field, rows, cols });
        }
        if self.elevation.len() != rows.saturating_mul(cols) {
            return Err(GridError::WrongLength {
                field,
                got: self.elevation.len(),
                rows,
                cols,
            });
        }
        let [dx, dy] = self.cell_size;
        if !(dx > 0.0 && dy > 0.0 && dx.is_finite() && dy.is_finite()) {
            return Err(GridError::BadCellSize { field, dx, dy });
        }
        if !(self.origin[0].is_finite() && self.origin[1].is_finite()) {
            return Err(GridError::NotFinite {
                field: format!("{field}.origin"),
            });
        }
        if let Some(k) = self
            .elevation
            .iter()
            .position(|z| z.is_some_and(|z| !z.is_finite()))
        {
            return Err(GridError::NotFinite {
                field: format!("{field}.elevation_m[{k}]"),
            });
        }
        if self.units == Units::Degrees {
            let (north, south) = (self.row_latitude(0), self.row_latitude(rows - 1));
            if north.abs() > 89.9 || south.abs() > 89.9 {
                return Err(GridError::Polar { field });
            }
        }
        Ok(self)
    }

    /// Elevation at `(row, col)`, m (`None`: no data or outside the grid).
    pub fn at(&self, row: usize, col: usize) -> Option<f64> {
        if row >= self.rows || col >= self.cols {
            return None;
        }
        self.elevation[row * self.cols + col]
    }

    /// Latitude of the centre of `row`, degrees (geographic grids).
    pub fn row_latitude(&self, row: usize) -> f64 {
        self.origin[1] - (row as f64 + 0.5) * self.cell_size[1]
    }

    /// Cell size `[dx, dy]` in metres for `row`: as given for projected grids; for geographic
    /// ones `dx = Δλ · 111 320 · cos φ_row`, `dy = Δφ · 110 574` (terrain §2).
    pub fn metric_cell_size(&self, row: usize) -> [f64; 2] {
        match self.units {
            Units::Metres => self.cell_size,
            Units::Degrees => {
                let phi = self.row_latitude(row).to_radians();
                [
                    self.cell_size[0] * M_PER_DEG_LON * phi.cos(),
                    self.cell_size[1] * M_PER_DEG_LAT,
                ]
            }
        }
    }

    /// The grid's extent `[x_west, x_east, y_south, y_north]`, CRS units.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.origin[0],
            self.origin[0] + self.cols as f64 * self.cell_size[0],
            self.origin[1] - self.rows as f64 * self.cell_size[1],
            self.origin[1],
        ]
    }

    /// Centre of cell `(row, col)` in CRS coordinates `[x, y]`.
    pub fn cell_centre(&self, row: usize, col: usize) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.cell_size[0],
            self.origin[1] - (row as f64 + 0.5) * self.cell_size[1],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(rows: usize, cols: usize) -> Vec<Option<f64>> {
        vec![Some(100.0); rows * cols]
    }

    /// A metric grid of `rows × cols` cells of `cell` m at the origin (not yet checked).
    fn metric(rows: usize, cols: usize, cell: [f64; 2], elevation: Vec<Option<f64>>) -> Grid {
        Grid {
            rows,
            cols,
            cell_size: cell,
            origin: [0.0, 0.0],
            crs: None,
            units: Units::Metres,
            elevation,
        }
    }

    #[test]
    fn shape_and_values_are_checked_with_the_field_named() {
        assert!(
            metric(3, 4, [10.0, 10.0], flat(3, 4))
                .checked("dem")
                .is_ok()
        );
        let e = metric(2, 4, [10.0, 10.0], flat(2, 4)).checked("dem");
        assert!(matches!(e, Err(GridError::TooSmall { rows: 2, .. })));
        let e = metric(3, 3, [10.0, 10.0], flat(3, 4)).checked("dem");
        assert!(matches!(e, Err(GridError::WrongLength { got: 12, .. })));
        let e = metric(3, 3, [0.0, 10.0], flat(3, 3)).checked("dem");
        assert!(matches!(e, Err(GridError::BadCellSize { .. })));
        let mut z = flat(3, 3);
        z[4] = Some(f64::NAN);
        let e = metric(3, 3, [1.0, 1.0], z).checked("dem");
        assert_eq!(
            e.unwrap_err().to_string(),
            "dem.elevation_m[4]: must be finite"
        );
        let polar = Grid {
            origin: [0.0, 90.0],
            units: Units::Degrees,
            ..metric(3, 3, [0.1, 0.1], flat(3, 3))
        };
        assert!(matches!(polar.checked("dem"), Err(GridError::Polar { .. })));
    }

    #[test]
    fn geographic_cells_in_metres() {
        // 1 arc-second cells whose first row is centred on 60° N.
        let d = 1.0 / 3600.0;
        let g = Grid {
            origin: [10.0, 60.0 + d / 2.0],
            crs: Some("EPSG:4326".into()),
            units: Units::Degrees,
            ..metric(3, 3, [d, d], flat(3, 3))
        }
        .checked("dem")
        .unwrap();
        let [dx, dy] = g.metric_cell_size(0);
        assert!((dx - d * 111_320.0 * 0.5).abs() < 1e-9, "{dx}");
        assert!((dy - d * 110_574.0).abs() < 1e-9, "{dy}");
        // Rows run north to south: further south, wider.
        assert!(g.metric_cell_size(2)[0] > dx);
        assert_eq!(g.cell_centre(0, 0), [10.0 + d / 2.0, 60.0]);
    }
}
