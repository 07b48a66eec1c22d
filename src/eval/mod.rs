//! Evaluation: the only place where estimates meet the ground truth. [`fill`] runs paper 1's
//! estimators over a dataset and writes the analogues of its tables; [`plot`] draws the figures.

pub mod fill;
pub mod plot;
pub mod viscosity;
