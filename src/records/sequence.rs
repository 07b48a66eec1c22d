//! `sequence.json`: a rendered sequence's modal truth, frame by frame (the push, the modes and
//! each frame's amplitudes), beside `frames/NNNNN/`. Written as [`SequenceRecord`]; read back
//! as [`SensorSequence`] by the viscosity estimator (the frame count alone: a recording's) and
//! as [`SequenceEntry`] by `eval viscosity` (the truth it reports), their fields optional so
//! that a record of another liquidsim still reads.

use super::{FormatVersion, SEQUENCE_VERSION};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The `sequence.json` of a sequence.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct SequenceRecord {
    /// [`SEQUENCE_VERSION`].
    pub format_version: FormatVersion<SEQUENCE_VERSION>,
    /// The scene file as given (`scene.toml` inside a dataset sample).
    pub scene: String,
    /// Frame rate, Hz.
    pub fps: f64,
    /// Frames rendered.
    pub frames: u32,
    /// What each frame holds.
    pub outputs: SequenceOutputs,
    /// Liquid name.
    pub liquid: String,
    /// Its kinematic viscosity, cSt.
    pub viscosity_cst: f32,
    /// Whether the modes oscillate (false: overdamped, every mode creeps back).
    pub oscillates: bool,
    /// The push.
    pub push: PushRecord,
    /// Radius of the mean free surface, metres.
    pub surface_radius_m: f64,
    /// The driven modes.
    pub modes: Vec<ModeRecord>,
    /// Every frame's truth, in order.
    pub per_frame: Vec<FrameTruth>,
}

/// The push that excites the liquid, as rendered (a `peak_fraction` resolved to its distance).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PushRecord {
    /// `human` (near-ballistic) or `robot` (jerk-limited).
    #[schemars(extend("enum" = ["human", "robot"]))]
    pub kind: String,
    /// Distance the container travels, metres.
    pub distance_m: f64,
    /// The fraction of the highest wall elevation the scene asked for, if it set the push that
    /// way.
    pub peak_fraction: Option<f32>,
    /// Duration of the push, seconds.
    pub duration_s: f64,
    /// Whether the container comes back to its start.
    pub back_and_forth: bool,
    /// Direction, degrees from world +x.
    pub direction_deg: f32,
    /// Factor on the modal surface elevation (1: the linear model's).
    pub surface_factor: f32,
}

/// One driven sloshing mode.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct ModeRecord {
    /// λ = ω² R_s / g (dimensionless eigenvalue).
    pub lambda: f64,
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Amplitude decay rate γ, 1/s.
    pub gamma_per_s: f64,
    /// Participation factor Γ (dimensionless).
    pub participation: f64,
}

/// One frame's truth (read back by `export`, which puts it on the recording's truth topic).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FrameTruth {
    /// Frame index (its folder `frames/NNNNN`).
    pub frame: usize,
    /// Time, seconds from the first frame.
    pub t_s: f64,
    /// Container displacement along the push, metres.
    pub container_displacement_m: f64,
    /// Container offset in the table plane (world x, y), metres.
    pub container_offset_m: [f32; 2],
    /// Each driven mode's amplitude at the wall, metres.
    pub modal_amplitudes_m: Vec<f64>,
    /// Variance of the free surface's height over its area, m².
    pub surface_variance_m2: f64,
}

/// What a sequence writes per frame.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    clap::ValueEnum,
    serde::Deserialize,
    serde::Serialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum SequenceOutputs {
    /// Every file of a sample (docs/architecture.md, per-sample files): RGB, IR, sensor depth, both cameras' truth.
    #[default]
    All,
    /// Sensor depth only (`depth.exr` and `meta.json`): what paper 2's estimator reads; the RGB
    /// camera and the IR image are not rendered, and in ideal mode neither is the pattern.
    Depth,
}

/// `sequence.json` as `export` reads it: the frame rate and every frame's truth.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct SequenceTruth {
    /// Frame rate, Hz ([`SequenceRecord::fps`]).
    pub fps: f64,
    /// Every frame's truth, in order ([`SequenceRecord::per_frame`]).
    pub per_frame: Vec<FrameTruth>,
}

/// The part of `sequence.json` a recording may give, as the viscosity estimator reads it.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct SensorSequence {
    /// Frames recorded ([`SequenceRecord::frames`]).
    pub frames: Option<u64>,
}

/// `sequence.json` as `eval viscosity` reads it: the truth it reports beside the estimate.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct SequenceEntry {
    /// Frame rate, Hz ([`SequenceRecord::fps`]).
    pub fps: Option<f64>,
    /// The driven modes, the fundamental first ([`SequenceRecord::modes`]).
    pub modes: Option<Vec<ModeEntry>>,
    /// The push ([`SequenceRecord::push`]).
    pub push: Option<PushEntry>,
}

/// A mode of a [`SequenceEntry`] ([`ModeRecord`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct ModeEntry {
    /// Amplitude decay rate γ, 1/s.
    pub gamma_per_s: Option<f64>,
}

/// The push of a [`SequenceEntry`] ([`PushRecord`]).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
pub struct PushEntry {
    /// `human` or `robot`.
    pub kind: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The readers' fields are the writer's: a written record reads back with its values.
    #[test]
    fn a_written_sequence_record_reads_back() {
        let record = SequenceRecord {
            format_version: FormatVersion,
            scene: "scene.toml".into(),
            fps: 30.0,
            frames: 12,
            outputs: SequenceOutputs::Depth,
            liquid: "milk".into(),
            viscosity_cst: 2.0,
            oscillates: true,
            push: PushRecord {
                kind: "robot".into(),
                distance_m: 0.01,
                peak_fraction: None,
                duration_s: 0.2,
                back_and_forth: false,
                direction_deg: 0.0,
                surface_factor: 1.0,
            },
            surface_radius_m: 0.04,
            modes: vec![ModeRecord {
                lambda: 1.84,
                frequency_hz: 3.0,
                gamma_per_s: 0.5,
                participation: 0.8,
            }],
            per_frame: Vec::new(),
        };
        let text = serde_json::to_string(&super::super::tidy_json(&record).unwrap()).unwrap();
        let truth: SequenceEntry = serde_json::from_str(&text).unwrap();
        assert_eq!(truth.fps, Some(30.0));
        assert_eq!(truth.modes.unwrap()[0].gamma_per_s, Some(0.5));
        assert_eq!(truth.push.unwrap().kind.as_deref(), Some("robot"));
        let sensor: SensorSequence = serde_json::from_str(&text).unwrap();
        assert_eq!(sensor.frames, Some(12));
    }
}
