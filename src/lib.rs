//! # liquidsim
//!
//! A simulator and dataset generator for liquids in cups, pots and bowls as an RGB-D
//! structured-light camera (Kinect v1, ASUS Xtion) sees them.
//!
//! ## Architecture (data flow, one way)
//!
//! ```text
//! sweep (TOML) ─▶ dataset::sweep ─▶ one scene file per sample (dataset::generate, --shard i/N)
//!                                                         ▼
//! scene file (TOML) ─▶ scene::desc ─▶ scene::build ─▶ World (flat, GPU-ready arrays + BVH)
//!   geometry (lathe cups, glTF, free surface) ─┘          │
//!                                 trace::cpu (the oracle) ├─▶ gpu (WGSL kernels via wgpu)
//!                                                         ▼
//!      sensor::rgb ─▶ Frame { rgb, depth_gt, labels }     sensor::structured_light ─▶ IR, depth
//!                                                         ▼
//!      dataset (PNG / EXR / JSON, atomic sample folders, manifest.jsonl, inspect, preview)
//!                                                         ▼
//!      estimate::fill (reads sensor outputs only) ─▶ eval::fill (joins the truth: tables, plots)
//!
//! slosh (modes, damping, push) ─▶ each frame's free surface ─▶ pipeline::render_sequence
//!      ─▶ frames/NNNNN/depth.exr + sequence.json ─▶ estimate::viscosity ─▶ eval::viscosity
//! ```
//!
//! - [`scene`] parses strict TOML ([`scene::desc`]), looks liquids up in the library
//!   ([`scene::liquids`]) and compiles everything into a [`world::World`].
//! - [`geometry`] builds labelled container meshes and the liquid's closed volume: the container's
//!   inner surface below the free surface plus the free surface itself.
//! - [`trace::cpu`] answers closest-hit and transmittance queries and follows specular chains with
//!   exact Fresnel, Snell and total internal reflection ([`optics`]).
//! - [`sensor::rgb`] is the RGB camera, [`sensor::structured_light`] the Kinect-style depth sensor
//!   (projector, IR image, [`sensor::ideal_depth`] traced straight to the projector, or [`depth`]
//!   by block matching, a pure image algorithm); [`pipeline`] renders and writes one sample.
//! - [`gpu`] runs the same passes as WGSL compute kernels; every kernel mirrors a CPU function and
//!   is tested against it.
//! - [`slosh`] makes the liquid move: the container's sloshing modes (exact cylinder modes, a
//!   Rayleigh–Ritz solve for any axisymmetric wall), their viscous damping and a push.
//! - [`dataset`] expands sweeps (still views or pushed sequences), renders them resumably and
//!   shardably, and inspects the result.
//! - [`estimate`] holds the papers' estimators, which see only what a sensor gives; [`eval`] runs
//!   them over datasets and reports against the ground truth.
//! - [`records`] are the typed, versioned JSON files every command writes; [`schema`] publishes
//!   their JSON Schemas (`docs/schema/`). Output folders are claimed and replaced only under the
//!   ownership rules of [`io::output_dir`].
//! - [`validate`] holds the field validators (and their error, [`validate::Invalid`]) that the
//!   scene compiler and the sensor check their inputs with.
//!
//! ## Layers
//!
//! The modules depend one way, bottom to top; a module uses only the layers below its own:
//! leaves ([`rng`], [`optics`], [`input`], [`io`], [`validate`], [`records`], [`gpu_types`], [`profile`]) →
//! [`geometry`] → [`world`] → [`trace`] → [`depth`] → [`sensor`] → [`slosh`] → [`scene`] →
//! [`gpu`] → [`pipeline`] → [`dataset`] → [`estimate`] → [`eval`] → [`schema`], [`bench`](mod@bench). Each
//! lower layer builds from parameters it owns (the sensor from its `[sensor]` table, the sloshing
//! model from a filled container), so the scene compiler hands parts down and nothing reaches
//! up. `tests/it/module_layers.rs` checks this order, and that no module folder's submodules form a
//! cycle.

//! ## Example
//!
//! ```
//! use liquidsim::scene::{self, Overrides};
//! let ov = Overrides { width_px: Some(64), height_px: Some(48), spp: Some(1), seed: None };
//! let scene = scene::load(std::path::Path::new("scenes/mug_water.toml"), &ov).unwrap();
//! let (frame, stats) = liquidsim::pipeline::render_rgb(&scene, &|| {});
//! assert_eq!(frame.rgb.len(), 64 * 48);
//! assert!(stats.rays > 0);
//! // Three quarters of "full" (2 cm below the 95 mm rim of the default mug, above its 7 mm bottom).
//! assert!((scene.fill.fill_height_m - 0.75 * (0.095 - 0.02 - 0.007)).abs() < 1e-6);
//! ```

#![warn(missing_docs)]

pub mod bench;
pub mod dataset;
pub mod depth;
pub mod estimate;
pub mod eval;
pub mod export;
pub mod geometry;
pub mod gpu;
pub mod gpu_types;
pub mod input;
pub mod io;
pub mod optics;
pub mod pipeline;
pub mod profile;
pub mod records;
pub mod rng;
pub mod scene;
pub mod schema;
pub mod sensor;
pub mod slosh;
pub mod trace;
pub mod validate;
pub mod world;
