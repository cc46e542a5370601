//! Rust mirrors of `visualization_msgs/MarkerArray` (ROS 2 Jazzy) and the
//! standard types inside it, fields in `.msg` order (CDR has no field names),
//! plus a bound on a marker's CDR size for chunking (see [`super::markers`]).
use ros2_client::Message;
use serde::{Deserialize, Serialize};

use super::msgs::{Header, Point, RosType};

/// `builtin_interfaces/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    /// The identity rotation.
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `std_msgs/ColorRGBA`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRGBA {
    /// Red, 0..1.
    pub r: f32,
    /// Green, 0..1.
    pub g: f32,
    /// Blue, 0..1.
    pub b: f32,
    /// Opacity, 0..1.
    pub a: f32,
}

/// `sensor_msgs/CompressedImage` (unused by our markers: empty).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// Image format.
    pub format: String,
    /// Image bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/UVCoordinate`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/MeshFile` (unused by our markers: empty).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// File bytes.
    pub data: Vec<u8>,
}

/// `visualization_msgs/Marker` (Jazzy).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Marker {
    /// Frame and stamp.
    pub header: Header,
    /// Namespace (with `id`, the marker's identity).
    pub ns: String,
    /// Id within `ns`.
    pub id: i32,
    /// Shape (`SPHERE_LIST`, ...).
    #[serde(rename = "type")]
    pub kind: i32,
    /// `ADD` or `DELETE`.
    pub action: i32,
    /// Pose of the marker.
    pub pose: Pose,
    /// Size.
    pub scale: Vector3,
    /// Colour (of the whole marker).
    pub color: ColorRGBA,
    /// How long the marker lives (0: until replaced or deleted).
    pub lifetime: Duration,
    /// Re-transformed every frame.
    pub frame_locked: bool,
    /// Points of list and line markers.
    pub points: Vec<Point>,
    /// One colour per point (lists).
    pub colors: Vec<ColorRGBA>,
    /// Texture resource.
    pub texture_resource: String,
    /// Texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of `TEXT_VIEW_FACING`.
    pub text: String,
    /// Mesh resource.
    pub mesh_resource: String,
    /// Mesh file.
    pub mesh_file: MeshFile,
    /// Use the mesh's materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// Marker types used here.
    pub const CYLINDER: i32 = 3;
    /// Pairs of points.
    pub const LINE_LIST: i32 = 5;
    /// Spheres at `points`, coloured by `colors`.
    pub const SPHERE_LIST: i32 = 7;
    /// Text facing the viewer.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Add or replace.
    pub const ADD: i32 = 0;
    /// Delete `(ns, id)`.
    pub const DELETE: i32 = 2;

    /// An upper bound on this marker's CDR size in bytes (checked against the
    /// encoder in the tests): the fixed fields with their worst alignment,
    /// the strings, 24 bytes a point and 16 a colour.
    pub fn cdr_size_bound(&self) -> usize {
        const FIXED: usize = 256;
        FIXED
            + self.header.frame_id.len()
            + self.ns.len()
            + self.text.len()
            + self.texture_resource.len()
            + self.mesh_resource.len()
            + 24 * self.points.len()
            + 16 * self.colors.len()
    }
}

/// `visualization_msgs/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

impl Message for MarkerArray {}

impl RosType for MarkerArray {
    const PACKAGE: &'static str = "visualization_msgs";
    const NAME: &'static str = "MarkerArray";
    const FIELDS: &'static [(&'static str, &'static str)] =
        &[("markers", "visualization_msgs/Marker[]")];
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encoded_len(m: &Marker) -> usize {
        rustdds::cdr_encoding::to_vec::<Marker, byteorder::LittleEndian>(m)
            .map(|v| v.len())
            .unwrap_or(usize::MAX)
    }

    #[test]
    fn the_size_bound_holds_and_is_tight() {
        let mut m = Marker {
            ns: "robots".into(),
            ..Marker::default()
        };
        for n in [0usize, 1, 7, 100, 1500] {
            m.points = vec![Point::default(); n];
            m.colors = vec![ColorRGBA::default(); n];
            m.text = "x".repeat(n % 13);
            m.header.frame_id = "map".repeat(n % 5);
            let real = encoded_len(&m);
            let bound = m.cdr_size_bound();
            assert!(real <= bound, "{n} points: {real} > bound {bound}");
            assert!(
                bound - real <= 64,
                "{n} points: bound {bound} far above {real}"
            );
        }
    }
}
