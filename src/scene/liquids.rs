//! The liquids library: optical and mechanical properties of the liquids of both papers.
//!
//! Each liquid has two optical descriptions, one for visible light (the RGB camera) and one at
//! 830 nm (the Kinect's IR projector), because the two differ in kind: cola is dark brown in RGB
//! yet clear in IR; milk and orange juice scatter so strongly that they act as diffuse surfaces in
//! both. Sources: `docs/physics.md` §3 and the values cited there; absorption
//! coefficients of the tinted liquids are chosen to reproduce their look through a few centimetres
//! (estimates, marked as such).

use serde::Serialize;

/// How a liquid interacts with light in one band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Optics {
    /// A clear (possibly absorbing) dielectric: Snell + Fresnel at the surface, Beer–Lambert inside.
    Clear {
        /// Refractive index in this band.
        n: f32,
        /// Absorption coefficient per channel, 1/m (RGB: red, green, blue; IR: all three equal).
        sigma_a_per_m: [f32; 3],
    },
    /// A strongly scattering liquid: a diffuse surface under a smooth Fresnel interface.
    Diffuse {
        /// Refractive index of the surface (sets its specular reflection).
        n: f32,
        /// Diffuse albedo per channel (RGB, or IR replicated three times).
        albedo: [f32; 3],
    },
}

impl Optics {
    /// Refractive index of the surface.
    pub fn n(&self) -> f32 {
        match *self {
            Optics::Clear { n, .. } | Optics::Diffuse { n, .. } => n,
        }
    }

    /// True when the liquid acts as a diffuse surface in this band.
    pub fn is_diffuse(&self) -> bool {
        matches!(self, Optics::Diffuse { .. })
    }
}

/// One liquid of the library.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Liquid {
    /// Library name, as written in scene files.
    pub name: &'static str,
    /// Refractive index at 589 nm (sodium D line), the usual handbook value.
    pub n_589nm: f32,
    /// Refractive index at 830 nm (Kinect v1 IR).
    pub n_830nm: f32,
    /// Behaviour in visible light (RGB camera).
    pub visible: Optics,
    /// Behaviour at 830 nm (IR projector and camera).
    pub ir: Optics,
    /// Kinematic viscosity, cSt (mm²/s).
    pub viscosity_cst: f32,
    /// Density, kg/m³.
    pub density_kg_m3: f32,
    /// Surface tension against air, N/m (estimate for mixtures).
    pub surface_tension_n_m: f32,
}

impl Liquid {
    /// "Opaque" as paper 1 uses the word for the RGB image: diffuse, or so dark that less than 5 %
    /// of any channel gets through 1 cm.
    pub fn opaque_visible(&self) -> bool {
        match self.visible {
            Optics::Diffuse { .. } => true,
            Optics::Clear { sigma_a_per_m, .. } => {
                sigma_a_per_m.iter().all(|s| (-s * 0.01).exp() < 0.05)
            }
        }
    }

    /// Opaque for the depth sensor: the IR pattern lands on the surface (paper 1: n = ∞).
    pub fn opaque_ir(&self) -> bool {
        self.ir.is_diffuse()
    }
}

/// Pure water's absorption at 830 nm, 1/m (Hale & Querry 1973: ~2.9 /m near 830 nm).
const WATER_IR_SIGMA: f32 = 2.9;

const fn clear(n: f32, sigma: [f32; 3]) -> Optics {
    Optics::Clear {
        n,
        sigma_a_per_m: sigma,
    }
}

const fn clear_ir(n: f32, sigma: f32) -> Optics {
    Optics::Clear {
        n,
        sigma_a_per_m: [sigma; 3],
    }
}

const fn diffuse(n: f32, albedo: [f32; 3]) -> Optics {
    Optics::Diffuse { n, albedo }
}

/// All liquids of the library, in the order of paper 1 then paper 2.
pub const LIQUIDS: [Liquid; 12] = [
    Liquid {
        name: "water",
        n_589nm: 1.3333,
        n_830nm: 1.3281, // Daimon & Masumura 2007
        // Pope & Fry 1997: ~0.35 /m red, 0.06 green, 0.02 blue.
        visible: clear(1.3333, [0.35, 0.06, 0.02]),
        ir: clear_ir(1.3281, WATER_IR_SIGMA),
        viscosity_cst: 1.0,
        density_kg_m3: 998.0,
        surface_tension_n_m: 0.072,
    },
    Liquid {
        name: "vodka",
        n_589nm: 1.3600, // 40 % ethanol by volume
        n_830nm: 1.3550,
        visible: clear(1.3600, [0.35, 0.06, 0.02]),
        ir: clear_ir(1.3550, WATER_IR_SIGMA),
        viscosity_cst: 2.5,
        density_kg_m3: 948.0,
        surface_tension_n_m: 0.030,
    },
    Liquid {
        name: "olive_oil",
        n_589nm: 1.4680,
        n_830nm: 1.4630, // normal dispersion, ~0.005 lower than at 589 nm
        // Yellow tint: strong blue absorption by carotenoids (estimate).
        visible: clear(1.4680, [2.0, 6.0, 45.0]),
        ir: clear_ir(1.4630, 0.5),
        viscosity_cst: 84.0,
        density_kg_m3: 911.0,
        surface_tension_n_m: 0.032,
    },
    Liquid {
        name: "cola",
        n_589nm: 1.3480, // ~10 % sugar
        n_830nm: 1.3440,
        // Caramel colour: near opaque through a cup, red passes most (estimate).
        visible: clear(1.3480, [350.0, 550.0, 900.0]),
        ir: clear_ir(1.3440, 5.0),
        viscosity_cst: 1.2,
        density_kg_m3: 1040.0,
        surface_tension_n_m: 0.070,
    },
    Liquid {
        name: "apple_juice",
        n_589nm: 1.3510, // ~12 °Brix
        n_830nm: 1.3470,
        // Amber tint (estimate).
        visible: clear(1.3510, [4.0, 15.0, 80.0]),
        ir: clear_ir(1.3470, 3.5),
        viscosity_cst: 1.3,
        density_kg_m3: 1045.0,
        surface_tension_n_m: 0.065,
    },
    Liquid {
        name: "orange_juice",
        n_589nm: 1.3460,
        n_830nm: 1.3420,
        visible: diffuse(1.3460, [0.90, 0.50, 0.08]),
        ir: diffuse(1.3420, [0.70; 3]),
        viscosity_cst: 5.0,
        density_kg_m3: 1045.0,
        surface_tension_n_m: 0.065,
    },
    Liquid {
        name: "milk",
        n_589nm: 1.3470,
        n_830nm: 1.3430,
        visible: diffuse(1.3470, [0.88, 0.87, 0.82]),
        ir: diffuse(1.3430, [0.85; 3]),
        viscosity_cst: 3.0, // paper 2
        density_kg_m3: 1030.0,
        surface_tension_n_m: 0.045,
    },
    Liquid {
        name: "cream",
        n_589nm: 1.3500,
        n_830nm: 1.3460,
        visible: diffuse(1.3500, [0.90, 0.89, 0.83]),
        ir: diffuse(1.3460, [0.87; 3]),
        viscosity_cst: 20.0, // paper 2
        density_kg_m3: 1000.0,
        surface_tension_n_m: 0.045,
    },
    Liquid {
        name: "buttermilk",
        n_589nm: 1.3480,
        n_830nm: 1.3440,
        visible: diffuse(1.3480, [0.86, 0.85, 0.77]),
        ir: diffuse(1.3440, [0.83; 3]),
        viscosity_cst: 50.0, // paper 2
        density_kg_m3: 1035.0,
        surface_tension_n_m: 0.045,
    },
    // Paper 2's unseen test liquids (§VI): it gives no viscosities for them, so these are
    // documented choices, not measurements.
    Liquid {
        name: "buttermilk_cream_mix",
        n_589nm: 1.3490,
        n_830nm: 1.3450,
        visible: diffuse(1.3490, [0.88, 0.87, 0.80]),
        ir: diffuse(1.3450, [0.85; 3]),
        // Equal parts buttermilk (50 cSt) and cream (20 cSt), by the Arrhenius mixing rule
        // ln ν = ½ ln ν₁ + ½ ln ν₂: √(50 · 20) ≈ 31.6 cSt (paper 2 mixed them for an intermediate
        // viscosity).
        viscosity_cst: 31.6,
        density_kg_m3: 1018.0,
        surface_tension_n_m: 0.045,
    },
    Liquid {
        name: "kefir",
        n_589nm: 1.3470,
        n_830nm: 1.3430,
        visible: diffuse(1.3470, [0.89, 0.88, 0.83]),
        ir: diffuse(1.3430, [0.85; 3]),
        // Drinking kefir at the low shear of sloshing: tens of mPa·s (shear thinning); 40 cSt
        // chosen, between cream and buttermilk.
        viscosity_cst: 40.0,
        density_kg_m3: 1030.0,
        surface_tension_n_m: 0.045,
    },
    Liquid {
        name: "yogurt",
        n_589nm: 1.3480,
        n_830nm: 1.3440,
        visible: diffuse(1.3480, [0.92, 0.91, 0.87]),
        ir: diffuse(1.3440, [0.88; 3]),
        // Stirred yogurt: thousands of cSt with a yield stress (docs/physics.md §3): overdamped, it
        // creeps back without ringing.
        viscosity_cst: 3000.0,
        density_kg_m3: 1050.0,
        surface_tension_n_m: 0.045,
    },
];

/// Looks a liquid up by its library name.
pub fn by_name(name: &str) -> Option<&'static Liquid> {
    LIQUIDS.iter().find(|l| l.name == name)
}

/// The names of the library, for error messages.
pub fn names() -> Vec<&'static str> {
    LIQUIDS.iter().map(|l| l.name).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_one_classes_hold() {
        // Paper 1: milk and orange juice are opaque in IR; cola is dark in RGB but clear in IR.
        for name in [
            "milk",
            "orange_juice",
            "cream",
            "buttermilk",
            "buttermilk_cream_mix",
            "kefir",
            "yogurt",
        ] {
            assert!(by_name(name).unwrap().opaque_ir(), "{name}");
        }
        for name in ["water", "vodka", "olive_oil", "cola", "apple_juice"] {
            let l = by_name(name).unwrap();
            assert!(!l.opaque_ir(), "{name}");
            // Household clear liquids lie in paper 1's [1.33, 1.47].
            assert!((1.33..=1.47).contains(&l.n_589nm), "{name}");
            assert!(l.n_830nm < l.n_589nm, "normal dispersion for {name}");
        }
        assert!(by_name("cola").unwrap().opaque_visible());
        assert!(!by_name("water").unwrap().opaque_visible());
    }
}
