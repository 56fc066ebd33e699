//! Terrain for planners (terrain.md): elevation grids and their geometry, on top of the model.
//! Pure and synchronous like `crate::model`.
//!
//! - `grid`: the elevation grid, its georeferencing and metric cell sizes (§2);
//! - `geometry`: Horn slope and aspect per cell, travel azimuth → spec heading (§3);
//! - `geotiff`: GeoTIFF DEMs in (§2); `geotiff_out`: GeoTIFF bands out (§4);
//! - `lattice`: (cell, direction) pairs rounded to the distinct points to solve (§4);
//! - `map`: a map's plan (geometry, lattice, problems) and its layers and summary (§4);
//! - `nav2`: nav2 map_server PGM + YAML maps out (§4);
//! - `path`: route polylines, points by distance, azimuth and signed curvature (§5);
//! - `picture`: the PNG picture of a map (§4); `route`: a route's samples and problems (§5);
//! - `soil_map`: soil per cell from a class raster and its legend (§3).

pub mod geometry;
pub mod geotiff;
pub mod geotiff_out;
pub mod grid;
pub mod lattice;
pub mod map;
pub mod nav2;
pub mod path;
pub mod picture;
pub mod route;
pub mod soil_map;
