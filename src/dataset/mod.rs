//! Writing samples to disk: file formats and atomic sample folders.

pub mod formats;
pub mod writer;
