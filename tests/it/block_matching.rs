//! The block matcher against the ideal-mode oracle, and the depth quantisation and noise of a
//! flat wall against the sensor's published behaviour.

use crate::common;

use liquidsim::geometry::Label;
use liquidsim::scene::Scene;
use liquidsim::sensor::ideal_depth as ideal;
use liquidsim::sensor::rgb::ground_truth;

/// The table seen straight down from `height_m`, far from the mug: a textured flat wall
/// perpendicular to the optical axis, of IR albedo `albedo`.
fn flat_scene(height_m: f32, mode: &str, albedo: f32, extra: &str) -> Scene {
    let text = format!(
        r#"
[container]
kind = "mug"
[liquid]
name = "water"
fill_fraction = 0.5
[camera]
position_m = [4.0, 0.0, {height_m}]
look_at_m = [4.0, 0.0, 0.0]
[table]
size_m = 12.0
albedo_ir = {albedo}
[sensor]
depth_mode = "{mode}"
{extra}
"#
    );
    common::load_text(&text, 32, 24, 1)
}

#[test]
fn block_matching_agrees_with_the_ideal_disparity_on_a_flat_scene() {
    // Noise-free IR at 4 spp: the matcher's own error against the traced oracle (the noise is
    // the next test's subject).
    for height in [0.8f32, 1.5, 2.5] {
        let s = flat_scene(
            height,
            "block_matching",
            0.5,
            "ir_noise = false\nir_spp = 4",
        );
        let sl = s.sensor.as_ref().unwrap();
        let frame = sl.capture(&s.rest_frame());
        let oracle = ideal::render(&s.world, s.surface.as_ref(), &sl.rig);
        let (mut both, mut agree) = (0usize, 0usize);
        for (bm, id) in frame.depth.z.iter().zip(&oracle.z) {
            if *bm > 0.0 && *id > 0.0 {
                both += 1;
                let d_bm = sl.rig.disparity_from_depth(*bm);
                let d_id = sl.rig.disparity_from_depth(*id);
                // One disparity step, with slack for the f32 round trip through depth.
                if (d_bm - d_id).abs() <= sl.rig.params.disparity_step_px * 1.01 {
                    agree += 1;
                }
            }
        }
        let valid = frame.depth.valid_fraction();
        eprintln!("height {height}: valid {valid:.3}, agree {agree}/{both}");
        assert!(valid > 0.85, "only {valid} of the flat scene has depth");
        assert!(
            agree as f32 >= 0.95 * both as f32,
            "{agree} of {both} agree"
        );
    }
}

#[test]
fn wall_depth_is_quantised_and_about_as_noisy_as_the_kinect() {
    for z_wall in [0.6f32, 1.0, 2.0, 3.0] {
        for mode in ["ideal", "block_matching"] {
            // A white matte wall (830 nm albedo 0.85), as noise studies measure.
            let s = flat_scene(z_wall, mode, 0.85, "");
            let sl = s.sensor.as_ref().unwrap();
            let rig = &sl.rig;
            let frame = sl.capture(&s.rest_frame());
            let k = rig.ir.intrinsics;
            let mut errors = Vec::new();
            for v in 0..k.height {
                for u in 0..k.width {
                    let z = frame.depth.z[(v * k.width + u) as usize];
                    if z <= 0.0 {
                        continue;
                    }
                    // On a quantisation level: the disparity is a whole number of 1/8 px
                    // (slack for the f32 round trip disparity → depth → disparity).
                    let d = rig.disparity_from_depth(z) / rig.params.disparity_step_px;
                    assert!(
                        (d - d.round()).abs() < 2e-3 * d.abs().max(1.0),
                        "{z} m: {d} steps"
                    );
                    let (truth, label) = ground_truth(&s.world, &rig.ir, u as f32, v as f32);
                    if label == Label::Table as u8 {
                        errors.push(z - truth);
                    }
                }
            }
            errors.sort_by(f32::total_cmp);
            let q = |f: f32| errors[((errors.len() - 1) as f32 * f) as usize];
            // Noise: standard deviation of the error after dropping gross mismatches (beyond six
            // quantisation steps), as plane-fit noise studies do.
            let step = rig.depth_step_at(z_wall);
            let kept: Vec<f32> = errors
                .iter()
                .copied()
                .filter(|e| e.abs() <= 6.0 * step)
                .collect();
            let mean = kept.iter().sum::<f32>() / kept.len() as f32;
            let sigma =
                (kept.iter().map(|e| (e - mean).powi(2)).sum::<f32>() / kept.len() as f32).sqrt();
            // Nguyen, Izadi & Lovell 2012, axial noise for a surface facing the sensor.
            let nguyen = 0.0012 + 0.0019 * (z_wall - 0.4).powi(2);
            let valid = frame.depth.valid_fraction();
            eprintln!(
                "{mode} wall {z_wall} m: valid {valid:.3}, median error {:.2} mm, σ {:.2} mm = {:.2} × Nguyen ({:.2} mm), step {:.2} mm, {} gross of {}",
                q(0.5) * 1e3,
                sigma * 1e3,
                sigma / nguyen,
                nguyen * 1e3,
                step * 1e3,
                errors.len() - kept.len(),
                errors.len()
            );
            // No bias beyond one quantisation step.
            assert!(
                q(0.5).abs() <= step,
                "{mode} {z_wall} m: median error {}",
                q(0.5)
            );
            if mode == "ideal" {
                assert!(valid > 0.99);
                // Quantisation alone on a wall facing the sensor: at most one step of spread.
                assert!(q(0.9) - q(0.1) <= step * 1.01, "{z_wall} m");
            } else {
                assert!(valid > 0.6, "{z_wall} m: valid {valid}");
                // Within a factor 2 of Nguyen's model at every distance. The per-frame part of
                // the dot brightness (`speckle_contrast`) was calibrated on this wall, so this
                // checks one parameter against four distances and both bounds.
                assert!(
                    (0.5 * nguyen..=2.0 * nguyen).contains(&sigma),
                    "{z_wall} m: σ {sigma} vs Nguyen {nguyen}"
                );
                assert!(
                    (errors.len() - kept.len()) * 100 <= errors.len(),
                    "gross mismatches"
                );
            }
        }
    }
}

#[test]
fn the_xtion_profile_has_its_own_focal_length_and_range() {
    // Ideal mode: a wall at 1 m reads 1 m within a step; at 0.7 m it is inside the Kinect's
    // range but below the Xtion's 0.8 m minimum.
    for (z_wall, readable) in [(1.0f32, true), (0.7, false)] {
        let s = flat_scene(z_wall, "ideal", 0.5, "profile = \"xtion\"");
        let sl = s.sensor.as_ref().unwrap();
        assert_eq!(sl.rig.ir.intrinsics.fx, 570.0);
        assert_eq!(sl.rig.params.profile, "xtion");
        let frame = sl.capture(&s.rest_frame());
        let k = sl.rig.ir.intrinsics;
        let centre = frame.depth.z[(k.height / 2 * k.width + k.width / 2) as usize];
        if readable {
            assert!(
                (centre - z_wall).abs() <= sl.rig.depth_step_at(z_wall),
                "{centre}"
            );
        } else {
            assert_eq!(centre, 0.0);
        }
    }
}
