//! Evaluation: the only place where estimates meet the ground truth. [`fill`] runs paper 1's
//! estimators over a dataset and writes the analogues of its tables, [`viscosity`] paper 2's
//! protocol; each draws its own figures in `plot`'s frame, and both summarise with
//! [`stats`]. A user's own estimator is scored beside the papers' from a file of its
//! [`predictions`], and `--fail-above` thresholds check a report's metrics. The submodules
//! depend one way: `fill` and `viscosity` on `plot`, `predictions` and `stats`, never on each
//! other.

use anyhow::{Context, Result};
use std::path::Path;

pub mod fill;
mod plot;
pub mod predictions;
pub mod stats;
pub mod viscosity;

/// Writes `bytes` to `out/name` all or nothing ([`crate::io::write_atomically`]), so a report
/// folder never holds a half-written file.
pub(crate) fn write_atomically(out: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    let path = out.join(name);
    crate::io::write_atomically(&path, bytes)
        .with_context(|| format!("{}: cannot write", path.display()))
}
