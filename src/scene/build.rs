//! Compiles a parsed [`SceneDesc`] into a validated [`Scene`]: container mesh, liquid and fill,
//! camera, lights, and the flat [`World`] the tracers read.

use super::desc::*;
use super::liquids::{self, Liquid, Optics};
use crate::geometry::lathe::{Profile, ARC_STEPS};
use crate::geometry::Wetting;
use crate::geometry::{self, gltf, FreeSurface, Label, Mesh};
use crate::gpu_types::*;
use crate::sensor::rgb::RgbSettings;
use crate::sensor::{Intrinsics, PinholeCamera};
use crate::trace::bvh::intersect_triangle;
use crate::validate::{
    albedo1, albedo3, check_intrinsics, finite3, in_range, non_negative, positive, within, within3,
    Invalid,
};
use crate::world::{World, WorldPart};
use glam::Vec3;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;
use std::path::{Path, PathBuf};

/// "Full" is this far below the rim (paper 1, section IV), metres.
pub const FULL_BELOW_RIM_M: f32 = 0.02;

/// Farthest camera accepted, metres (f32 scenes lose precision beyond).
pub const MAX_CAMERA_DISTANCE_M: f32 = 1000.0;

/// Largest image accepted, pixels (8192²: ~0.6 GB of colour, depth and labels).
pub const MAX_PIXELS: u64 = 8192 * 8192;

/// Largest table side, metres: a room is ~10 m; far larger tables break the BVH's f32 bounds
/// (`size_m = 3.4e38` made obvhs index out of bounds).
pub const MAX_TABLE_SIZE_M: f32 = 100.0;

/// Largest radiance or radiant intensity of a light or the environment, W/sr(/m²) per channel:
/// ~10⁴ times the default lights; beyond it an 8-bit image is white at any sane exposure.
pub const MAX_RADIANCE: f32 = 1.0e6;

/// Exposure limits (linear radiance-to-value scale); the default is 1.
pub const EXPOSURE: std::ops::RangeInclusive<f32> = 1.0e-6..=1.0e6;

/// Command-line overrides of `[render]` settings, applied before validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Image width, pixels (intrinsics scale with it).
    pub width_px: Option<u32>,
    /// Image height, pixels (intrinsics scale with it).
    pub height_px: Option<u32>,
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Seed.
    pub seed: Option<u32>,
}

/// The container as built.
#[derive(Clone, Debug)]
pub struct ContainerInfo {
    /// `mug`, `pot`, `bowl` or `gltf`.
    pub kind: &'static str,
    /// The mesh, before splitting at the free surface.
    pub mesh: Mesh,
    /// Height of the inner bottom on the axis, metres.
    pub inner_bottom_z_m: f32,
    /// Height of the rim top, metres.
    pub rim_z_m: f32,
    /// Highest point of the inner wall, metres: the liquid must stay below it.
    pub inner_top_z_m: f32,
    /// Source file of a glTF container.
    pub source: Option<PathBuf>,
    /// Whether the mesh is closed (every edge shared by exactly two triangles).
    pub closed: bool,
    /// Axisymmetry at the free surface ([`geometry::free_surface::Wetting::radius_spread`]); None when empty.
    pub inner_radius_spread: Option<f32>,
}

/// How much liquid there is and where its surface lies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fill {
    /// Height of the free surface above the inner bottom, metres (paper 1's h).
    pub fill_height_m: f32,
    /// The same as a fraction of "full" (2 cm below the rim).
    pub fill_fraction: f32,
    /// Height of "full" above the inner bottom, metres.
    pub full_height_m: f32,
    /// World height of the free surface, metres.
    pub surface_z_m: f32,
    /// Radius of the free surface (mean contact-line radius), metres; 0 when empty.
    pub surface_radius_m: f32,
}

/// A validated, compiled scene.
pub struct Scene {
    /// The description, with command-line overrides applied.
    pub desc: SceneDesc,
    /// The liquid.
    pub liquid: &'static Liquid,
    /// The container.
    pub container: ContainerInfo,
    /// The fill.
    pub fill: Fill,
    /// The free surface (flat at rest); a sequence's frames carry their own
    /// ([`crate::sensor::SceneFrame`]).
    pub surface: Option<FreeSurface>,
    /// The RGB camera.
    pub camera: PinholeCamera,
    /// The structured-light sensor, when the scene has a `[sensor]`.
    pub sensor: Option<crate::sensor::structured_light::StructuredLight>,
    /// RGB render settings.
    pub rgb: RgbSettings,
    /// The flat world at rest.
    pub world: World,
    /// Where the scene's keys stand in its file (for errors found later, e.g. by `[slosh]`).
    pub source: super::SourceMap,
}

/// A point within [`MAX_CAMERA_DISTANCE_M`] of the origin, metres.
fn point_m(field: &str, v: [f32; 3]) -> Result<Vec3, Invalid> {
    let p = finite3(field, v)?;
    if p.length() > MAX_CAMERA_DISTANCE_M {
        return Err(Invalid::new(
            field,
            format!(
                "must lie within {MAX_CAMERA_DISTANCE_M} m of the origin (got {v:?}, {:.4e} m away)",
                p.length()
            ),
        ));
    }
    Ok(p)
}

/// Validates and compiles `desc`; relative paths resolve against `dir` (the scene's folder).
pub fn compile(mut desc: SceneDesc, dir: &Path, ov: &Overrides) -> Result<Scene, Invalid> {
    let _timer = crate::profile::start(crate::profile::Stage::SceneCompile);
    let (w0, h0) = (desc.render.width_px, desc.render.height_px);
    in_range("render.width_px", w0, 1, 16384)?;
    in_range("render.height_px", h0, 1, 16384)?;
    if let Some(w) = ov.width_px {
        desc.render.width_px = in_range("--width", w, 1, 16384)?;
    }
    if let Some(h) = ov.height_px {
        desc.render.height_px = in_range("--height", h, 1, 16384)?;
    }
    if let Some(s) = ov.spp {
        desc.render.spp = s;
    }
    if let Some(s) = ov.seed {
        desc.render.seed = s;
    }
    let pixels = desc.render.width_px as u64 * desc.render.height_px as u64;
    if pixels > MAX_PIXELS {
        let field = if ov.width_px.is_some() || ov.height_px.is_some() {
            "--width"
        } else {
            "render.width_px"
        };
        return Err(Invalid::new(
            field,
            format!(
                "{}x{} is {pixels} pixels; at most {MAX_PIXELS} (8192x8192) fit in memory with their ground truth",
                desc.render.width_px, desc.render.height_px
            ),
        ));
    }
    let spp_field = if ov.spp.is_some() {
        "--spp"
    } else {
        "render.spp"
    };
    in_range(spp_field, desc.render.spp, 1, 65536)?;
    in_range("render.max_bounces", desc.render.max_bounces, 1, 64)?;

    let (mesh, glaze, kind, source) = container_mesh(&desc.container, dir)?;
    let mut container = describe_container(mesh, kind, source)?;
    let liquid = liquids::by_name(&desc.liquid.name).ok_or_else(|| {
        Invalid::new(
            "liquid.name",
            format!(
                "unknown liquid `{}`; the library has: {}",
                crate::input::user_text(&desc.liquid.name),
                liquids::names().join(", ")
            ),
        )
    })?;
    let (mut fill, surface) = resolve_fill(&desc.liquid, &container)?;
    let wetting = match &surface {
        Some(s) => Some(geometry::wet(&container.mesh, s).ok_or_else(|| {
            Invalid::new(
                fill_field(&desc.liquid),
                "the free surface does not meet the container's inner wall".to_string(),
            )
        })?),
        None => None,
    };
    if let Some(w) = &wetting {
        fill.surface_radius_m = w.surface_radius();
        container.inner_radius_spread = Some(w.radius_spread());
        if let Some(warning) = w.axisymmetry_warning() {
            eprintln!(
                "warning: {}: {warning}",
                container.source.as_deref().unwrap_or(dir).display()
            );
        }
    }
    let mut camera = build_camera(&desc, &container, &fill, (w0, h0))?;
    let rig = match &desc.sensor {
        Some(sensor) => {
            // `[camera]` places the rig's IR camera; the RGB camera rides along its x axis.
            let look_at = camera.position + camera.forward();
            let rig = crate::sensor::rig::build(sensor, camera.position, look_at)?;
            camera.position = rig.ir.position + rig.ir.rotation.x_axis * rig.params.rgb_offset_m;
            camera.rotation = rig.ir.rotation;
            check_camera_outside_wall(&container, rig.projector, &desc.camera)?;
            check_camera_outside_wall(&container, rig.ir.position, &desc.camera)?;
            Some(rig)
        }
        None => None,
    };
    check_camera_outside_wall(&container, camera.position, &desc.camera)?;

    let materials = build_materials(&glaze, &desc.table)?;
    let media = vec![air(), liquid_medium(liquid)];
    let lights = build_lights(&desc.lights)?;
    let env = within3(
        "environment.radiance_rgb",
        desc.environment.radiance_rgb,
        0.0..=MAX_RADIANCE,
        "W/(sr·m²)",
    )?;
    if let Some(slosh) = &desc.slosh {
        crate::slosh::sequence::check_desc(slosh)
            .map_err(|(field, message)| Invalid::new(format!("slosh.{field}"), message))?;
    }
    let table = table_mesh(&desc.table)?;
    let world = assemble_world(
        &container.mesh,
        wetting.as_ref(),
        table.as_ref(),
        materials,
        media,
        lights,
        [env.x, env.y, env.z, 0.0],
        obvhs::BvhBuildParams::medium_build(),
        None,
    );
    let sensor = match (&desc.sensor, rig) {
        (Some(d), Some(rig)) => Some(crate::sensor::structured_light::StructuredLight::new(
            d,
            rig,
            dir,
            desc.render.seed,
        )?),
        _ => None,
    };
    let c = &desc.camera;
    let rgb = RgbSettings {
        spp: desc.render.spp,
        seed: desc.render.seed,
        max_bounces: desc.render.max_bounces,
        exposure: within("camera.exposure", c.exposure, EXPOSURE, "")?,
        noise_read_std: within("camera.noise_read_std", c.noise_read_std, 0.0..=1.0, "")?,
        noise_shot_gain: within("camera.noise_shot_gain", c.noise_shot_gain, 0.0..=1.0, "")?,
    };
    Ok(Scene {
        desc,
        liquid,
        container,
        fill,
        surface,
        camera,
        sensor,
        rgb,
        world,
        source: super::SourceMap::default(),
    })
}

/// Material slots of every scene.
const MAT_TABLE: u32 = 0;
pub(super) const MAT_CERAMIC: u32 = 1;
const MAT_LIQUID_SURFACE: u32 = 2;

fn profile_error((field, message): (&'static str, String)) -> Invalid {
    Invalid::new(format!("container.{field}"), message)
}

type ContainerParts = (Mesh, GlazeDesc, &'static str, Option<PathBuf>);

/// A checked lathe profile revolved with `segments` facets.
fn lathe(profile: &impl Profile, segments: u32) -> Result<Mesh, Invalid> {
    profile.check().map_err(profile_error)?;
    let n = in_range("container.segments", segments, 16, 4096)? as usize;
    Ok(geometry::lathe::revolve(&profile.pieces(ARC_STEPS), n))
}

fn container_mesh(desc: &ContainerDesc, dir: &Path) -> Result<ContainerParts, Invalid> {
    Ok(match desc {
        ContainerDesc::Mug(m) => (
            lathe(&m.profile(), m.segments)?,
            m.glaze.clone(),
            "mug",
            None,
        ),
        ContainerDesc::Pot(m) => (
            lathe(&m.profile(), m.segments)?,
            m.glaze.clone(),
            "pot",
            None,
        ),
        ContainerDesc::Bowl(b) => (
            lathe(&b.profile(), b.segments)?,
            b.glaze.clone(),
            "bowl",
            None,
        ),
        ContainerDesc::Gltf(g) => {
            within(
                "container.scale_m_per_unit",
                g.scale_m_per_unit,
                1.0e-6..=1.0e3,
                "m per model unit",
            )?;
            let path = dir.join(&g.path);
            let opts = gltf::ImportOptions {
                scale_m_per_unit: g.scale_m_per_unit,
                up: match g.up_axis {
                    UpAxis::Y => gltf::ModelUp::Y,
                    UpAxis::Z => gltf::ModelUp::Z,
                },
                center: g.center,
                ..Default::default()
            };
            let mesh = gltf::import(&path, &opts).map_err(|e| {
                Invalid::new(
                    "container.path",
                    crate::input::sanitize_message(&e.to_string()),
                )
            })?;
            (mesh, g.glaze.clone(), "gltf", Some(path))
        }
    })
}

/// Measures the container: inner bottom on the axis, rim, top of the inner wall, closedness.
fn describe_container(
    mesh: Mesh,
    kind: &'static str,
    source: Option<PathBuf>,
) -> Result<ContainerInfo, Invalid> {
    let (lo, hi) = mesh
        .bounds()
        .ok_or_else(|| Invalid::new("container", "the container has no triangles"))?;
    let reach = lo.abs().max(hi.abs()).max_element();
    if !(reach.is_finite() && reach <= geometry::lathe::MAX_LENGTH_M) {
        return Err(Invalid::new(
            "container",
            format!(
                "the container reaches {reach:.4e} m from the origin; containers must lie within {} m (check scale_m_per_unit)",
                geometry::lathe::MAX_LENGTH_M
            ),
        ));
    }
    let tris: Vec<Triangle> = (0..mesh.triangle_count())
        .map(|i| {
            let [a, b, c] = mesh.corners(i);
            Triangle {
                v0: a.into(),
                v1: b.into(),
                v2: c.into(),
            }
        })
        .collect();
    // The inner bottom: first surface met by a ray down the axis from above.
    let ray = Ray::new(
        Vec3::new(0.0, 0.0, hi.z + 1.0).into(),
        Vec3::NEG_Z.into(),
        0.0,
        f32::INFINITY,
    );
    let closest = tris
        .iter()
        .enumerate()
        .map(|(i, t)| (intersect_triangle(t, &ray), i))
        .filter(|(t, _)| t.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((_, hit)) = closest else {
        return Err(Invalid::new(
            "container",
            "no inner bottom on the container's axis (a glTF container must be centred on z; set center = true)",
        ));
    };
    // Exact height of the hit triangle's plane on the axis (f64), free of the probe ray's
    // rounding.
    let [a, b, c] = mesh.corners(hit).map(|p| p.as_dvec3());
    let n = (b - a).cross(c - a);
    let inner_bottom_z_m = if n.z.abs() > 1e-12 {
        (a.z + (n.x * a.x + n.y * a.y) / n.z) as f32
    } else {
        a.z as f32
    };
    let inner_top_z_m = (0..mesh.triangle_count())
        .filter(|&i| mesh.labels[i] == Label::InnerWall)
        .flat_map(|i| mesh.corners(i))
        .map(|p| p.z)
        .fold(f32::NEG_INFINITY, f32::max);
    let inner_top_z_m = if inner_top_z_m.is_finite() {
        inner_top_z_m
    } else {
        hi.z
    };
    Ok(ContainerInfo {
        kind,
        closed: mesh.open_edge_count() == 0,
        mesh,
        inner_bottom_z_m,
        rim_z_m: hi.z,
        inner_top_z_m,
        source,
        inner_radius_spread: None,
    })
}

pub(super) fn fill_field(l: &LiquidDesc) -> &'static str {
    if l.fill_fraction.is_some() {
        "liquid.fill_fraction"
    } else {
        "liquid.fill_height_m"
    }
}

fn resolve_fill(l: &LiquidDesc, c: &ContainerInfo) -> Result<(Fill, Option<FreeSurface>), Invalid> {
    let full = c.rim_z_m - FULL_BELOW_RIM_M - c.inner_bottom_z_m;
    let height = match (l.fill_height_m, l.fill_fraction) {
        (Some(_), Some(_)) => {
            return Err(Invalid::new(
                "liquid.fill_fraction",
                "give either fill_height_m or fill_fraction, not both",
            ))
        }
        (None, None) => {
            return Err(Invalid::new(
                "liquid",
                "missing field `fill_height_m` or `fill_fraction`",
            ))
        }
        (Some(h), None) => non_negative("liquid.fill_height_m", h)?,
        (None, Some(f)) => {
            non_negative("liquid.fill_fraction", f)?;
            if full <= 0.0 {
                return Err(Invalid::new(
                    "liquid.fill_fraction",
                    format!(
                        "the container is too shallow for \"full\" (2 cm below the rim): inner depth {:.4} m; give fill_height_m",
                        c.rim_z_m - c.inner_bottom_z_m
                    ),
                ));
            }
            f * full
        }
    };
    let surface_z = c.inner_bottom_z_m + height;
    if height > 0.0 && surface_z >= c.inner_top_z_m {
        return Err(Invalid::new(
            fill_field(l),
            format!(
                "fill above the rim: the surface would lie at z = {surface_z:.4} m, at or above the top of the inner wall ({:.4} m; rim top {:.4} m)",
                c.inner_top_z_m, c.rim_z_m
            ),
        ));
    }
    let fill = Fill {
        fill_height_m: height,
        fill_fraction: if full > 0.0 { height / full } else { 0.0 },
        full_height_m: full,
        surface_z_m: surface_z,
        surface_radius_m: 0.0,
    };
    let surface = (height > 0.0).then_some(FreeSurface::Flat { z_m: surface_z });
    Ok((fill, surface))
}

/// The world of a container (split at the free surface when there is liquid), its liquid surface
/// and the table.
#[allow(clippy::too_many_arguments)] // the world's parts, each a plain value
pub(super) fn assemble_world(
    container: &Mesh,
    wetting: Option<&Wetting>,
    table: Option<&Mesh>,
    materials: Vec<GpuMaterial>,
    media: Vec<GpuMedium>,
    lights: Vec<GpuLight>,
    environment: [f32; 4],
    params: obvhs::BvhBuildParams,
    tree: Option<&mut Option<crate::world::ReusableTree>>,
) -> World {
    let mut parts = Vec::new();
    match wetting {
        Some(w) => {
            let n = w.container.triangle_count();
            parts.push(WorldPart {
                mesh: &w.container,
                material: vec![MAT_CERAMIC; n],
                front_medium: w
                    .wetted
                    .iter()
                    .map(|&wet| if wet { MEDIUM_LIQUID } else { MEDIUM_AIR })
                    .collect(),
                back_medium: vec![MEDIUM_AIR; n],
            });
            parts.push(WorldPart::uniform(
                &w.surface,
                MAT_LIQUID_SURFACE,
                MEDIUM_AIR,
                MEDIUM_LIQUID,
            ));
        }
        None => parts.push(WorldPart::uniform(
            container,
            MAT_CERAMIC,
            MEDIUM_AIR,
            MEDIUM_AIR,
        )),
    }
    if let Some(t) = table {
        parts.push(WorldPart::uniform(t, MAT_TABLE, MEDIUM_AIR, MEDIUM_AIR));
    }
    World::build_reusing(&parts, materials, media, lights, environment, params, tree)
}

impl Scene {
    /// The scene's one frame when it stands still: frame 0 of its world and its surface at rest.
    pub fn rest_frame(&self) -> crate::sensor::SceneFrame<'_> {
        crate::sensor::SceneFrame {
            index: 0,
            world: &self.world,
            surface: self.surface.as_ref(),
        }
    }

    /// The same scene with another still free surface (a wavy one, say): the container is split
    /// again where it meets `surface`.
    pub fn with_surface(mut self, surface: FreeSurface) -> Result<Scene, Invalid> {
        self.world = self.world_at(&surface, glam::Vec2::ZERO)?;
        self.surface = Some(surface);
        Ok(self)
    }

    /// The world with the container (and its liquid) moved by `offset` metres across the table
    /// and split at `surface`, which must be centred on the moved axis: a frame of a pushed
    /// container (a sequence builds the next frame's world while the current one renders). The
    /// scene itself stays as compiled.
    pub fn world_at(&self, surface: &FreeSurface, offset: glam::Vec2) -> Result<World, Invalid> {
        let field = fill_field(&self.desc.liquid);
        let mut moved = self.container.mesh.clone();
        for p in &mut moved.positions {
            *p += offset.extend(0.0);
        }
        let wetting = geometry::wet(&moved, surface).ok_or_else(|| {
            Invalid::new(
                field,
                "the free surface does not meet the container's inner wall",
            )
        })?;
        let table = table_mesh(&self.desc.table)?;
        Ok(assemble_world(
            &moved,
            Some(&wetting),
            table.as_ref(),
            self.world.materials.clone(),
            self.world.media.clone(),
            self.world.lights.clone(),
            self.world.environment,
            // Rebuilt every frame of a sequence, on the core the frame's sensor leaves: obvhs'
            // very fast build (up to 8 triangles per leaf, a little reinsertion). Measured with
            // `bench --sequence` (docs/performance.md): the medium build of a still scene costs
            // twice the build time, `fast_build` 1.5 times for a slower frame, and
            // `fastest_build` (one triangle per leaf) traces 10–20 % slower.
            obvhs::BvhBuildParams::very_fast_build(),
            None,
        ))
    }
}

fn build_camera(
    desc: &SceneDesc,
    container: &ContainerInfo,
    fill: &Fill,
    (w0, h0): (u32, u32),
) -> Result<PinholeCamera, Invalid> {
    let c = &desc.camera;
    let (w, h) = (desc.render.width_px, desc.render.height_px);
    let (sx, sy) = (w as f32 / w0 as f32, h as f32 / h0 as f32);
    let fx0 = c.fx_px.unwrap_or(525.0 * w0 as f32 / 640.0);
    let fy0 = c.fy_px.unwrap_or(fx0);
    let cx0 = c.cx_px.unwrap_or((w0 as f32 - 1.0) * 0.5);
    let cy0 = c.cy_px.unwrap_or((h0 as f32 - 1.0) * 0.5);
    // Checked at the file's own resolution, where the user wrote them.
    check_intrinsics("camera.", (w0, h0), (fx0, fy0), (cx0, cy0))?;
    let (fx, fy) = (fx0 * sx, fy0 * sy);
    let scale_pp = |p: f32, s: f32| (p + 0.5) * s - 0.5;
    let (cx, cy) = (scale_pp(cx0, sx), scale_pp(cy0, sy));
    let k = Intrinsics {
        width: w,
        height: h,
        fx,
        fy,
        cx,
        cy,
    };
    let default_target = Vec3::new(
        0.0,
        0.0,
        if fill.fill_height_m > 0.0 {
            fill.surface_z_m
        } else {
            container.inner_bottom_z_m
        },
    );
    let target = match c.target_m {
        Some(t) => point_m("camera.target_m", t)?,
        None => default_target,
    };
    let orbit = c.angle_from_vertical_deg.is_some() || c.distance_m.is_some();
    let position = match (c.position_m, orbit) {
        (Some(_), true) => {
            return Err(Invalid::new(
                "camera.position_m",
                "give either position_m or angle_from_vertical_deg + distance_m, not both",
            ))
        }
        (Some(p), false) => point_m("camera.position_m", p)?,
        (None, true) => {
            let a = c
                .angle_from_vertical_deg
                .ok_or_else(|| Invalid::new("camera", "missing field `angle_from_vertical_deg`"))?;
            let d = c
                .distance_m
                .ok_or_else(|| Invalid::new("camera", "missing field `distance_m`"))?;
            if !(a.is_finite() && (0.0..90.0).contains(&a)) {
                return Err(Invalid::new(
                    "camera.angle_from_vertical_deg",
                    format!("must lie in [0, 90) degrees (got {a})"),
                ));
            }
            positive("camera.distance_m", d)?;
            if d > MAX_CAMERA_DISTANCE_M {
                return Err(Invalid::new(
                    "camera.distance_m",
                    format!("must be at most {MAX_CAMERA_DISTANCE_M} m (got {d})"),
                ));
            }
            within(
                "camera.azimuth_deg",
                c.azimuth_deg,
                -3600.0..=3600.0,
                "degrees",
            )?;
            let (a, az) = (a.to_radians(), c.azimuth_deg.to_radians());
            target + d * Vec3::new(a.sin() * az.cos(), a.sin() * az.sin(), a.cos())
        }
        (None, false) => return Err(Invalid::new(
            "camera",
            "missing camera placement: give position_m, or angle_from_vertical_deg and distance_m",
        )),
    };
    let look_at = match c.look_at_m {
        Some(t) => point_m("camera.look_at_m", t)?,
        None => target,
    };
    PinholeCamera::look_at(k, position, look_at)
        .ok_or_else(|| Invalid::new("camera.look_at_m", "the camera looks at its own position"))
}

/// Refuses a camera inside the ceramic (odd number of wall crossings to infinity).
fn check_camera_outside_wall(
    c: &ContainerInfo,
    position: Vec3,
    desc: &CameraDesc,
) -> Result<(), Invalid> {
    if !c.closed {
        return Ok(()); // parity is meaningless for an open mesh
    }
    // An irrational-looking direction avoids grazing edges and vertices of lathe meshes.
    let dir = Vec3::new(0.48, 0.61, 0.63).normalize();
    let ray = Ray::new(position.into(), dir.into(), 0.0, f32::INFINITY);
    let crossings = (0..c.mesh.triangle_count())
        .filter(|&i| {
            let [a, b, cc] = c.mesh.corners(i);
            let tri = Triangle {
                v0: a.into(),
                v1: b.into(),
                v2: cc.into(),
            };
            intersect_triangle(&tri, &ray).is_finite()
        })
        .count();
    if crossings % 2 == 1 {
        let field = if desc.position_m.is_some() {
            "camera.position_m"
        } else {
            "camera.distance_m"
        };
        return Err(Invalid::new(
            field,
            format!(
                "the camera at ({:.4}, {:.4}, {:.4}) m is inside the container wall",
                position.x, position.y, position.z
            ),
        ));
    }
    Ok(())
}

fn build_materials(g: &GlazeDesc, t: &TableDesc) -> Result<Vec<GpuMaterial>, Invalid> {
    let coat_ior = g.coat_ior;
    if !(coat_ior.is_finite() && (1.0..=3.0).contains(&coat_ior)) {
        return Err(Invalid::new(
            "container.glaze.coat_ior",
            format!("a glaze's refractive index must lie in [1, 3] (got {coat_ior})"),
        ));
    }
    let r = g.coat_roughness;
    if !(r.is_finite() && r > 0.0 && r <= 1.0) {
        return Err(Invalid::new(
            "container.glaze.coat_roughness",
            format!("must lie in (0, 1] (got {r})"),
        ));
    }
    let table = GpuMaterial {
        kind: material_kind::DIFFUSE,
        roughness: 1.0,
        coat_ior: 1.0,
        checker_size_m: within(
            "table.checker_size_m",
            t.checker_size_m,
            0.0..=MAX_TABLE_SIZE_M,
            "m",
        )?,
        albedo_rgb: albedo3("table.albedo_rgb", t.albedo_rgb)?,
        albedo_ir: albedo1("table.albedo_ir", t.albedo_ir)?,
        albedo2_rgb: albedo3("table.checker_albedo_rgb", t.checker_albedo_rgb)?,
        albedo2_ir: t.albedo_ir,
    };
    let ceramic = GpuMaterial {
        kind: material_kind::COATED,
        roughness: r,
        coat_ior,
        checker_size_m: 0.0,
        albedo_rgb: albedo3("container.glaze.albedo_rgb", g.albedo_rgb)?,
        albedo_ir: albedo1("container.glaze.albedo_ir", g.albedo_ir)?,
        albedo2_rgb: g.albedo_rgb,
        albedo2_ir: g.albedo_ir,
    };
    let surface = GpuMaterial {
        kind: material_kind::INTERFACE,
        roughness: crate::sensor::rgb::LIQUID_SURFACE_ROUGHNESS,
        coat_ior: 1.0,
        ..Default::default()
    };
    Ok(vec![table, ceramic, surface])
}

fn air() -> GpuMedium {
    GpuMedium {
        n_rgb: 1.0,
        n_ir: 1.0,
        ..Default::default()
    }
}

/// The liquid's medium record in both bands.
pub fn liquid_medium(l: &Liquid) -> GpuMedium {
    let mut m = GpuMedium {
        n_rgb: l.visible.n(),
        n_ir: l.ir.n(),
        ..Default::default()
    };
    match l.visible {
        Optics::Clear { sigma_a_per_m, .. } => m.sigma_a_rgb = sigma_a_per_m,
        Optics::Diffuse { albedo, .. } => {
            m.diffuse_rgb = 1;
            m.albedo_rgb = albedo;
        }
    }
    match l.ir {
        Optics::Clear { sigma_a_per_m, .. } => m.sigma_a_ir = sigma_a_per_m[0],
        Optics::Diffuse { albedo, .. } => {
            m.diffuse_ir = 1;
            m.albedo_ir = albedo[0];
        }
    }
    m
}

/// Most lights in a scene: every shading point visits each one.
pub const MAX_LIGHTS: usize = 256;

fn build_lights(lights: &[LightDesc]) -> Result<Vec<GpuLight>, Invalid> {
    if lights.len() > MAX_LIGHTS {
        return Err(Invalid::new(
            "light",
            format!(
                "{} lights; at most {MAX_LIGHTS} (every shading point visits each)",
                lights.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(lights.len());
    for (i, l) in lights.iter().enumerate() {
        let f = |name: &str| format!("light[{i}].{name}");
        match l {
            LightDesc::Point(p) => {
                let pos = point_m(&f("position_m"), p.position_m)?;
                let int = within3(
                    &f("intensity_w_sr"),
                    p.intensity_w_sr,
                    0.0..=MAX_RADIANCE,
                    "W/sr",
                )?;
                out.push(GpuLight {
                    kind: light_kind::POINT,
                    samples: 1,
                    position: pos.into(),
                    intensity: int.into(),
                    ..Default::default()
                });
            }
            LightDesc::Area(a) => {
                let c = point_m(&f("center_m"), a.center_m)?;
                let t = point_m(&f("look_at_m"), a.look_at_m)?;
                let rad = within3(
                    &f("radiance_w_sr_m2"),
                    a.radiance_w_sr_m2,
                    0.0..=MAX_RADIANCE,
                    "W/(sr·m²)",
                )?;
                let w = within(&f("size_m"), a.size_m[0], 1.0e-4..=MAX_TABLE_SIZE_M, "m")?;
                let h = within(&f("size_m"), a.size_m[1], 1.0e-4..=MAX_TABLE_SIZE_M, "m")?;
                let samples = in_range(&f("samples"), a.samples, 1, 256)?;
                let n = (t - c)
                    .try_normalize()
                    .ok_or_else(|| Invalid::new(f("look_at_m"), "must differ from center_m"))?;
                let u = Vec3::Z.cross(n).try_normalize().unwrap_or(Vec3::X);
                let v = n.cross(u);
                let (eu, ev) = (u * w, v * h);
                out.push(GpuLight {
                    kind: light_kind::RECT,
                    samples,
                    position: (c - 0.5 * eu - 0.5 * ev).into(),
                    intensity: rad.into(),
                    edge_u: eu.into(),
                    edge_v: ev.into(),
                    ..Default::default()
                });
            }
        }
    }
    Ok(out)
}

pub(super) fn table_mesh(t: &TableDesc) -> Result<Option<Mesh>, Invalid> {
    if !t.enabled {
        return Ok(None);
    }
    let half = 0.5 * within("table.size_m", t.size_m, 0.01..=MAX_TABLE_SIZE_M, "m")?;
    // Cells per side. Measured: one cell (two triangles) traces faster than a 16x16 grid, since
    // most primary rays end on the table and find it at once.
    const CELLS: u32 = 1;
    let mut mesh = Mesh::default();
    for j in 0..=CELLS {
        for i in 0..=CELLS {
            let (x, y) = (i as f32 / CELLS as f32, j as f32 / CELLS as f32);
            mesh.positions.push(Vec3::new(
                (2.0 * x - 1.0) * half,
                (2.0 * y - 1.0) * half,
                0.0,
            ));
            mesh.normals.push(Vec3::Z);
        }
    }
    let idx = |i: u32, j: u32| j * (CELLS + 1) + i;
    for j in 0..CELLS {
        for i in 0..CELLS {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([a, c, d]);
            mesh.labels.extend([Label::Table; 2]);
        }
    }
    Ok(Some(mesh))
}
