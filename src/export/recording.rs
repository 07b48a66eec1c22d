//! An MCAP recording of ROS 2 messages in CDR (profile `ros2`), as `ros2 bag play` (with the
//! MCAP storage plugin), Foxglove and Rerun read it, zstd-compressed in chunks. Topics follow the
//! ROS OpenNI camera driver:
//!
//! | topic | type | frame |
//! | --- | --- | --- |
//! | `/camera/rgb/image_raw`, `/camera/rgb/camera_info` | `sensor_msgs/Image` (rgb8), `CameraInfo` | `camera_rgb_optical_frame` |
//! | `/camera/depth/image_raw`, `/camera/depth/camera_info` | `Image` (32FC1 metres, NaN = no reading), `CameraInfo` | `camera_depth_optical_frame` |
//! | `/camera/depth_registered/image_raw`, `/camera/depth_registered/camera_info` | the same in the RGB camera (`--register rgb`) | `camera_rgb_optical_frame` |
//! | `/camera/ir/image_raw`, `/camera/ir/camera_info` | `Image` (mono16, 10-bit units), `CameraInfo` | `camera_depth_optical_frame` |
//! | `/camera/depth/points` | `sensor_msgs/PointCloud2` (x, y, z float32, valid readings only) | `camera_depth_optical_frame` |
//! | `/tf` | `tf2_msgs/TFMessage`: world → container, world → each camera | `world` |
//! | `/liquidsim/truth` | `std_msgs/String`: a JSON [`FrameTruthMessage`] | — |
//!
//! Every message of a frame is stamped (header, log and publish time) with the frame's time.

use super::registration::register_depth;
use super::ros2::{self, MessageType};
use super::source::{self, Frame, FrameCamera};
use super::DepthCamera;
use crate::records::export::FrameTruthMessage;
use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// The world frame of `/tf`.
pub const WORLD_FRAME: &str = "world";
/// The container's frame (moves in a sequence).
pub const CONTAINER_FRAME: &str = "container";
/// The RGB camera's optical frame.
pub const RGB_FRAME: &str = "camera_rgb_optical_frame";
/// The IR (depth) camera's optical frame.
pub const DEPTH_FRAME: &str = "camera_depth_optical_frame";

/// What one recording holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct McapWritten {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
}

struct Channels<W: std::io::Write + std::io::Seek> {
    writer: mcap::Writer<W>,
    ids: BTreeMap<&'static str, (u16, u32)>,
    written: McapWritten,
}

impl<W: std::io::Write + std::io::Seek> Channels<W> {
    fn publish<T: serde::Serialize>(
        &mut self,
        topic: &'static str,
        kind: MessageType,
        time_ns: u64,
        msg: &T,
    ) -> Result<()> {
        let id = match self.ids.get(topic) {
            Some(&(id, _)) => id,
            None => {
                let schema =
                    self.writer
                        .add_schema(kind.name(), "ros2msg", kind.definition().as_bytes())?;
                let id = self
                    .writer
                    .add_channel(schema, topic, "cdr", &BTreeMap::new())?;
                self.ids.insert(topic, (id, 0));
                id
            }
        };
        let entry = self.ids.get_mut(topic).context("a channel just added")?;
        let sequence = entry.1;
        entry.1 += 1;
        let data = ros2::encode(msg)?;
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence,
                log_time: time_ns,
                publish_time: time_ns,
            },
            &data,
        )?;
        *self.written.messages.entry(topic.to_string()).or_default() += 1;
        Ok(())
    }
}

fn header(time_ns: u64, frame: &str) -> ros2::Header {
    ros2::Header {
        stamp: ros2::Time::from_nanos(time_ns),
        frame_id: frame.to_string(),
    }
}

fn camera_info(c: &FrameCamera, h: ros2::Header) -> ros2::CameraInfo {
    let k = &c.intrinsics;
    let (fx, fy, cx, cy) = (k.fx as f64, k.fy as f64, k.cx as f64, k.cy as f64);
    ros2::CameraInfo {
        header: h,
        height: k.height,
        width: k.width,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: ros2::RegionOfInterest::default(),
    }
}

/// Depth (metres, 0 = none) as a 32FC1 image with NaN where there is no reading (REP 118).
fn depth_image(z: &[f32], c: &FrameCamera, h: ros2::Header) -> ros2::Image {
    let k = &c.intrinsics;
    let mut data = Vec::with_capacity(z.len() * 4);
    for &v in z {
        let v = if v > 0.0 { v } else { f32::NAN };
        data.extend_from_slice(&v.to_le_bytes());
    }
    ros2::Image {
        header: h,
        height: k.height,
        width: k.width,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: 4 * k.width,
        data: ros2::Bytes(data),
    }
}

/// The valid readings of `z` as points (metres) in the camera's optical frame.
fn point_cloud(z: &[f32], c: &FrameCamera, h: ros2::Header) -> ros2::PointCloud2 {
    let k = &c.intrinsics;
    let w = k.width as usize;
    let mut data = Vec::new();
    let mut n = 0u32;
    for (i, &d) in z.iter().enumerate() {
        if d.is_nan() || d <= 0.0 {
            continue;
        }
        let (u, v) = ((i % w) as f32, (i / w) as f32);
        let p = [(u - k.cx) / k.fx * d, (v - k.cy) / k.fy * d, d];
        for c in p {
            data.extend_from_slice(&c.to_le_bytes());
        }
        n += 1;
    }
    let field = |name: &str, offset| ros2::PointField {
        name: name.into(),
        offset,
        datatype: ros2::FLOAT32,
        count: 1,
    };
    ros2::PointCloud2 {
        header: h,
        height: 1,
        width: n,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        is_bigendian: false,
        point_step: 12,
        row_step: 12 * n,
        data: ros2::Bytes(data),
        is_dense: true,
    }
}

fn transform(parent_to_child: &glam::Mat4, h: ros2::Header, child: &str) -> ros2::TransformStamped {
    let (t, q) = source::translation_rotation(parent_to_child);
    ros2::TransformStamped {
        header: h,
        child_frame_id: child.to_string(),
        transform: ros2::Transform {
            translation: ros2::Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: ros2::Quaternion {
                x: q.x,
                y: q.y,
                z: q.z,
                w: q.w,
            },
        },
    }
}

/// A frame's time in nanoseconds (rounded).
pub fn time_ns(time_s: f64) -> u64 {
    (time_s * 1e9).round() as u64
}

/// Writes `frames` as an MCAP recording at `path` (a new file); `on_frame` after each frame.
pub fn write(
    frames: &[Frame],
    path: &Path,
    depth_camera: DepthCamera,
    on_frame: &dyn Fn(),
) -> Result<McapWritten> {
    if frames.is_empty() {
        bail!("nothing to export: no frames");
    }
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let writer = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("liquidsim ", env!("CARGO_PKG_VERSION")))
        .compression(Some(mcap::Compression::Zstd))
        .create(std::io::BufWriter::new(file))
        .with_context(|| format!("cannot write {}", path.display()))?;
    let mut ch = Channels {
        writer,
        ids: BTreeMap::new(),
        written: McapWritten::default(),
    };
    for frame in frames {
        let t = time_ns(frame.time_s);
        let mut tf = vec![];
        let [x, y] = frame.truth.container_offset_m;
        let container = glam::Mat4::from_translation(glam::Vec3::new(x, y, 0.0));
        tf.push(transform(
            &container,
            header(t, WORLD_FRAME),
            CONTAINER_FRAME,
        ));
        tf.push(transform(
            &frame.rgb.t_world_camera,
            header(t, WORLD_FRAME),
            RGB_FRAME,
        ));
        if let Some(ir) = &frame.ir {
            tf.push(transform(
                &ir.t_world_camera,
                header(t, WORLD_FRAME),
                DEPTH_FRAME,
            ));
        }
        ch.publish(
            "/tf",
            MessageType::TfMessage,
            t,
            &ros2::TfMessage { transforms: tf },
        )?;
        if let Some(img) = source::rgb_image(frame)? {
            let (w, h) = img.dimensions();
            let msg = ros2::Image {
                header: header(t, RGB_FRAME),
                height: h,
                width: w,
                encoding: "rgb8".into(),
                is_bigendian: 0,
                step: 3 * w,
                data: ros2::Bytes(img.into_raw()),
            };
            ch.publish("/camera/rgb/image_raw", MessageType::Image, t, &msg)?;
            let info = camera_info(&frame.rgb, header(t, RGB_FRAME));
            ch.publish("/camera/rgb/camera_info", MessageType::CameraInfo, t, &info)?;
        }
        if let (Some(ir), Some(z)) = (&frame.ir, source::sensor_depth(frame)?) {
            let msg = depth_image(&z, ir, header(t, DEPTH_FRAME));
            ch.publish("/camera/depth/image_raw", MessageType::Image, t, &msg)?;
            let info = camera_info(ir, header(t, DEPTH_FRAME));
            ch.publish(
                "/camera/depth/camera_info",
                MessageType::CameraInfo,
                t,
                &info,
            )?;
            let cloud = point_cloud(&z, ir, header(t, DEPTH_FRAME));
            ch.publish("/camera/depth/points", MessageType::PointCloud2, t, &cloud)?;
            if depth_camera == DepthCamera::Rgb {
                let zr = register_depth(&z, ir, &frame.rgb);
                let msg = depth_image(&zr, &frame.rgb, header(t, RGB_FRAME));
                ch.publish(
                    "/camera/depth_registered/image_raw",
                    MessageType::Image,
                    t,
                    &msg,
                )?;
                let info = camera_info(&frame.rgb, header(t, RGB_FRAME));
                ch.publish(
                    "/camera/depth_registered/camera_info",
                    MessageType::CameraInfo,
                    t,
                    &info,
                )?;
            }
        } else if depth_camera == DepthCamera::Rgb {
            bail!(
                "{}: --register rgb needs the sensor's depth (depth.exr), which this frame does not have",
                frame.dir.display()
            );
        }
        if let (Some(ir), Some(img)) = (&frame.ir, source::ir_image(frame)?) {
            let (w, h) = img.dimensions();
            let mut data = Vec::with_capacity((w * h * 2) as usize);
            for v in img.into_raw() {
                data.extend_from_slice(&v.to_le_bytes());
            }
            let msg = ros2::Image {
                header: header(t, DEPTH_FRAME),
                height: h,
                width: w,
                encoding: "mono16".into(),
                is_bigendian: 0,
                step: 2 * w,
                data: ros2::Bytes(data),
            };
            ch.publish("/camera/ir/image_raw", MessageType::Image, t, &msg)?;
            let info = camera_info(ir, header(t, DEPTH_FRAME));
            ch.publish("/camera/ir/camera_info", MessageType::CameraInfo, t, &info)?;
        }
        let truth: &FrameTruthMessage = &frame.truth;
        let text = serde_json::to_string(&crate::records::tidy_json(truth)?)?;
        ch.publish(
            "/liquidsim/truth",
            MessageType::String,
            t,
            &ros2::StringMessage { data: text },
        )?;
        on_frame();
    }
    ch.writer
        .finish()
        .with_context(|| format!("cannot finish {}", path.display()))?;
    Ok(ch.written)
}
