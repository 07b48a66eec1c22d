//! Projector shadows become holes in the depth image exactly where the geometry says: checked
//! against the test's own brute-force visibility of the projector from each seen point.

use crate::common;

use liquidsim::sensor::ideal_depth as ideal;
use obvhs::ray::Ray;

#[test]
fn holes_are_the_projector_shadows() {
    // An empty mug (no refraction) at 0.6 m, 35° off vertical: the rim and the wall cast
    // projector shadows into the mug and onto the table beside it.
    let text = r#"
[container]
kind = "mug"
segments = 64
[liquid]
name = "water"
fill_height_m = 0.0
[camera]
angle_from_vertical_deg = 35
distance_m = 0.6
[sensor]
depth_mode = "ideal"
ir_width_px = 320
ir_height_px = 240
ir_fx_px = 290.0
"#;
    let scene = common::load_text(text, 32, 24, 1);
    let sensor = scene.sensor.as_ref().unwrap();
    let rig = &sensor.rig;
    let world = &scene.world;
    let depth = ideal::render(world, None, rig);
    let k = rig.ir.intrinsics;
    let (mut shadowed, mut mismatched, mut total) = (0, 0, 0);
    for v in 0..k.height {
        for u in 0..k.width {
            let dir = rig.ir.ray_direction(u as f32, v as f32);
            let Some(hit) = world.intersect(rig.ir.position, dir, f32::INFINITY) else {
                continue;
            };
            // Outside the sensor's range there is no reading whatever the light (±5 mm margin
            // for quantisation at the limits).
            let z = rig.ir.to_camera(hit.point).z;
            if z < rig.params.min_range_m + 0.005 || z > rig.params.max_range_m - 0.005 {
                continue;
            }
            total += 1;
            // Own visibility test: the segment from the point (lifted off its surface) to the
            // projector against every triangle, with obvhs' triangle test.
            let p = hit.point + hit.normal * 1e-5;
            let to = rig.projector - p;
            let len = to.length();
            let ray = Ray::new(p.into(), (to / len).into(), 0.0, len);
            let blocked = world.triangles.iter().any(|t| t.intersect(&ray) < len);
            let facing = hit.normal.dot(to) > 0.0;
            let lit = facing && !blocked;
            let has_depth = depth.z[(v * k.width + u) as usize] > 0.0;
            if !lit {
                shadowed += 1;
            }
            if lit != has_depth {
                mismatched += 1;
            }
        }
    }
    eprintln!("{shadowed} shadowed of {total}, {mismatched} disagree");
    assert!(total > 50_000, "{total}");
    assert!(
        shadowed * 300 > total,
        "too few shadows ({shadowed}) to test anything"
    );
    // Points within a few µm of a shadow edge may fall either way (ray offsets of 10 µm).
    assert!(
        mismatched * 1000 <= total,
        "{mismatched} of {total} pixels disagree"
    );
}
