//! Sloshing: linear potential-flow modes of the liquid in its container and their viscous damping
//! (docs/physics.md §2, paper 2).
//!
//! - [`modes`]: the exact cases (upright cylinder: Bessel modes; rectangular tank) and the
//!   dispersion relation with surface tension.
//! - [`ritz`]: a Rayleigh–Ritz solve on the liquid's meridian domain for any axisymmetric
//!   container (bowls, tapered mugs, lathe and glTF profiles); it reproduces the exact cases.
//! - [`container`]: the Ritz modes of a real container, its wall read off the mesh.
//! - [`damping`]: Stokes boundary layer on walls and bottom plus the bulk term, the frequency shift,
//!   and the overdamped regime of very viscous liquids.
//! - [`excitation`]: pushes (ballistic human, minimum-jerk robot) and the forced damped modal
//!   oscillators; [`surface`]: the resulting elevation of a cylinder's surface, with spill checks.
//! - [`nonlinear`]: how hard the linear model may be driven (the weakly nonlinear frequency
//!   shift of Tadjbakhsh & Keller bounds the wall elevation).
//!
//! - [`desc`]: the `[slosh]` table of a scene file (the push and the model's size).
//! - [`sequence`]: a plan (a container's modes, damped, driven by a `[slosh]` push) turned into
//!   each frame's free surface; `pipeline::render_sequence` renders the frames and the dataset
//!   generator sweeps trials of them.
//!
//! The model builds from its own parameters ([`container::FilledContainer`], [`desc::SloshDesc`]);
//! the scene compiler hands them over (`Scene::filled_container`, `SloshPlan::for_scene`).
// Input reaches these modules: no panicking shortcuts outside tests (issue 23).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod container;
pub mod damping;
pub mod desc;
pub mod excitation;
pub mod modes;
pub mod nonlinear;
pub mod ritz;
pub mod sequence;
pub mod surface;

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;
