//! The whole structured-light sensor: rig, projector pattern, IR camera settings, matcher and
//! the reference image of a plane at `z_ref` (rendered once by the same IR pipeline and reused
//! for every frame).

use super::camera::PinholeCamera;
use super::desc::{DepthMode, SensorDesc};
use super::ideal_depth;
use super::ir::{self, IrSettings};
use super::kept::Kept;
use super::projector::{Pattern, PatternSettings, MAX_PATTERN_TEXELS};
use super::rig::Rig;
use super::static_samples::{ChangingBox, StaticDepths, StaticSamples};
use crate::depth::block_match::{self, MatchSettings};
use crate::depth::{DepthImage, IrImage};
use crate::geometry::{Label, Mesh};
use crate::gpu_types::{material_kind, GpuMaterial, GpuMedium};
use crate::profile::{timed, Stage};
use crate::validate::Invalid;
use crate::world::{World, WorldPart};
use glam::{Mat3, Vec3};
use std::path::Path;
use std::sync::Arc;

/// A configured sensor with its reference image.
pub struct StructuredLight {
    /// The posed rig.
    pub rig: Rig,
    /// The projected pattern (shared by the scenes of one sensor profile in a process).
    pub pattern: Arc<Pattern>,
    /// IR radiometry and noise.
    pub ir: IrSettings,
    /// Block matcher settings.
    pub matcher: MatchSettings,
    /// Pattern settings (recorded in `meta.json`).
    pub pattern_settings: PatternSettings,
    /// IR image of the reference plane (shared by the scenes of one sensor configuration in a
    /// process: it does not depend on where the rig stands).
    pub reference: Arc<IrImage>,
}

/// What the sensor gives for one frame.
pub struct SensorFrame {
    /// The IR image.
    pub ir: IrImage,
    /// Sensor depth (0 = no reading).
    pub depth: DepthImage,
}

fn check(field: &str, ok: bool, message: String) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid::new(field, message))
    }
}

impl StructuredLight {
    /// Validates the pattern, IR and matcher settings of `desc` and renders the reference image.
    /// `dir` resolves a relative `pattern_png`; `seed` keys the IR noise.
    pub fn new(desc: &SensorDesc, rig: Rig, dir: &Path, seed: u32) -> Result<Self, Invalid> {
        check(
            "sensor.ir_spp",
            (1..=64).contains(&desc.ir_spp),
            format!("must lie in 1..=64 (got {})", desc.ir_spp),
        )?;
        check(
            "sensor.pattern_dots",
            (900..=200_000).contains(&desc.pattern_dots),
            format!("must lie in 900..=200000 (got {})", desc.pattern_dots),
        )?;
        check(
            "sensor.dot_sigma_px",
            desc.dot_sigma_px.is_finite() && (0.2..=5.0).contains(&desc.dot_sigma_px),
            format!("must lie in [0.2, 5] pixels (got {})", desc.dot_sigma_px),
        )?;
        check(
            "sensor.pattern_blur_px",
            desc.pattern_blur_px.is_finite() && (0.0..=5.0).contains(&desc.pattern_blur_px),
            format!("must lie in [0, 5] pixels (got {})", desc.pattern_blur_px),
        )?;
        check(
            "sensor.centre_dot_gain",
            desc.centre_dot_gain.is_finite() && (1.0..=100.0).contains(&desc.centre_dot_gain),
            format!(
                "must lie in [1, 100]: above it the ordinary dots vanish (got {})",
                desc.centre_dot_gain
            ),
        )?;
        check(
            "sensor.pincushion",
            desc.pincushion.is_finite() && desc.pincushion.abs() < 1.0,
            format!("must lie in (−1, 1) (got {})", desc.pincushion),
        )?;
        for (field, v) in [
            ("sensor.peak_at_1m", desc.peak_at_1m),
            ("sensor.ambient_ir", desc.ambient_ir),
        ] {
            check(
                field,
                v.is_finite() && (0.0..=1.0e6).contains(&v),
                format!("must lie in [0, 1000000] 10-bit units (got {v})"),
            )?;
        }
        let landau = ir::landau_contrast();
        check(
            "sensor.speckle_contrast",
            desc.speckle_contrast.is_finite() && (0.0..=landau).contains(&desc.speckle_contrast),
            format!(
                "must lie in [0, {landau:.3}] (Landau's whole dot-brightness contrast; the rest is the projector's fixed spread) (got {})",
                desc.speckle_contrast
            ),
        )?;
        check(
            "sensor.window_px",
            desc.window_px % 2 == 1 && (3..=31).contains(&desc.window_px),
            format!("must be odd and in 3..=31 (got {})", desc.window_px),
        )?;
        check(
            "sensor.min_correlation",
            desc.min_correlation.is_finite()
                && desc.min_correlation > 0.0
                && desc.min_correlation < 1.0,
            format!("must lie in (0, 1) (got {})", desc.min_correlation),
        )?;
        let k = rig.ir.intrinsics;
        // The pattern covers what the IR camera can see of it: its field of view (from the
        // principal point to the farther edge) plus the parallax b/z of the nearest depth, + 10 %.
        let far_x = k.cx.max(k.width as f32 - 1.0 - k.cx) + 0.5;
        let far_y = k.cy.max(k.height as f32 - 1.0 - k.cy) + 0.5;
        let half_extent = [
            1.1 * (far_x / k.fx + rig.params.baseline_m / rig.params.min_range_m),
            1.1 * far_y / k.fy,
        ];
        let pattern_settings = PatternSettings {
            seed: desc.pattern_seed,
            dots: desc.pattern_dots,
            // A Gaussian dot under Gaussian blur stays Gaussian: the radii add in quadrature.
            dot_sigma_px: desc.dot_sigma_px.hypot(desc.pattern_blur_px),
            centre_gain: desc.centre_dot_gain,
            pincushion: desc.pincushion,
            half_extent,
        };
        if desc.pattern_png.is_none() {
            let (pw, ph) = Pattern::generated_size(&pattern_settings, k.fx);
            let texels = pw * ph;
            // NaN counts as too large.
            if texels.is_nan() || texels > MAX_PATTERN_TEXELS as f64 {
                return Err(Invalid::new(
                    "sensor",
                    format!(
                        "the projector pattern would be {pw:.0}x{ph:.0} = {texels:.3e} texels, more than the limit of {MAX_PATTERN_TEXELS}: it grows with ir_fx_px, with ir_fx_px / ir_fy_px and with baseline_m / min_range_m (IR camera {}x{}, fx {} px, fy {} px)",
                        k.width, k.height, k.fx, k.fy
                    ),
                ));
            }
        }
        let pattern = match &desc.pattern_png {
            Some(p) => Arc::new(
                Pattern::from_png(&dir.join(p), half_extent, k.width).map_err(|e| {
                    Invalid::new("sensor.pattern_png", crate::input::sanitize_message(&e))
                })?,
            ),
            None => timed(Stage::Pattern, || {
                Pattern::generate_shared(&pattern_settings, k.fx)
            }),
        };
        let ir = IrSettings {
            spp: desc.ir_spp,
            seed,
            peak_at_1m: desc.peak_at_1m,
            ambient: desc.ambient_ir,
            noise: desc.ir_noise,
            pattern_seed: desc.pattern_seed,
            speckle_contrast: desc.speckle_contrast,
        };
        let matcher = MatchSettings {
            window_px: desc.window_px as usize,
            min_correlation: desc.min_correlation,
            uniqueness_exclusion_px: pattern_settings.dot_sigma_px.ceil().max(1.0) as usize,
            ..MatchSettings::default()
        };
        let reference = shared_reference(&rig, &pattern, &ir);
        Ok(StructuredLight {
            rig,
            pattern,
            ir,
            matcher,
            pattern_settings,
            reference,
        })
    }

    /// The sensor depth of `frame` alone: in ideal mode the IR image is not rendered at all
    /// (the triangulation needs none).
    pub fn capture_depth(&self, frame: &super::SceneFrame) -> DepthImage {
        self.capture_depth_with(frame, None)
    }

    /// [`Self::capture_depth`] of a sequence's frame with its [`StaticSamples`].
    pub fn capture_depth_with(
        &self,
        frame: &super::SceneFrame,
        still: Option<&StaticSamples>,
    ) -> DepthImage {
        match self.rig.params.depth_mode {
            DepthMode::Ideal => self.ideal_depth_with(frame, None),
            DepthMode::BlockMatching => self.capture_with(frame, still).depth,
        }
    }

    /// The ideal depth of a sequence's frame, with the depths of its static pixels taken from
    /// `still` instead of traced again (the same values).
    pub fn ideal_depth_with(
        &self,
        frame: &super::SceneFrame,
        still: Option<&StaticDepths>,
    ) -> DepthImage {
        timed(Stage::IdealDepth, || {
            ideal_depth::render_with(
                frame.world,
                frame.surface,
                &self.rig,
                still.map(|s| s as &dyn ideal_depth::KnownDepths),
            )
        })
    }

    /// Captures `frame` (its index keys the IR noise and the speckle).
    pub fn capture(&self, frame: &super::SceneFrame) -> SensorFrame {
        self.capture_with(frame, None)
    }

    /// [`Self::capture`] of a sequence's frame, with the IR samples that see the same in every
    /// frame taken from `still` instead of traced again (the same values).
    pub fn capture_with(
        &self,
        frame: &super::SceneFrame,
        still: Option<&StaticSamples>,
    ) -> SensorFrame {
        let (world, surface) = (frame.world, frame.surface);
        let ir = timed(Stage::Ir, || {
            ir::render_frame(
                world,
                surface,
                &self.rig,
                &self.pattern,
                &self.ir,
                frame.index,
                still.map(|s| s as &dyn ir::KnownSamples),
            )
        });
        let depth = match self.rig.params.depth_mode {
            DepthMode::Ideal => timed(Stage::IdealDepth, || {
                ideal_depth::render(world, surface, &self.rig)
            }),
            DepthMode::BlockMatching => timed(Stage::Matching, || {
                block_match::depth(
                    &ir,
                    &self.reference,
                    &self.rig.triangulation(),
                    &self.matcher,
                )
            }),
        };
        SensorFrame { ir, depth }
    }

    /// The IR samples of `frame` whose light stays clear of `changing`, for the frames that
    /// share it (counted as IR image time).
    pub fn static_samples(
        &self,
        frame: &super::SceneFrame,
        changing: &ChangingBox,
    ) -> StaticSamples {
        timed(Stage::Ir, || {
            StaticSamples::trace(frame.world, frame.surface, &self.rig, self.ir.spp, changing)
        })
    }

    /// The ideal depths of `frame`'s pixels whose light stays clear of `changing`, for the
    /// frames that share it (counted as ideal depth time).
    pub fn static_depths(&self, frame: &super::SceneFrame, changing: &ChangingBox) -> StaticDepths {
        timed(Stage::IdealDepth, || {
            StaticDepths::trace(frame.world, frame.surface, &self.rig, changing)
        })
    }
}

/// A white plane facing the IR camera at `z_ref` along its optical axis, in an otherwise empty
/// world: what the sensor's factory calibration recorded.
pub fn reference_world(rig: &Rig) -> World {
    let cam = &rig.ir;
    let z = rig.params.z_ref_m;
    let centre = cam.position + cam.forward() * z;
    let k = cam.intrinsics;
    let (hx, hy) = (
        2.0 * z * k.width as f32 / k.fx,
        2.0 * z * k.height as f32 / k.fy,
    );
    let (right, down) = (cam.rotation.x_axis * hx, cam.rotation.y_axis * hy);
    let positions = vec![
        centre - right - down,
        centre + right - down,
        centre + right + down,
        centre - right + down,
    ];
    // Counter-clockwise seen from the camera: the normal points back at it.
    let mesh = Mesh {
        normals: vec![-cam.forward(); 4],
        positions,
        triangles: vec![[0, 2, 1], [0, 3, 2]],
        labels: vec![Label::Table; 2],
    };
    let white = GpuMaterial {
        kind: material_kind::DIFFUSE,
        roughness: 1.0,
        coat_ior: 1.0,
        albedo_rgb: [1.0; 3],
        albedo_ir: 1.0,
        albedo2_rgb: [1.0; 3],
        albedo2_ir: 1.0,
        ..Default::default()
    };
    let air = GpuMedium {
        n_rgb: 1.0,
        n_ir: 1.0,
        ..Default::default()
    };
    World::build(
        &[WorldPart::uniform(&mesh, 0, 0, 0)],
        vec![white],
        vec![air, air],
        vec![],
        [0.0; 4],
    )
}

/// The rig `rig` at the world's origin, looking along +z with image x along +x (its projector
/// `baseline_m` along +x): where its reference image is rendered.
pub fn rig_at_origin(rig: &Rig) -> Rig {
    let ir = PinholeCamera {
        intrinsics: rig.ir.intrinsics,
        position: Vec3::ZERO,
        rotation: Mat3::IDENTITY,
    };
    Rig {
        params: rig.params,
        ir,
        projector: Vec3::X * rig.params.baseline_m,
    }
}

/// Reference images [`shared_reference`] keeps (a 640x480 one is 1.2 MB; at most 4096x4096,
/// 64 MB).
pub const SHARED_REFERENCES: usize = 4;

/// The inputs of a reference image besides its pattern, bit for bit: the rig's intrinsics and
/// parameters and the IR settings the reference uses (not the noise seed: the reference has no
/// frame noise; not the rig's pose: it is rendered at the origin).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ReferenceKey {
    intrinsics: [u32; 6],
    params: [u32; 7],
    profile: &'static str,
    ir: [u32; 6],
}

impl ReferenceKey {
    fn of(rig: &Rig, ir: &IrSettings) -> Self {
        let (k, p) = (rig.ir.intrinsics, rig.params);
        ReferenceKey {
            intrinsics: [
                k.width,
                k.height,
                k.fx.to_bits(),
                k.fy.to_bits(),
                k.cx.to_bits(),
                k.cy.to_bits(),
            ],
            params: [
                p.baseline_m,
                p.rgb_offset_m,
                p.z_ref_m,
                p.disparity_step_px,
                p.min_range_m,
                p.max_range_m,
                p.max_row_mismatch_px,
            ]
            .map(f32::to_bits),
            profile: p.profile,
            ir: [
                ir.spp,
                ir.peak_at_1m.to_bits(),
                ir.ambient.to_bits(),
                ir.noise as u32,
                ir.pattern_seed,
                ir.speckle_contrast.to_bits(),
            ],
        }
    }
}

/// The pattern a reference image was rendered with, compared by identity (held, so that the
/// pointer it is recognised by stays that pattern's).
struct PatternRef(Arc<Pattern>);

impl PartialEq for PatternRef {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// The reference image of `rig`'s sensor with `pattern` and `ir`, rendered with the rig at the
/// origin ([`rig_at_origin`]): the calibration plane is fixed to the rig, so the image is the
/// same wherever the rig stands, and the one rendered earlier in this process for the same
/// configuration is reused (a dataset's views differ only in pose; rendering it took about
/// 0.12 s of a Kinect v1 sample's 0.9 s). The last [`SHARED_REFERENCES`] are kept.
pub fn shared_reference(rig: &Rig, pattern: &Arc<Pattern>, ir: &IrSettings) -> Arc<IrImage> {
    static MADE: Kept<(ReferenceKey, PatternRef), IrImage> = Kept::new(SHARED_REFERENCES);
    let key = (ReferenceKey::of(rig, ir), PatternRef(pattern.clone()));
    MADE.get_or_make(key, || {
        timed(Stage::ReferenceImage, || {
            let at_origin = rig_at_origin(rig);
            ir::render_reference(&reference_world(&at_origin), &at_origin, pattern, ir)
        })
    })
}
