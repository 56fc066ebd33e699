//! nav2 `map_server` maps out (terrain §4): a PGM (P5, 8-bit) image and its YAML, in
//! `mode: raw`, so the cell values are the costs themselves: 0–99 the cost scaled over the
//! request's feasible range, 100 lethal, 255 unknown. The YAML's `origin` is the lower-left
//! pixel's corner (map_server's rule), and `resolution` needs square metric cells.

use super::grid::Grid;

/// Raw value of a lethal cell (infeasible).
pub const LETHAL: u8 = 100;
/// Raw value of an unknown cell (no slope, outside the DEM).
pub const UNKNOWN: u8 = 255;

/// A cell's answer for the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    /// Feasible at this cost.
    Cost(f64),
    /// Infeasible.
    Lethal,
    /// No answer.
    Unknown,
}

/// Raw values: feasible costs scaled linearly over `[lo, hi]` to 0–99 (all 0 when the range is
/// empty), 100 lethal, 255 unknown.
pub fn raw_values(cells: &[Cell], lo: f64, hi: f64) -> Vec<u8> {
    let span = hi - lo;
    cells
        .iter()
        .map(|c| match *c {
            Cell::Cost(x) if span > 0.0 => (((x - lo) / span).clamp(0.0, 1.0) * 99.0).round() as u8,
            Cell::Cost(_) => 0,
            Cell::Lethal => LETHAL,
            Cell::Unknown => UNKNOWN,
        })
        .collect()
}

/// The feasible cost range of `cells` (`None` when nothing is feasible).
pub fn feasible_range(cells: &[Cell]) -> Option<(f64, f64)> {
    cells.iter().fold(None, |r, c| match (*c, r) {
        (Cell::Cost(x), None) => Some((x, x)),
        (Cell::Cost(x), Some((lo, hi))) => Some((lo.min(x), hi.max(x))),
        (_, r) => r,
    })
}

/// The `any` layer (terrain §4): per cell, the least cost over the directions that are
/// feasible; lethal when none is; unknown when the cell has no answer in any direction.
pub fn any_layer(layers: &[Vec<Cell>]) -> Vec<Cell> {
    combine(layers, |a, b| match (a, b) {
        (Cell::Cost(x), Cell::Cost(y)) => Cell::Cost(x.min(y)),
        (Cell::Cost(x), _) | (_, Cell::Cost(x)) => Cell::Cost(x),
        (Cell::Lethal, _) | (_, Cell::Lethal) => Cell::Lethal,
        _ => Cell::Unknown,
    })
}

/// The `all` layer (terrain §4): per cell, the worst direction: unknown when any direction
/// is, else lethal when any is, else the largest cost.
pub fn all_layer(layers: &[Vec<Cell>]) -> Vec<Cell> {
    combine(layers, |a, b| match (a, b) {
        (Cell::Unknown, _) | (_, Cell::Unknown) => Cell::Unknown,
        (Cell::Lethal, _) | (_, Cell::Lethal) => Cell::Lethal,
        (Cell::Cost(x), Cell::Cost(y)) => Cell::Cost(x.max(y)),
    })
}

fn combine(layers: &[Vec<Cell>], f: impl Fn(Cell, Cell) -> Cell) -> Vec<Cell> {
    let Some((first, rest)) = layers.split_first() else {
        return Vec::new();
    };
    let mut out = first.clone();
    for l in rest {
        for (o, c) in out.iter_mut().zip(l) {
            *o = f(*o, *c);
        }
    }
    out
}

/// The binary PGM (P5, maxval 255) of `values`, `rows × cols`, north row first (the image's top
/// row, as map_server reads it).
pub fn pgm(rows: usize, cols: usize, values: &[u8]) -> Vec<u8> {
    let mut out = format!("P5\n{cols} {rows}\n255\n").into_bytes();
    out.extend_from_slice(values);
    out
}

/// Why a grid cannot be a nav2 map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Nav2Error {
    /// Cells that are not square in metres (map_server has one `resolution`).
    #[error("nav2 maps need square cells: this grid's are {dx} × {dy} m")]
    NotSquare {
        /// East–west, m.
        dx: f64,
        /// North–south, m.
        dy: f64,
    },
    /// A geographic grid (its metric cells change with latitude).
    #[error("nav2 maps need a projected grid in metres; warp the DEM first (gdalwarp)")]
    Geographic,
}

/// The map's YAML for `image` (the PGM's file name) on `grid`.
pub fn yaml(grid: &Grid, image: &str) -> Result<String, Nav2Error> {
    if grid.units != super::grid::Units::Metres {
        return Err(Nav2Error::Geographic);
    }
    let [dx, dy] = grid.cell_size;
    if (dx - dy).abs() > 1e-9 * dx.max(dy) {
        return Err(Nav2Error::NotSquare { dx, dy });
    }
    // map_server's origin is the lower-left pixel's lower-left corner.
    let x = grid.origin[0];
    let y = grid.origin[1] - grid.rows as f64 * dy;
    Ok(format!(
        "image: {image}\nmode: raw\nresolution: {dx}\norigin: [{x}, {y}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n"
    ))
}

#[cfg(test)]
mod tests {
    use super::super::grid::Units;
    use super::*;

    fn grid(cell: [f64; 2], units: Units) -> Grid {
        Grid {
            rows: 3,
            cols: 4,
            cell_size: cell,
            origin: [1000.0, 2000.0],
            crs: None,
            units,
            elevation: vec![Some(0.0); 12],
        }
    }

    /// A reader that follows map_server's rules (nav2_map_server `loadMapFromFile`): the PGM's
    /// top row is the map's last row (y up), `mode: raw` keeps the values, the origin is the
    /// lower-left corner of the lower-left pixel.
    fn read_map(pgm: &[u8], yaml: &str) -> (Vec<Vec<u8>>, f64, [f64; 2]) {
        // The header: four whitespace-separated ASCII tokens, then one whitespace byte.
        let mut head: Vec<String> = Vec::new();
        let mut token = String::new();
        for &b in pgm {
            if b.is_ascii_whitespace() {
                if !token.is_empty() {
                    head.push(std::mem::take(&mut token));
                    if head.len() == 4 {
                        break;
                    }
                }
            } else {
                token.push(b as char);
            }
        }
        assert_eq!(head[0], "P5");
        let (w, h): (usize, usize) = (head[1].parse().unwrap(), head[2].parse().unwrap());
        assert_eq!(head[3], "255");
        let start = pgm.len() - w * h;
        // Map row 0 is the bottom of the image.
        let rows = (0..h)
            .map(|r| pgm[start + (h - 1 - r) * w..start + (h - r) * w].to_vec())
            .collect();
        let field = |k: &str| {
            yaml.lines()
                .find_map(|l| l.strip_prefix(&format!("{k}: ")))
                .unwrap_or_else(|| panic!("{k} missing"))
                .to_string()
        };
        assert_eq!(field("mode"), "raw");
        assert_eq!(field("negate"), "0");
        let res: f64 = field("resolution").parse().unwrap();
        let o: Vec<f64> = field("origin")
            .trim_matches(|c| c == '[' || c == ']')
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect();
        (rows, res, [o[0], o[1]])
    }

    #[test]
    fn maps_read_back_by_the_map_server_rules() {
        let g = grid([5.0, 5.0], Units::Metres);
        let cells: Vec<Cell> = (0..12)
            .map(|k| match k {
                3 => Cell::Lethal,
                7 => Cell::Unknown,
                k => Cell::Cost(1.0 + k as f64),
            })
            .collect();
        let (lo, hi) = feasible_range(&cells).unwrap();
        assert_eq!((lo, hi), (1.0, 12.0));
        let raw = raw_values(&cells, lo, hi);
        assert_eq!(raw[0], 0);
        assert_eq!(raw[11], 99);
        assert_eq!(raw[3], LETHAL);
        assert_eq!(raw[7], UNKNOWN);
        let image = pgm(3, 4, &raw);
        let (map, res, origin) = read_map(&image, &yaml(&g, "dir_000.pgm").unwrap());
        assert_eq!(res, 5.0);
        // The grid's north-west corner is (1000, 2000); 3 rows of 5 m below it.
        assert_eq!(origin, [1000.0, 1985.0]);
        // Map row 0 (south) is the grid's last row; the north-east cell is map (2, 3).
        assert_eq!(map[0], raw[8..12].to_vec());
        assert_eq!(map[2][3], LETHAL);
    }

    #[test]
    fn any_and_all_layers() {
        use Cell::*;
        let north = vec![Cost(2.0), Lethal, Unknown, Cost(5.0), Lethal];
        let east = vec![Cost(3.0), Cost(4.0), Unknown, Cost(1.0), Lethal];
        let layers = [north, east];
        assert_eq!(
            any_layer(&layers),
            vec![Cost(2.0), Cost(4.0), Unknown, Cost(1.0), Lethal]
        );
        assert_eq!(
            all_layer(&layers),
            vec![Cost(3.0), Lethal, Unknown, Cost(5.0), Lethal]
        );
        assert!(any_layer(&[]).is_empty());
    }

    #[test]
    fn non_square_or_geographic_grids_are_refused() {
        assert_eq!(
            yaml(&grid([5.0, 4.0], Units::Metres), "x.pgm"),
            Err(Nav2Error::NotSquare { dx: 5.0, dy: 4.0 })
        );
        assert_eq!(
            yaml(&grid([0.001, 0.001], Units::Degrees), "x.pgm"),
            Err(Nav2Error::Geographic)
        );
        assert_eq!(feasible_range(&[Cell::Lethal, Cell::Unknown]), None);
        assert_eq!(raw_values(&[Cell::Cost(3.0)], 3.0, 3.0), vec![0]);
    }
}
