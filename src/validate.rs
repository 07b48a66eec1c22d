//! Field validators of the input files: each takes the field's dotted path (`container.height_m`,
//! `sensor.ir_fx_px`) and its value, and returns the value or an [`Invalid`] naming the field.
//!
//! A leaf: the scene compiler and the sensor (which builds from its own `[sensor]` table) both
//! check their numbers here, so neither has to reach into the other for them.

use glam::Vec3;
use std::ops::RangeInclusive;

/// A validation failure inside an input file: the dotted field path and the problem. The scene
/// loader turns it into a `SceneError` with the field's line and column.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// Dotted path of the field.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl Invalid {
    /// A failure of `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Invalid {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Focal length limits of a camera relative to its image side, f/width (f/height for fy):
/// 0.05 is a ~168° field of view, 50 is ~1.1° — beyond either the pinhole model is useless and
/// the projector pattern, sized by f, grows without bound.
pub const FOCAL_PER_PIXEL: RangeInclusive<f32> = 0.05..=50.0;

/// Pixel aspect limits fy/fx of a camera (real sensors are within a few percent of 1).
pub const PIXEL_ASPECT: RangeInclusive<f32> = 0.25..=4.0;

/// `v` if it is a positive finite number, else an error for `field`.
pub fn positive(field: &str, v: f32) -> Result<f32, Invalid> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Invalid::new(
            field,
            format!("must be positive and finite (got {v})"),
        ))
    }
}

/// `v` if it is finite and not negative, else an error for `field`.
pub fn non_negative(field: &str, v: f32) -> Result<f32, Invalid> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(Invalid::new(
            field,
            format!("must be finite and ≥ 0 (got {v})"),
        ))
    }
}

/// `v` as a vector if all three are finite, else an error for `field`.
pub fn finite3(field: &str, v: [f32; 3]) -> Result<Vec3, Invalid> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vec3::from(v))
    } else {
        Err(Invalid::new(field, format!("must be finite (got {v:?})")))
    }
}

/// An RGB albedo: each channel in [0, 1].
pub fn albedo3(field: &str, v: [f32; 3]) -> Result<[f32; 3], Invalid> {
    if v.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) {
        Ok(v)
    } else {
        Err(Invalid::new(
            field,
            format!("must lie in [0, 1] (got {v:?})"),
        ))
    }
}

/// A single-band albedo in [0, 1].
pub fn albedo1(field: &str, v: f32) -> Result<f32, Invalid> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(Invalid::new(field, format!("must lie in [0, 1] (got {v})")))
    }
}

/// `v` if it is finite and within `range` (given in `unit`), else an error for `field`.
pub fn within(field: &str, v: f32, range: RangeInclusive<f32>, unit: &str) -> Result<f32, Invalid> {
    if v.is_finite() && range.contains(&v) {
        Ok(v)
    } else {
        let sep = if unit.is_empty() { "" } else { " " };
        Err(Invalid::new(
            field,
            format!(
                "must lie in [{}, {}]{sep}{unit} (got {v})",
                range.start(),
                range.end()
            ),
        ))
    }
}

/// Each of `v` finite and within `range`.
pub fn within3(
    field: &str,
    v: [f32; 3],
    range: RangeInclusive<f32>,
    unit: &str,
) -> Result<Vec3, Invalid> {
    if v.iter().all(|x| x.is_finite() && range.contains(x)) {
        Ok(Vec3::from(v))
    } else {
        let sep = if unit.is_empty() { "" } else { " " };
        Err(Invalid::new(
            field,
            format!(
                "each value must lie in [{}, {}]{sep}{unit} (got {v:?})",
                range.start(),
                range.end()
            ),
        ))
    }
}

/// A count in `lo..=hi`.
pub fn in_range(field: &str, v: u32, lo: u32, hi: u32) -> Result<u32, Invalid> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(Invalid::new(
            field,
            format!("must lie in {lo}..={hi} (got {v})"),
        ))
    }
}

/// A camera's focal lengths and principal point, checked against its image size (`w` × `h`
/// pixels); `prefix` names the fields (`camera.` + `fx_px`, or `sensor.ir_` + `fx_px`).
pub fn check_intrinsics(
    prefix: &str,
    (w, h): (u32, u32),
    (fx, fy): (f32, f32),
    (cx, cy): (f32, f32),
) -> Result<(), Invalid> {
    for (name, f, side) in [("fx_px", fx, w), ("fy_px", fy, h)] {
        let field = format!("{prefix}{name}");
        positive(&field, f)?;
        let (lo, hi) = (
            FOCAL_PER_PIXEL.start() * side as f32,
            FOCAL_PER_PIXEL.end() * side as f32,
        );
        if !(lo..=hi).contains(&f) {
            return Err(Invalid::new(
                field,
                format!(
                    "must lie in [{lo}, {hi}] px for an image side of {side} px ({}–{} times the side: fields of view of ~168° to ~1.1°) (got {f})",
                    FOCAL_PER_PIXEL.start(),
                    FOCAL_PER_PIXEL.end()
                ),
            ));
        }
    }
    let aspect = fy / fx;
    if !PIXEL_ASPECT.contains(&aspect) {
        return Err(Invalid::new(
            format!("{prefix}fy_px"),
            format!(
                "fy / fx = {aspect:.4} is no real pixel; it must lie in [{}, {}] (fx {fx}, fy {fy})",
                PIXEL_ASPECT.start(),
                PIXEL_ASPECT.end()
            ),
        ));
    }
    for (name, c, side) in [("cx_px", cx, w), ("cy_px", cy, h)] {
        if !(c.is_finite() && (0.0..side as f32).contains(&c)) {
            return Err(Invalid::new(
                format!("{prefix}{name}"),
                format!("must lie inside the image, in [0, {side}) px (got {c})"),
            ));
        }
    }
    Ok(())
}
