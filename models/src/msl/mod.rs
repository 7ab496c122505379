//! Examples of the Modelica Standard Library, built from our components, with the reference
//! results they must reproduce (`models/data/reference`).

pub mod backlash;
pub mod coupled_clutches;
pub mod dcee_start;
pub mod dcpm_start;
pub mod lossy_gear_demo;
pub mod simple_gear_shift;
pub mod vehicle;
