//! The physics of model §2–§4 and §6.4: kinematics, vertical loads and pressures, soil sinkage
//! and resistances, the track–soil shear laws, one unit's tracks, and the steering cylinders.

pub mod friction;
pub mod hydraulics;
pub mod kinematics;
pub mod loads;
pub mod soil;
pub mod track;
