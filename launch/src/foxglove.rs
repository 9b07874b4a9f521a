//! Foxglove's view of a run (issue 16): the messages between the stages turned into Foxglove's
//! own schemas (the `foxglove` crate's), logged on one context whose sinks are the recording's
//! MCAP writer and the live WebSocket server. What each channel shows:
//!
//! | topic | schema | from |
//! |---|---|---|
//! | `/left/image`, `/right/image` | `foxglove.RawImage` (mono8) | each eye's network: its image at its own size |
//! | `/left/regions`, `/right/regions` | `foxglove.ImageAnnotations` | each region's BOUNDARY_TRACE as a closed line, coloured by TYPE |
//! | `/left/calibration`, `/right/calibration` | `foxglove.CameraCalibration` | the mesh's camera: the rectified pair |
//! | `/disparity` | `foxglove.RawImage` (32FC1, pixels, unknown NaN) | the mesh's disparity map |
//! | `/disparity/colour` | `foxglove.RawImage` (rgb8) | the same in `disparity.png`'s colours |
//! | `/scene/mesh` | `foxglove.SceneUpdate` | the mesh's triangles, coloured by depth (2nd to 98th percentile) |
//! | `/scene/points` | `foxglove.PointCloud` | the fused boundary points 3-BUILD kept (the mesh's vertices) |
//! | `/tf` | `foxglove.FrameTransforms` | the cameras' frames in the scene's |
//!
//! Frames. Foxglove's 3-D panel is right-handed; the robot frame of our files (x right, y up, z
//! forward) is not. So the 3-D channels are in [`SCENE_FRAME`], the robot frame with y turned
//! down (x right, y down, z forward: ROS's optical convention), and each camera's frame is the
//! optical frame of the rectified camera, as a `camera_info` would place it.

use foxglove::messages::{
    points_annotation, CameraCalibration, Color, FrameTransform, FrameTransforms, ImageAnnotations,
    PackedElementField, Point2, Point3, PointCloud, PointsAnnotation, Pose, Quaternion, RawImage,
    SceneEntity, SceneUpdate, Timestamp, TriangleListPrimitive, Vector3,
};
use foxglove::{Channel, Context, PartialMetadata};
use nalgebra::{Quaternion as Q, UnitQuaternion, Vector3 as V3};
use protocol::pfm::DisparityMap;
use protocol::{
    decode, decode_header, ChainDirection, GreyImage, Mesh, MessageKind, RegionNetwork, RegionType,
    RigCamera, Side,
};
use std::sync::Arc;

/// The scene's frame: the robot frame with y down (right-handed).
pub const SCENE_FRAME: &str = "robot_optical";
/// The cameras' optical frames.
pub const CAMERA_FRAMES: [&str; 2] = ["left_camera", "right_camera"];

/// The Foxglove channels of a run, on one context.
pub struct Channels {
    images: [Channel<RawImage>; 2],
    regions: [Channel<ImageAnnotations>; 2],
    calibrations: [Channel<CameraCalibration>; 2],
    disparity: Channel<RawImage>,
    disparity_colour: Channel<RawImage>,
    mesh: Channel<SceneUpdate>,
    points: Channel<PointCloud>,
    transforms: Channel<FrameTransforms>,
}

/// The Foxglove topics, as [`Channels`] names them.
pub const TOPICS: [&str; 11] = [
    "/left/image",
    "/right/image",
    "/left/regions",
    "/right/regions",
    "/left/calibration",
    "/right/calibration",
    "/disparity",
    "/disparity/colour",
    "/scene/mesh",
    "/scene/points",
    "/tf",
];

impl Channels {
    pub fn new(ctx: &Arc<Context>) -> Channels {
        fn build<T: foxglove::Encode>(ctx: &Arc<Context>, topic: &str) -> Channel<T> {
            ctx.channel_builder(topic).build()
        }
        let t = TOPICS;
        Channels {
            images: [build(ctx, t[0]), build(ctx, t[1])],
            regions: [build(ctx, t[2]), build(ctx, t[3])],
            calibrations: [build(ctx, t[4]), build(ctx, t[5])],
            disparity: build(ctx, t[6]),
            disparity_colour: build(ctx, t[7]),
            mesh: build(ctx, t[8]),
            points: build(ctx, t[9]),
            transforms: build(ctx, t[10]),
        }
    }

    /// Whether any sink wants any of the channels.
    fn wanted(&self) -> bool {
        self.images.iter().any(Channel::has_sinks)
            || self.regions.iter().any(Channel::has_sinks)
            || self.calibrations.iter().any(Channel::has_sinks)
            || [&self.disparity, &self.disparity_colour]
                .iter()
                .any(|c| c.has_sinks())
            || self.mesh.has_sinks()
            || self.points.has_sinks()
            || self.transforms.has_sinks()
    }

    /// Logs what one message between the stages shows, at `log_time` (ns since the epoch),
    /// stamped with the frame's capture time. A message that does not decode shows nothing (the
    /// stages skip it too); a fusion shows through the mesh 3-BUILD makes of it.
    pub fn log(&self, bytes: &[u8], log_time: u64) {
        // Nothing is decoded when no sink wants any channel (a live server without clients).
        if !self.wanted() {
            return;
        }
        let Ok(header) = decode_header(bytes) else {
            return;
        };
        let stamp = timestamp(header.timestamp_ns);
        let meta = PartialMetadata::with_log_time(log_time);
        // Nor is a channel that no sink wants converted.
        fn log<T: foxglove::Encode>(
            meta: PartialMetadata,
            channel: &Channel<T>,
            make: impl FnOnce() -> T,
        ) {
            if channel.has_sinks() {
                channel.log_with_meta(&make(), meta);
            }
        }
        match header.kind {
            MessageKind::RegionNetwork => {
                let Ok((_, network)) = decode::<RegionNetwork>(bytes) else {
                    return;
                };
                let side = (network.side == Side::Right) as usize;
                if self.images[side].has_sinks() {
                    if let Some(image) = network_image(&network, stamp) {
                        self.images[side].log_with_meta(&image, meta);
                    }
                }
                log(meta, &self.regions[side], || regions(&network, stamp));
            }
            MessageKind::Fusion => {}
            MessageKind::Mesh => {
                let Ok((_, mesh)) = decode::<Mesh>(bytes) else {
                    return;
                };
                log(meta, &self.transforms, || transforms(&mesh.camera, stamp));
                for side in 0..2 {
                    log(meta, &self.calibrations[side], || {
                        calibration(&mesh.camera, side, stamp)
                    });
                }
                if let Some((map, max)) = &mesh.disparity {
                    log(meta, &self.disparity, || disparity(map, stamp));
                    log(meta, &self.disparity_colour, || {
                        disparity_colour(map, *max, stamp)
                    });
                }
                log(meta, &self.mesh, || scene(&mesh, stamp));
                log(meta, &self.points, || points(&mesh, stamp));
            }
        }
    }
}

pub fn timestamp(ns: u64) -> Timestamp {
    let sec = (ns / 1_000_000_000).min(u32::MAX as u64) as u32;
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// A raw image of `width`×`height` pixels of `bytes` bytes each, rows unpadded.
fn raw_image(
    frame_id: &str,
    (width, height): (u32, u32),
    (encoding, bytes): (&str, u32),
    data: Vec<u8>,
    stamp: Timestamp,
) -> RawImage {
    RawImage {
        timestamp: Some(stamp),
        frame_id: frame_id.into(),
        width,
        height,
        encoding: encoding.into(),
        step: width * bytes,
        data: data.into(),
    }
}

fn mono8(image: &GreyImage, frame_id: &str, stamp: Timestamp) -> RawImage {
    let size = (image.width, image.height);
    raw_image(frame_id, size, ("mono8", 1), image.pixels.clone(), stamp)
}

/// The image an eye's network partitions, at its own size: the original of a block-averaged
/// network, else the network's own intensity image; `None` when the eye sent neither.
pub fn network_image(network: &RegionNetwork, stamp: Timestamp) -> Option<RawImage> {
    let frame = CAMERA_FRAMES[(network.side == Side::Right) as usize];
    if let Some(original) = &network.original {
        return Some(mono8(original, frame, stamp));
    }
    network.intensity_image.as_ref().map(|pixels| {
        let image = GreyImage {
            width: network.width,
            height: network.height,
            pixels: pixels.clone(),
        };
        mono8(&image, frame, stamp)
    })
}

/// The colour of a region's boundary by its TYPE: uniform regions cyan, shaded ones yellow,
/// arrowless regions of change magenta, single cells red.
fn type_colour(t: RegionType) -> Color {
    let (r, g, b) = match t {
        RegionType::Uniform => (0.0, 0.9, 1.0),
        RegionType::Shaded => (1.0, 0.85, 0.0),
        RegionType::Change => (1.0, 0.2, 0.9),
        RegionType::Point => (1.0, 0.1, 0.1),
    };
    Color { r, g, b, a: 1.0 }
}

/// Each region's boundary (its BOUNDARY_TRACE walked from LOCATION) as a closed line through
/// its boundary cells' centres, in the pixels of [`network_image`]'s image (a block-averaged
/// cell spans `block` pixels).
pub fn regions(network: &RegionNetwork, stamp: Timestamp) -> ImageAnnotations {
    let block = network.params.block.max(1) as f64;
    let at = |line: i64, column: i64| Point2 {
        x: (column as f64 + 0.5) * block,
        y: (line as f64 + 0.5) * block,
    };
    let mut points = Vec::with_capacity(network.regions.len());
    for (r, region) in network.regions.iter().enumerate() {
        let (mut line, mut column) = (region.location.line as i64, region.location.column as i64);
        let mut loop_points = vec![at(line, column)];
        for &code in network.trace_of(r) {
            let Some(direction) = ChainDirection::from_code(code) else {
                break;
            };
            let (dl, dc) = direction.delta();
            line += dl as i64;
            column += dc as i64;
            loop_points.push(at(line, column));
        }
        // The trace returns to LOCATION: the loop closes itself.
        if loop_points.len() > 1 && loop_points.first() == loop_points.last() {
            loop_points.pop();
        }
        let kind = if loop_points.len() == 1 {
            points_annotation::Type::Points
        } else {
            points_annotation::Type::LineLoop
        };
        // The annotations' own timestamps are left out: the message's serves them all, and
        // a fine network has tens of thousands of regions.
        points.push(PointsAnnotation {
            r#type: kind as i32,
            points: loop_points,
            outline_color: Some(type_colour(region.region_type)),
            thickness: 1.0,
            ..Default::default()
        });
    }
    ImageAnnotations {
        timestamp: Some(stamp),
        points,
        ..Default::default()
    }
}

/// The disparity map as a 32-bit float image (pixels of disparity; unknown NaN, which
/// Foxglove leaves transparent).
pub fn disparity(map: &DisparityMap, stamp: Timestamp) -> RawImage {
    let mut data = Vec::with_capacity(map.values.len() * 4);
    for &d in &map.values {
        let d = if d.is_finite() { d } else { f32::NAN };
        data.extend(d.to_le_bytes());
    }
    let size = (map.width, map.height);
    raw_image(CAMERA_FRAMES[0], size, ("32FC1", 4), data, stamp)
}

/// The disparity map in `disparity.png`'s colours: near red, far blue, unknown black, scaled
/// to `max_disparity` so that a movie's frames compare.
pub fn disparity_colour(map: &DisparityMap, max_disparity: u32, stamp: Timestamp) -> RawImage {
    let scale = max_disparity.max(1) as f64;
    let mut data = Vec::with_capacity(map.values.len() * 3);
    for &d in &map.values {
        if d.is_finite() {
            data.extend(protocol::colour::turbo(d as f64 / scale));
        } else {
            data.extend([0; 3]);
        }
    }
    let size = (map.width, map.height);
    raw_image(CAMERA_FRAMES[0], size, ("rgb8", 3), data, stamp)
}

/// A robot-frame point in [`SCENE_FRAME`].
fn to_scene(p: [f64; 3]) -> [f64; 3] {
    [p[0], -p[1], p[2]]
}

/// Colours by depth over the vertices' own range, near red, far blue (turbo): the range from
/// the 2nd to the 98th percentile of their depths, so that a few points at pseudo-infinity do
/// not turn the rest of the scene one colour.
fn depth_colours(vertices: &[[f32; 3]]) -> Vec<Color> {
    let mut depths: Vec<f32> = vertices.iter().map(|v| v[2]).collect();
    depths.sort_by(f32::total_cmp);
    let at = |share: f64| {
        let k = ((depths.len().saturating_sub(1)) as f64 * share).round() as usize;
        depths.get(k).copied().unwrap_or(0.0)
    };
    let (near, far) = (at(0.02), at(0.98));
    let range = (far - near).max(f32::EPSILON) as f64;
    vertices
        .iter()
        .map(|v| {
            let [r, g, b] = protocol::colour::turbo(1.0 - (v[2] - near) as f64 / range);
            Color {
                r: r as f64 / 255.0,
                g: g as f64 / 255.0,
                b: b as f64 / 255.0,
                a: 1.0,
            }
        })
        .collect()
}

/// The mesh as one scene entity: its triangles (shared vertices, indexed), each vertex
/// coloured by its depth.
pub fn scene(mesh: &Mesh, stamp: Timestamp) -> SceneUpdate {
    let points = mesh
        .vertices
        .iter()
        .map(|v| {
            let [x, y, z] = to_scene(v.map(f64::from));
            Point3 { x, y, z }
        })
        .collect();
    // The y flip turns the rings' winding: reverse each triangle so that it stays
    // counter-clockwise as seen from the cameras.
    let indices = mesh
        .triangles
        .iter()
        .flat_map(|t| [t[0], t[2], t[1]])
        .collect();
    let triangles = TriangleListPrimitive {
        pose: Some(identity_pose()),
        points,
        colors: depth_colours(&mesh.vertices),
        indices,
        ..Default::default()
    };
    SceneUpdate {
        entities: vec![SceneEntity {
            timestamp: Some(stamp),
            frame_id: SCENE_FRAME.into(),
            id: "mesh".into(),
            triangles: vec![triangles],
            ..Default::default()
        }],
        ..Default::default()
    }
}

fn identity_pose() -> Pose {
    Pose {
        position: Some(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// The fused boundary points 3-BUILD kept (the mesh's vertices): float32 x, y, z in
/// [`SCENE_FRAME`].
pub fn points(mesh: &Mesh, stamp: Timestamp) -> PointCloud {
    let field = |name: &str, offset: u32| PackedElementField {
        name: name.into(),
        offset,
        r#type: foxglove::messages::packed_element_field::NumericType::Float32 as i32,
    };
    let mut data = Vec::with_capacity(mesh.vertices.len() * 12);
    for v in &mesh.vertices {
        for c in to_scene(v.map(f64::from)) {
            data.extend((c as f32).to_le_bytes());
        }
    }
    PointCloud {
        timestamp: Some(stamp),
        frame_id: SCENE_FRAME.into(),
        pose: Some(identity_pose()),
        point_stride: 12,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        data: data.into(),
    }
}

/// Each camera's optical frame in [`SCENE_FRAME`]: at its focal point (the rig's x = ∓B/2),
/// turned as the rig is. The rig's pose R, t in the robot frame becomes F R F, F t in the
/// scene's (F turns y over).
pub fn transforms(camera: &RigCamera, stamp: Timestamp) -> FrameTransforms {
    let [x, y, z, w] = camera.rotation;
    let rig = UnitQuaternion::from_quaternion(Q::new(w, x, y, z));
    let t = V3::from(camera.translation);
    // F R F for a rotation R: the axis turned over by F, the angle reversed.
    let q = UnitQuaternion::from_quaternion(Q::new(w, -x, y, -z));
    let transforms = [-0.5, 0.5]
        .iter()
        .zip(CAMERA_FRAMES)
        .map(|(&s, child)| {
            let focal = rig * V3::new(s * camera.baseline_m, 0.0, 0.0) + t;
            let [tx, ty, tz] = to_scene([focal.x, focal.y, focal.z]);
            FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: SCENE_FRAME.into(),
                child_frame_id: child.into(),
                translation: Some(Vector3 {
                    x: tx,
                    y: ty,
                    z: tz,
                }),
                rotation: Some(Quaternion {
                    x: q.i,
                    y: q.j,
                    z: q.k,
                    w: q.w,
                }),
            }
        })
        .collect();
    FrameTransforms { transforms }
}

/// A rectified camera's calibration, as ROS's `camera_info` gives it: no distortion, K the
/// rig's, P with the right camera's −f·B.
pub fn calibration(camera: &RigCamera, side: usize, stamp: Timestamp) -> CameraCalibration {
    let (f, cx, cy) = (camera.focal_px, camera.cx, camera.cy);
    let tx = if side == 0 {
        0.0
    } else {
        -f * camera.baseline_m
    };
    CameraCalibration {
        timestamp: Some(stamp),
        frame_id: CAMERA_FRAMES[side].into(),
        width: camera.width,
        height: camera.height,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: vec![f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0],
        r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: vec![f, 0.0, cx, tx, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{ExtractionParams, Location, Region, ShadeVector, Span};

    fn stamp() -> Timestamp {
        timestamp(1_500_000_000_123_456_789)
    }

    #[test]
    fn a_timestamp_keeps_seconds_and_nanoseconds() {
        assert_eq!(
            (stamp().sec(), stamp().nsec()),
            (1_500_000_000, 123_456_789)
        );
    }

    /// A 2×2 square region at line 1, column 3, traced east, south, west, north back to
    /// LOCATION, and a single cell.
    fn network(block: u32) -> RegionNetwork {
        let params = ExtractionParams {
            contrast: 4,
            block,
            window: None,
            consume_gradient: 0,
            nearest_reach: 8,
        };
        let mut n = RegionNetwork::empty(Side::Right, 4, 8, 6, params);
        let region = |t, line, column, trace: Span| Region {
            region_type: t,
            location: Location { line, column },
            bottom: line + 1,
            area: 4,
            vertical_size: 2,
            intensity: 0.0,
            shade_vector: ShadeVector::default(),
            boundary_trace: trace,
            intervals: Span::default(),
            insiders: Span::default(),
            outsiders: Span::default(),
            nearest: Span::default(),
        };
        n.trace_codes = vec![0, 6, 4, 2];
        n.regions = vec![
            region(RegionType::Uniform, 1, 3, Span { start: 0, len: 4 }),
            region(RegionType::Point, 5, 0, Span::default()),
        ];
        n.intensity_image = Some((0..48).collect());
        n
    }

    #[test]
    fn a_boundary_is_a_closed_line_through_its_cells_centres_in_image_pixels() {
        let a = regions(&network(2), stamp());
        assert_eq!(a.points.len(), 2);
        let square = &a.points[0];
        assert_eq!(square.r#type, points_annotation::Type::LineLoop as i32);
        let xy: Vec<(f64, f64)> = square.points.iter().map(|p| (p.x, p.y)).collect();
        // Cells (1,3) (1,4) (2,4) (2,3), each spanning 2×2 pixels: centres at (2c+1, 2l+1).
        assert_eq!(xy, [(7.0, 3.0), (9.0, 3.0), (9.0, 5.0), (7.0, 5.0)]);
        let cell = &a.points[1];
        assert_eq!(cell.r#type, points_annotation::Type::Points as i32);
        assert_eq!((cell.points[0].x, cell.points[0].y), (1.0, 11.0));
        assert_ne!(square.outline_color, cell.outline_color);
    }

    #[test]
    fn an_eye_shows_its_image_in_its_cameras_frame() {
        let image = network_image(&network(1), stamp()).unwrap();
        assert_eq!((image.width, image.height, image.step), (8, 6, 8));
        assert_eq!(
            (image.encoding.as_str(), image.frame_id.as_str()),
            ("mono8", "right_camera")
        );
        assert_eq!(image.data.len(), 48);
        let mut bare = network(1);
        bare.intensity_image = None;
        assert!(network_image(&bare, stamp()).is_none());
    }

    #[test]
    fn unknown_disparity_is_nan_and_the_colours_black() {
        let map = DisparityMap {
            width: 3,
            height: 1,
            values: vec![1.5, f32::INFINITY, 8.0],
        };
        let d = disparity(&map, stamp());
        assert_eq!((d.encoding.as_str(), d.step), ("32FC1", 12));
        let v: Vec<f32> = d
            .data
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(v[0], 1.5);
        assert!(v[1].is_nan());
        assert_eq!(v[2], 8.0);
        let c = disparity_colour(&map, 8, stamp());
        assert_eq!(&c.data[3..6], &[0, 0, 0]);
        assert_eq!(&c.data[6..9], &protocol::colour::turbo(1.0));
    }

    fn camera(rotation: UnitQuaternion<f64>) -> RigCamera {
        let q = rotation.quaternion();
        RigCamera {
            width: 8,
            height: 6,
            focal_px: 500.0,
            baseline_m: 0.2,
            cx: 3.5,
            cy: 2.5,
            rotation: [q.i, q.j, q.k, q.w],
            translation: [0.1, 0.3, -0.2],
        }
    }

    fn mesh(camera: RigCamera) -> Mesh {
        Mesh {
            frame: 0,
            vertices: vec![[0.0, 0.5, 1.0], [1.0, 0.5, 2.0], [0.0, -0.5, 3.0]],
            polygons: vec![Span { start: 0, len: 3 }],
            indices: vec![0, 1, 2],
            polygon_steregion: vec![0],
            polygon_triangles: vec![Span { start: 0, len: 1 }],
            triangles: vec![[0, 1, 2]],
            disparity: None,
            camera,
        }
    }

    #[test]
    fn the_mesh_is_its_triangles_in_the_right_handed_scene_frame_coloured_near_to_far() {
        let m = mesh(camera(UnitQuaternion::identity()));
        assert_eq!(m.check(), Ok(()));
        let update = scene(&m, stamp());
        let t = &update.entities[0].triangles[0];
        assert_eq!(update.entities[0].frame_id, SCENE_FRAME);
        assert_eq!(t.indices, [0, 2, 1]);
        assert_eq!((t.points[0].y, t.points[2].y), (-0.5, 0.5));
        // The nearest vertex at turbo's red end, the farthest at its dark blue end.
        let rgb = |c: &Color| [c.r, c.g, c.b].map(|v| (v * 255.0).round() as u8);
        assert_eq!(rgb(&t.colors[0]), protocol::colour::turbo(1.0));
        assert_eq!(rgb(&t.colors[2]), protocol::colour::turbo(0.0));
        let cloud = points(&m, stamp());
        assert_eq!(cloud.data.len(), 3 * 12);
        assert_eq!(
            f32::from_le_bytes(cloud.data[4..8].try_into().unwrap()),
            -0.5
        );
    }

    #[test]
    fn a_cameras_frame_is_the_rigs_pose_with_y_turned_down() {
        let rotation = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.1);
        let c = camera(rotation);
        let f = nalgebra::Matrix3::from_diagonal(&V3::new(1.0, -1.0, 1.0));
        let tf = transforms(&c, stamp());
        for (k, s) in [-0.5, 0.5].into_iter().enumerate() {
            let t = &tf.transforms[k];
            assert_eq!(t.child_frame_id, CAMERA_FRAMES[k]);
            let focal = f * (rotation * V3::new(s * 0.2, 0.0, 0.0) + V3::new(0.1, 0.3, -0.2));
            let got = t.translation.as_ref().unwrap();
            assert!((V3::new(got.x, got.y, got.z) - focal).norm() < 1e-12);
            let r = t.rotation.as_ref().unwrap();
            let q = UnitQuaternion::from_quaternion(Q::new(r.w, r.x, r.y, r.z));
            // The optical axes (x right, y down, z forward) land where F R F sends them.
            let m = f * rotation.to_rotation_matrix().matrix() * f;
            for axis in [V3::x(), V3::y(), V3::z()] {
                assert!((q * axis - m * axis).norm() < 1e-12);
            }
        }
        let right = calibration(&c, 1, stamp());
        assert_eq!(right.p[3], -100.0);
        assert_eq!(calibration(&c, 0, stamp()).p[3], 0.0);
    }
}
