//! Scene files: the serde types of the TOML format. Every table rejects unknown keys, every length
//! carries its unit in its name, and each field's default and meaning sit beside it. The README's
//! scene-file reference is written from these comments. The `[sensor]` and `[slosh]` tables live
//! with the models that build from them ([`crate::sensor::desc`], [`crate::slosh::desc`]) and
//! are re-exported here; the container defaults are the lathe profiles' own
//! ([`CupProfile::MUG`], [`CupProfile::POT`], [`BowlProfile::CEREAL_BOWL`]).
//!
//! ```toml
//! [container]
//! kind = "mug"                 # mug | pot | bowl | gltf
//! [liquid]
//! name = "water"
//! fill_fraction = 0.75         # of "full" = 2 cm below the rim (paper 1)
//! [camera]
//! angle_from_vertical_deg = 40
//! distance_m = 0.6
//! [render]
//! spp = 16
//! ```

use crate::geometry::lathe::DEFAULT_SEGMENTS;
use crate::geometry::{BowlProfile, CupProfile};
use serde::Deserialize;

/// The `[sensor]` table, owned by the sensor that builds from it.
pub use crate::sensor::desc::{DepthMode, SensorDesc, SensorProfile};
/// The `[slosh]` table, owned by the sloshing model that plans from it.
pub use crate::slosh::desc::{PushKind, SloshDesc};

/// A whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// The container (required).
    pub container: ContainerDesc,
    /// The liquid and how high it stands (required).
    pub liquid: LiquidDesc,
    /// The table the container stands on. Default: a 1 m × 1 m light wood-coloured top.
    #[serde(default)]
    pub table: TableDesc,
    /// Light sources. Default: one point light above and to the side, one softbox.
    #[serde(default = "default_lights", rename = "light")]
    pub lights: Vec<LightDesc>,
    /// Light from everything far away (rays that leave the scene).
    #[serde(default)]
    pub environment: EnvironmentDesc,
    /// The RGB camera (required).
    pub camera: CameraDesc,
    /// Image size, sampling and seed.
    #[serde(default)]
    pub render: RenderDesc,
    /// The structured-light depth sensor. Absent: RGB only. Present: `[camera]` places the rig
    /// (its IR camera) and the RGB camera sits `rgb_offset_m` along the IR camera's x axis.
    pub sensor: Option<SensorDesc>,
    /// A push that makes the liquid slosh (`liquidsim sequence`). Absent: the liquid is at rest.
    pub slosh: Option<SloshDesc>,
}

/// The container, chosen by `kind`.
///
/// Read through a flat form ([`RawContainer`]) so that a wrong value anywhere in the table is
/// reported at its own key: serde's internally tagged enums lose the keys' positions.
#[derive(Clone, Debug, Deserialize)]
#[serde(try_from = "RawContainer")]
pub enum ContainerDesc {
    /// A coffee mug: tapered inner wall, rounded inner bottom edge and rim.
    Mug(MugDesc),
    /// A straight-walled cooking pot.
    Pot(PotDesc),
    /// A bowl with a spherical-cap inside on a foot ring.
    Bowl(BowlDesc),
    /// A container mesh from a glTF 2.0 file (.gltf or .glb).
    Gltf(GltfDesc),
}

/// Glaze of a ceramic container: a diffuse body under a glossy dielectric coat.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GlazeDesc {
    /// Diffuse albedo of the body, linear RGB in [0, 1]. Default: off-white `[0.80, 0.78, 0.74]`.
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub albedo_rgb: [f32; 3],
    /// Diffuse albedo at 830 nm in [0, 1]. Default 0.8.
    pub albedo_ir: f32,
    /// Refractive index of the glaze, 1–3. Default 1.5.
    pub coat_ior: f32,
    /// GGX roughness (alpha) of the glaze highlight, in (0, 1]. Default 0.08.
    pub coat_roughness: f32,
}

impl Default for GlazeDesc {
    fn default() -> Self {
        GlazeDesc {
            albedo_rgb: [0.80, 0.78, 0.74],
            albedo_ir: 0.8,
            coat_ior: 1.5,
            coat_roughness: 0.08,
        }
    }
}

/// A mug. Defaults: a typical 300 ml coffee mug.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MugDesc {
    /// Outer radius, metres. Default 0.042.
    pub outer_radius_m: f32,
    /// Height, table to rim top, metres. Default 0.095.
    pub height_m: f32,
    /// Wall thickness at the rim, metres (the rim is a half-round of this diameter). Default 0.0045.
    pub wall_thickness_m: f32,
    /// Bottom thickness, metres: the inner bottom's height. Default 0.007.
    pub bottom_thickness_m: f32,
    /// Inward taper of the inner wall towards the bottom, degrees from vertical. Default 3.
    pub inner_taper_deg: f32,
    /// Radius of the rounded inner bottom edge, metres. Default 0.008.
    pub inner_fillet_radius_m: f32,
    /// Radius of the rounded outer bottom edge, metres. Default 0.002.
    pub outer_fillet_radius_m: f32,
    /// Facets around the axis, 16–4096. Default 192.
    pub segments: u32,
    /// The glaze.
    pub glaze: GlazeDesc,
}

impl Default for MugDesc {
    fn default() -> Self {
        let p = CupProfile::MUG;
        MugDesc {
            outer_radius_m: p.outer_radius_m,
            height_m: p.height_m,
            wall_thickness_m: p.wall_thickness_m,
            bottom_thickness_m: p.bottom_thickness_m,
            inner_taper_deg: p.inner_taper_deg,
            inner_fillet_radius_m: p.inner_fillet_radius_m,
            outer_fillet_radius_m: p.outer_fillet_radius_m,
            segments: DEFAULT_SEGMENTS,
            glaze: GlazeDesc::default(),
        }
    }
}

impl MugDesc {
    /// The lathe profile these dimensions describe.
    pub fn profile(&self) -> CupProfile {
        CupProfile {
            outer_radius_m: self.outer_radius_m,
            height_m: self.height_m,
            wall_thickness_m: self.wall_thickness_m,
            bottom_thickness_m: self.bottom_thickness_m,
            inner_taper_deg: self.inner_taper_deg,
            inner_fillet_radius_m: self.inner_fillet_radius_m,
            outer_fillet_radius_m: self.outer_fillet_radius_m,
        }
    }
}

/// A straight pot. Defaults: a medium cooking pot (paper 2's containers).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PotDesc {
    /// Outer radius, metres. Default 0.08.
    pub outer_radius_m: f32,
    /// Height, metres. Default 0.11.
    pub height_m: f32,
    /// Wall thickness, metres. Default 0.003.
    pub wall_thickness_m: f32,
    /// Bottom thickness, metres. Default 0.004.
    pub bottom_thickness_m: f32,
    /// Radius of the rounded inner bottom edge, metres. Default 0.006.
    pub inner_fillet_radius_m: f32,
    /// Facets around the axis, 16–4096. Default 192.
    pub segments: u32,
    /// The glaze (enamel).
    pub glaze: GlazeDesc,
}

impl Default for PotDesc {
    fn default() -> Self {
        let p = CupProfile::POT;
        PotDesc {
            outer_radius_m: p.outer_radius_m,
            height_m: p.height_m,
            wall_thickness_m: p.wall_thickness_m,
            bottom_thickness_m: p.bottom_thickness_m,
            inner_fillet_radius_m: p.inner_fillet_radius_m,
            segments: DEFAULT_SEGMENTS,
            glaze: GlazeDesc::default(),
        }
    }
}

impl PotDesc {
    /// The lathe profile: a mug profile without taper or outer fillet.
    pub fn profile(&self) -> CupProfile {
        CupProfile {
            outer_radius_m: self.outer_radius_m,
            height_m: self.height_m,
            wall_thickness_m: self.wall_thickness_m,
            bottom_thickness_m: self.bottom_thickness_m,
            inner_taper_deg: 0.0,
            inner_fillet_radius_m: self.inner_fillet_radius_m,
            outer_fillet_radius_m: 0.0,
        }
    }
}

/// A bowl. Defaults: a 16 cm cereal bowl.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BowlDesc {
    /// Inner radius at the rim, metres. Default 0.08.
    pub rim_radius_m: f32,
    /// Inner depth, rim plane to inner bottom, metres (≤ rim radius). Default 0.055.
    pub depth_m: f32,
    /// Wall thickness, metres. Default 0.005.
    pub wall_thickness_m: f32,
    /// Radius of the foot ring, metres. Default 0.035.
    pub foot_radius_m: f32,
    /// Height of the foot ring, metres. Default 0.006.
    pub foot_height_m: f32,
    /// Facets around the axis, 16–4096. Default 192.
    pub segments: u32,
    /// The glaze.
    pub glaze: GlazeDesc,
}

impl Default for BowlDesc {
    fn default() -> Self {
        let p = BowlProfile::CEREAL_BOWL;
        BowlDesc {
            rim_radius_m: p.rim_radius_m,
            depth_m: p.depth_m,
            wall_thickness_m: p.wall_thickness_m,
            foot_radius_m: p.foot_radius_m,
            foot_height_m: p.foot_height_m,
            segments: DEFAULT_SEGMENTS,
            glaze: GlazeDesc::default(),
        }
    }
}

impl BowlDesc {
    /// The lathe profile these dimensions describe.
    pub fn profile(&self) -> BowlProfile {
        BowlProfile {
            rim_radius_m: self.rim_radius_m,
            depth_m: self.depth_m,
            wall_thickness_m: self.wall_thickness_m,
            foot_radius_m: self.foot_radius_m,
            foot_height_m: self.foot_height_m,
        }
    }
}

/// Which model axis points up in a glTF file.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum UpAxis {
    /// +Y up, the glTF 2.0 convention (default).
    #[default]
    Y,
    /// +Z up (many CAD exports).
    Z,
}

/// A container from a glTF 2.0 file. Primitives named after a region (`outer_wall`, `inner_wall`,
/// `inner_bottom`, `rim`; mesh or material name) get that label; others are classified by their
/// normals. The mesh must be closed for the liquid to be bounded.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GltfDesc {
    /// Path of the .gltf or .glb file, relative to the scene file (required).
    pub path: String,
    /// Metres per model unit, 1e-6–1000; the scaled model must lie within 10 m of the origin.
    /// Default 1 (glTF's unit is the metre).
    #[serde(default = "one")]
    pub scale_m_per_unit: f32,
    /// Up axis of the model. Default "y".
    #[serde(default)]
    pub up_axis: UpAxis,
    /// Move the model so its bounding box is centred on the z axis with its bottom on the table.
    /// Default true.
    #[serde(default = "yes")]
    pub center: bool,
    /// The glaze.
    #[serde(default)]
    pub glaze: GlazeDesc,
}

/// The liquid.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LiquidDesc {
    /// Name from the liquids library: water, vodka, olive_oil, cola, apple_juice, orange_juice,
    /// milk, cream, buttermilk (required).
    pub name: String,
    /// Fill height above the inner bottom, metres. Give this or `fill_fraction`; 0 = empty.
    pub fill_height_m: Option<f32>,
    /// Fill height as a fraction of "full", which paper 1 defines as 2 cm below the rim.
    pub fill_fraction: Option<f32>,
}

/// The table: a horizontal square at z = 0 centred under the container.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TableDesc {
    /// Draw the table at all. Default true.
    pub enabled: bool,
    /// Side length, metres, 0.01–100. Default 1.0.
    pub size_m: f32,
    /// Diffuse albedo, linear RGB. Default `[0.42, 0.30, 0.20]` (light wood).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub albedo_rgb: [f32; 3],
    /// Diffuse albedo at 830 nm. Default 0.5.
    pub albedo_ir: f32,
    /// Checker square size, metres, 0–100; 0 = plain. Default 0.
    pub checker_size_m: f32,
    /// Second checker colour, linear RGB. Default `[0.25, 0.17, 0.11]`.
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub checker_albedo_rgb: [f32; 3],
}

impl Default for TableDesc {
    fn default() -> Self {
        TableDesc {
            enabled: true,
            size_m: 1.0,
            albedo_rgb: [0.42, 0.30, 0.20],
            albedo_ir: 0.5,
            checker_size_m: 0.0,
            checker_albedo_rgb: [0.25, 0.17, 0.11],
        }
    }
}

/// A light source, chosen by `kind`. Lights are not visible to the camera themselves. Read
/// through the flat [`RawLight`] for exact error positions.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(try_from = "RawLight")]
pub enum LightDesc {
    /// An isotropic point light.
    Point(PointLightDesc),
    /// A one-sided rectangular area light (a softbox or window).
    Area(AreaLightDesc),
}

/// A point light.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointLightDesc {
    /// Position, metres, within 1000 m of the origin (required).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub position_m: [f32; 3],
    /// Radiant intensity, W/sr per linear RGB channel, 0–10⁶ (required).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub intensity_w_sr: [f32; 3],
}

/// A rectangular area light facing `look_at_m`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AreaLightDesc {
    /// Centre of the rectangle, metres, within 1000 m of the origin (required).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub center_m: [f32; 3],
    /// Point the rectangle faces, metres. Default: the origin.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub look_at_m: [f32; 3],
    /// Width and height of the rectangle, metres, 1e-4–100 each (required).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub size_m: [f32; 2],
    /// Emitted radiance, W/(sr·m²) per linear RGB channel, 0–10⁶ (required).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub radiance_w_sr_m2: [f32; 3],
    /// Shadow samples per shading point, 1–256 (stratified across the pixel's samples as well).
    /// Default 1.
    #[serde(default = "one_u32")]
    pub samples: u32,
}

/// Uniform radiance arriving from far away.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentDesc {
    /// Radiance, W/(sr·m²) per linear RGB channel, 0–10⁶. Default `[0.25, 0.26, 0.28]` (a dim
    /// room).
    #[serde(deserialize_with = "crate::scene::strict::array")]
    pub radiance_rgb: [f32; 3],
}

impl Default for EnvironmentDesc {
    fn default() -> Self {
        EnvironmentDesc {
            radiance_rgb: [0.25, 0.26, 0.28],
        }
    }
}

/// The RGB camera: a pinhole in the OpenCV convention. Place it either by `position_m` (+
/// `look_at_m`) or by `angle_from_vertical_deg` + `distance_m` around a target.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Camera centre, metres, within 1000 m of the origin. Excludes the orbit fields.
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    pub position_m: Option<[f32; 3]>,
    /// Point on the optical axis, metres. Default: the orbit target (see `target_m`).
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    pub look_at_m: Option<[f32; 3]>,
    /// Viewing angle between the optical axis and the vertical, degrees in [0, 90): paper 1's α.
    pub angle_from_vertical_deg: Option<f32>,
    /// Distance from the target, metres, at most 1000.
    pub distance_m: Option<f32>,
    /// Direction of the camera around the z axis, degrees from +x, within ±3600. Default -90
    /// (camera on −y).
    #[serde(default = "minus_ninety")]
    pub azimuth_deg: f32,
    /// Point the orbit looks at, metres. Default: the centre of the free surface (or of the inner
    /// bottom when empty).
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    pub target_m: Option<[f32; 3]>,
    /// Focal length, pixels at the `[render]` resolution. Default 525 (Kinect v1 RGB at 640x480),
    /// scaled with the width when the render size differs from 640x480; 0.05–50 times the
    /// width (fields of view of ~168° to ~1.1°).
    pub fx_px: Option<f32>,
    /// Focal length along y, pixels, 0.05–50 times the height and 0.25–4 times `fx_px`.
    /// Default: `fx_px`.
    pub fy_px: Option<f32>,
    /// Principal point x, pixels, inside the image. Default (width − 1) / 2.
    pub cx_px: Option<f32>,
    /// Principal point y, pixels, inside the image. Default (height − 1) / 2.
    pub cy_px: Option<f32>,
    /// Exposure: linear scale from radiance to sensor value before the sRGB curve, 1e-6–10⁶.
    /// Default 1.
    #[serde(default = "one")]
    pub exposure: f32,
    /// Sensor read noise, standard deviation in linear [0, 1] units, 0–1. Default 0 (no noise).
    #[serde(default)]
    pub noise_read_std: f32,
    /// Shot noise: variance per unit of linear signal (σ² = noise_shot_gain · value), 0–1.
    /// Default 0.
    #[serde(default)]
    pub noise_shot_gain: f32,
}

/// Image size and sampling.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    /// Image width, pixels. Default 640.
    pub width_px: u32,
    /// Image height, pixels. Default 480.
    pub height_px: u32,
    /// Samples per pixel, stratified over the pixel, 1–65536. Default 16.
    pub spp: u32,
    /// Seed of every random number of the render. Default 0.
    pub seed: u32,
    /// Longest chain of specular bounces (refraction, reflection) per path, 1–64. Default 8.
    pub max_bounces: u32,
}

impl Default for RenderDesc {
    fn default() -> Self {
        RenderDesc {
            width_px: 640,
            height_px: 480,
            spp: 16,
            seed: 0,
            max_bounces: 8,
        }
    }
}

fn default_lights() -> Vec<LightDesc> {
    vec![
        LightDesc::Point(PointLightDesc {
            position_m: [0.35, -0.25, 0.9],
            intensity_w_sr: [1.6, 1.55, 1.45],
        }),
        LightDesc::Area(AreaLightDesc {
            center_m: [-0.5, -0.4, 0.6],
            look_at_m: [0.0, 0.0, 0.05],
            size_m: [0.4, 0.4],
            radiance_w_sr_m2: [3.0, 3.0, 3.1],
            samples: 1,
        }),
    ]
}

fn one() -> f32 {
    1.0
}
fn one_u32() -> u32 {
    1
}
fn yes() -> bool {
    true
}
fn minus_ninety() -> f32 {
    -90.0
}

/// Container kinds.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ContainerKind {
    /// See [`MugDesc`].
    Mug,
    /// See [`PotDesc`].
    Pot,
    /// See [`BowlDesc`].
    Bowl,
    /// See [`GltfDesc`].
    Gltf,
}

/// The `[container]` table as written: every field of every kind, each optional.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawContainer {
    kind: ContainerKind,
    outer_radius_m: Option<f32>,
    height_m: Option<f32>,
    wall_thickness_m: Option<f32>,
    bottom_thickness_m: Option<f32>,
    inner_taper_deg: Option<f32>,
    inner_fillet_radius_m: Option<f32>,
    outer_fillet_radius_m: Option<f32>,
    rim_radius_m: Option<f32>,
    depth_m: Option<f32>,
    foot_radius_m: Option<f32>,
    foot_height_m: Option<f32>,
    segments: Option<u32>,
    path: Option<String>,
    scale_m_per_unit: Option<f32>,
    up_axis: Option<UpAxis>,
    center: Option<bool>,
    glaze: Option<GlazeDesc>,
}

/// Refuses fields given for a kind they do not apply to; names them in backticks so the loader
/// can point at their line.
fn only(kind: &str, allowed: &[&str], given: &[(&str, bool)]) -> Result<(), String> {
    match given
        .iter()
        .find(|(name, set)| *set && !allowed.contains(name))
    {
        Some((name, _)) => Err(format!(
            "field `{name}` does not apply to kind = \"{kind}\""
        )),
        None => Ok(()),
    }
}

impl TryFrom<RawContainer> for ContainerDesc {
    type Error = String;

    fn try_from(r: RawContainer) -> Result<Self, String> {
        let given = [
            ("outer_radius_m", r.outer_radius_m.is_some()),
            ("height_m", r.height_m.is_some()),
            ("wall_thickness_m", r.wall_thickness_m.is_some()),
            ("bottom_thickness_m", r.bottom_thickness_m.is_some()),
            ("inner_taper_deg", r.inner_taper_deg.is_some()),
            ("inner_fillet_radius_m", r.inner_fillet_radius_m.is_some()),
            ("outer_fillet_radius_m", r.outer_fillet_radius_m.is_some()),
            ("rim_radius_m", r.rim_radius_m.is_some()),
            ("depth_m", r.depth_m.is_some()),
            ("foot_radius_m", r.foot_radius_m.is_some()),
            ("foot_height_m", r.foot_height_m.is_some()),
            ("segments", r.segments.is_some()),
            ("path", r.path.is_some()),
            ("scale_m_per_unit", r.scale_m_per_unit.is_some()),
            ("up_axis", r.up_axis.is_some()),
            ("center", r.center.is_some()),
        ];
        let glaze = r.glaze.unwrap_or_default();
        Ok(match r.kind {
            ContainerKind::Mug => {
                only(
                    "mug",
                    &[
                        "outer_radius_m",
                        "height_m",
                        "wall_thickness_m",
                        "bottom_thickness_m",
                        "inner_taper_deg",
                        "inner_fillet_radius_m",
                        "outer_fillet_radius_m",
                        "segments",
                    ],
                    &given,
                )?;
                let d = MugDesc::default();
                ContainerDesc::Mug(MugDesc {
                    outer_radius_m: r.outer_radius_m.unwrap_or(d.outer_radius_m),
                    height_m: r.height_m.unwrap_or(d.height_m),
                    wall_thickness_m: r.wall_thickness_m.unwrap_or(d.wall_thickness_m),
                    bottom_thickness_m: r.bottom_thickness_m.unwrap_or(d.bottom_thickness_m),
                    inner_taper_deg: r.inner_taper_deg.unwrap_or(d.inner_taper_deg),
                    inner_fillet_radius_m: r
                        .inner_fillet_radius_m
                        .unwrap_or(d.inner_fillet_radius_m),
                    outer_fillet_radius_m: r
                        .outer_fillet_radius_m
                        .unwrap_or(d.outer_fillet_radius_m),
                    segments: r.segments.unwrap_or(d.segments),
                    glaze,
                })
            }
            ContainerKind::Pot => {
                only(
                    "pot",
                    &[
                        "outer_radius_m",
                        "height_m",
                        "wall_thickness_m",
                        "bottom_thickness_m",
                        "inner_fillet_radius_m",
                        "segments",
                    ],
                    &given,
                )?;
                let d = PotDesc::default();
                ContainerDesc::Pot(PotDesc {
                    outer_radius_m: r.outer_radius_m.unwrap_or(d.outer_radius_m),
                    height_m: r.height_m.unwrap_or(d.height_m),
                    wall_thickness_m: r.wall_thickness_m.unwrap_or(d.wall_thickness_m),
                    bottom_thickness_m: r.bottom_thickness_m.unwrap_or(d.bottom_thickness_m),
                    inner_fillet_radius_m: r
                        .inner_fillet_radius_m
                        .unwrap_or(d.inner_fillet_radius_m),
                    segments: r.segments.unwrap_or(d.segments),
                    glaze,
                })
            }
            ContainerKind::Bowl => {
                only(
                    "bowl",
                    &[
                        "rim_radius_m",
                        "depth_m",
                        "wall_thickness_m",
                        "foot_radius_m",
                        "foot_height_m",
                        "segments",
                    ],
                    &given,
                )?;
                let d = BowlDesc::default();
                ContainerDesc::Bowl(BowlDesc {
                    rim_radius_m: r.rim_radius_m.unwrap_or(d.rim_radius_m),
                    depth_m: r.depth_m.unwrap_or(d.depth_m),
                    wall_thickness_m: r.wall_thickness_m.unwrap_or(d.wall_thickness_m),
                    foot_radius_m: r.foot_radius_m.unwrap_or(d.foot_radius_m),
                    foot_height_m: r.foot_height_m.unwrap_or(d.foot_height_m),
                    segments: r.segments.unwrap_or(d.segments),
                    glaze,
                })
            }
            ContainerKind::Gltf => {
                only(
                    "gltf",
                    &["path", "scale_m_per_unit", "up_axis", "center"],
                    &given,
                )?;
                ContainerDesc::Gltf(GltfDesc {
                    path: r
                        .path
                        .ok_or("missing field `path` (the .gltf or .glb file)")?,
                    scale_m_per_unit: r.scale_m_per_unit.unwrap_or(1.0),
                    up_axis: r.up_axis.unwrap_or_default(),
                    center: r.center.unwrap_or(true),
                    glaze,
                })
            }
        })
    }
}

/// Light kinds.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LightKind {
    /// See [`PointLightDesc`].
    Point,
    /// See [`AreaLightDesc`].
    Area,
}

/// A `[[light]]` table as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLight {
    kind: LightKind,
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    position_m: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    intensity_w_sr: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    center_m: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    look_at_m: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    size_m: Option<[f32; 2]>,
    #[serde(default, deserialize_with = "crate::scene::strict::option_array")]
    radiance_w_sr_m2: Option<[f32; 3]>,
    samples: Option<u32>,
}

impl TryFrom<RawLight> for LightDesc {
    type Error = String;

    fn try_from(r: RawLight) -> Result<Self, String> {
        let given = [
            ("position_m", r.position_m.is_some()),
            ("intensity_w_sr", r.intensity_w_sr.is_some()),
            ("center_m", r.center_m.is_some()),
            ("look_at_m", r.look_at_m.is_some()),
            ("size_m", r.size_m.is_some()),
            ("radiance_w_sr_m2", r.radiance_w_sr_m2.is_some()),
            ("samples", r.samples.is_some()),
        ];
        let missing = |name: &str| format!("missing field `{name}`");
        Ok(match r.kind {
            LightKind::Point => {
                only("point", &["position_m", "intensity_w_sr"], &given)?;
                LightDesc::Point(PointLightDesc {
                    position_m: r.position_m.ok_or_else(|| missing("position_m"))?,
                    intensity_w_sr: r.intensity_w_sr.ok_or_else(|| missing("intensity_w_sr"))?,
                })
            }
            LightKind::Area => {
                only(
                    "area",
                    &[
                        "center_m",
                        "look_at_m",
                        "size_m",
                        "radiance_w_sr_m2",
                        "samples",
                    ],
                    &given,
                )?;
                LightDesc::Area(AreaLightDesc {
                    center_m: r.center_m.ok_or_else(|| missing("center_m"))?,
                    look_at_m: r.look_at_m.unwrap_or_default(),
                    size_m: r.size_m.ok_or_else(|| missing("size_m"))?,
                    radiance_w_sr_m2: r
                        .radiance_w_sr_m2
                        .ok_or_else(|| missing("radiance_w_sr_m2"))?,
                    samples: r.samples.unwrap_or(1),
                })
            }
        })
    }
}
