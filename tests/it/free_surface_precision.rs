//! Depth precision of the liquid's free surface: where a camera ray meets the surface mesh
//! (f32 Möller–Trumbore, `trace::bvh::intersect_triangle`) against the exact intersection in f64,
//! over every pixel of full 640×480 views that sees the surface first.

use crate::common;

use glam::Vec3;
use liquidsim::geometry::free_surface::RadialWaves;
use liquidsim::geometry::{FreeSurface, Label};
use liquidsim::scene::Scene;
use liquidsim::sensor::camera::PinholeCamera;
use liquidsim::sensor::rgb::ground_truth;
use liquidsim::world::World;
use rayon::prelude::*;

/// Max and rms of the hit points' vertical offsets from the exact surface, metres, and the
/// pixels that saw the surface.
#[derive(Debug)]
struct SurfaceError {
    max_m: f64,
    rms_m: f64,
    pixels: usize,
}

/// A shipped mug scene at 640×480 with ideal depth (no reference image to match against), its
/// mug of `segments` facets when given (default 192: a contact line of 384 vertices).
fn shipped(name: &str, segments: Option<u32>) -> Scene {
    shipped_ir(name, segments, (640, 480))
}

/// As [`shipped`], with an IR camera of (width, height) pixels (the profile's focal length).
fn shipped_ir(name: &str, segments: Option<u32>, (w, h): (u32, u32)) -> Scene {
    let mut text = std::fs::read_to_string(common::root().join("scenes").join(name)).unwrap();
    // Scenes without a sensor (mug_water.toml) are measured through their RGB camera alone.
    if text.contains("[sensor]") {
        text = common::edit(
            &common::edit(&text, "\"block_matching\"", "\"ideal\""),
            "[sensor]",
            &format!("[sensor]\nir_width_px = {w}\nir_height_px = {h}"),
        );
    }
    if let Some(n) = segments {
        text = common::edit(
            &text,
            "kind = \"mug\"",
            &format!("kind = \"mug\"\nsegments = {n}"),
        );
    }
    common::load_text(&text, 640, 480, 1)
}

/// Vertical offset (metres) of the traced hit `origin + t·dir` from the plane of the hit
/// triangle, all in f64: |n·(P − v0)| / |n_z| = |t − t_exact| |n·d| / |n_z|. For a flat surface
/// (every vertex at z_m exactly) that is |P_z − z_m|.
fn plane_offset(world: &World, prim: usize, origin: Vec3, dir: Vec3, t: f32) -> f64 {
    let tri = &world.triangles[prim];
    let [v0, v1, v2] = [tri.v0, tri.v1, tri.v2].map(|v| Vec3::from(v).as_dvec3());
    let n = (v1 - v0).cross(v2 - v0);
    let p = origin.as_dvec3() + dir.as_dvec3() * t as f64;
    (n.dot(p - v0) / n.z).abs()
}

/// The error over every pixel of `camera` whose first hit is the liquid surface.
fn surface_error(world: &World, camera: &PinholeCamera) -> SurfaceError {
    let k = camera.intrinsics;
    let errors: Vec<f64> = (0..k.height)
        .into_par_iter()
        .flat_map_iter(|v| {
            (0..k.width).filter_map(move |u| {
                let dir = camera.ray_direction(u as f32, v as f32);
                let hit = world.intersect(camera.position, dir, f32::INFINITY)?;
                (world.label(hit.prim) == Label::LiquidSurface)
                    .then(|| plane_offset(world, hit.prim, camera.position, dir, hit.t))
            })
        })
        .collect();
    let n = errors.len().max(1) as f64;
    SurfaceError {
        max_m: errors.iter().copied().fold(0.0, f64::max),
        rms_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        pixels: errors.len(),
    }
}

/// Both cameras of `scene`: (name, camera).
fn cameras(scene: &Scene) -> Vec<(&'static str, PinholeCamera)> {
    let mut c = vec![("rgb", scene.camera)];
    if let Some(s) = &scene.sensor {
        c.push(("ir", s.rig.ir));
    }
    c
}

/// Largest error allowed, metres: the target. A ray of 0.7 m carries f32 rounding of a
/// few 6e-8 m; Möller–Trumbore multiplies that by 1/sin of the angle at the triangle's first
/// corner. With the fan's wedges apex first (0.94° for the 192-facet mug) the flat views below
/// read up to 20.6 µm (rms 1.6 µm), the sloshing ones 7.9 µm, the GPU's 18.3 µm; with the
/// widest corner first (geometry::free_surface), 0.07–0.22 µm.
const MAX_ERROR_M: f64 = 0.5e-6;

#[test]
fn flat_surface_hits_lie_on_the_plane_within_half_a_micrometre() {
    let mut worst = 0.0f64;
    // The shipped mug (a fan of 384 wedges), one of 512 wedges, and one of 2048 contact
    // vertices (more than FAN_MAX_WEDGES: meshed in rings).
    for (name, segments) in [
        ("kinect_mug_water.toml", None),
        ("mug_water.toml", None),
        ("kinect_mug_water.toml", Some(256)),
        ("kinect_mug_water.toml", Some(1024)),
    ] {
        let scene = shipped(name, segments);
        assert!(matches!(scene.surface, Some(FreeSurface::Flat { .. })));
        for (cam, camera) in cameras(&scene) {
            let e = surface_error(&scene.world, &camera);
            eprintln!(
                "{name} ({segments:?} facets) {cam}: {} surface pixels, max {:.3} µm, rms {:.3} µm, {} surface triangles",
                e.pixels,
                e.max_m * 1e6,
                e.rms_m * 1e6,
                surface_triangles(&scene.world)
            );
            assert!(e.pixels > 1000, "{name} {cam}: {} pixels", e.pixels);
            worst = worst.max(e.max_m);
        }
    }
    assert!(worst < MAX_ERROR_M, "max {worst:e} m");
}

/// Triangles of the free surface in `world`.
fn surface_triangles(world: &World) -> usize {
    (0..world.triangle_count())
        .filter(|&i| world.label(i) == Label::LiquidSurface)
        .count()
}

/// The shipped Kinect water scene with a sloshing surface: the m = 1 mode J₁(1.8412 r/R),
/// `wall_mm` high at the wall (as tests/gpu_equivalence.rs), and the seconds `wet` + the world
/// build took.
fn sloshing(mut scene: Scene, wall_mm: f64) -> (Scene, f64) {
    let (z, radius) = (scene.fill.surface_z_m, scene.fill.surface_radius_m as f64);
    let j1 = |x: f64| {
        (0..8)
            .fold((0.0, x / 2.0), |(sum, term), k| {
                let next = -term * x * x / (4.0 * (k as f64 + 1.0) * (k as f64 + 2.0));
                (sum + term, next)
            })
            .0
    };
    let amplitude = move |r: f64| 1e-3 * wall_mm * j1(1.8412 * r / radius) / j1(1.8412);
    let waves = RadialWaves::from_profile(amplitude, (radius * 1.05) as f32, 0.7, 512);
    let surface = FreeSurface::Waves {
        z_m: z,
        waves: std::sync::Arc::new(waves),
    };
    let start = std::time::Instant::now();
    let world = scene.world_at(&surface, glam::Vec2::ZERO).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    scene.world = world;
    scene.surface = Some(surface);
    (scene, seconds)
}

/// Largest vertical distance (metres) of the traced surface hits of `camera` from the analytic
/// heightfield: the mesh's chord error plus the intersection's.
fn heightfield_offset(world: &World, camera: &PinholeCamera, surface: &FreeSurface) -> f64 {
    let k = camera.intrinsics;
    (0..k.height)
        .into_par_iter()
        .flat_map_iter(|v| {
            (0..k.width).filter_map(move |u| {
                let dir = camera.ray_direction(u as f32, v as f32);
                let hit = world.intersect(camera.position, dir, f32::INFINITY)?;
                (world.label(hit.prim) == Label::LiquidSurface).then(|| {
                    let p = camera.position.as_dvec3() + dir.as_dvec3() * hit.t as f64;
                    (p.z - surface.height_at(p.x as f32, p.y as f32) as f64).abs()
                })
            })
        })
        .reduce(|| 0.0, f64::max)
}

/// A sloshing surface is meshed with a chord error against its heightfield (WAVE_RINGS: 2.5 µm
/// for 4 mm waves, printed here, not asserted): the intersection's own error is measured against
/// the plane of the triangle each ray hits.
#[test]
fn sloshing_surface_hits_lie_on_their_triangles_within_half_a_micrometre() {
    let flat = shipped("kinect_mug_water.toml", None);
    let start = std::time::Instant::now();
    let rebuilt = flat.world_at(flat.surface.as_ref().unwrap(), glam::Vec2::ZERO);
    let flat_seconds = start.elapsed().as_secs_f64();
    let flat_triangles = surface_triangles(&rebuilt.unwrap());
    let (scene, seconds) = sloshing(flat, 4.0);
    eprintln!(
        "wet + world build: flat {flat_triangles} surface triangles {:.3} s, sloshing {} surface triangles {:.3} s",
        flat_seconds,
        surface_triangles(&scene.world),
        seconds
    );
    let mut worst = 0.0f64;
    for (cam, camera) in cameras(&scene) {
        let e = surface_error(&scene.world, &camera);
        let chord = heightfield_offset(&scene.world, &camera, scene.surface.as_ref().unwrap());
        eprintln!(
            "sloshing {cam}: {} surface pixels, max {:.3} µm, rms {:.3} µm from the triangles' planes; {:.3} µm from the heightfield at most",
            e.pixels,
            e.max_m * 1e6,
            e.rms_m * 1e6,
            chord * 1e6
        );
        assert!(e.pixels > 1000, "{cam}: {} pixels", e.pixels);
        worst = worst.max(e.max_m);
    }
    assert!(worst < MAX_ERROR_M, "max {worst:e} m");
}

/// The error of hits recovered from a z-depth image (metres along the optical axis, as
/// `depth_gt`): t = depth / (d·forward) along the CPU's ray d of each pixel labelled
/// `LiquidSurface`, measured from the plane of the triangle the CPU hits there (the surface's
/// triangles meet along shared edges, so near one the neighbour's plane is as close).
fn depth_image_error(
    world: &World,
    camera: &PinholeCamera,
    depth: &[f32],
    labels: &[u8],
) -> SurfaceError {
    let k = camera.intrinsics;
    let forward = camera.forward().as_dvec3();
    let mut errors = Vec::new();
    for v in 0..k.height {
        for u in 0..k.width {
            let i = (v * k.width + u) as usize;
            if labels[i] != Label::LiquidSurface as u8 {
                continue;
            }
            let dir = camera.ray_direction(u as f32, v as f32);
            let Some(hit) = world.intersect(camera.position, dir, f32::INFINITY) else {
                continue;
            };
            if world.label(hit.prim) != Label::LiquidSurface {
                continue;
            }
            let t = depth[i] as f64 / dir.as_dvec3().dot(forward);
            let tri = &world.triangles[hit.prim];
            let [v0, v1, v2] = [tri.v0, tri.v1, tri.v2].map(|v| Vec3::from(v).as_dvec3());
            let n = (v1 - v0).cross(v2 - v0);
            let p = camera.position.as_dvec3() + dir.as_dvec3() * t;
            errors.push((n.dot(p - v0) / n.z).abs());
        }
    }
    let n = errors.len().max(1) as f64;
    SurfaceError {
        max_m: errors.iter().copied().fold(0.0, f64::max),
        rms_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        pixels: errors.len(),
    }
}

/// The GPU ground-truth kernel (shaders/trace.wgsl's `intersect_triangle` on the same mesh)
/// against the exact surface, flat and sloshing, through the IR camera's `depth_gt`; the CPU's
/// `depth_gt` through the same measurement alongside. Skips without an adapter unless
/// `LIQUIDSIM_CI` is set ([`crate::common::gpu`]).
#[test]
fn gpu_ground_truth_hits_lie_on_the_surface_within_half_a_micrometre() {
    let ctx = gpu_or_skip!();
    // The IR image the capture also renders costs 5 s at 640×480 on lavapipe: a 256×192 IR
    // camera of the same focal length sees the same surface pixels (a narrower view).
    let small = || shipped_ir("kinect_mug_water.toml", None, (256, 192));
    let flat = small();
    let (waved, _) = sloshing(small(), 4.0);
    let mut worst = 0.0f64;
    for (what, scene) in [("flat", &flat), ("sloshing", &waved)] {
        let sl = scene.sensor.as_ref().unwrap();
        let camera = sl.rig.ir;
        let mut gpu =
            liquidsim::gpu::sensor::GpuSensor::new(&ctx, &scene.world, sl, scene.surface.as_ref())
                .unwrap();
        gpu.set_ir_spp(1);
        let g = gpu.capture(0).unwrap();
        let e = depth_image_error(&scene.world, &camera, &g.depth_gt, &g.labels);
        let k = camera.intrinsics;
        let (depth, labels): (Vec<f32>, Vec<u8>) = (0..k.height)
            .flat_map(|v| (0..k.width).map(move |u| (u, v)))
            .map(|(u, v)| ground_truth(&scene.world, &camera, u as f32, v as f32))
            .unzip();
        let c = depth_image_error(&scene.world, &camera, &depth, &labels);
        for (backend, e) in [("gpu", &e), ("cpu", &c)] {
            eprintln!(
                "{what} {backend} depth_gt: {} surface pixels, max {:.3} µm, rms {:.3} µm",
                e.pixels,
                e.max_m * 1e6,
                e.rms_m * 1e6
            );
            assert!(e.pixels > 1000, "{what} {backend}: {} pixels", e.pixels);
            worst = worst.max(e.max_m);
        }
    }
    assert!(worst < MAX_ERROR_M, "max {worst:e} m");
}

/// Rays from `origin` aimed at points `offset_m` beside the surface's interior edges (shared by
/// two triangles; towards the inside of one of them, in its plane, and by −`offset_m` into the
/// other): how many pass through the surface (the first hit is neither the surface nor in front
/// of it), of how many reach it unoccluded.
fn edge_leaks(world: &World, origin: Vec3, offset_m: f32) -> (usize, usize) {
    let key = |v: glam::Vec3A| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let mut edges: std::collections::HashMap<_, Vec<usize>> = Default::default();
    for i in (0..world.triangle_count()).filter(|&i| world.label(i) == Label::LiquidSurface) {
        let t = &world.triangles[i];
        let c = [t.v0, t.v1, t.v2];
        for k in 0..3 {
            let (a, b) = (key(c[k]), key(c[(k + 1) % 3]));
            edges.entry((a.min(b), a.max(b))).or_default().push(i);
        }
    }
    let (mut leaks, mut tried) = (0, 0);
    for ((a, b), tris) in &edges {
        let [i, _] = tris[..] else { continue };
        let [a, b] = [a, b].map(|k| Vec3::from_array(k.map(f32::from_bits)));
        let t = &world.triangles[i];
        let to_c = Vec3::from((t.v0 + t.v1 + t.v2) / 3.0) - a;
        let along = (b - a).normalize();
        let inward = (to_c - along * to_c.dot(along)).normalize();
        for s in 0..16 {
            let p = a.lerp(b, (s as f32 + 0.5) / 16.0) + inward * offset_m;
            let to_p = p - origin;
            let dir = to_p.normalize();
            let hit = world.intersect(origin, dir, f32::INFINITY);
            match hit {
                Some(h) if world.label(h.prim) == Label::LiquidSurface => tried += 1,
                Some(h) if h.t < to_p.length() - 1e-5 => {} // the rim or wall in front
                _ => {
                    leaks += 1;
                    tried += 1;
                }
            }
        }
    }
    (leaks, tried)
}

#[test]
fn rays_beside_the_surface_edges_hit_the_surface() {
    // Möller–Trumbore in f32 is not watertight: a ray through a shared edge can miss both
    // triangles. On well-conditioned corners the crack is the f32 rounding of a 0.7 m ray
    // (~4e-8 m): rays aimed 2e-7 m beside an edge (either side) pass it. With the fan's corners
    // at the wedge apex, 5.9 % of them leaked through a sloshing surface (and 0.2 % through a
    // flat ring mesh); what still leaks crosses the needles that near-coincident contact points
    // make (two wall crossings 0.4 µm apart), 1.6e-4 at most.
    let mut worst = 0.0f64;
    for segments in [None, Some(1024)] {
        let scene = shipped("kinect_mug_water.toml", segments);
        let origin = scene.sensor.as_ref().unwrap().rig.ir.position;
        let (waved, _) = sloshing(shipped("kinect_mug_water.toml", segments), 4.0);
        for (what, world) in [("flat", &scene.world), ("sloshing", &waved.world)] {
            for offset in [2e-7, -2e-7] {
                let (leaks, tried) = edge_leaks(world, origin, offset);
                eprintln!(
                    "{segments:?} facets, {what}, {offset:e} m beside the edges: {leaks} of {tried} rays leak"
                );
                assert!(tried > 5000, "{tried}");
                worst = worst.max(leaks as f64 / tried as f64);
            }
        }
    }
    assert!(worst < 1e-3, "{worst}");
}
