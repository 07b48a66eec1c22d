//! A sequence's static IR samples ([`StaticSamples`]): once the push has ended, the samples
//! whose light stays clear of the waterline's band are traced in one frame, and every later
//! frame built from them is bit for bit the frame traced whole, while the surface sloshes. A box
//! that misses what changes makes the same comparison fail, so it can.

use liquidsim::depth::DepthImage;
use liquidsim::pipeline::sequence::waterline_band;
use liquidsim::pipeline::{plan_sequence, SequenceOptions, SequenceOutputs};
use liquidsim::scene::{load_text, Overrides, Scene};
use liquidsim::sensor::static_samples::{ChangingBox, StaticDepths, StaticSamples};
use liquidsim::sensor::structured_light::{SensorFrame, StructuredLight};
use liquidsim::sensor::SceneFrame;
use std::path::Path;

/// Milk in a mug pushed by hand, a Kinect v1 cropped to 160x120 at 2 IR samples per pixel, with
/// its noise and speckle on (keyed by frame, so each frame's own).
const SCENE: &str = r#"
[container]
kind = "mug"
[liquid]
name = "milk"
fill_fraction = 0.7
[camera]
angle_from_vertical_deg = 30
distance_m = 0.6
[sensor]
profile = "kinect_v1"
depth_mode = "block_matching"
ir_width_px = 160
ir_height_px = 120
ir_spp = 2
[slosh]
push = "human"
distance_m = 0.01
duration_s = 0.3
[render]
width_px = 32
height_px = 24
spp = 1
"#;

/// The first frame after the push (0.3 s at 30 Hz: frame 9 is its last) and three later ones,
/// sloshing.
const FRAMES: [usize; 4] = [10, 14, 19, 27];

/// `look` at frame `k` as the sequence builds it (its world from the waterline band).
fn at_frame<T>(scene: &Scene, k: usize, look: impl FnOnce(&SceneFrame) -> T) -> T {
    let plan = plan_sequence(scene, Path::new("s.toml"), &options()).unwrap();
    let band = waterline_band(scene, &plan).unwrap();
    let offset = plan.plan.offset_at(plan.times[k]);
    let amps: Vec<f64> = plan.amplitudes.iter().map(|m| m[k]).collect();
    let surface = plan.plan.surface(&amps, offset);
    assert!(band.holds(&surface), "frame {k}");
    let world = band.world_at(scene, &surface, offset).unwrap();
    look(&SceneFrame {
        index: k as u32,
        world: &world,
        surface: Some(&surface),
    })
}

/// Frame `k`'s capture, traced whole or with `still`.
fn capture(
    scene: &Scene,
    sensor: &StructuredLight,
    k: usize,
    still: Option<&StaticSamples>,
) -> SensorFrame {
    at_frame(scene, k, |frame| sensor.capture_with(frame, still))
}

/// Frame `k`'s ideal depth, traced whole or with `still`.
fn ideal_depth(
    scene: &Scene,
    sensor: &StructuredLight,
    k: usize,
    still: Option<&StaticDepths>,
) -> DepthImage {
    at_frame(scene, k, |frame| sensor.ideal_depth_with(frame, still))
}

fn options() -> SequenceOptions {
    SequenceOptions {
        frames: 30,
        fps: 30.0,
        outputs: SequenceOutputs::Depth,
    }
}

/// The static samples and ideal depths against `changing` (unless given, the box around what
/// changes once the push has ended), traced in the first frame after the push.
fn static_samples(
    scene: &Scene,
    sensor: &StructuredLight,
    changing: Option<ChangingBox>,
) -> (StaticDepths, StaticSamples) {
    let plan = plan_sequence(scene, Path::new("s.toml"), &options()).unwrap();
    let band = waterline_band(scene, &plan).unwrap();
    let k = FRAMES[0];
    let offset = plan.plan.offset_at(plan.times[k]);
    assert_eq!(offset, plan.plan.offset_at(plan.times[k - 1]), "at rest");
    let (lo, hi) = band.changing_bounds(offset).unwrap();
    let changing = changing.unwrap_or(ChangingBox::new(lo, hi));
    at_frame(scene, k, |frame| {
        (
            sensor.static_depths(frame, &changing),
            sensor.static_samples(frame, &changing),
        )
    })
}

/// Pixels whose depths differ in bits.
fn differing_depths(a: &DepthImage, b: &DepthImage) -> usize {
    (a.z.iter())
        .zip(&b.z)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count()
}

/// Pixels whose IR value, or depth, differ in bits between two captures.
fn differing(a: &SensorFrame, b: &SensorFrame) -> (usize, usize) {
    let ir = (a.ir.values.iter())
        .zip(&b.ir.values)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count();
    let depth = (a.depth.z.iter())
        .zip(&b.depth.z)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count();
    (ir, depth)
}

#[test]
fn frames_from_the_static_samples_equal_the_frames_traced_whole_bit_for_bit() {
    let scene = load_text(
        SCENE,
        Path::new("s.toml"),
        Path::new("."),
        &Overrides::default(),
    )
    .unwrap();
    let sensor = scene.sensor.as_ref().unwrap();
    let (depths, still) = static_samples(&scene, sensor, None);
    let fraction = still.static_fraction();
    println!("static fraction of the IR samples: {fraction:.3}");
    // The table, the mug's outside and its inner wall above the waves are most of this image;
    // the surface and the band around it are not.
    assert!(
        (0.3..0.95).contains(&fraction),
        "static fraction {fraction}"
    );
    // The surface sloshes: the frames do change.
    let first = capture(&scene, sensor, FRAMES[0], None);
    let last = capture(&scene, sensor, *FRAMES.last().unwrap(), None);
    let (ir_moved, _) = differing(&first, &last);
    println!(
        "{ir_moved} IR pixels changed from frame {} to {}",
        FRAMES[0], FRAMES[3]
    );
    assert!(ir_moved > 200, "{ir_moved} IR pixels changed");
    for k in FRAMES {
        let whole = capture(&scene, sensor, k, None);
        let cached = capture(&scene, sensor, k, Some(&still));
        assert_eq!(differing(&whole, &cached), (0, 0), "frame {k}");
        assert!(
            cached.depth.z.iter().filter(|z| **z > 0.0).count() > 1000,
            "frame {k}"
        );
    }
    // The same for the ideal depth, pixel by pixel at the pixel centres (quantised to 1/8 px of
    // disparity, it changes only where the waves move the surface by more than a step).
    let fraction = depths.static_fraction();
    println!("static fraction of the ideal depth's pixels: {fraction:.3}");
    assert!((0.3..0.95).contains(&fraction), "{fraction}");
    let moved = differing_depths(
        &ideal_depth(&scene, sensor, FRAMES[0], None),
        &ideal_depth(&scene, sensor, FRAMES[3], None),
    );
    println!(
        "{moved} ideal depths changed from frame {} to {}",
        FRAMES[0], FRAMES[3]
    );
    assert!(moved > 50, "{moved}");
    for k in FRAMES {
        let whole = ideal_depth(&scene, sensor, k, None);
        let cached = ideal_depth(&scene, sensor, k, Some(&depths));
        assert_eq!(differing_depths(&whole, &cached), 0, "frame {k}");
        assert!(
            cached.z.iter().filter(|z| **z > 0.0).count() > 10_000,
            "frame {k}"
        );
    }
}

#[test]
fn a_box_that_misses_what_moves_makes_the_frames_differ() {
    let scene = load_text(
        SCENE,
        Path::new("s.toml"),
        Path::new("."),
        &Overrides::default(),
    )
    .unwrap();
    let sensor = scene.sensor.as_ref().unwrap();
    // A box off to the side of the mug: every straight sample, the surface's too, is taken as
    // static, as the first frame after the push saw it.
    let aside = ChangingBox::new(
        glam::Vec3::new(1.0, 1.0, 0.0),
        glam::Vec3::new(1.1, 1.1, 0.1),
    );
    let (depths, still) = static_samples(&scene, sensor, Some(aside));
    assert!(still.static_fraction() > 0.99);
    let k = *FRAMES.last().unwrap();
    let (ir, depth) = differing(
        &capture(&scene, sensor, k, None),
        &capture(&scene, sensor, k, Some(&still)),
    );
    println!("a box aside: {ir} IR and {depth} depth pixels differ");
    assert!(
        ir > 200 && depth > 20,
        "{ir} IR and {depth} depth pixels differ"
    );
    assert!(depths.static_fraction() > 0.99);
    let ideal = differing_depths(
        &ideal_depth(&scene, sensor, k, None),
        &ideal_depth(&scene, sensor, k, Some(&depths)),
    );
    println!("a box aside: {ideal} ideal depths differ");
    assert!(ideal > 50, "{ideal} ideal depths differ");
}
