//! A TUM RGB-D folder (Sturm et al. 2012), as SLAM and reconstruction tools read it: `rgb/` and
//! `depth/` images named by their timestamps, `rgb.txt`, `depth.txt`, `associations.txt`
//! (TUM's `associate.py` output: rgb then depth), `groundtruth.txt` (the depth camera's pose in
//! the world per frame: `timestamp tx ty tz qx qy qz qw`), `container.txt` (the container's pose,
//! which moves in a sequence), `camera_intrinsic.json` (the depth camera, as Open3D's
//! `read_pinhole_camera_intrinsic` reads it) and `cameras.json` (both cameras).
//!
//! Depth PNGs are 16-bit, 5000 per metre (0.2 mm steps), 0 = no reading: the sensor's depth
//! as it is, in the IR camera, or registered into the RGB camera (`--register rgb`).

use super::registration::register_depth;
use super::source::{self, Frame, FrameCamera};
use super::DepthCamera;
use crate::io::formats;
use crate::records::export::{TumCamera, TumCameras};
use crate::records::meta::CameraName;
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Depth PNG units per metre.
pub const DEPTH_SCALE: f64 = 5000.0;

/// What one TUM export wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TumWritten {
    /// Frames with an RGB image.
    pub rgb_frames: usize,
    /// Frames with a depth image.
    pub depth_frames: usize,
    /// Readings beyond the 16-bit range (13.1 m) written as no reading.
    pub clipped_readings: usize,
}

/// The TUM timestamp of a frame: seconds with 6 decimals (TUM's own form).
pub fn timestamp(time_s: f64) -> String {
    format!("{time_s:.6}")
}

/// `T` as TUM's `tx ty tz qx qy qz qw` (metres; unit quaternion, w last).
fn tum_pose(t: &glam::Mat4) -> String {
    let (p, q) = source::translation_rotation(t);
    format!(
        "{:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}",
        p.x, p.y, p.z, q.x, q.y, q.z, q.w
    )
}

/// Depth in metres as TUM's 16-bit units (round to the nearest 0.2 mm); readings beyond the
/// 16-bit range become no reading, counted in `clipped`.
fn depth_units(z: &[f32], clipped: &mut usize) -> Vec<u16> {
    z.iter()
        .map(|&z| {
            if z.is_nan() || z <= 0.0 {
                return 0;
            }
            let v = (z as f64 * DEPTH_SCALE).round();
            if v > u16::MAX as f64 {
                *clipped += 1;
                0
            } else {
                v as u16
            }
        })
        .collect()
}

fn tum_camera(c: &FrameCamera) -> TumCamera {
    let k = &c.intrinsics;
    let rows = c.t_world_camera.transpose().to_cols_array();
    TumCamera {
        width: k.width,
        height: k.height,
        fx: k.fx as f64,
        fy: k.fy as f64,
        cx: k.cx as f64,
        cy: k.cy as f64,
        t_world_camera: rows.map(|v| v as f64),
    }
}

/// Writes `frames` as a TUM RGB-D folder into the (new, empty) folder `dir`; `on_frame` after
/// each frame.
pub fn write(
    frames: &[Frame],
    dir: &Path,
    depth_camera: DepthCamera,
    on_frame: &dyn Fn(),
) -> Result<TumWritten> {
    let Some(first) = frames.first() else {
        bail!("nothing to export: no frames");
    };
    let has_depth = first.has_depth();
    if depth_camera == DepthCamera::Rgb && !has_depth {
        bail!(
            "{}: --register rgb needs the sensor's depth (depth.exr), which this source does not have",
            first.dir.display()
        );
    }
    let mkdir = |name: &str| {
        let p = dir.join(name);
        std::fs::create_dir(&p).with_context(|| format!("cannot create {}", p.display()))
    };
    let mut written = TumWritten::default();
    let (mut rgb_txt, mut depth_txt, mut assoc, mut truth, mut container) = (
        String::new(),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
    );
    let header = |what: &str, columns: &str| {
        format!(
            "# {what}\n# exported by liquidsim {}\n# {columns}\n",
            env!("CARGO_PKG_VERSION")
        )
    };
    rgb_txt += &header("color images", "timestamp filename");
    depth_txt += &header(
        "depth images (16-bit PNG, 5000 per metre, 0 = no reading)",
        "timestamp filename",
    );
    // associations.txt has no comment lines: TUM's associate.py writes none, and readers such as
    // ORB-SLAM's parse every line as a pair (rgb.txt and depth.txt keep TUM's three).
    truth += &header(
        "ground-truth trajectory of the depth camera in the world (metres)",
        "timestamp tx ty tz qx qy qz qw",
    );
    container += &header(
        "ground-truth pose of the container in the world (metres)",
        "timestamp tx ty tz qx qy qz qw",
    );
    // One camera for the whole export: the IR camera's when its depth is exported as it is.
    let in_ir = has_depth && depth_camera == DepthCamera::Ir;
    let mut previous: Option<String> = None;
    for frame in frames {
        let ts = timestamp(frame.time_s);
        if previous.as_deref() == Some(ts.as_str()) {
            bail!(
                "{}: its time {ts} s is the previous frame's to TUM's microsecond: the file names would collide",
                frame.dir.display()
            );
        }
        previous = Some(ts.clone());
        let rgb_name = format!("rgb/{ts}.png");
        let depth_name = format!("depth/{ts}.png");
        let rgb_src = frame.file("rgb.png");
        if let Some(src) = &rgb_src {
            if written.rgb_frames == 0 {
                mkdir("rgb")?;
            }
            // Checked (size, 8-bit RGB) before it is copied byte for byte.
            source::rgb_image(frame)?;
            std::fs::copy(src, dir.join(&rgb_name))
                .with_context(|| format!("cannot copy {}", src.display()))?;
            writeln!(rgb_txt, "{ts} {rgb_name}")?;
            written.rgb_frames += 1;
        }
        let depth = source::sensor_depth(frame)?;
        if depth.is_some() != has_depth {
            bail!(
                "{}: {} the sensor's depth, unlike the first frame ({}): one export holds one kind of frame",
                frame.dir.display(),
                if has_depth { "lacks" } else { "has" },
                first.dir.display()
            );
        }
        let camera = match (in_ir, &frame.ir) {
            (true, Some(ir)) => *ir,
            (true, None) => bail!("{}: no cameras.ir in meta.json", frame.dir.display()),
            (false, _) => frame.rgb,
        };
        if let (Some(z), Some(ir)) = (depth, &frame.ir) {
            let z = match depth_camera {
                DepthCamera::Ir => z,
                DepthCamera::Rgb => register_depth(&z, ir, &frame.rgb),
            };
            if written.depth_frames == 0 {
                mkdir("depth")?;
            }
            let k = camera.intrinsics;
            let units = depth_units(&z, &mut written.clipped_readings);
            formats::write_gray16(&dir.join(&depth_name), k.width, k.height, &units)?;
            writeln!(depth_txt, "{ts} {depth_name}")?;
            if rgb_src.is_some() {
                writeln!(assoc, "{ts} {rgb_name} {ts} {depth_name}")?;
            }
            written.depth_frames += 1;
        }
        writeln!(truth, "{ts} {}", tum_pose(&camera.t_world_camera))?;
        let [x, y] = frame.truth.container_offset_m;
        let moved = glam::Mat4::from_translation(glam::Vec3::new(x, y, 0.0));
        writeln!(container, "{ts} {}", tum_pose(&moved))?;
        on_frame();
    }
    let write = |name: &str, text: &str| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
    };
    if written.rgb_frames > 0 {
        write("rgb.txt", &rgb_txt)?;
    }
    if written.depth_frames > 0 {
        write("depth.txt", &depth_txt)?;
        if written.rgb_frames > 0 {
            write("associations.txt", &assoc)?;
        }
    }
    write("groundtruth.txt", &truth)?;
    write("container.txt", &container)?;
    let depth_cam = match (in_ir, &first.ir) {
        (true, Some(ir)) => (CameraName::Ir, *ir),
        _ => (CameraName::Rgb, first.rgb),
    };
    let k = depth_cam.1.intrinsics;
    // Open3D's PinholeCameraIntrinsic JSON: the 3x3 matrix column by column.
    let open3d = serde_json::json!({
        "width": k.width,
        "height": k.height,
        "intrinsic_matrix": [k.fx, 0.0, 0.0, 0.0, k.fy, 0.0, k.cx, k.cy, 1.0],
    });
    formats::write_json(&dir.join("camera_intrinsic.json"), &open3d)?;
    let cameras = TumCameras {
        format_version: crate::records::FormatVersion,
        depth_camera: depth_cam.0,
        depth_scale: DEPTH_SCALE,
        rgb: tum_camera(&first.rgb),
        ir: first.ir.as_ref().map(tum_camera),
    };
    formats::write_json(
        &dir.join("cameras.json"),
        &crate::records::tidy_json(&cameras)?,
    )?;
    Ok(written)
}
