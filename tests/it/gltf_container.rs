//! glTF containers in scenes: the shipped assets are what `liquidsim assets` generates, a glTF
//! mug renders the same ground truth as the procedural one, and bad assets are refused.

use crate::common;

use liquidsim::geometry::assets;
use liquidsim::pipeline;

#[test]
fn shipped_assets_are_what_the_generator_writes() {
    let tmp = tempfile::tempdir().unwrap();
    let written = assets::write_all(tmp.path()).unwrap();
    assert_eq!(written.len(), 3);
    for path in written {
        let name = path.file_name().unwrap();
        let shipped = common::root().join("assets/containers").join(name);
        assert!(
            std::fs::read(&shipped).unwrap() == std::fs::read(&path).unwrap(),
            "{} is stale: run `cargo run --release -- assets`",
            shipped.display()
        );
    }
}

#[test]
fn gltf_mug_renders_the_same_ground_truth_as_the_procedural_mug() {
    let (w, h) = (160, 120);
    let gltf = common::load(&common::root().join("scenes/gltf_mug_water.toml"), w, h, 1);
    let text = std::fs::read_to_string(common::root().join("scenes/mug_water.toml")).unwrap();
    let text = common::edit(
        &text,
        "kind = \"mug\"",
        &format!("kind = \"mug\"\nsegments = {}", assets::ASSET_SEGMENTS),
    );
    let lathe = common::load_text(&text, w, h, 1);
    assert_eq!(
        gltf.world.triangle_count(),
        lathe.world.triangle_count(),
        "same mesh, same split"
    );
    assert!((gltf.fill.surface_z_m - lathe.fill.surface_z_m).abs() < 1e-6);
    let (a, _) = pipeline::render_rgb(&gltf, &|| {});
    let (b, _) = pipeline::render_rgb(&lathe, &|| {});
    let n = a.depth_gt.len();
    let depth_ok = a
        .depth_gt
        .iter()
        .zip(&b.depth_gt)
        .filter(|(x, y)| (*x - *y).abs() < 1e-4)
        .count();
    let labels_ok = a
        .labels
        .iter()
        .zip(&b.labels)
        .filter(|(x, y)| x == y)
        .count();
    assert!(depth_ok * 1000 >= n * 999, "{depth_ok} of {n} depths agree");
    assert!(
        labels_ok * 1000 >= n * 999,
        "{labels_ok} of {n} labels agree"
    );
}

#[test]
fn a_scene_with_an_escaping_gltf_buffer_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let gltf = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"../secret.bin","byteLength":36}],
        "bufferViews":[{"buffer":0,"byteLength":36}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}]}"#;
    std::fs::write(tmp.path().join("cup.gltf"), gltf).unwrap();
    let scene = tmp.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[container]\nkind = \"gltf\"\npath = \"cup.gltf\"\n[liquid]\nname = \"water\"\nfill_height_m = 0.01\n[camera]\nangle_from_vertical_deg = 30\ndistance_m = 0.5\n",
    )
    .unwrap();
    let err = liquidsim::scene::load(&scene, &Default::default())
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("scene.toml:3:"), "{err}");
    assert!(err.contains("container.path"), "{err}");
    assert!(err.contains("../secret.bin"), "{err}");
}

/// Loads `mesh`, written as a GLB, as the container of a water scene filled to 6 cm; returns
/// the scene's meta.json "container" object.
fn container_meta(mesh: &liquidsim::geometry::Mesh) -> serde_json::Value {
    let tmp = tempfile::tempdir().unwrap();
    liquidsim::geometry::gltf::export_glb(mesh, &tmp.path().join("cup.glb")).unwrap();
    let scene = tmp.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[container]\nkind = \"gltf\"\npath = \"cup.glb\"\nup_axis = \"y\"\n[liquid]\nname = \"water\"\nfill_height_m = 0.054\n[camera]\nangle_from_vertical_deg = 40\ndistance_m = 0.45\n[render]\nwidth_px = 32\nheight_px = 24\n",
    )
    .unwrap();
    let s = liquidsim::scene::load(&scene, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
    serde_json::to_value(pipeline::meta(&s, &scene, 0)).unwrap()["container"].clone()
}

#[test]
fn inside_out_gltf_reports_the_inner_radius_and_keeps_its_rim() {
    // Before: clockwise winding swapped the wall labels and meta.json gave the outer radius.
    let mesh = assets::default_mug(64);
    let mut inverted = mesh.clone();
    for t in &mut inverted.triangles {
        t.swap(1, 2);
    }
    let (right, wrong) = (container_meta(&mesh), container_meta(&inverted));
    let r = |m: &serde_json::Value, k: &str| m[k].as_f64().unwrap_or(f64::NAN);
    // Inside the 4.5 mm wall of the 0.042 m mug (tapered by 3°), not at the outer 0.042 m.
    let inner = r(&right, "inner_radius_m");
    assert!(inner > 0.03 && inner < 0.042 - 0.0045 + 1e-4, "{right}");
    for k in ["inner_radius_m", "inner_bottom_z_m", "rim_z_m"] {
        assert!(
            (r(&wrong, k) - r(&right, k)).abs() < 1e-6,
            "{k}: {wrong} vs {right}"
        );
    }
}

#[test]
fn square_cup_records_its_radius_spread_in_meta() {
    // Before: a non-axisymmetric cup got a radius and no warning.
    let round = container_meta(&assets::default_mug(128));
    let square = container_meta(&assets::default_mug(4));
    let spread = |m: &serde_json::Value| m["inner_radius_spread"].as_f64().unwrap_or(f64::NAN);
    // 128 facets: chord midpoints at r cos(π/128), a spread of 3.0e-4.
    assert!(spread(&round) < 3.1e-4, "{round}");
    // Four facets: corners at r, the cut diagonals down to r/√2.
    assert!(spread(&square) > 0.05, "{square}");
    let tol = liquidsim::geometry::free_surface::AXISYMMETRY_TOLERANCE as f64;
    assert!(spread(&square) > tol && spread(&round) < tol);
}
