//! The ROS 2 messages an MCAP export carries, as serde structs mirroring their `.msg`
//! definitions field for field, encoded in plain little-endian CDR (the ROS 2 wire format: a
//! 4-byte encapsulation header, then the fields aligned to their size from the header's end),
//! and the definitions themselves, as `ros2 bag record` stores them in an MCAP schema: the
//! message's own fields, then each type it uses after a `MSG: package/Type` separator.

use serde::{Serialize, Serializer};

/// A ROS `uint8[]`: a CDR sequence, its length (uint32) then its bytes. `cdr_encoding` writes
/// serde's bytes raw, without the length a sequence carries, so the length goes first as its
/// own element (and the bytes are copied at once rather than element by element).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bytes(pub Vec<u8>);

impl Serialize for Bytes {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(2)?;
        t.serialize_element(&(self.0.len() as u32))?;
        t.serialize_element(serde_bytes::Bytes::new(&self.0))?;
        t.end()
    }
}

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, < 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after zero.
    pub fn from_nanos(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// The frame the data is in (a camera's optical frame: x right, y down, z forward).
    pub frame_id: String,
}

/// `sensor_msgs/Image`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Image {
    /// Stamp and optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `rgb8`, `mono16` or `32FC1`.
    pub encoding: String,
    /// 0: little-endian pixels.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// Row-major pixels.
    pub data: Bytes,
}

/// `sensor_msgs/RegionOfInterest`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RegionOfInterest {
    /// Leftmost pixel of the region.
    pub x_offset: u32,
    /// Topmost pixel of the region.
    pub y_offset: u32,
    /// Rows (0: the full image).
    pub height: u32,
    /// Columns (0: the full image).
    pub width: u32,
    /// Whether the region is to be rectified.
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CameraInfo {
    /// Stamp and optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `plumb_bob` (with zero coefficients: liquidsim's cameras are ideal pinholes).
    pub distortion_model: String,
    /// Distortion coefficients (k1, k2, t1, t2, k3), all 0.
    pub d: Vec<f64>,
    /// Intrinsic matrix, row-major, pixels.
    pub k: [f64; 9],
    /// Rectification rotation (identity).
    pub r: [f64; 9],
    /// Projection matrix, row-major, pixels (no stereo offset).
    pub p: [f64; 12],
    /// Binning (0: none).
    pub binning_x: u32,
    /// Binning (0: none).
    pub binning_y: u32,
    /// The full image.
    pub roi: RegionOfInterest,
}

/// `sensor_msgs/PointField`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointField {
    /// Field name (`x`, `y`, `z`).
    pub name: String,
    /// Byte offset in a point.
    pub offset: u32,
    /// 7: FLOAT32.
    pub datatype: u8,
    /// Elements (1).
    pub count: u32,
}

/// `PointField::datatype` of a 32-bit float.
pub const FLOAT32: u8 = 7;

/// `sensor_msgs/PointCloud2`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointCloud2 {
    /// Stamp and optical frame.
    pub header: Header,
    /// 1: an unordered cloud.
    pub height: u32,
    /// Points.
    pub width: u32,
    /// The point layout.
    pub fields: Vec<PointField>,
    /// false: little-endian.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The points.
    pub data: Bytes,
    /// true: no invalid points.
    pub is_dense: bool,
}

/// `geometry_msgs/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Vector3 {
    /// metres.
    pub x: f64,
    /// metres.
    pub y: f64,
    /// metres.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quaternion {
    /// Vector part.
    pub x: f64,
    /// Vector part.
    pub y: f64,
    /// Vector part.
    pub z: f64,
    /// Scalar part.
    pub w: f64,
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Transform {
    /// The child frame's origin in the parent frame, metres.
    pub translation: Vector3,
    /// The child frame's orientation in the parent frame.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// Child to parent.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `std_msgs/String`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StringMessage {
    /// The text (a JSON document on the truth topic).
    pub data: String,
}

/// `msg` in plain little-endian CDR with its encapsulation header (CDR_LE, options 0).
pub fn encode<T: Serialize>(msg: &T) -> anyhow::Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg)
        .map_err(|e| anyhow::anyhow!("encoding a ROS 2 message: {e}"))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// The separator `ros2 bag record` puts between a schema's message definitions.
const SEPARATOR: &str =
    "================================================================================\n";

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const IMAGE: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n";
const ROI: &str =
    "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n";
const CAMERA_INFO: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n";
const POINT_FIELD: &str = "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n";
const POINT_CLOUD2: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
const TRANSFORM: &str = "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n";
const TRANSFORM_STAMPED: &str =
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n";
const TF_MESSAGE: &str = "geometry_msgs/TransformStamped[] transforms\n";
const STRING: &str = "string data\n";

/// The message types of an export (a closed set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum MessageType {
    /// `sensor_msgs/msg/Image`.
    Image,
    /// `sensor_msgs/msg/CameraInfo`.
    CameraInfo,
    /// `sensor_msgs/msg/PointCloud2`.
    PointCloud2,
    /// `tf2_msgs/msg/TFMessage`.
    TfMessage,
    /// `std_msgs/msg/String`.
    String,
}

impl MessageType {
    /// The schema name ROS 2 records (`package/msg/Type`).
    pub fn name(self) -> &'static str {
        match self {
            MessageType::Image => "sensor_msgs/msg/Image",
            MessageType::CameraInfo => "sensor_msgs/msg/CameraInfo",
            MessageType::PointCloud2 => "sensor_msgs/msg/PointCloud2",
            MessageType::TfMessage => "tf2_msgs/msg/TFMessage",
            MessageType::String => "std_msgs/msg/String",
        }
    }

    /// The `ros2msg` definition: the type's fields, then every type it uses.
    pub fn definition(self) -> String {
        let (own, used): (&str, &[(&str, &str)]) = match self {
            MessageType::Image => (
                IMAGE,
                &[
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                ],
            ),
            MessageType::CameraInfo => (
                CAMERA_INFO,
                &[
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                    ("sensor_msgs/RegionOfInterest", ROI),
                ],
            ),
            MessageType::PointCloud2 => (
                POINT_CLOUD2,
                &[
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                    ("sensor_msgs/PointField", POINT_FIELD),
                ],
            ),
            MessageType::TfMessage => (
                TF_MESSAGE,
                &[
                    ("geometry_msgs/TransformStamped", TRANSFORM_STAMPED),
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                    ("geometry_msgs/Transform", TRANSFORM),
                    ("geometry_msgs/Vector3", VECTOR3),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ),
            MessageType::String => (STRING, &[]),
        };
        let mut text = own.to_string();
        for (name, fields) in used {
            text.push_str(SEPARATOR);
            text.push_str(&format!("MSG: {name}\n"));
            text.push_str(fields);
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layout plain CDR prescribes, worked by hand: a string is its length with the NUL,
    /// the bytes and the NUL; a uint32 after it is aligned to 4 from the header's end.
    #[test]
    fn a_header_encodes_as_ros2_cdr() {
        let h = Header {
            stamp: Time { sec: 2, nanosec: 5 },
            frame_id: "ab".into(),
        };
        let bytes = encode(&h).unwrap();
        assert_eq!(
            bytes,
            [0, 1, 0, 0, 2, 0, 0, 0, 5, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]
        );
        // An f64 after a 3-byte string starts at the next multiple of 8 of the body.
        #[derive(Serialize)]
        struct S {
            s: String,
            x: f64,
        }
        let bytes = encode(&S {
            s: "ab".into(),
            x: 1.0,
        })
        .unwrap();
        assert_eq!(bytes.len(), 4 + 8 + 8);
        assert_eq!(&bytes[12..], &1.0f64.to_le_bytes());
        // uint8[]: the length, then the bytes; a following uint8 right after them.
        #[derive(Serialize)]
        struct B {
            d: Bytes,
            e: u8,
        }
        let bytes = encode(&B {
            d: Bytes(vec![1, 2, 3]),
            e: 9,
        })
        .unwrap();
        assert_eq!(bytes, [0, 1, 0, 0, 3, 0, 0, 0, 1, 2, 3, 9]);
    }
}
