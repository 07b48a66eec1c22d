//! Per-sample file formats (docs/architecture.md): 8-bit sRGB PNG, 8- and 16-bit grey PNG,
//! float32 EXR with one `Z` channel, pretty JSON and binary PLY point clouds.

use anyhow::{Context, Result};
use image::{ImageBuffer, Luma, Rgb};
use std::path::Path;

/// Writes an 8-bit sRGB PNG.
pub fn write_rgb8(path: &Path, width: u32, height: u32, pixels: &[[u8; 3]]) -> Result<()> {
    let raw: Vec<u8> = pixels.iter().flatten().copied().collect();
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_raw(width, height, raw).context("RGB buffer has the wrong size")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes an 8-bit single-channel PNG (labels).
pub fn write_gray8(path: &Path, width: u32, height: u32, pixels: &[u8]) -> Result<()> {
    let img: ImageBuffer<Luma<u8>, _> = ImageBuffer::from_raw(width, height, pixels.to_vec())
        .context("grey buffer has the wrong size")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes a 16-bit single-channel PNG (IR, depth in mm).
pub fn write_gray16(path: &Path, width: u32, height: u32, pixels: &[u16]) -> Result<()> {
    let img: ImageBuffer<Luma<u16>, _> = ImageBuffer::from_raw(width, height, pixels.to_vec())
        .context("16-bit buffer has the wrong size")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes a float32 EXR with a single channel `Z` (metres), losslessly compressed.
pub fn write_depth_exr(path: &Path, width: u32, height: u32, z: &[f32]) -> Result<()> {
    use exr::prelude::*;
    anyhow::ensure!(
        z.len() == width as usize * height as usize,
        "depth buffer has the wrong size"
    );
    let channel = AnyChannel::new("Z", FlatSamples::F32(z.to_vec()));
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("depth"),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(smallvec::smallvec![channel]),
    );
    // On the calling thread: the exr crate's parallel writer starts a thread pool per image,
    // which costs more than it saves for one small channel and competes with the renderer's
    // own threads (a sequence writes each frame beside the next frame's rendering).
    Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_file(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Largest depth image [`read_depth_exr`] decodes, pixels: the largest image a scene may have
/// (8192², `scene::build::MAX_PIXELS`; a unit test holds the two equal).
pub const MAX_DEPTH_PIXELS: u64 = 8192 * 8192;

/// Most channels [`read_depth_exr`] decodes (it decodes all of them; liquidsim writes `Z` alone).
pub const MAX_EXR_CHANNELS: usize = 4;

/// Reads the `Z` channel of an EXR written by [`write_depth_exr`]: (width, height, values). The
/// header is checked before any pixel is decoded: one flat layer of at most
/// [`MAX_DEPTH_PIXELS`] pixels and [`MAX_EXR_CHANNELS`] channels, with a float `Z`.
pub fn read_depth_exr(path: &Path) -> Result<(u32, u32, Vec<f32>)> {
    use exr::prelude::*;
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .with_context(|| format!("reading {}", path.display()))?;
    let header = meta
        .headers
        .first()
        .with_context(|| format!("{}: an EXR file without a layer", path.display()))?;
    let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
    let max = MAX_DEPTH_PIXELS;
    anyhow::ensure!(
        w > 0 && h > 0 && w.saturating_mul(h) <= max,
        "{}: a {w}x{h} EXR; depth images have 1 to {max} pixels",
        path.display()
    );
    anyhow::ensure!(
        !header.deep,
        "{}: deep EXR data, not a depth image",
        path.display()
    );
    let channels = &header.channels.list;
    anyhow::ensure!(
        channels.len() <= MAX_EXR_CHANNELS,
        "{}: {} channels; at most {MAX_EXR_CHANNELS} are read (liquidsim writes Z alone)",
        path.display(),
        channels.len()
    );
    let z = channels
        .iter()
        .find(|c| c.name.eq("Z"))
        .with_context(|| format!("{}: no channel Z", path.display()))?;
    anyhow::ensure!(
        z.sample_type != exr::meta::attribute::SampleType::U32,
        "{}: channel Z holds 32-bit integers, not float metres",
        path.display()
    );
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .with_context(|| format!("reading {}", path.display()))?;
    let layer = image.layer_data;
    let size = layer.size;
    let channel = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.eq("Z"))
        .with_context(|| format!("{}: no channel Z", path.display()))?;
    let values = match &channel.sample_data {
        FlatSamples::F32(v) => v.clone(),
        FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
        FlatSamples::U32(_) => anyhow::bail!("{}: channel Z holds integers", path.display()),
    };
    Ok((size.0 as u32, size.1 as u32, values))
}

/// Writes a JSON value, pretty-printed, with a trailing newline.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Writes `points` (the valid depth readings, x, y, z float32 metres in the IR camera frame:
/// OpenCV axes) as a binary little-endian PLY point cloud.
pub fn write_ply(path: &Path, points: &[[f32; 3]]) -> Result<()> {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?,
    );
    write!(
        f,
        "ply\nformat binary_little_endian 1.0\ncomment liquidsim sensor depth, IR camera frame, metres\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    )?;
    for c in points.iter().flatten() {
        f.write_all(&c.to_le_bytes())?;
    }
    f.flush()
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes an EXR with the given channels (name, u32 samples?) of `w` x `h` pixels.
    fn exr_with(path: &Path, w: usize, h: usize, channels: &[(&str, bool)]) {
        use exr::prelude::*;
        let list = channels
            .iter()
            .map(|(name, int)| {
                let data = if *int {
                    FlatSamples::U32(vec![1; w * h])
                } else {
                    FlatSamples::F32(vec![1.0; w * h])
                };
                AnyChannel::new(*name, data)
            })
            .collect();
        let layer = Layer::new(
            (w, h),
            LayerAttributes::named("depth"),
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(list),
        );
        Image::from_layer(layer).write().to_file(path).unwrap();
    }

    #[test]
    fn the_depth_bound_is_the_scenes_image_bound() {
        assert_eq!(MAX_DEPTH_PIXELS, crate::scene::build::MAX_PIXELS);
    }

    #[test]
    fn a_depth_exr_is_checked_from_its_header() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("d.exr");
        write_depth_exr(&p, 3, 2, &[0.5; 6]).unwrap();
        assert_eq!(read_depth_exr(&p).unwrap(), (3, 2, vec![0.5; 6]));
        // Integer depth is not metres (it used to be read as metres).
        exr_with(&p, 3, 2, &[("Z", true)]);
        let e = read_depth_exr(&p).unwrap_err().to_string();
        assert!(e.contains("32-bit integers"), "{e}");
        // Many channels are refused before the decoder allocates them all.
        let many: Vec<(String, bool)> = (0..5).map(|i| (format!("C{i}"), false)).collect();
        let many: Vec<(&str, bool)> = many.iter().map(|(n, i)| (n.as_str(), *i)).collect();
        exr_with(&p, 3, 2, &many);
        let e = read_depth_exr(&p).unwrap_err().to_string();
        assert!(e.contains("5 channels"), "{e}");
        exr_with(&p, 3, 2, &[("Y", false)]);
        let e = read_depth_exr(&p).unwrap_err().to_string();
        assert!(e.contains("no channel Z"), "{e}");
    }
}
