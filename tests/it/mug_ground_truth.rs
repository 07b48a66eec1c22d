//! A mug of water seen at a known angle: ground-truth depth and labels against closed-form
//! geometry, and the refracted view of the inner bottom against Snell's law.

use crate::common;

use glam::Vec3;
use liquidsim::geometry::Label;
use liquidsim::pipeline;
use liquidsim::trace::{specular_chain, Band};

// The default mug's dimensions (scene::desc::MugDesc), restated here as the analytic model.
const R_OUT: f32 = 0.042;
const H: f32 = 0.095;
const WALL: f32 = 0.0045;
const Z_BOTTOM: f32 = 0.007;
const FILLET: f32 = 0.008;
const TAPER_DEG: f32 = 3.0;
const FILL_M: f32 = 0.045;

/// Inner wall radius at height z on its straight, tapered part.
fn inner_radius(z: f32) -> f32 {
    let (r_top, z_top, z0) = (R_OUT - WALL, H - 0.5 * WALL, Z_BOTTOM + FILLET);
    let r_low = r_top - TAPER_DEG.to_radians().tan() * (z_top - z0);
    r_low + (z - z0) / (z_top - z0) * (r_top - r_low)
}

/// Radius of the opening at height z: the tapered wall, then the half-round rim.
fn opening_radius(z: f32) -> f32 {
    let zc = H - 0.5 * WALL;
    if z <= zc {
        inner_radius(z)
    } else {
        let dz = z - zc;
        (R_OUT - 0.5 * WALL) - ((0.5 * WALL).powi(2) - dz * dz).max(0.0).sqrt()
    }
}

fn scene_text(fill_m: f32, angle_deg: f32) -> String {
    format!(
        r#"
[container]
kind = "mug"
[liquid]
name = "water"
fill_height_m = {fill_m}
[camera]
angle_from_vertical_deg = {angle_deg}
distance_m = 0.3
[render]
spp = 1
"#
    )
}

/// Where the pixel ray meets the plane z = `z`, if it goes down to it.
fn plane_hit(o: Vec3, d: Vec3, z: f32) -> Option<Vec3> {
    let t = (z - o.z) / d.z;
    (t > 0.0).then(|| o + d * t)
}

/// Does the straight segment from `o` to `p` (inside the cup) pass the opening unobstructed?
fn passes_opening(o: Vec3, p: Vec3) -> bool {
    (0..=400).all(|k| {
        let q = p.lerp(o, k as f32 / 400.0);
        q.z > H || q.truncate().length() < opening_radius(q.z)
    })
}

#[test]
fn liquid_surface_depth_and_label_match_the_analytic_surface() {
    let (w, h) = (640, 480);
    let scene = common::load_text(&scene_text(FILL_M, 35.0), w, h, 1);
    let z_s = Z_BOTTOM + FILL_M;
    assert!((scene.fill.surface_z_m - z_s).abs() < 1e-6);
    let r_s = inner_radius(z_s);
    // The contact line lies on the faceted wall: its mean radius matches within the facet sag
    // r(1 − cos(π/192)) ≈ 5 µm.
    assert!((scene.fill.surface_radius_m - r_s).abs() < 1e-5);
    let (frame, _) = pipeline::render_rgb(&scene, &|| {});
    let cam = scene.camera;
    let analytic = |u: u32, v: u32| -> Option<f32> {
        let d = cam.ray_direction(u as f32, v as f32);
        let p = plane_hit(cam.position, d, z_s)?;
        (p.truncate().length() < r_s && passes_opening(cam.position, p)).then(|| cam.to_camera(p).z)
    };
    let mut inside = 0;
    let mut mismatches = 0;
    for v in 0..h {
        for u in 0..w {
            let i = frame.index(u, v);
            let is_liquid = frame.labels[i] == Label::LiquidSurface as u8;
            let truth = analytic(u, v);
            if let (true, Some(z)) = (is_liquid, truth) {
                inside += 1;
                // Depth along the optical axis within 0.1 mm (f32 rounding at 0.3 m is ~3e-8 m).
                assert!(
                    (frame.depth_gt[i] - z).abs() < 1e-4,
                    "pixel ({u},{v}): {} vs {z}",
                    frame.depth_gt[i]
                );
            }
            if is_liquid != truth.is_some() {
                mismatches += 1;
                // Within 1 px of the analytic border: a neighbour is classified the other way.
                let near_border = (-1i32..=1).any(|dv| {
                    (-1i32..=1).any(|du| {
                        let (uu, vv) = (u as i32 + du, v as i32 + dv);
                        uu >= 0
                            && vv >= 0
                            && uu < w as i32
                            && vv < h as i32
                            && analytic(uu as u32, vv as u32).is_some() == is_liquid
                    })
                });
                assert!(near_border, "label mismatch off the border at ({u},{v})");
            }
        }
    }
    // The visible surface is a sizeable ellipse, and mismatches are a thin border at most.
    assert!(inside > 2000, "only {inside} liquid pixels");
    assert!(
        mismatches * 20 < inside,
        "{mismatches} mismatches of {inside}"
    );
}

#[test]
fn empty_mug_inner_bottom_depth_matches_the_analytic_plane() {
    let (w, h) = (320, 240);
    let scene = common::load_text(&scene_text(0.0, 15.0), w, h, 1);
    assert!((scene.container.inner_bottom_z_m - Z_BOTTOM).abs() < 1e-6);
    let (frame, _) = pipeline::render_rgb(&scene, &|| {});
    let cam = scene.camera;
    let flat_radius = inner_radius(Z_BOTTOM + FILLET) - FILLET;
    let mut checked = 0;
    for v in 0..h {
        for u in 0..w {
            let d = cam.ray_direction(u as f32, v as f32);
            let Some(p) = plane_hit(cam.position, d, Z_BOTTOM) else {
                continue;
            };
            if p.truncate().length() > flat_radius - 1e-3 || !passes_opening(cam.position, p) {
                continue;
            }
            let i = frame.index(u, v);
            assert_eq!(frame.labels[i], Label::InnerBottom as u8, "({u},{v})");
            assert!((frame.depth_gt[i] - cam.to_camera(p).z).abs() < 1e-4);
            checked += 1;
        }
    }
    assert!(checked > 500, "only {checked} bottom pixels checked");
}

#[test]
fn refracted_camera_rays_reach_the_inner_bottom_where_snell_says() {
    let scene = common::load_text(&scene_text(FILL_M, 20.0), 320, 240, 1);
    let z_s = Z_BOTTOM + FILL_M;
    let n = 1.3333f32; // water at 589 nm, the RGB camera's index
    let cam = scene.camera;
    let flat_radius = inner_radius(Z_BOTTOM + FILLET) - FILLET;
    let mut checked = 0;
    for v in (0..240).step_by(2) {
        for u in (0..320).step_by(2) {
            let d = cam.ray_direction(u as f32, v as f32);
            let Some(x) = plane_hit(cam.position, d, z_s) else {
                continue;
            };
            if x.truncate().length() > inner_radius(z_s) - 1e-3 || !passes_opening(cam.position, x)
            {
                continue;
            }
            // Snell in the plane of incidence: sin θt = sin θi / n, same azimuth.
            let sin_i = d.truncate().length();
            let sin_t = sin_i / n;
            let cos_t = (1.0 - sin_t * sin_t).sqrt();
            let horizontal = d.truncate().normalize_or_zero();
            let depth = z_s - Z_BOTTOM;
            let landing = x.truncate() + horizontal * (depth * sin_t / cos_t);
            if landing.length() > flat_radius - 1e-3 {
                continue; // lands on the fillet or wall: no closed form here
            }
            let end = specular_chain(&scene.world, cam.position, d, Band::Rgb, 8).unwrap();
            assert_eq!(scene.world.label(end.hit.prim), Label::InnerBottom);
            assert_eq!(end.interfaces, 1);
            let got = end.hit.point;
            assert!((got.z - Z_BOTTOM).abs() < 1e-5);
            assert!(
                (got.truncate() - landing).length() < 1e-4,
                "({u},{v}): traced {:?} vs Snell {:?}",
                got.truncate(),
                landing
            );
            // The apparent depth effect: without refraction the ray would land farther out.
            let straight = plane_hit(cam.position, d, Z_BOTTOM).unwrap().truncate();
            if sin_i > 0.2 {
                assert!((straight - x.truncate()).length() > (landing - x.truncate()).length());
            }
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} rays checked");
}
