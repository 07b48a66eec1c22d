//! Rendering end to end: a compiled [`Scene`](crate::scene::Scene) rendered on the CPU or the GPU
//! and written as one sample's files, or as a sequence of a pushed, sloshing liquid.
//!
//! - [`dispatch`]: which backend renders each camera, what it took, and the record of the choice;
//! - [`sample`]: one sample's files and its `meta.json`;
//! - [`sequence`]: a sequence's plan, its frame loop and `sequence.json`.
//!
//! The scene stays as compiled: every renderer is handed the frame it renders
//! ([`SceneFrame`](crate::sensor::SceneFrame)), the scene's rest frame for a still sample.

pub mod dispatch;
pub mod sample;
pub mod sequence;

pub use dispatch::{
    render_rgb, render_rgb_on, render_sensor, BackendRecord, FrameRenderer, RenderStats,
    SensorOutputs,
};
pub use sample::{meta, write_sample};
pub use sequence::{
    plan_sequence, render_sequence, render_sequence_into, SequenceOptions, SequenceOutputs,
    SequencePlan, SequenceTimings, MAX_SEQUENCE_FRAMES,
};
