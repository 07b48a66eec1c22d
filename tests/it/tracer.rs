//! The CPU tracer against independent computations: brute-force intersection, closed-form liquid
//! volume, Beer–Lambert + Fresnel transmittance, rays that start inside the liquid, and the
//! radiometry of a diffuse surface under a point light.

use crate::common;

use glam::Vec3;
use liquidsim::geometry::Label;
use liquidsim::gpu_types::MEDIUM_LIQUID;
use liquidsim::optics::fresnel_dielectric;
use liquidsim::rng::SampleRng;
use liquidsim::trace::bvh;
use liquidsim::trace::cpu::scatter_interface;
use liquidsim::trace::Band;
use liquidsim::world::World;
use obvhs::ray::Ray;

const MUG_WATER: &str = r#"
[container]
kind = "mug"
[liquid]
name = "water"
fill_fraction = 0.75
[camera]
angle_from_vertical_deg = 30
distance_m = 0.4
"#;

/// Closest hit by testing every triangle: the oracle for the BVH's traversal. It uses the
/// tracer's own triangle test (`bvh::intersect_triangle`): obvhs' rejects a barycentric of −0,
/// so an axis-aligned ray through the free surface's centre vertex, where hundreds of wedges
/// meet, would miss every one of them.
fn brute_force(world: &World, o: Vec3, d: Vec3) -> Option<(f32, usize)> {
    let ray = Ray::new(o.into(), d.into(), 0.0, f32::INFINITY);
    (0..world.triangle_count())
        .map(|i| (bvh::intersect_triangle(&world.triangles[i], &ray), i))
        .filter(|(t, _)| t.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

#[test]
fn bvh_closest_and_any_hit_agree_with_brute_force() {
    let scene = common::load_text(MUG_WATER, 64, 48, 1);
    let world = &scene.world;
    let mut rng = SampleRng::new(1, 0, 0, 0);
    let mut hits = 0;
    let mut same_triangle = 0;
    for _ in 0..3000 {
        // Rays from around the mug towards random points inside its bounding box.
        let o = Vec3::new(
            rng.next_f32() * 0.4 - 0.2,
            rng.next_f32() * 0.4 - 0.2,
            rng.next_f32() * 0.3 + 0.01,
        );
        let target = Vec3::new(
            rng.next_f32() * 0.1 - 0.05,
            rng.next_f32() * 0.1 - 0.05,
            rng.next_f32() * 0.1,
        );
        let d = (target - o).normalize();
        let expected = brute_force(world, o, d);
        let got = world.closest_hit(Ray::new(o.into(), d.into(), 0.0, f32::INFINITY));
        match (expected, got) {
            (Some((te, pe)), Some((tg, pg))) => {
                // Two Möller–Trumbore implementations that round differently (and differ on
                // shared edges, where obvhs rejects a barycentric of −0): 10 µm apart at most.
                assert!((te - tg).abs() <= 1e-5, "t {te} vs {tg}");
                hits += 1;
                same_triangle += usize::from(pe == pg);
            }
            (None, None) => {}
            (e, g) => panic!("brute force {e:?}, BVH {g:?}"),
        }
        let any = world.any_hit(Ray::new(o.into(), d.into(), 0.0, f32::INFINITY));
        assert_eq!(any.is_some(), expected.is_some());
    }
    assert!(hits > 2000, "{hits} of 3000 rays hit");
    assert!(
        same_triangle * 100 >= hits * 99,
        "{same_triangle} of {hits} on the same triangle"
    );
}

#[test]
fn axis_aligned_rays_find_what_brute_force_finds() {
    // Rays along the axes through vertices and seams of the lathe mesh and the surface fan: the
    // cases where a ray's inverse direction and edge handling matter.
    let scene = common::load_text(MUG_WATER, 64, 48, 1);
    let world = &scene.world;
    let z_s = scene.fill.surface_z_m;
    let dirs = [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ];
    let mut checked = 0;
    for o in [
        Vec3::new(0.0, 0.0, z_s - 0.01),
        Vec3::new(0.0, 0.0, 0.2),
        Vec3::new(0.0, 0.0, 0.03),
        Vec3::new(0.01, 0.0, z_s - 0.005),
        Vec3::new(0.0, -0.3, 0.05),
    ] {
        for d in dirs {
            let expected = brute_force(world, o, d).map(|(t, _)| t);
            let got = world
                .closest_hit(Ray::new(o.into(), d.into(), 0.0, f32::INFINITY))
                .map(|(t, _)| t);
            match (expected, got) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-5, "{o} {d}: {a} vs {b}"),
                (None, None) => {}
                (a, b) => panic!("{o} along {d}: brute force {a:?}, BVH {b:?}"),
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 30);
}

/// Edges of a triangle soup keyed by exact vertex positions.
fn open_edges(tris: &[[Vec3; 3]]) -> usize {
    use std::collections::HashMap;
    let key = |p: Vec3| {
        [
            (p.x + 0.0).to_bits(),
            (p.y + 0.0).to_bits(),
            (p.z + 0.0).to_bits(),
        ]
    };
    let mut count: HashMap<_, u32> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (key(t[k]), key(t[(k + 1) % 3]));
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    count.values().filter(|&&n| n != 2).count()
}

#[test]
fn liquid_volume_is_closed_and_has_the_closed_form_volume() {
    // A pot without fillet: the liquid is a prism over a regular 64-gon of the inner radius.
    let text = r#"
[container]
kind = "pot"
inner_fillet_radius_m = 0.0
segments = 64
[liquid]
name = "water"
fill_height_m = 0.05
[camera]
angle_from_vertical_deg = 30
distance_m = 0.6
"#;
    let scene = common::load_text(text, 32, 24, 1);
    let world = &scene.world;
    // The liquid's boundary: triangles with the liquid on one side; orient them outwards.
    let mut tris = Vec::new();
    for (i, info) in world.tri_info.iter().enumerate() {
        let t = &world.triangles[i];
        let (a, b, c) = (Vec3::from(t.v0), Vec3::from(t.v1), Vec3::from(t.v2));
        if info.back_medium == MEDIUM_LIQUID {
            tris.push([a, b, c]); // normal points out of the liquid (the free surface)
        } else if info.front_medium == MEDIUM_LIQUID {
            tris.push([a, c, b]); // wetted wall: normal points into the liquid, flip it
        }
    }
    assert_eq!(open_edges(&tris), 0, "the liquid volume must be watertight");
    let volume: f64 = tris
        .iter()
        .map(|[a, b, c]| {
            let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    let r = 0.08f64 - 0.003; // outer radius − wall
    let n = 64.0;
    let expected = 0.5 * n * r * r * (std::f64::consts::TAU / n).sin() * 0.05;
    // Tolerance: vertices are f32 (sin/cos and products round at ~1e-7 relative per
    // coordinate), which moves the volume by a few 1e-6 relative.
    assert!(
        (volume - expected).abs() < 1e-5 * expected,
        "volume {volume} vs {expected}"
    );
    // ≈ 0.93 litre (π r² h = 0.931 l for the round pot).
    assert!((expected - 9.3e-4).abs() < 1e-5);
}

#[test]
fn shadow_rays_through_the_liquid_follow_beer_lambert_and_fresnel() {
    let text = common::edit(MUG_WATER, "\"water\"", "\"cola\"");
    let scene = common::load_text(&text, 32, 24, 1);
    let z_s = scene.fill.surface_z_m;
    let depth = 0.02;
    let from = Vec3::new(0.0, 0.0, z_s - depth);
    let to = Vec3::new(0.0, 0.0, z_s + 0.03);
    let t = scene.world.transmittance(from, to, Band::Rgb);
    let n = 1.3480f32; // cola at 589 nm
    let r0 = ((n - 1.0) / (n + 1.0)).powi(2);
    let sigma = [350.0f32, 550.0, 900.0];
    for c in 0..3 {
        let expected = (-sigma[c] * depth).exp() * (1.0 - r0);
        assert!(
            (t[c] - expected).abs() < 1e-3 * expected + 1e-9,
            "channel {c}: {} vs {expected}",
            t[c]
        );
    }
    // At 830 nm cola is nearly clear: σ = 5 /m.
    let t_ir = scene.world.transmittance(from, to, Band::Ir);
    let n_ir = 1.344f32;
    let expected = (-5.0f32 * depth).exp() * (1.0 - ((n_ir - 1.0) / (n_ir + 1.0)).powi(2));
    assert!((t_ir.x - expected).abs() < 1e-5);
    // Opaque things block: a segment from inside the liquid through the wall.
    let out = Vec3::new(0.2, 0.0, z_s - depth);
    assert_eq!(scene.world.transmittance(from, out, Band::Rgb), Vec3::ZERO);
}

#[test]
fn rays_starting_inside_the_liquid_refract_out_or_totally_reflect() {
    let scene = common::load_text(MUG_WATER, 32, 24, 1);
    let world = &scene.world;
    let z_s = scene.fill.surface_z_m;
    let o = Vec3::new(0.0, 0.0, z_s - 0.01);
    let n = 1.3333f32;
    let critical = (1.0 / n).asin();
    for deg in [0.0f32, 20.0, 40.0, 48.0, 49.0, 60.0] {
        let th = deg.to_radians();
        let d = Vec3::new(th.sin(), 0.0, th.cos());
        let hit = world.intersect(o, d, f32::INFINITY).unwrap();
        assert_eq!(world.label(hit.prim), Label::LiquidSurface);
        assert!(!hit.front, "hit from below, the liquid side");
        assert_eq!(hit.incoming_medium(world), MEDIUM_LIQUID);
        assert!((hit.t - 0.01 / th.cos()).abs() < 1e-6);
        let s = scatter_interface(world, &hit, d, Band::Rgb, 1.0);
        if th < critical {
            assert!(s.transmitted);
            // Snell: n sin θ = sin θ_out.
            assert!((s.dir.x - n * th.sin()).abs() < 1e-5, "{deg}°");
            assert!(s.dir.z > 0.0);
        } else {
            assert!(!s.transmitted, "{deg}° is beyond the critical angle");
            assert!((s.dir - Vec3::new(d.x, 0.0, -d.z)).length() < 1e-6);
        }
        let f = fresnel_dielectric(th.cos(), n);
        assert_eq!(f >= 1.0, th >= critical);
    }
}

#[test]
fn a_diffuse_table_under_a_point_light_has_the_closed_form_radiance() {
    // Camera straight down at (0.3, 0, 0.5); light 0.4 m above the table at (0.3, 0, 0.4).
    let text = r#"
[container]
kind = "mug"
[liquid]
name = "water"
fill_fraction = 0.5
[camera]
position_m = [0.3, 0.0, 0.5]
look_at_m = [0.3, 0.0, 0.0]
[[light]]
kind = "point"
position_m = [0.3, 0.0, 0.4]
intensity_w_sr = [0.5, 0.5, 0.5]
[environment]
radiance_rgb = [0.0, 0.0, 0.0]
[render]
spp = 4
"#;
    let (w, h) = (160, 120);
    let scene = common::load_text(text, w, h, 4);
    let (frame, _) = liquidsim::pipeline::render_rgb(&scene, &|| {});
    let albedo = [0.42f32, 0.30, 0.20]; // the default table
    let srgb = liquidsim::sensor::rgb::srgb_encode;
    let cam = scene.camera;
    let mut checked = 0;
    for (u, v) in [(80, 60), (100, 60), (80, 90), (120, 30), (95, 75)] {
        let d = cam.ray_direction(u as f32, v as f32);
        let p = cam.position + d * (cam.position.z / -d.z);
        let to_light = Vec3::new(0.3, 0.0, 0.4) - p;
        let dist2 = to_light.length_squared();
        let cos = to_light.z / dist2.sqrt();
        let i = frame.index(u, v);
        assert_eq!(frame.labels[i], Label::Table as u8);
        for (c, rho) in albedo.iter().enumerate() {
            // L = (ρ/π) · I cos θ / d²; the pixel is its sRGB code, ±1 for 8-bit rounding and
            // the pixel footprint (the radiance varies by < 0.5 % across one pixel here).
            let l = rho / std::f32::consts::PI * 0.5 * cos / dist2;
            let expected = srgb(l) * 255.0;
            let got = frame.rgb[i][c] as f32;
            assert!(
                (got - expected).abs() <= 1.0,
                "({u},{v}) ch {c}: {got} vs {expected}"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 5);
}
