//! The IR projector's dot pattern: a seeded pseudo-random pattern in 3x3 tiles with a brighter dot
//! at each tile centre (the Kinect v1 layout), about 30 000 dots, with configurable dot size, blur
//! and pincushion distortion; or a user-supplied PNG.
//!
//! The pattern is an image over the projector's normalised image plane (x = X/Z, y = Y/Z in the
//! projector frame, which shares the IR camera's orientation). `sample(x, y)` returns the relative
//! radiant intensity in [0, 1] of the ray through (x, y).
//!
//! Each texel also records the dot it belongs to (the one that lights it most; a PNG's texels
//! are their own dots), so that speckle can scale a whole dot by one factor, as Landau, Choo &
//! Beling (2016) model it (`sensor::ir::speckle`).

use super::kept::Kept;
use crate::rng::pcg_hash;
use std::path::Path;
use std::sync::Arc;

/// Pattern settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternSettings {
    /// Seed of the dot positions.
    pub seed: u32,
    /// Total number of dots over the 3x3 tiles.
    pub dots: u32,
    /// Gaussian radius (σ) of a dot, in IR-camera pixels at the IR focal length.
    pub dot_sigma_px: f32,
    /// Brightness of the tile-centre dots relative to the ordinary ones (centre dots have
    /// intensity 1, ordinary dots 1/centre_gain).
    pub centre_gain: f32,
    /// Pincushion coefficient k: a dot at radius r moves to r·(1 + k r²) (normalised units).
    pub pincushion: f32,
    /// Half field of view of the pattern, normalised units (tan of the half angle) in x and y.
    pub half_extent: [f32; 2],
}

/// A rasterised pattern.
#[derive(Clone, Debug)]
pub struct Pattern {
    width: usize,
    height: usize,
    /// Pattern pixels per normalised unit.
    scale: f32,
    half_extent: [f32; 2],
    data: Vec<f32>,
    /// Per texel, the index of the dot it belongs to (`u32::MAX`: none, unlit).
    dot_of: Vec<u32>,
    /// Number of dots.
    dots: u32,
}

/// The dot index of a texel that no dot lights.
pub const NO_DOT: u32 = u32::MAX;

/// Pattern pixels per IR pixel: dots are rasterised at twice the IR resolution.
const OVERSAMPLE: f32 = 2.0;

/// Most texels a pattern may have: 2²⁶ (67 M). Generating one costs 12 bytes a texel (value,
/// dot id, strongest weight: 0.8 GB at the limit) and the GPU keeps 8. The Kinect v1 default
/// needs 1.9 M; a 2048x1536 IR camera about 20 M. Checked before allocating
/// ([`Pattern::generated_size`]): `ir_fy_px = 1e-6` once asked for 128 TB.
pub const MAX_PATTERN_TEXELS: u64 = 1 << 26;

/// Largest pattern PNG file read, bytes (a 16-bit grey PNG at [`MAX_PATTERN_TEXELS`] compresses
/// far below this).
pub const MAX_PATTERN_PNG_BYTES: u64 = 256 << 20;

/// Patterns [`Pattern::generate_shared`] keeps: a sweep over both sensor profiles needs two.
/// Each is at most [`MAX_PATTERN_TEXELS`] texels of 8 bytes; a Kinect v1's is 1791x1056, 15 MB.
pub const SHARED_PATTERNS: usize = 2;

/// The exact inputs of [`Pattern::generate`], bit for bit (so −0 and 0 differ, and NaN matches
/// itself: the same bits make the same pattern).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PatternKey([u32; 8]);

impl PatternKey {
    fn of(s: &PatternSettings, fx_px: f32) -> Self {
        PatternKey([
            s.seed,
            s.dots,
            s.dot_sigma_px.to_bits(),
            s.centre_gain.to_bits(),
            s.pincushion.to_bits(),
            s.half_extent[0].to_bits(),
            s.half_extent[1].to_bits(),
            fx_px.to_bits(),
        ])
    }
}

impl Pattern {
    /// Width and height, texels, of the pattern [`Pattern::generate`] makes, computed without
    /// allocating (f64, so that a huge or infinite size is reported, not wrapped).
    pub fn generated_size(s: &PatternSettings, fx_px: f32) -> (f64, f64) {
        let scale = fx_px * OVERSAMPLE;
        (
            (2.0 * s.half_extent[0] * scale).ceil() as f64,
            (2.0 * s.half_extent[1] * scale).ceil() as f64,
        )
    }

    /// [`Pattern::generate`], shared: the pattern of the same settings and focal length made
    /// earlier in this process if there is one. Every sample of a dataset has the same sensor
    /// profile, and generating its pattern (2·10⁵ Gaussian splats) was the largest part of
    /// compiling a sample's scene. The last [`SHARED_PATTERNS`] patterns are kept.
    pub fn generate_shared(s: &PatternSettings, fx_px: f32) -> Arc<Pattern> {
        static MADE: Kept<PatternKey, Pattern> = Kept::new(SHARED_PATTERNS);
        MADE.get_or_make(PatternKey::of(s, fx_px), || Self::generate(s, fx_px))
    }

    /// Generates the seeded dot pattern for an IR camera of focal length `fx_px`. The caller
    /// checks [`Pattern::generated_size`] against [`MAX_PATTERN_TEXELS`] first.
    pub fn generate(s: &PatternSettings, fx_px: f32) -> Pattern {
        let scale = fx_px * OVERSAMPLE;
        let (width, height) = Self::generated_size(s, fx_px);
        let (width, height) = (width as usize, height as usize);
        let mut data = vec![0.0f32; width * height];
        let mut dot_of = vec![NO_DOT; width * height];
        let mut strongest = vec![0.0f32; width * height];
        let mut next_dot = 0u32;
        let sigma = s.dot_sigma_px * OVERSAMPLE;
        let reach = (3.0 * sigma).ceil() as i64;
        let per_tile = s.dots / 9;
        let mut splat = |x: f32, y: f32, gain: f32| {
            let id = next_dot;
            next_dot += 1;
            // Pincushion distortion of the normalised position.
            let r2 = x * x + y * y;
            let (x, y) = (x * (1.0 + s.pincushion * r2), y * (1.0 + s.pincushion * r2));
            let px = (x + s.half_extent[0]) * scale;
            let py = (y + s.half_extent[1]) * scale;
            for j in (py as i64 - reach)..=(py as i64 + reach) {
                for i in (px as i64 - reach)..=(px as i64 + reach) {
                    if i < 0 || j < 0 || i >= width as i64 || j >= height as i64 {
                        continue;
                    }
                    let (dx, dy) = (i as f32 + 0.5 - px, j as f32 + 0.5 - py);
                    let g = gain * (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
                    let t = j as usize * width + i as usize;
                    data[t] = (data[t] + g).min(1.0);
                    if g > strongest[t] {
                        strongest[t] = g;
                        dot_of[t] = id;
                    }
                }
            }
        };
        let tile_w = 2.0 * s.half_extent[0] / 3.0;
        let tile_h = 2.0 * s.half_extent[1] / 3.0;
        let unit = |h: u32| (h >> 8) as f32 / 16_777_216.0;
        for tile in 0..9u32 {
            let (tx, ty) = (tile % 3, tile / 3);
            let x0 = -s.half_extent[0] + tx as f32 * tile_w;
            let y0 = -s.half_extent[1] + ty as f32 * tile_h;
            for k in 0..per_tile {
                let h = pcg_hash(s.seed ^ pcg_hash(tile * 1_000_003 + k));
                let x = x0 + unit(h) * tile_w;
                let y = y0 + unit(pcg_hash(h)) * tile_h;
                splat(x, y, s.centre_gain.recip().min(1.0));
            }
            splat(x0 + 0.5 * tile_w, y0 + 0.5 * tile_h, 1.0);
        }
        Pattern {
            width,
            height,
            scale,
            half_extent: s.half_extent,
            data,
            dot_of,
            dots: next_dot,
        }
    }

    /// Loads a 8- or 16-bit grey PNG spanning the field `half_extent`; the image's width must be
    /// at least the IR image width (one pattern pixel per IR pixel or finer).
    pub fn from_png(path: &Path, half_extent: [f32; 2], min_width: u32) -> Result<Pattern, String> {
        let bytes = crate::input::read_limited(path, MAX_PATTERN_PNG_BYTES)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let reader = || {
            image::ImageReader::new(std::io::Cursor::new(&bytes))
                .with_guessed_format()
                .map_err(|e| format!("cannot read {}: {e}", path.display()))
        };
        // The size first, from the header: refuse a huge image before decoding it.
        let mut probe = reader()?;
        // Reading the header allocates nothing large; the decoder's own limit would only
        // replace the message below with a vaguer one.
        probe.no_limits();
        let (w, h) = probe
            .into_dimensions()
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if w as u64 * h as u64 > MAX_PATTERN_TEXELS {
            return Err(format!(
                "{}: the pattern is {w}x{h} = {} texels; at most {MAX_PATTERN_TEXELS}",
                path.display(),
                w as u64 * h as u64
            ));
        }
        let mut limits = image::Limits::default();
        // 16-bit grey with alpha is the largest accepted layout: 4 bytes a texel.
        limits.max_alloc = Some(MAX_PATTERN_TEXELS * 4 + (1 << 20));
        let mut reader = reader()?;
        reader.limits(limits);
        let img = reader
            .decode()
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if !matches!(
            img.color(),
            image::ColorType::L8 | image::ColorType::L16 | image::ColorType::La8
        ) {
            return Err(format!(
                "{}: a pattern must be a grey PNG (got {:?})",
                path.display(),
                img.color()
            ));
        }
        let grey = img.to_luma16();
        let (w, h) = grey.dimensions();
        let expected_h = (w as f32 * half_extent[1] / half_extent[0]).round() as u32;
        if w < min_width || h.abs_diff(expected_h) > 1 {
            return Err(format!(
                "{}: the pattern is {w}x{h}; it must be at least {min_width} wide with the field's aspect ({w}x{expected_h})",
                path.display()
            ));
        }
        // A user pattern has no dot list: every texel is its own dot, as in Landau's simulator,
        // whose binary pattern is at the IR resolution.
        Ok(Pattern {
            width: w as usize,
            height: h as usize,
            scale: w as f32 / (2.0 * half_extent[0]),
            half_extent,
            data: grey.pixels().map(|p| p.0[0] as f32 / 65535.0).collect(),
            dot_of: (0..w * h).collect(),
            dots: w * h,
        })
    }

    /// Relative intensity of the projector ray through normalised (x, y), bilinear; 0 outside.
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        self.sample_with(x, y, |_| 1.0)
    }

    /// As [`Pattern::sample`], each texel scaled by `factors[its dot]` (unlit texels by 1).
    pub fn sample_speckled(&self, x: f32, y: f32, factors: &[f32]) -> f32 {
        self.sample_with(x, y, |dot| {
            factors.get(dot as usize).copied().unwrap_or(1.0)
        })
    }

    /// Bilinear interpolation of texel value × `factor(dot of the texel)`.
    fn sample_with(&self, x: f32, y: f32, factor: impl Fn(u32) -> f32) -> f32 {
        let px = (x + self.half_extent[0]) * self.scale - 0.5;
        let py = (y + self.half_extent[1]) * self.scale - 0.5;
        if !(px >= 0.0 && py >= 0.0) {
            return 0.0;
        }
        let (i, j) = (px as usize, py as usize);
        if i + 1 >= self.width || j + 1 >= self.height {
            return 0.0;
        }
        let (fx, fy) = (px - i as f32, py - j as f32);
        let at = |i: usize, j: usize| {
            let t = j * self.width + i;
            self.data[t] * factor(self.dot_of[t])
        };
        let top = at(i, j) * (1.0 - fx) + at(i + 1, j) * fx;
        let bottom = at(i, j + 1) * (1.0 - fx) + at(i + 1, j + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The raster, row-major, relative intensities in [0, 1] (uploaded to the GPU).
    pub fn texels(&self) -> &[f32] {
        &self.data
    }

    /// Per texel, the dot it belongs to ([`NO_DOT`]: none), row-major (uploaded to the GPU).
    pub fn dot_of(&self) -> &[u32] {
        &self.dot_of
    }

    /// Number of dots (of texels, for a PNG pattern).
    pub fn dots(&self) -> u32 {
        self.dots
    }

    /// Raster texels per normalised image unit.
    pub fn texels_per_unit(&self) -> f32 {
        self.scale
    }

    /// Half extent of the field the raster spans, normalised image units (x, y).
    pub fn half_extent(&self) -> [f32; 2] {
        self.half_extent
    }

    /// Size of the raster, pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Mean intensity over the raster (fill factor of the dots).
    pub fn mean(&self) -> f32 {
        self.data.iter().sum::<f32>() / self.data.len() as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_settings() -> PatternSettings {
        PatternSettings {
            seed: 3,
            dots: 900,
            dot_sigma_px: 0.76,
            centre_gain: 2.0,
            pincushion: 0.0,
            half_extent: [0.2, 0.15],
        }
    }

    #[test]
    fn a_shared_pattern_is_made_once_per_settings_and_equals_a_fresh_one() {
        let s = small_settings();
        let a = Pattern::generate_shared(&s, 300.0);
        let b = Pattern::generate_shared(&s, 300.0);
        assert!(Arc::ptr_eq(&a, &b), "the second call made its own pattern");
        let fresh = Pattern::generate(&s, 300.0);
        assert_eq!(a.texels(), fresh.texels());
        assert_eq!(a.dot_of(), fresh.dot_of());
        // Any other input bit makes another pattern.
        let other = PatternSettings {
            seed: 4,
            ..s.clone()
        };
        let c = Pattern::generate_shared(&other, 300.0);
        assert!(!Arc::ptr_eq(&a, &c));
        assert_ne!(c.texels(), a.texels());
        let d = Pattern::generate_shared(&s, 300.5);
        assert!(!Arc::ptr_eq(&a, &d));
    }

    fn small_pattern() -> Pattern {
        Pattern::generate(&small_settings(), 580.0)
    }

    #[test]
    fn the_size_checked_before_generating_is_the_size_generated() {
        let p = small_pattern();
        let s = small_settings();
        let (w, h) = Pattern::generated_size(&s, 580.0);
        // 2 · 0.2 · 1160 = 464, 2 · 0.15 · 1160 = 348 (up to f32 rounding of the ceiling).
        assert!(
            (w - 464.0).abs() <= 1.0 && (h - 348.0).abs() <= 1.0,
            "{w}x{h}"
        );
        assert_eq!(p.size(), (w as usize, h as usize));
        // A focal length that would need terabytes reports it instead of wrapping.
        let (w, h) = Pattern::generated_size(&s, 1.0e20);
        assert!(w * h > 1.0e39, "{w}x{h}");
    }

    #[test]
    fn every_lit_texel_belongs_to_one_of_the_dots() {
        let p = small_pattern();
        // 100 random dots per tile and the 9 tile centres.
        assert_eq!(p.dots(), 9 * 100 + 9);
        for (v, d) in p.texels().iter().zip(p.dot_of()) {
            if *v > 1e-3 {
                assert!(*d < p.dots(), "lit texel ({v}) without a dot");
            } else if *v == 0.0 {
                assert_eq!(*d, NO_DOT);
            }
        }
    }

    #[test]
    fn speckle_scales_each_dot_by_its_own_factor() {
        let p = small_pattern();
        let ones = vec![1.0f32; p.dots() as usize];
        let (x, y) = (0.031, -0.017);
        assert_eq!(p.sample_speckled(x, y, &ones), p.sample(x, y));
        // Doubling every factor doubles every sample; the factor of the dot a texel belongs
        // to is the one applied.
        let twos = vec![2.0f32; p.dots() as usize];
        for k in 0..50 {
            let (x, y) = (-0.19 + 0.0076 * k as f32, 0.1 - 0.004 * k as f32);
            let (a, b) = (p.sample(x, y), p.sample_speckled(x, y, &twos));
            assert!((b - 2.0 * a).abs() <= 1e-6, "{a} {b}");
        }
        // The centre dot of the middle tile (index 4·101 + 100) alone at its centre.
        let centre = 4 * 101 + 100;
        let mut one = ones.clone();
        one[centre] = 3.0;
        let (a, b) = (p.sample(0.0, 0.0), p.sample_speckled(0.0, 0.0, &one));
        assert!(a > 0.5 && (b / a - 3.0).abs() < 0.05, "{a} {b}");
    }
}
