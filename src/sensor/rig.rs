//! The structured-light rig: IR camera at the rig origin, projector `baseline_m` along the IR
//! camera's +x axis, RGB camera `rgb_offset_m` along the same axis, all with the IR camera's
//! orientation (docs/architecture.md, rig and camera conventions; Kinect v1 defaults).

use super::camera::{Intrinsics, PinholeCamera};
use super::desc::{DepthMode, SensorDesc, SensorProfile};
use crate::depth::Triangulation;
use crate::validate::{check_intrinsics, positive, within, Invalid};
use glam::Vec3;
use serde::Serialize;

/// Smallest IR image side, pixels (the matcher's largest window is 31).
pub const MIN_IR_SIDE_PX: u32 = 16;

/// Largest IR image side, pixels (Kinect v1: 640x480). A 4096x4096 frame costs about 44 bytes
/// a pixel (IR image, reference, their integral images, depth: 0.74 GB) plus the matcher's
/// per-task column sums (4 bytes × width × disparity shifts ≤ 2 × width: 128 MiB a task).
pub const MAX_IR_SIDE_PX: u32 = 4096;

/// Baselines accepted, metres: 5 mm to 1 m (Kinect v1: 75 mm). Far below, depth from any
/// match is the reference plane's (`baseline_m = 1e-45` gave 1.0 m everywhere).
pub const BASELINE_M: std::ops::RangeInclusive<f32> = 0.005..=1.0;

/// Largest IR-to-RGB camera offset, metres (Kinect v1: 25 mm).
pub const MAX_RGB_OFFSET_M: f32 = 1.0;

/// Nearest and farthest range limits accepted, metres (Kinect v1: 0.5–4 m).
pub const RANGE_M: std::ops::RangeInclusive<f32> = 0.05..=100.0;

/// Disparity steps accepted, pixels (Kinect v1: 1/8). A step as coarse as the disparity range
/// rounds every match to the reference plane (`3.4e38` gave 1.0 m everywhere).
pub const DISPARITY_STEP_PX: std::ops::RangeInclusive<f32> = (1.0 / 1024.0)..=1.0;

/// Row mismatch accepted between camera and projector images, pixels (default 1).
pub const MAX_ROW_MISMATCH_PX: std::ops::RangeInclusive<f32> = 0.01..=16.0;

/// Resolved sensor numbers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SensorParams {
    /// Profile name.
    pub profile: &'static str,
    /// Depth computation.
    #[serde(skip)]
    pub depth_mode: DepthMode,
    /// IR camera to projector, metres (+x of the IR camera).
    pub baseline_m: f32,
    /// IR camera to RGB camera, metres (+x of the IR camera).
    pub rgb_offset_m: f32,
    /// Reference plane distance, metres.
    pub z_ref_m: f32,
    /// Disparity quantisation step, pixels.
    pub disparity_step_px: f32,
    /// Nearest reported depth, metres.
    pub min_range_m: f32,
    /// Farthest reported depth, metres.
    pub max_range_m: f32,
    /// Largest row offset between camera and projector images that still matches, pixels.
    pub max_row_mismatch_px: f32,
}

/// The posed rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rig {
    /// Sensor numbers.
    pub params: SensorParams,
    /// The IR (depth) camera.
    pub ir: PinholeCamera,
    /// Projector centre, metres (world).
    pub projector: Vec3,
}

impl Rig {
    /// The rig's disparity–depth relation (IR focal length, baseline, reference plane, step and
    /// range), all that block matching needs of it.
    pub fn triangulation(&self) -> Triangulation {
        Triangulation {
            focal_px: self.ir.intrinsics.fx,
            baseline_m: self.params.baseline_m,
            z_ref_m: self.params.z_ref_m,
            disparity_step_px: self.params.disparity_step_px,
            min_range_m: self.params.min_range_m,
            max_range_m: self.params.max_range_m,
        }
    }

    /// Depth along the IR optical axis from a disparity `d` in pixels relative to the reference
    /// plane ([`Triangulation::depth_from_disparity`]).
    pub fn depth_from_disparity(&self, d: f32) -> f32 {
        self.triangulation().depth_from_disparity(d)
    }

    /// Disparity in pixels relative to the reference plane of a point at depth `z`.
    pub fn disparity_from_depth(&self, z: f32) -> f32 {
        self.triangulation().disparity_from_depth(z)
    }

    /// Rounds a disparity to the sensor's step.
    pub fn quantise(&self, d: f32) -> f32 {
        self.triangulation().quantise(d)
    }

    /// Depth step between neighbouring disparity levels at depth `z`: ≈ z²·step/(f·b).
    pub fn depth_step_at(&self, z: f32) -> f32 {
        self.triangulation().depth_step_at(z)
    }
}

/// Resolves `desc` against its profile and poses the rig with its IR camera at `ir_position`
/// looking at `look_at`.
pub fn build(desc: &SensorDesc, ir_position: Vec3, look_at: Vec3) -> Result<Rig, Invalid> {
    let (name, f0, near, far) = match desc.profile {
        SensorProfile::KinectV1 => ("kinect_v1", 580.0, 0.5, 4.0),
        SensorProfile::Xtion => ("xtion", 570.0, 0.8, 3.5),
    };
    let w = desc.ir_width_px.unwrap_or(640);
    let h = desc.ir_height_px.unwrap_or(480);
    for (field, v) in [("sensor.ir_width_px", w), ("sensor.ir_height_px", h)] {
        if !(MIN_IR_SIDE_PX..=MAX_IR_SIDE_PX).contains(&v) {
            return Err(Invalid::new(
                field,
                format!("must lie in {MIN_IR_SIDE_PX}..={MAX_IR_SIDE_PX} (got {v})"),
            ));
        }
    }
    let fx = positive("sensor.ir_fx_px", desc.ir_fx_px.unwrap_or(f0))?;
    let fy = positive("sensor.ir_fy_px", desc.ir_fy_px.unwrap_or(fx))?;
    let cx = desc.ir_cx_px.unwrap_or((w as f32 - 1.0) * 0.5);
    let cy = desc.ir_cy_px.unwrap_or((h as f32 - 1.0) * 0.5);
    check_intrinsics("sensor.ir_", (w, h), (fx, fy), (cx, cy))?;
    let baseline = within(
        "sensor.baseline_m",
        positive("sensor.baseline_m", desc.baseline_m.unwrap_or(0.075))?,
        BASELINE_M,
        "m",
    )?;
    let rgb_offset = within(
        "sensor.rgb_offset_m",
        desc.rgb_offset_m.unwrap_or(0.025),
        -MAX_RGB_OFFSET_M..=MAX_RGB_OFFSET_M,
        "m",
    )?;
    let min_range = within(
        "sensor.min_range_m",
        positive("sensor.min_range_m", desc.min_range_m.unwrap_or(near))?,
        RANGE_M,
        "m",
    )?;
    let max_range = within(
        "sensor.max_range_m",
        positive("sensor.max_range_m", desc.max_range_m.unwrap_or(far))?,
        RANGE_M,
        "m",
    )?;
    if min_range >= max_range {
        return Err(Invalid::new(
            "sensor.max_range_m",
            format!("must exceed min_range_m ({max_range} ≤ {min_range})"),
        ));
    }
    let span = fx * baseline * (1.0 / min_range - 1.0 / max_range);
    if span > 4096.0 {
        return Err(Invalid::new(
            "sensor.min_range_m",
            format!(
                "the range {min_range}–{max_range} m spans {span:.0} px of disparity with f = {fx} px and b = {baseline} m; at most 4096"
            ),
        ));
    }
    let z_ref = positive("sensor.z_ref_m", desc.z_ref_m.unwrap_or(1.0))?;
    if !(min_range..=max_range).contains(&z_ref) {
        return Err(Invalid::new(
            "sensor.z_ref_m",
            format!("must lie in the range [{min_range}, {max_range}] m (got {z_ref})"),
        ));
    }
    let step = within(
        "sensor.disparity_step_px",
        positive(
            "sensor.disparity_step_px",
            desc.disparity_step_px.unwrap_or(0.125),
        )?,
        DISPARITY_STEP_PX,
        "px",
    )?;
    if span < 2.0 * step {
        return Err(Invalid::new(
            "sensor.max_range_m",
            format!(
                "the range {min_range}–{max_range} m spans {span:.4} px of disparity, less than two disparity steps of {step} px: the sensor could report at most one depth"
            ),
        ));
    }
    let mismatch = within(
        "sensor.max_row_mismatch_px",
        positive(
            "sensor.max_row_mismatch_px",
            desc.max_row_mismatch_px.unwrap_or(1.0),
        )?,
        MAX_ROW_MISMATCH_PX,
        "px",
    )?;
    let k = Intrinsics {
        width: w,
        height: h,
        fx,
        fy,
        cx,
        cy,
    };
    let ir = PinholeCamera::look_at(k, ir_position, look_at)
        .ok_or_else(|| Invalid::new("camera.look_at_m", "the camera looks at its own position"))?;
    let projector = ir.position + ir.rotation.x_axis * baseline;
    Ok(Rig {
        params: SensorParams {
            profile: name,
            depth_mode: desc.depth_mode,
            baseline_m: baseline,
            rgb_offset_m: rgb_offset,
            z_ref_m: z_ref,
            disparity_step_px: step,
            min_range_m: min_range,
            max_range_m: max_range,
            max_row_mismatch_px: mismatch,
        },
        ir,
        projector,
    })
}
