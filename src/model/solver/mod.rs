//! The equilibrium solver of model §5: unknowns and residuals (`equilibrium`), damped Newton
//! (`newton`), pre-checks, continuation and classification (`solve`), the skid-steer validation
//! mode (`single_unit`), and the cancellation flag every solve checks (`cancel`).

pub mod cancel;
mod classify;
pub mod equilibrium;
pub mod newton;
pub mod single_unit;
pub mod solve;
