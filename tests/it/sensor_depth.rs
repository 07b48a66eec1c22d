//! The structured-light sensor against paper 1's refraction model: the raw height of a liquid
//! in the simulated depth matches h_r = h·(1 − cos α/√(n² − sin² α)) for clear liquids and the
//! true height for opaque ones.

use crate::common;

use glam::Vec3;
use liquidsim::depth::DepthImage;
use liquidsim::geometry::Label;
use liquidsim::scene::desc::DepthMode;
use liquidsim::scene::Scene;
use liquidsim::sensor::rgb::ground_truth;
use liquidsim::trace::{specular_chain, Band};

const BASELINE: f32 = 0.075;

/// Radius of the flat inner bottom (inside the rounded edge) of a mug of `outer_radius_m` with
/// the default wall (4.5 mm), taper (3°), height (95 mm), bottom (7 mm) and fillet (8 mm), less
/// a 1 mm margin, metres.
fn flat_bottom_radius(outer_radius_m: f32) -> f32 {
    let straight = 0.095 - 0.00225 - 0.007 - 0.008;
    outer_radius_m - 0.0045 - 3f32.to_radians().tan() * straight - 0.008 - 0.001
}

/// A mug of `liquid` at `fill` of full, the rig's baseline midpoint at `angle_deg` from the
/// vertical above the surface centre, `distance_m` away.
fn scene(
    liquid: &str,
    fill: f32,
    angle_deg: f32,
    distance_m: f32,
    mode: &str,
    radius_m: f32,
) -> Scene {
    // First find the surface height, then aim the rig so that the baseline's midpoint (not the
    // IR camera) looks at the surface centre: the surface centre is then on the perpendicular
    // bisector of the baseline, where paper 1's formula is exact.
    let probe_text = text(liquid, fill, angle_deg, distance_m, mode, 0.0, radius_m);
    let probe_text = &probe_text[..probe_text.find("[sensor]").unwrap()];
    let probe = common::load_text(probe_text, 32, 24, 1);
    let z_s = probe.fill.surface_z_m;
    common::load_text(
        &text(liquid, fill, angle_deg, distance_m, mode, z_s, radius_m),
        32,
        24,
        1,
    )
}

fn text(
    liquid: &str,
    fill: f32,
    angle: f32,
    distance: f32,
    mode: &str,
    z_s: f32,
    radius_m: f32,
) -> String {
    format!(
        r#"
[container]
kind = "mug"
outer_radius_m = {radius_m}
[liquid]
name = "{liquid}"
fill_fraction = {fill}
[camera]
angle_from_vertical_deg = {angle}
distance_m = {distance}
target_m = [{x}, 0.0, {z_s}]
[sensor]
profile = "kinect_v1"
depth_mode = "{mode}"
"#,
        x = -0.5 * BASELINE
    )
}

/// Median height above the inner bottom of the depth readings on the liquid's region, over the
/// pixels whose view goes through the surface onto the flat inner bottom (paper 1's model is
/// about the bottom seen through the surface; pixels that see the refracted wall are left out,
/// which the test can tell from its own trace of the camera ray).
fn raw_height(scene: &Scene, depth: &DepthImage, flat_radius_m: f32) -> Option<(f32, usize)> {
    let sensor = scene.sensor.as_ref().unwrap();
    let rig = &sensor.rig;
    let k = rig.ir.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    // Which pixels see the region the model is about.
    let mut region = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let (_, label) = ground_truth(&scene.world, &rig.ir, u as f32, v as f32);
            if label != Label::LiquidSurface as u8 {
                continue;
            }
            if !scene.liquid.opaque_ir() {
                let dir = rig.ir.ray_direction(u as f32, v as f32);
                let end = specular_chain(&scene.world, rig.ir.position, dir, Band::Ir, 8).unwrap();
                let flat = end.hit.point.truncate().length() < flat_radius_m;
                if scene.world.label(end.hit.prim) != Label::InnerBottom || !flat {
                    continue;
                }
            }
            region[v * w + u] = true;
        }
    }
    // Block matching reads a window: keep pixels whose whole window lies in the region (a
    // window straddling the wall mixes two depths, on the device as here).
    let r = if sensor.rig.params.depth_mode == DepthMode::BlockMatching {
        sensor.matcher.window_px / 2
    } else {
        0
    };
    let inside = |u: usize, v: usize| {
        u >= r
            && v >= r
            && u + r < w
            && v + r < h
            && (v - r..=v + r).all(|y| (u - r..=u + r).all(|x| region[y * w + x]))
    };
    let mut heights = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let z = depth.z[v * w + u];
            if z <= 0.0 || !inside(u, v) {
                continue;
            }
            let ray = Vec3::new((u as f32 - k.cx) / k.fx, (v as f32 - k.cy) / k.fy, 1.0);
            let p = rig.ir.position + rig.ir.rotation * (ray * z);
            heights.push(p.z - scene.container.inner_bottom_z_m);
        }
    }
    if heights.len() < 20 {
        return None;
    }
    heights.sort_by(f32::total_cmp);
    Some((heights[heights.len() / 2], heights.len()))
}

fn expected_raw_height(h: f32, n: f32, alpha_deg: f32) -> f32 {
    let a = alpha_deg.to_radians();
    h * (1.0 - a.cos() / (n * n - a.sin().powi(2)).sqrt())
}

fn ideal_mode_raw_height_follows_paper_one() {
    raw_height_follows_paper_one("ideal");
}

fn block_matching_raw_height_follows_paper_one() {
    raw_height_follows_paper_one("block_matching");
}

fn raw_height_follows_paper_one(mode: &str) {
    let distance = 0.7;
    // The default mug, and a wide one whose bottom stays visible through the surface at 50°
    // (in the default mug the near wall hides it there).
    let cases: [(f32, &[f32]); 2] = [(0.042, &[20.0, 30.0, 40.0, 50.0]), (0.08, &[50.0])];
    let mut checked = 0;
    for (radius, angles) in cases {
        for (liquid, n) in [
            ("water", Some(1.3281f32)),
            ("olive_oil", Some(1.463)),
            ("milk", None),
        ] {
            for fill in [0.25f32, 0.5, 0.75, 1.0] {
                for &angle in angles {
                    let s = scene(liquid, fill, angle, distance, mode, radius);
                    let sensor = s.sensor.as_ref().unwrap();
                    let rig = sensor.rig;
                    let depth = sensor.capture(&s.rest_frame()).depth;
                    let Some((measured, count)) =
                        raw_height(&s, &depth, flat_bottom_radius(radius))
                    else {
                        assert!(
                            radius < 0.05,
                            "wide mug, {liquid} {fill} {angle}°: not seen"
                        );
                        eprintln!("{liquid} {fill} {angle}°: bottom not seen through the surface");
                        continue;
                    };
                    let h = s.fill.fill_height_m;
                    let expected = n.map_or(h, |n| expected_raw_height(h, n, angle));
                    let step = rig.depth_step_at(distance);
                    eprintln!(
                        "{mode} R {radius} {liquid} fill {fill} α {angle}°: h {:.1} mm, raw {:.2} mm, model {:.2} mm, step {:.2} mm, {count} px",
                        h * 1e3,
                        measured * 1e3,
                        expected * 1e3,
                        step * 1e3
                    );
                    assert!(
                        (measured - expected).abs() <= 1.5e-3 + step,
                        "R {radius} {liquid} fill {fill} α {angle}°: raw {measured} vs {expected}"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(
        checked >= 36,
        "only {checked} configurations had a visible surface"
    );
}

/// The ideal image renders a row at a time (directions, traces, depths in separate passes):
/// it must equal the one-pixel oracle `pixel_depth` bit for bit, refracted pixels included.
#[test]
fn ideal_image_equals_the_per_pixel_oracle() {
    use liquidsim::sensor::ideal_depth as ideal;
    let s = scene("water", 0.75, 35.0, 0.7, "ideal", 0.042);
    let rig = &s.sensor.as_ref().unwrap().rig;
    let depth = ideal::render(&s.world, s.surface.as_ref(), rig);
    let k = rig.ir.intrinsics;
    let (mut refracted, mut valid) = (0, 0);
    for v in 0..k.height {
        for u in 0..k.width {
            let oracle = ideal::pixel_depth(&s.world, s.surface.as_ref(), rig, u, v);
            let got = depth.z[(v * k.width + u) as usize];
            assert_eq!(got.to_bits(), oracle.to_bits(), "pixel ({u}, {v})");
            valid += (got > 0.0) as u32;
            let path = ideal::trace_pixel(&s.world, s.surface.as_ref(), rig, u as f32, v as f32);
            refracted += path.is_some_and(|p| p.end.interfaces > 0 && got > 0.0) as u32;
        }
    }
    // The comparison means something: most pixels read a depth, and many see through water.
    assert!(valid > k.width * k.height / 2, "{valid} valid pixels");
    assert!(
        refracted > 1000,
        "{refracted} refracted pixels with a depth"
    );
}

/// The IR image also renders a row at a time (all sample directions, then the traces): it must
/// equal the mean of the one-ray oracle `ir::radiance` over each pixel's sample cells, bit for bit.
#[test]
fn ir_image_equals_the_per_pixel_oracle() {
    use liquidsim::sensor::ir;
    let s = scene("water", 0.75, 35.0, 0.7, "ideal", 0.042);
    let sl = s.sensor.as_ref().unwrap();
    let settings = ir::IrSettings {
        spp: 4,
        noise: false,
        ..sl.ir
    };
    let image = ir::render(
        &s.world,
        s.surface.as_ref(),
        &sl.rig,
        &sl.pattern,
        &settings,
        0,
    );
    let k = sl.rig.ir.intrinsics;
    let mut lit = 0;
    for v in 0..k.height {
        for u in 0..k.width {
            let mut sum = 0.0;
            for c in 0..settings.spp {
                let (du, dv) = ir::cell_centre(c, settings.spp);
                let (x, y) = (u as f32 - 0.5 + du, v as f32 - 0.5 + dv);
                sum += ir::radiance(
                    &s.world,
                    s.surface.as_ref(),
                    &sl.rig,
                    &sl.pattern,
                    &settings,
                    None,
                    x,
                    y,
                );
            }
            let oracle = (sum / settings.spp as f32).clamp(0.0, 1023.0);
            let got = image.values[(v * k.width + u) as usize];
            assert_eq!(got.to_bits(), oracle.to_bits(), "pixel ({u}, {v})");
            lit += (got > 50.0) as u32;
        }
    }
    assert!(lit > 1000, "{lit} pixels brighter than 50 units");
}

#[test]
fn the_shared_reference_image_equals_the_one_rendered_at_the_rigs_pose() {
    use liquidsim::depth::block_match;
    use liquidsim::sensor::ir;
    use liquidsim::sensor::structured_light::reference_world;
    // The reference is rendered once with the rig at the origin and shared by every pose: the
    // calibration plane is fixed to the rig, so the image is the posed one up to rounding.
    let a = scene("water", 0.75, 35.0, 0.7, "block_matching", 0.042);
    let b = scene("milk", 0.5, 45.0, 0.6, "block_matching", 0.042);
    let (sa, sb) = (a.sensor.as_ref().unwrap(), b.sensor.as_ref().unwrap());
    assert!(
        std::sync::Arc::ptr_eq(&sa.reference, &sb.reference),
        "two poses of one sensor rendered two references"
    );
    let posed = ir::render_reference(&reference_world(&sa.rig), &sa.rig, &sa.pattern, &sa.ir);
    let shared = &sa.reference;
    let (mut largest, mut sum) = (0.0f32, 0.0f64);
    let mut bright = 0;
    for (p, q) in posed.values.iter().zip(&shared.values) {
        largest = largest.max((p - q).abs());
        sum += f64::from((p - q).abs());
        bright += (*p > 100.0) as u32;
    }
    let mean = sum / posed.values.len() as f64;
    assert!(bright > 10_000, "{bright} bright reference pixels");
    // Rounding of positions (1e-7 relative) on the steep flanks of the dots (up to ~10³ units
    // per pixel): far below one 10-bit unit and the detector's σ of 10.4.
    assert!(
        largest <= 0.5 && mean <= 0.02,
        "reference images differ by up to {largest} units, {mean} on average"
    );
    // Block matching against either: the same depth but where a decision sits at its
    // threshold (the last bits of a correlation).
    let frame = a.rest_frame();
    let image = ir::render(
        frame.world,
        frame.surface,
        &sa.rig,
        &sa.pattern,
        &sa.ir,
        frame.index,
    );
    let t = sa.rig.triangulation();
    let with_posed = block_match::depth(&image, &posed, &t, &sa.matcher);
    let with_shared = block_match::depth(&image, shared, &t, &sa.matcher);
    let n = with_posed.z.len();
    let same = with_posed
        .z
        .iter()
        .zip(&with_shared.z)
        .filter(|(p, q)| p.to_bits() == q.to_bits())
        .count();
    let valid = |d: &liquidsim::depth::DepthImage| d.z.iter().filter(|z| **z > 0.0).count();
    assert!(
        valid(&with_posed) > n / 4,
        "{} valid of {n}",
        valid(&with_posed)
    );
    assert!(same * 1000 >= n * 998, "{same} of {n} depth pixels equal");
    assert!(
        valid(&with_posed).abs_diff(valid(&with_shared)) * 1000 <= n,
        "valid pixels differ"
    );
}

/// The paper-scale tests of this file: they run with `LIQUIDSIM_FULL_TESTS=1`
/// (`LIQUIDSIM_FULL_TESTS=1 cargo test --test it paper_scale`) and otherwise skip with a notice.
mod paper_scale {
    #[test]
    fn ideal_mode_raw_height_follows_paper_one() {
        skip_unless_full!();
        super::ideal_mode_raw_height_follows_paper_one();
    }

    #[test]
    fn block_matching_raw_height_follows_paper_one() {
        skip_unless_full!();
        super::block_matching_raw_height_follows_paper_one();
    }
}
