//! A sloshing (m = 1) free surface in the renderer: the liquid stays a closed volume of the same
//! size, the traced surface matches the analytic heightfield, the sensor reads it to within its
//! quantisation, and the projector connection obeys Snell's law across the tilted surface.

use crate::common;

use liquidsim::geometry::free_surface::RadialWaves;
use liquidsim::geometry::{wet, FreeSurface, Label, Mesh};
use liquidsim::scene::Scene;
use liquidsim::sensor::connection::refraction_point;
use liquidsim::sensor::ideal_depth as ideal;
use liquidsim::sensor::rgb::ground_truth;
use liquidsim::slosh::modes::{bessel_j, bessel_j_prime_zero};
use std::sync::Arc;

fn scene(liquid: &str) -> Scene {
    let text = format!(
        "[container]\nkind = \"mug\"\n[liquid]\nname = \"{liquid}\"\nfill_fraction = 0.7\n[camera]\nangle_from_vertical_deg = 25\ndistance_m = 0.6\n[sensor]\ndepth_mode = \"ideal\"\nir_noise = false\n"
    );
    common::load_text(&text, 32, 24, 1)
}

/// Mode (1, 1) of the surface, `wall_m` high at the wall.
fn waves(scene: &Scene, wall_m: f64) -> FreeSurface {
    let rs = scene.fill.surface_radius_m as f64;
    let xi = bessel_j_prime_zero(1, 1);
    let shape = move |r: f64| wall_m * bessel_j(1, xi * r / rs) / bessel_j(1, xi);
    FreeSurface::Waves {
        z_m: scene.fill.surface_z_m,
        waves: Arc::new(RadialWaves::from_profile(
            shape,
            (rs * 1.05) as f32,
            0.3,
            2048,
        )),
    }
}

/// The liquid's boundary, outward: the free surface plus the wetted walls turned around.
fn liquid_mesh(container: &Mesh, surface: &FreeSurface) -> Mesh {
    let w = wet(container, surface).unwrap();
    let mut m = w.surface.clone();
    let mut walls = w.container.clone();
    let keep: Vec<usize> = (0..walls.triangle_count())
        .filter(|&i| w.wetted[i])
        .collect();
    walls.triangles = keep
        .iter()
        .map(|&i| {
            let t = w.container.triangles[i];
            [t[0], t[2], t[1]]
        })
        .collect();
    walls.labels = keep.iter().map(|&i| w.container.labels[i]).collect();
    m.append(&walls);
    m
}

#[test]
fn the_wavy_liquid_is_closed_and_keeps_its_volume() {
    let s = scene("water");
    let flat = FreeSurface::Flat {
        z_m: s.fill.surface_z_m,
    };
    let tilted = waves(&s, 0.003);
    let (a, b) = (
        liquid_mesh(&s.container.mesh, &flat),
        liquid_mesh(&s.container.mesh, &tilted),
    );
    assert_eq!(b.open_edge_count(), 0, "the wavy liquid leaks");
    // m = 1 waves carry no volume; the meshes agree to the faceting of the contact line.
    let (va, vb) = (a.volume(), b.volume());
    assert!(((vb - va) / va).abs() < 2e-3, "{va} vs {vb}");
    // The surface really moves: 3 mm up on one side of the wall, down on the other.
    let w = wet(&s.container.mesh, &tilted).unwrap();
    let (lo, hi) = w
        .contact_line
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p.z), h.max(p.z)));
    assert!(
        ((hi - lo) as f64 - 0.006).abs() < 3e-4,
        "contact line spans {} m",
        hi - lo
    );
}

#[test]
fn the_traced_surface_and_the_sensor_follow_the_heightfield() {
    let s = scene("milk"); // opaque: the IR pattern lands on the surface itself
    let surface = waves(&s, 0.003);
    let s = s.with_surface(surface.clone()).unwrap();
    let sl = s.sensor.as_ref().unwrap();
    let rig = &sl.rig;
    let depth = ideal::render(&s.world, s.surface.as_ref(), rig);
    let k = rig.ir.intrinsics;
    let (mut n, mut traced_ok, mut read, mut sensor_ok) = (0, 0, 0, 0);
    for v in (0..k.height).step_by(2) {
        for u in (0..k.width).step_by(2) {
            let (z_gt, label) = ground_truth(&s.world, &rig.ir, u as f32, v as f32);
            if label != Label::LiquidSurface as u8 {
                continue;
            }
            n += 1;
            // The analytic heightfield along the same ray: bisect the signed height.
            let dir = rig.ir.ray_direction(u as f32, v as f32);
            let along = |t: f32| surface.signed_height(rig.ir.position + dir * t);
            let (mut lo, mut hi) = (0.0f32, 2.0f32);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if along(mid) > 0.0 {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            let z_exact = lo * dir.dot(rig.ir.forward());
            traced_ok += ((z_gt - z_exact).abs() < 2e-5) as usize;
            let z = depth.z[(v * k.width + u) as usize];
            if z > 0.0 {
                read += 1;
                // The disparity is rounded to 1/8 px: the depth lies within one step of the truth.
                sensor_ok += ((z - z_exact).abs() <= rig.depth_step_at(z_exact) * 1.01) as usize;
            }
        }
    }
    assert!(n > 200, "{n} surface pixels");
    assert!(
        traced_ok as f64 >= 0.999 * n as f64,
        "traced {traced_ok} of {n}"
    );
    // Holes: surface pixels the projector cannot light past the rim (as on the flat surface).
    eprintln!("{n} surface pixels: traced {traced_ok}, read {read}, within a step {sensor_ok}");
    assert!(read as f64 >= 0.9 * n as f64, "sensor reads {read} of {n}");
    assert!(
        sensor_ok as f64 >= 0.99 * read as f64,
        "sensor {sensor_ok} of {read}"
    );
}

#[test]
fn the_projector_connection_obeys_snell_on_the_tilted_surface() {
    let s = scene("water");
    let surface = waves(&s, 0.003);
    let s = s.with_surface(surface.clone()).unwrap();
    let rig = &s.sensor.as_ref().unwrap().rig;
    let n = s.world.media[1].n_ir;
    let bottom = s.container.inner_bottom_z_m + 0.002;
    for (x, y) in [(0.0f32, 0.0f32), (0.015, -0.01), (-0.02, 0.012)] {
        let p = glam::Vec3::new(x, y, bottom);
        let xs = refraction_point(&surface, p, rig.projector, n).expect("Newton converges");
        assert!((xs.z - surface.height_at(xs.x, xs.y)).abs() < 1e-6);
        // Vector Snell: n·d_liquid − d_air is parallel to the local normal.
        let d_air = (xs - rig.projector).normalize();
        let d_liq = (p - xs).normalize();
        let normal = surface.normal_at(xs.x, xs.y);
        let residual = (n * d_liq - d_air).cross(normal).length();
        assert!(residual < 1e-4, "({x}, {y}): {residual}");
    }
    // Through the moving surface, the sensor still reads the refracted bottom.
    let depth = ideal::render(&s.world, s.surface.as_ref(), rig);
    assert!(depth.valid_fraction() > 0.5);
}
