//! `liquidsim preview SAMPLE_DIR`: a contact sheet of one sample for a quick look without other
//! tools. Tiles (320x240 each, left to right, top to bottom): RGB, IR, sensor depth, ground-truth
//! depth of the same camera, labels. Depths share one colour scale over their 1st–99th
//! percentile (near = red, far = blue, no reading = black); IR is stretched to its 99th percentile.

use crate::io::formats::read_depth_exr;
use crate::io::output_dir;
use anyhow::{Context, Result};
use image::{imageops, Rgb, RgbImage};
use std::path::Path;

const TILE: (u32, u32) = (320, 240);

/// The PNG text chunk that marks a contact sheet as liquidsim's, so that a later `preview` may
/// replace it and nothing else.
const SOFTWARE: (&str, &str) = ("Software", "liquidsim preview");

/// Writes the contact sheet of the sample at `dir` to `out` (a `.png`). An existing `out` is
/// replaced only when it is an earlier contact sheet; the new one is written beside it and renamed
/// into place, so a failure leaves no partial or empty file.
pub fn preview(dir: &Path, out: &Path) -> Result<()> {
    check_destination(out)?;
    if !dir.join("meta.json").is_file() {
        anyhow::bail!("{}: not a sample folder (no meta.json)", dir.display());
    }
    let mut tiles = Vec::new();
    let rgb = image::open(dir.join("rgb.png"))
        .with_context(|| format!("{}: cannot read rgb.png", dir.display()))?
        .to_rgb8();
    tiles.push(rgb);
    if dir.join("ir.png").is_file() {
        let ir = image::open(dir.join("ir.png"))
            .with_context(|| format!("{}: cannot read ir.png", dir.display()))?
            .to_luma16();
        let mut values: Vec<u16> = ir.pixels().map(|p| p.0[0]).collect();
        values.sort_unstable();
        let top = values[(values.len() - 1) * 99 / 100].max(1) as f32;
        tiles.push(RgbImage::from_fn(ir.width(), ir.height(), |x, y| {
            let g = (ir.get_pixel(x, y).0[0] as f32 / top * 255.0).min(255.0) as u8;
            Rgb([g, g, g])
        }));
    }
    let depths: Vec<(u32, u32, Vec<f32>)> = ["depth.exr", "depth_gt.exr"]
        .iter()
        .filter(|n| dir.join(n).is_file())
        .map(|n| read_depth_exr(&dir.join(n)).with_context(|| format!("cannot read {n}")))
        .collect::<Result<_>>()?;
    // Colour range: the 1st to 99th percentile of every valid depth (a few far pixels at the
    // edge of the table would otherwise flatten the scale).
    let mut valid: Vec<f32> = depths
        .iter()
        .flat_map(|d| d.2.iter().copied())
        .filter(|z| *z > 0.0 && z.is_finite())
        .collect();
    valid.sort_by(f32::total_cmp);
    let at = |f: f32| {
        valid
            .get(((valid.len().max(1) - 1) as f32 * f) as usize)
            .copied()
    };
    let (lo, hi) = (at(0.01).unwrap_or(0.0), at(0.99).unwrap_or(1.0));
    for (w, h, z) in &depths {
        tiles.push(RgbImage::from_fn(*w, *h, |x, y| {
            colour(z[(y * w + x) as usize], lo, hi)
        }));
    }
    if dir.join("labels.png").is_file() {
        let labels = image::open(dir.join("labels.png"))?.to_luma8();
        tiles.push(RgbImage::from_fn(
            labels.width(),
            labels.height(),
            |x, y| label_colour(labels.get_pixel(x, y).0[0]),
        ));
    }
    let columns = 3;
    let rows = tiles.len().div_ceil(columns) as u32;
    let mut sheet = RgbImage::new(TILE.0 * columns as u32, TILE.1 * rows);
    for (i, tile) in tiles.iter().enumerate() {
        let scaled = imageops::resize(tile, TILE.0, TILE.1, imageops::FilterType::Triangle);
        let (x, y) = ((i % columns) as u32 * TILE.0, (i / columns) as u32 * TILE.1);
        imageops::replace(&mut sheet, &scaled, x as i64, y as i64);
    }
    let folder = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned());
    let name = name.unwrap_or_default();
    let png = encode_marked_png(out, &sheet)?;
    crate::io::write_atomically(out, &png)
        .with_context(|| format!("cannot write {}", out.display()))?;
    output_dir::adopt_file(folder, &name)
}

/// Refuses an `out` that is not a `.png` name or that exists and is not a liquidsim contact sheet.
fn check_destination(out: &Path) -> Result<()> {
    let is_png = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        anyhow::bail!(
            "{}: the contact sheet is a PNG: give a file name ending in .png",
            out.display()
        );
    }
    match std::fs::symlink_metadata(out) {
        Err(_) => Ok(()),
        Ok(m) if m.is_file() && is_contact_sheet(out) => Ok(()),
        Ok(_) => anyhow::bail!(
            "{} exists and is not a liquidsim contact sheet: choose another --out; nothing was changed",
            out.display()
        ),
    }
}

/// Whether `path` is a PNG carrying liquidsim's [`SOFTWARE`] text chunk.
fn is_contact_sheet(path: &Path) -> bool {
    let Ok(file) = std::fs::File::open(path) else {
        return false;
    };
    let Ok(reader) = png::Decoder::new(std::io::BufReader::new(file)).read_info() else {
        return false;
    };
    reader
        .info()
        .uncompressed_latin1_text
        .iter()
        .any(|t| t.keyword == SOFTWARE.0 && t.text == SOFTWARE.1)
}

/// Encodes an 8-bit RGB PNG with liquidsim's text chunk (`path` names the file in errors).
fn encode_marked_png(path: &Path, img: &RgbImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, img.width(), img.height());
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let fail = |e: png::EncodingError| anyhow::anyhow!("cannot write {}: {e}", path.display());
    enc.add_text_chunk(SOFTWARE.0.into(), SOFTWARE.1.into())
        .map_err(fail)?;
    let mut writer = enc.write_header().map_err(fail)?;
    writer.write_image_data(img.as_raw()).map_err(fail)?;
    writer.finish().map_err(fail)?;
    Ok(bytes)
}

/// Depth colour: red (near) through green to blue (far); black for no reading.
fn colour(z: f32, lo: f32, hi: f32) -> Rgb<u8> {
    if z <= 0.0 || !z.is_finite() {
        return Rgb([0, 0, 0]);
    }
    let t = ((z - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
    let (r, g, b) = if t < 0.5 {
        (1.0 - 2.0 * t, 2.0 * t, 0.0)
    } else {
        (0.0, 2.0 - 2.0 * t, 2.0 * t - 1.0)
    };
    Rgb([(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8])
}

/// A distinct colour per label id (geometry::Label).
fn label_colour(id: u8) -> Rgb<u8> {
    const PALETTE: [[u8; 3]; 7] = [
        [0, 0, 0],       // background
        [150, 110, 70],  // table
        [200, 200, 200], // outer wall
        [120, 120, 220], // inner wall
        [80, 200, 120],  // inner bottom
        [40, 160, 255],  // liquid surface
        [255, 200, 0],   // rim
    ];
    Rgb(PALETTE.get(id as usize).copied().unwrap_or([255, 0, 255]))
}
