//! Sloshing modes of a real container: the inner wall's radius is read off the container mesh
//! (any lathe or glTF container with labelled inner triangles), tabulated over the fill depth and
//! handed to the Rayleigh–Ritz solver.

use super::ritz::{self, RitzModes};
use crate::geometry::{Label, Mesh};

/// A container with liquid at rest in it, as the sloshing model sees it: the wall (a mesh centred
/// on the world z axis with labelled inner triangles) and the fill. The scene compiler makes one
/// of a scene; the model needs nothing else of it.
#[derive(Clone, Copy, Debug)]
pub struct FilledContainer<'a> {
    /// The container mesh, at rest; its inner wall and inner bottom bound the liquid.
    pub mesh: &'a Mesh,
    /// Height of the inner bottom on the axis, metres.
    pub inner_bottom_z_m: f32,
    /// Highest point of the inner wall, metres: the liquid spills above it.
    pub inner_top_z_m: f32,
    /// Height of the free surface above the inner bottom, metres (0 = empty).
    pub fill_height_m: f32,
    /// World height of the free surface at rest, metres.
    pub surface_z_m: f32,
    /// Kinematic viscosity of the liquid, centistokes (mm²/s).
    pub viscosity_cst: f32,
}

/// Levels of the tabulated wall profile over the fill depth.
const LEVELS: usize = 96;

/// Mean distance from the container axis (the world z axis) of the inner surface where it
/// crosses height `z`, metres; `None` if no inner triangle crosses it.
pub fn inner_radius_at(mesh: &Mesh, z: f32) -> Option<f64> {
    let mut sum = 0.0f64;
    let mut count = 0usize;
    for i in 0..mesh.triangle_count() {
        if !matches!(mesh.labels[i], Label::InnerWall | Label::InnerBottom) {
            continue;
        }
        let c = mesh.corners(i);
        for (a, b) in [(c[0], c[1]), (c[1], c[2]), (c[2], c[0])] {
            if (a.z - z) * (b.z - z) < 0.0 {
                let t = (z - a.z) / (b.z - a.z);
                let p = a + (b - a) * t;
                sum += (p.x as f64).hypot(p.y as f64);
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// The order-`m` sloshing modes of the liquid at rest in `container`, with `terms` solid
/// harmonics.
pub fn modes(container: &FilledContainer, m: u32, terms: usize) -> Result<RitzModes, String> {
    if container.fill_height_m <= 0.0 {
        return Err("the container is empty: nothing sloshes".into());
    }
    let mesh = container.mesh;
    let bottom = container.inner_bottom_z_m as f64;
    let depth = container.fill_height_m as f64;
    // Tabulate r(z) from just above the lowest wetted point to the surface.
    let table: Vec<(f64, f64)> = (0..=LEVELS)
        .filter_map(|k| {
            let z = (k as f64 / LEVELS as f64).max(1e-4) * depth;
            inner_radius_at(mesh, (bottom + z) as f32).map(|r| (z, r))
        })
        .collect();
    if table.len() < 4 {
        return Err("the container mesh has no labelled inner wall across the fill depth".into());
    }
    let radius_at = |z: f64| -> f64 {
        match table.iter().position(|(zk, _)| *zk >= z) {
            Some(0) => table[0].1 * (z / table[0].0).clamp(0.0, 1.0).sqrt().max(0.0),
            Some(k) => {
                let (z0, r0) = table[k - 1];
                let (z1, r1) = table[k];
                r0 + (r1 - r0) * (z - z0) / (z1 - z0)
            }
            None => table[table.len() - 1].1,
        }
    };
    ritz::solve(&radius_at, depth, m, terms)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Overrides, Scene};

    fn scene(text: &str) -> Scene {
        let dir = std::env::temp_dir().join(format!(
            "liquidsim-slosh-{}-{}",
            std::process::id(),
            text.len()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.toml");
        std::fs::write(&path, text).unwrap();
        let ov = Overrides {
            width_px: Some(8),
            height_px: Some(6),
            spp: Some(1),
            seed: None,
        };
        let s = crate::scene::load(&path, &ov).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        s
    }

    #[test]
    fn a_straight_pot_matches_the_cylinder() {
        let s = scene(
            "[container]\nkind = \"pot\"\n[liquid]\nname = \"water\"\nfill_fraction = 0.6\n[camera]\nangle_from_vertical_deg = 30\ndistance_m = 0.8\n",
        );
        let modes = modes(&s.filled_container(), 1, 16).unwrap();
        let (r, h) = (modes.surface_radius_m, s.fill.fill_height_m as f64);
        let xi = 1.8412f64;
        let exact = xi * (xi * h / r).tanh();
        // The pot's inner bottom edge is rounded: the fundamental stays within 1 % of the
        // cylinder's at this depth (the flow near the bottom corner barely moves).
        assert!(
            (modes.lambdas[0] / exact - 1.0).abs() < 0.01,
            "{} vs {exact}",
            modes.lambdas[0]
        );
        assert!((r - s.fill.surface_radius_m as f64).abs() < 1e-3);
    }

    #[test]
    fn a_bowl_follows_the_sphere_table() {
        // The bowl's inside is a spherical cap of radius ρ: filled to h = 0.4 ρ, λ = ω² ρ / g = 1.158.
        let s0 = scene("[container]\nkind = \"bowl\"\n[liquid]\nname = \"water\"\nfill_fraction = 0.5\n[camera]\nangle_from_vertical_deg = 30\ndistance_m = 0.8\n");
        let crate::scene::desc::ContainerDesc::Bowl(b) = &s0.desc.container else {
            panic!("not a bowl")
        };
        let rho = b.profile().sphere_radius() as f64;
        let h = 0.4 * rho;
        let s = scene(&format!("[container]\nkind = \"bowl\"\n[liquid]\nname = \"water\"\nfill_height_m = {h}\n[camera]\nangle_from_vertical_deg = 30\ndistance_m = 0.8\n"));
        let modes = modes(&s.filled_container(), 1, 18).unwrap();
        let lambda_sphere = modes.lambdas[0] * rho / modes.surface_radius_m;
        assert!(
            (lambda_sphere / 1.158 - 1.0).abs() < 0.02,
            "{lambda_sphere}"
        );
    }
}
