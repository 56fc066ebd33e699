//! Soil per cell (terrain §3): a raster of uint8 classes on the DEM's grid and a legend from
//! class to soil. Class 0 and no data are unknown soil: such cells are `unknown` in a map, and
//! route samples on them are `unknown`.

use thiserror::Error;

use super::grid::Grid;
use crate::model::Soil;

/// The soils of a map: one class per cell, as an index into `soils`.
#[derive(Debug, Clone, PartialEq)]
pub struct SoilMap {
    /// Per cell, row-major, north row first: the index into `soils` (`None`: unknown soil).
    pub cell_soil: Vec<Option<u8>>,
    /// The legend's soils, in the order of `classes`.
    pub soils: Vec<Soil>,
    /// The class number of each entry of `soils`.
    pub classes: Vec<u8>,
}

/// Why a soil map does not fit its DEM or legend.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SoilMapError {
    /// Another grid than the DEM's.
    #[error("soil_map: {why}")]
    OtherGrid {
        /// How it differs.
        why: String,
    },
    /// A value that is not a class number.
    #[error("soil_map: cell {cell} holds {value}, not a class number 0–255")]
    NotAClass {
        /// Row-major cell index.
        cell: usize,
        /// The value.
        value: f64,
    },
    /// A class of the map that the legend does not name.
    #[error(
        "soil_classes.{class}: class {class} is in soil_map ({cells} cells) but not in the legend"
    )]
    MissingClass {
        /// The class.
        class: u8,
        /// How many cells have it.
        cells: usize,
    },
}

impl SoilMapError {
    /// The request field the error names.
    pub fn field(&self) -> String {
        match self {
            SoilMapError::MissingClass { class, .. } => format!("soil_classes.{class}"),
            _ => "soil_map".to_string(),
        }
    }
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-6 * scale
}

/// The soil map of `classes` (a raster decoded like a DEM, its values the classes) over `dem`,
/// with the legend `legend` (class → soil; class 0 is not a legend entry, it is unknown).
pub fn soil_map(
    dem: &Grid,
    classes: &Grid,
    legend: &[(u8, Soil)],
) -> Result<SoilMap, SoilMapError> {
    if (classes.rows, classes.cols) != (dem.rows, dem.cols) {
        return Err(SoilMapError::OtherGrid {
            why: format!(
                "{} × {} cells, the DEM has {} × {}; give the soil map on the DEM's grid",
                classes.rows, classes.cols, dem.rows, dem.cols
            ),
        });
    }
    let [dx, dy] = dem.cell_size;
    if !(close(classes.cell_size[0], dx, dx)
        && close(classes.cell_size[1], dy, dy)
        && close(classes.origin[0], dem.origin[0], dx)
        && close(classes.origin[1], dem.origin[1], dy))
        || classes.units != dem.units
    {
        return Err(SoilMapError::OtherGrid {
            why: format!(
                "origin {:?} and cell size {:?}, the DEM's are {:?} and {:?}; give the soil map on \
                 the DEM's grid",
                classes.origin, classes.cell_size, dem.origin, dem.cell_size
            ),
        });
    }
    classes_map(&classes.elevation, legend)
}

/// The soil map of per-cell class values (`None` or 0: unknown) with the legend `legend`.
pub fn classes_map(values: &[Option<f64>], legend: &[(u8, Soil)]) -> Result<SoilMap, SoilMapError> {
    // Class → index into the legend (255 = not in it).
    let mut index = [u8::MAX; 256];
    for (i, (class, _)) in legend.iter().enumerate() {
        index[*class as usize] = i as u8;
    }
    let mut missing = [0usize; 256];
    let mut cell_soil = Vec::with_capacity(values.len());
    for (cell, v) in values.iter().enumerate() {
        let soil = match *v {
            None | Some(0.0) => None,
            Some(x) if x.fract() == 0.0 && (1.0..=255.0).contains(&x) => {
                let class = x as u8;
                let i = index[class as usize];
                if i == u8::MAX {
                    missing[class as usize] += 1;
                    None
                } else {
                    Some(i)
                }
            }
            Some(value) => return Err(SoilMapError::NotAClass { cell, value }),
        };
        cell_soil.push(soil);
    }
    if let Some(class) = (1..256).find(|c| missing[*c] > 0) {
        return Err(SoilMapError::MissingClass {
            class: class as u8,
            cells: missing[class],
        });
    }
    Ok(SoilMap {
        cell_soil,
        soils: legend.iter().map(|(_, s)| *s).collect(),
        classes: legend.iter().map(|(c, _)| *c).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::presets;
    use crate::terrain::grid::Units;

    fn grid(values: Vec<Option<f64>>) -> Grid {
        Grid {
            rows: 3,
            cols: 3,
            cell_size: [10.0, 10.0],
            origin: [0.0, 30.0],
            crs: None,
            units: Units::Metres,
            elevation: values,
        }
    }

    #[test]
    fn classes_index_the_legend_and_zero_or_no_data_is_unknown() {
        let sand = presets::soil("dry_sand").unwrap();
        let clay = presets::soil("lean_clay_22").unwrap();
        let legend = [(7, clay), (3, sand)];
        let v = [3.0, 7.0, 0.0, 3.0, 3.0, 7.0, 7.0, 3.0, 3.0];
        let mut values: Vec<Option<f64>> = v.iter().map(|x| Some(*x)).collect();
        values[4] = None;
        let dem = grid(vec![Some(1.0); 9]);
        let m = soil_map(&dem, &grid(values), &legend).unwrap();
        assert_eq!(
            m.cell_soil,
            [
                Some(1),
                Some(0),
                None,
                Some(1),
                None,
                Some(0),
                Some(0),
                Some(1),
                Some(1)
            ]
        );
        assert_eq!(m.soils, [clay, sand]);
        assert_eq!(m.classes, [7, 3]);
    }

    #[test]
    fn a_class_missing_from_the_legend_or_another_grid_is_named() {
        let sand = presets::soil("dry_sand").unwrap();
        let dem = grid(vec![Some(1.0); 9]);
        let mut v = vec![Some(3.0); 9];
        v[2] = Some(9.0);
        v[5] = Some(9.0);
        let e = soil_map(&dem, &grid(v.clone()), &[(3, sand)]).unwrap_err();
        assert_eq!(e, SoilMapError::MissingClass { class: 9, cells: 2 });
        assert_eq!(e.field(), "soil_classes.9");
        v[2] = Some(2.5);
        let e = soil_map(&dem, &grid(v), &[(3, sand)]).unwrap_err();
        assert!(matches!(e, SoilMapError::NotAClass { cell: 2, .. }), "{e}");
        let mut shifted = grid(vec![Some(3.0); 9]);
        shifted.origin[0] += 5.0;
        let e = soil_map(&dem, &shifted, &[(3, sand)]).unwrap_err();
        assert!(matches!(e, SoilMapError::OtherGrid { .. }), "{e}");
        assert_eq!(e.field(), "soil_map");
    }
}
