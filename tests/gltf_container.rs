//! glTF containers in scenes: the shipped assets are what `liquidsim assets` generates, a glTF
//! mug renders the same ground truth as the procedural one, and bad assets are refused.

mod common;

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
    let text = text.replace(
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
