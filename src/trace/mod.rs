//! Ray tracing backends over the [`World`](crate::world::World). The CPU backend is the oracle.

pub mod bvh;
pub mod cpu;

pub use cpu::{specular_chain, Band, ChainEnd, Hit};
