//! Datasets: sweep files and their expansion, shards, resumable generation with a manifest,
//! inspection and previews. The file formats and the output folders are [`crate::io`]'s.

pub mod generate;
pub mod inspect;
pub mod preview;
pub mod shard;
pub mod sweep;
