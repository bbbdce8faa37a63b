//! The published Foxglove schemas the log shows its scenes with:
//! `foxglove.RawImage` (the scene as a `mono8` image) and
//! `foxglove.ImageAnnotations` (its salient positions and its objects' boxes
//! drawn on top), so that Foxglove's Image panel shows a log with no extension.
//!
//! The two `FileDescriptorSet`s are vendored byte for byte from the Foxglove SDK
//! (the `foxglove` crate 0.25.3, MIT, `src/messages/data/*.bin`): they are the
//! schemas Foxglove publishes, with `google/protobuf/timestamp.proto` and the
//! annotation types they import. The structs below are the subset of their
//! fields the recorder writes, with the published field numbers and types
//! (prost ignores the fields it does not know). Depending on the SDK itself
//! would bring about 120 crates (a websocket server, tokio, rustls, and a
//! second `mcap`) for two descriptors.
//!
//! Image coordinates: the last axis of the world runs along `x` (columns), the
//! others, flattened row-major, along `y` (rows): a 2D scene is its own image,
//! a 1D scene one row, a 3D scene its slices along the first axis stacked.
//!
//! ```
//! use prost::Message;
//! use umwelt_record::foxglove::{self, RawImage};
//! use umwelt_world::Grid;
//! let scene = Grid::from_values([2, 3], vec![1, 2, 3, 4, 5, 10]);
//! let image = foxglove::raw_image(&scene, 10, 100_000_000);
//! assert_eq!((image.width, image.height, image.step), (3, 2, 3));
//! assert_eq!(image.encoding, "mono8");
//! // Values 1..=10 span 0..=255: value v is (v - 1) * 255 / 9, exactly invertible.
//! assert_eq!(image.data, [0, 28, 56, 85, 113, 255]);
//! assert_eq!(foxglove::values_of(&image.data, 10), Some(scene.values().to_vec()));
//! let decoded = RawImage::decode(image.encode_to_vec().as_slice()).unwrap();
//! assert_eq!(decoded.timestamp.unwrap().nanos, 100_000_000);
//! ```

use prost::Message as _;
use prost_types::Timestamp;
use umwelt_world::{Grid, Layout, Sensor};

/// `foxglove.RawImage`'s `FileDescriptorSet`, as the Foxglove SDK publishes it.
pub const RAW_IMAGE_DESCRIPTOR: &[u8] = include_bytes!("foxglove/RawImage.bin");
/// `foxglove.ImageAnnotations`' `FileDescriptorSet`, as the Foxglove SDK publishes it.
pub const IMAGE_ANNOTATIONS_DESCRIPTOR: &[u8] = include_bytes!("foxglove/ImageAnnotations.bin");
/// The topic of every scene's image.
pub const IMAGE_TOPIC: &str = "/scene/image";
/// The topic of every scene's annotations.
pub const ANNOTATIONS_TOPIC: &str = "/scene/annotations";
/// The frame every image and annotation is in.
pub const FRAME: &str = "world";

/// `foxglove.RawImage`: an uncompressed image.
#[derive(Clone, PartialEq, prost::Message)]
pub struct RawImage {
    /// Timestamp of the image: the scene's log time.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Image width in pixels.
    #[prost(fixed32, tag = "2")]
    pub width: u32,
    /// Image height in pixels.
    #[prost(fixed32, tag = "3")]
    pub height: u32,
    /// Encoding of the data: always `mono8` here.
    #[prost(string, tag = "4")]
    pub encoding: String,
    /// Bytes per row.
    #[prost(fixed32, tag = "5")]
    pub step: u32,
    /// The pixels, row after row.
    #[prost(bytes = "vec", tag = "6")]
    pub data: Vec<u8>,
    /// Frame of reference.
    #[prost(string, tag = "7")]
    pub frame_id: String,
}

/// `foxglove.Point2`: a point in image coordinates (pixels, origin at the
/// top-left corner of the top-left pixel).
#[derive(Clone, Copy, PartialEq, prost::Message)]
pub struct Point2 {
    /// Column coordinate.
    #[prost(double, tag = "1")]
    pub x: f64,
    /// Row coordinate.
    #[prost(double, tag = "2")]
    pub y: f64,
}

/// `foxglove.Color`: RGBA, each in 0..=1.
#[derive(Clone, Copy, PartialEq, prost::Message)]
pub struct Color {
    /// Red.
    #[prost(double, tag = "1")]
    pub r: f64,
    /// Green.
    #[prost(double, tag = "2")]
    pub g: f64,
    /// Blue.
    #[prost(double, tag = "3")]
    pub b: f64,
    /// Alpha.
    #[prost(double, tag = "4")]
    pub a: f64,
}

/// `foxglove.PointsAnnotation.Type`'s values used here.
pub mod points_type {
    /// Individual points.
    pub const POINTS: i32 = 1;
    /// A closed polygon.
    pub const LINE_LOOP: i32 = 2;
}

/// `foxglove.PointsAnnotation`: points or a polygon over an image.
#[derive(Clone, PartialEq, prost::Message)]
pub struct PointsAnnotation {
    /// Timestamp of the annotation.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// [`points_type::POINTS`] or [`points_type::LINE_LOOP`].
    #[prost(int32, tag = "2")]
    pub r#type: i32,
    /// The points.
    #[prost(message, repeated, tag = "3")]
    pub points: Vec<Point2>,
    /// Outline colour.
    #[prost(message, optional, tag = "4")]
    pub outline_color: Option<Color>,
    /// Fill colour.
    #[prost(message, optional, tag = "6")]
    pub fill_color: Option<Color>,
    /// Stroke thickness (or point size) in pixels.
    #[prost(double, tag = "7")]
    pub thickness: f64,
}

/// `foxglove.ImageAnnotations`: what is drawn over an image.
#[derive(Clone, PartialEq, prost::Message)]
pub struct ImageAnnotations {
    /// Points and polygons: the salient positions, then one box per object.
    #[prost(message, repeated, tag = "2")]
    pub points: Vec<PointsAnnotation>,
    /// Timestamp of the annotations: the scene's log time.
    #[prost(message, optional, tag = "5")]
    pub timestamp: Option<Timestamp>,
}

/// A log time (nanoseconds) as a protobuf timestamp.
pub fn timestamp(time: u64) -> Timestamp {
    Timestamp {
        seconds: (time / 1_000_000_000) as i64,
        nanos: (time % 1_000_000_000) as i32,
    }
}

/// The image's (width, height) for a world of `shape`.
fn image_size(shape: &[usize]) -> (usize, usize) {
    let (last, rest) = shape.split_last().expect("a world has an axis");
    (*last, rest.iter().product())
}

/// Element value `v` of `1..=values` as a `mono8` pixel: `(v - 1) · 255 / (values - 1)`.
fn pixel(v: u8, values: u8) -> u8 {
    let span = u32::from(values.max(2) - 1);
    (u32::from(v.saturating_sub(1)) * 255 / span) as u8
}

/// The `mono8` pixel of every element value (of `1..=values`): one division
/// per value rather than per element.
pub fn pixels(values: u8) -> [u8; 256] {
    std::array::from_fn(|v| pixel(v as u8, values))
}

/// The encoding of every image.
const MONO8: &str = "mono8";

/// Scene `scene` (values `1..=values`) at log time `time` as a `mono8` image.
pub fn raw_image<const D: usize>(scene: &Grid<D>, values: u8, time: u64) -> RawImage {
    let (width, height) = image_size(&scene.shape());
    let table = pixels(values);
    RawImage {
        timestamp: Some(timestamp(time)),
        width: width as u32,
        height: height as u32,
        encoding: MONO8.into(),
        step: width as u32,
        data: scene.values().iter().map(|&v| table[v as usize]).collect(),
        frame_id: FRAME.into(),
    }
}

/// Appends to `out` the encoded [`raw_image`] of `scene` (the same bytes),
/// `table` being its values' [`pixels`]: the pixels are written straight
/// into `out`, with no image built.
pub fn encode_raw_image<const D: usize>(
    scene: &Grid<D>,
    table: &[u8; 256],
    time: u64,
    out: &mut Vec<u8>,
) {
    use prost::encoding::{WireType, encode_key, encode_varint, fixed32, message};
    let (width, height) = image_size(&scene.shape());
    let values = scene.values();
    out.reserve(values.len() + 48);
    message::encode(1, &timestamp(time), out);
    // A length-delimited field's key and length (prost omits an empty field).
    let head = |tag, len: usize, out: &mut Vec<u8>| {
        if len != 0 {
            encode_key(tag, WireType::LengthDelimited, out);
            encode_varint(len as u64, out);
        }
    };
    for (tag, value) in [(2, width as u32), (3, height as u32)] {
        if value != 0 {
            fixed32::encode(tag, &value, out);
        }
    }
    head(4, MONO8.len(), out);
    out.extend_from_slice(MONO8.as_bytes());
    if width != 0 {
        fixed32::encode(5, &(width as u32), out);
    }
    head(6, values.len(), out);
    out.extend(values.iter().map(|&v| table[v as usize]));
    head(7, FRAME.len(), out);
    out.extend_from_slice(FRAME.as_bytes());
}

/// The element values of `mono8` pixels made by [`raw_image`], or `None` if a
/// pixel is not the image of a value in `1..=values`.
pub fn values_of(pixels: &[u8], values: u8) -> Option<Vec<u8>> {
    let mut inverse = [0u8; 256];
    for v in 1..=values {
        inverse[pixel(v, values) as usize] = v;
    }
    pixels
        .iter()
        .map(|&p| Some(inverse[p as usize]).filter(|&v| v != 0))
        .collect()
}

/// The image point of world coordinates `point` (fractional: a position's
/// centre) in a world of `shape`: the last axis is `x`, the others flattened
/// row-major are `y`, the fraction of the next-to-last axis kept.
fn image_point(point: &[f64], shape: &[usize]) -> Point2 {
    let (x, rest) = point.split_last().expect("a world has an axis");
    let y = match rest.split_last() {
        None => 0.5,
        Some((row, leading)) => {
            let mut slice = 0.0;
            for (k, &c) in leading.iter().enumerate() {
                slice = slice * shape[k] as f64 + c.floor();
            }
            slice * shape[rest.len() - 1] as f64 + row
        }
    };
    Point2 { x: *x, y }
}

/// A distinct colour per object.
fn object_color(object: usize) -> Color {
    const PALETTE: [(f64, f64, f64); 6] = [
        (0.90, 0.30, 0.24),
        (0.18, 0.55, 0.90),
        (0.30, 0.75, 0.35),
        (0.95, 0.70, 0.15),
        (0.65, 0.35, 0.85),
        (0.10, 0.75, 0.75),
    ];
    let (r, g, b) = PALETTE[object % PALETTE.len()];
    Color { r, g, b, a: 1.0 }
}

/// The colour of the salient positions' points.
const SALIENT_COLOR: Color = Color {
    r: 1.0,
    g: 0.85,
    b: 0.0,
    a: 1.0,
};
/// The size of the salient positions' points, in pixels.
const SALIENT_THICKNESS: f64 = 2.0;

/// The image point at the centre of each sensor position of `sensor`, in position order.
pub fn centres<const D: usize>(sensor: &Sensor<D>) -> Vec<Point2> {
    let (extent, world) = (sensor.shape(), sensor_world(sensor));
    (0..sensor.len())
        .map(|p| {
            let m = sensor.motor(p);
            let centre: [f64; D] = std::array::from_fn(|k| m[k] as f64 + extent[k] as f64 / 2.0);
            image_point(&centre, &world)
        })
        .collect()
}

/// The annotations of one scene at log time `time`: a point at the centre of
/// every salient sensor position in `salient` (position indices), then a box
/// around each object of `layout` (one per slice in 3D), objects of `shapes`.
pub fn annotations<const D: usize>(
    sensor: &Sensor<D>,
    salient: &[usize],
    layout: &Layout<D>,
    shapes: &[[usize; D]],
    time: u64,
) -> ImageAnnotations {
    let centres = centres(sensor);
    let mut points = vec![PointsAnnotation {
        timestamp: Some(timestamp(time)),
        r#type: points_type::POINTS,
        points: salient.iter().map(|&p| centres[p]).collect(),
        outline_color: Some(SALIENT_COLOR),
        fill_color: None,
        thickness: SALIENT_THICKNESS,
    }];
    points.extend(boxes(layout, shapes, &sensor_world(sensor), time));
    ImageAnnotations {
        points,
        timestamp: Some(timestamp(time)),
    }
}

/// The world's extent, from its sensor.
pub fn sensor_world<const D: usize>(sensor: &Sensor<D>) -> [usize; D] {
    let (extent, motor_shape) = (sensor.shape(), sensor.motor_shape());
    std::array::from_fn(|k| motor_shape[k] + extent[k] - 1)
}

/// The bytes of one salient point in its annotation: `points` (field 3), a
/// `Point2` of its two tagged doubles, which prost writes both since every
/// centre has x > 0 and y > 0.
pub type PointBytes = [u8; POINT];
const POINT: usize = 2 + 9 + 9;

/// The [`PointBytes`] of the centre of each sensor position of `sensor`, in position order.
pub fn centre_bytes<const D: usize>(sensor: &Sensor<D>) -> Vec<PointBytes> {
    let bytes = |Point2 { x, y }| {
        let mut point = [0; POINT];
        point[..3].copy_from_slice(&[3 << 3 | 2, 18, 1 << 3 | 1]);
        point[3..11].copy_from_slice(&x.to_le_bytes());
        point[11] = 2 << 3 | 1;
        point[12..].copy_from_slice(&y.to_le_bytes());
        point
    };
    centres(sensor).into_iter().map(bytes).collect()
}

/// Appends to `out` the encoded [`annotations`] of one scene (the same
/// bytes), `centres` being the sensor's [`centre_bytes`]: the salient points
/// are copied from `centres`, with no message built for them (a sim2 scene
/// has about 330, a third of the recorder's encoding work when they were
/// built and encoded as messages).
pub fn encode_annotations<const D: usize>(
    centres: &[PointBytes],
    salient: impl ExactSizeIterator<Item = usize>,
    layout: &Layout<D>,
    shapes: &[[usize; D]],
    world: [usize; D],
    time: u64,
    out: &mut Vec<u8>,
) {
    use prost::encoding::{WireType, encode_key, encode_varint, message};
    let stamp = timestamp(time);
    // The salient points' annotation: its fields as prost writes them, in tag order.
    let (stamp_len, color_len) = (stamp.encoded_len(), SALIENT_COLOR.encoded_len());
    let body = 1
        + prost::encoding::encoded_len_varint(stamp_len as u64)
        + stamp_len
        + 2
        + POINT * salient.len()
        + 1
        + prost::encoding::encoded_len_varint(color_len as u64)
        + color_len
        + 9;
    out.reserve(body + 16);
    encode_key(2, WireType::LengthDelimited, out);
    encode_varint(body as u64, out);
    message::encode(1, &stamp, out);
    encode_key(2, WireType::Varint, out);
    encode_varint(points_type::POINTS as u64, out);
    for p in salient {
        out.extend_from_slice(&centres[p]);
    }
    message::encode(4, &SALIENT_COLOR, out);
    encode_key(7, WireType::SixtyFourBit, out);
    out.extend_from_slice(&SALIENT_THICKNESS.to_le_bytes());
    for annotation in boxes(layout, shapes, &world, time) {
        message::encode(2, &annotation, out);
    }
    message::encode(5, &stamp, out);
}

/// A box around each object of `layout` (one per slice in 3D), objects of
/// `shapes`, in a world of extent `world`.
fn boxes<const D: usize>(
    layout: &Layout<D>,
    shapes: &[[usize; D]],
    world: &[usize; D],
    time: u64,
) -> Vec<PointsAnnotation> {
    let stamp = Some(timestamp(time));
    let mut points = Vec::new();
    for (object, (origin, shape)) in layout.placements.iter().zip(shapes).enumerate() {
        // A turned object's box is its turned box.
        let shape = &layout
            .turns
            .get(object)
            .map_or(*shape, |t| t.extent(*shape));
        // Each slice of the object along the axes before the last two gets its own box.
        let leading = D.saturating_sub(2);
        let slices: usize = shape[..leading].iter().product();
        for slice in 0..slices {
            let mut corner = [0.0; D];
            let mut rest = slice;
            for k in (0..leading).rev() {
                corner[k] = (origin[k] + rest % shape[k]) as f64;
                rest /= shape[k];
            }
            let far = |k: usize| (origin[k] + shape[k]) as f64;
            let near = |k: usize| origin[k] as f64;
            let at = |row: f64, col: f64| {
                let mut p = corner;
                p[D - 1] = col;
                if D > 1 {
                    p[D - 2] = row;
                }
                let point = image_point(&p, world);
                // A 1D world is one row tall: its boxes span the row.
                if D == 1 {
                    Point2 { x: point.x, y: row }
                } else {
                    point
                }
            };
            let (top, bottom) = if D > 1 {
                (near(D - 2), far(D - 2))
            } else {
                (0.0, 1.0)
            };
            let (left, right) = (near(D - 1), far(D - 1));
            points.push(PointsAnnotation {
                timestamp: stamp,
                r#type: points_type::LINE_LOOP,
                points: vec![
                    at(top, left),
                    at(top, right),
                    at(bottom, right),
                    at(bottom, left),
                ],
                outline_color: Some(object_color(object)),
                fill_color: None,
                thickness: 1.0,
            });
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost_types::FileDescriptorSet;

    #[test]
    fn the_vendored_descriptors_hold_the_published_messages_and_their_imports() {
        for (descriptor, name, imports) in [
            (
                RAW_IMAGE_DESCRIPTOR,
                "RawImage",
                &["google/protobuf/timestamp.proto"][..],
            ),
            (
                IMAGE_ANNOTATIONS_DESCRIPTOR,
                "ImageAnnotations",
                &[
                    "foxglove/Color.proto",
                    "foxglove/Point2.proto",
                    "foxglove/PointsAnnotation.proto",
                    "google/protobuf/timestamp.proto",
                ][..],
            ),
        ] {
            let set = FileDescriptorSet::decode(descriptor).unwrap();
            let files: Vec<&str> = set.file.iter().map(|f| f.name()).collect();
            assert!(
                files.contains(&format!("foxglove/{name}.proto").as_str()),
                "{files:?}"
            );
            for import in imports {
                assert!(files.contains(import), "{name}: {files:?}");
            }
            let file = set
                .file
                .iter()
                .find(|f| f.name() == format!("foxglove/{name}.proto"))
                .unwrap();
            assert_eq!(file.package(), "foxglove");
            assert_eq!(file.message_type[0].name(), name);
        }
    }

    #[test]
    fn pixels_map_values_one_to_one_onto_0_to_255() {
        for values in [2u8, 3, 10, 100, 255] {
            let all: Vec<u8> = (1..=values).collect();
            let pixels: Vec<u8> = all.iter().map(|&v| pixel(v, values)).collect();
            assert_eq!((pixels[0], *pixels.last().unwrap()), (0, 255));
            assert!(pixels.windows(2).all(|w| w[0] < w[1]), "{values}");
            assert_eq!(values_of(&pixels, values), Some(all));
        }
        assert_eq!(values_of(&[1], 10), None);
    }

    #[test]
    fn image_points_flatten_all_axes_but_the_last_into_rows() {
        assert_eq!(image_point(&[4.5], &[10]), Point2 { x: 4.5, y: 0.5 });
        assert_eq!(image_point(&[2.5, 7.5], &[5, 9]), Point2 { x: 7.5, y: 2.5 });
        // Slice 1 of a 3D world of 4 × 5 × 6 starts at row 5.
        assert_eq!(
            image_point(&[1.5, 2.5, 3.5], &[4, 5, 6]),
            Point2 { x: 3.5, y: 7.5 }
        );
    }

    /// Checks [`encode_annotations`] against the encoded [`annotations`] for
    /// a world of `world` and a sensor of `extent`, salient positions picked
    /// by `pick`, objects of `shapes` at `origins` (reduced into the world).
    fn encodes_as_the_messages<const D: usize>(
        world: [usize; D],
        extent: [usize; D],
        pick: &[bool],
        objects: &[([usize; D], [usize; D])],
        time: u64,
    ) {
        let sensor = Sensor::new(world, extent, 10).unwrap();
        let salient: Vec<usize> = (0..sensor.len())
            .filter(|&p| pick[p % pick.len()])
            .collect();
        let (shapes, placements): (Vec<_>, Vec<_>) = objects
            .iter()
            .map(|&(shape, origin)| {
                let shape: [usize; D] = std::array::from_fn(|k| 1 + shape[k] % world[k]);
                let origin = std::array::from_fn(|k| origin[k] % (world[k] - shape[k] + 1));
                (shape, origin)
            })
            .unzip();
        let layout = Layout {
            environment: 0,
            paste_order: (0..placements.len()).collect(),
            turns: vec![umwelt_world::Turn::NONE; placements.len()],
            placements,
        };
        let expected = annotations(&sensor, &salient, &layout, &shapes, time).encode_to_vec();
        let mut out = vec![7];
        let (centres, extent) = (centre_bytes(&sensor), sensor_world(&sensor));
        encode_annotations(
            &centres,
            salient.iter().copied(),
            &layout,
            &shapes,
            extent,
            time,
            &mut out,
        );
        assert_eq!(out[1..], expected[..]);
    }

    proptest::proptest! {
        #[test]
        fn the_direct_image_encoding_is_the_images_encoding(
            shape in proptest::array::uniform3(1usize..12),
            values in 2u8..=255,
            seed in proptest::num::u64::ANY,
            time in proptest::prop_oneof![proptest::strategy::Just(0u64), 0u64..u64::MAX],
        ) {
            // Values in 1..=values, scattered by a multiplicative hash.
            let value = |k: usize| {
                let h = (k as u64 ^ seed).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40;
                1 + (h % u64::from(values)) as u8
            };
            let (table, mut out) = (pixels(values), vec![7]);
            let scene = Grid::from_values(shape, (0..shape.iter().product()).map(value).collect());
            encode_raw_image(&scene, &table, time, &mut out);
            proptest::prop_assert_eq!(&out[1..], &raw_image(&scene, values, time).encode_to_vec()[..]);
            let row = Grid::from_values([shape[0]], (0..shape[0]).map(value).collect());
            out.truncate(1);
            encode_raw_image(&row, &table, time, &mut out);
            proptest::prop_assert_eq!(&out[1..], &raw_image(&row, values, time).encode_to_vec()[..]);
        }
    }

    proptest::proptest! {
        #[test]
        fn the_direct_encoding_is_the_messages_encoding(
            world in proptest::array::uniform3(3usize..9),
            extent in proptest::array::uniform3(1usize..4),
            pick in proptest::collection::vec(proptest::bool::ANY, 1..40),
            objects in proptest::collection::vec(
                (proptest::array::uniform3(0usize..9), proptest::array::uniform3(0usize..9)),
                0..4,
            ),
            time in proptest::prop_oneof![proptest::strategy::Just(0u64), 0u64..u64::MAX],
        ) {
            let extent3 = std::array::from_fn(|k| extent[k].min(world[k]));
            let pairs = |n: usize| -> Vec<([usize; 2], [usize; 2])> {
                objects[..n.min(objects.len())]
                    .iter()
                    .map(|(s, o)| ([s[0], s[1]], [o[0], o[1]]))
                    .collect()
            };
            let singles: Vec<([usize; 1], [usize; 1])> =
                objects.iter().map(|(s, o)| ([s[0]], [o[0]])).collect();
            encodes_as_the_messages([world[0]], [extent3[0]], &pick, &singles, time);
            encodes_as_the_messages(
                [world[0], world[1]],
                [extent3[0], extent3[1]],
                &pick,
                &pairs(objects.len()),
                time,
            );
            encodes_as_the_messages(world, extent3, &pick, &objects, time);
        }
    }

    #[test]
    fn annotations_mark_salient_centres_and_box_each_object() {
        let sensor = Sensor::new([10, 12], [3, 3], 10).unwrap();
        let layout = Layout {
            environment: 0,
            placements: vec![[1, 2], [5, 6]],
            paste_order: vec![1, 0],
            turns: vec![umwelt_world::Turn::NONE; 2],
        };
        let salient = [sensor.index([0, 0]).unwrap(), sensor.index([2, 4]).unwrap()];
        let a = annotations(&sensor, &salient, &layout, &[[3, 4]; 2], 7);
        assert_eq!(a.timestamp, Some(timestamp(7)));
        assert_eq!(
            a.points[0].points,
            [Point2 { x: 1.5, y: 1.5 }, Point2 { x: 5.5, y: 3.5 }]
        );
        assert_eq!(a.points.len(), 3);
        assert_eq!(a.points[1].r#type, points_type::LINE_LOOP);
        assert_eq!(
            a.points[1].points,
            [
                Point2 { x: 2.0, y: 1.0 },
                Point2 { x: 6.0, y: 1.0 },
                Point2 { x: 6.0, y: 4.0 },
                Point2 { x: 2.0, y: 4.0 }
            ]
        );
        // In 3D, an object 2 deep is boxed in both its slices.
        let sensor = Sensor::new([4, 5, 6], [3, 3, 3], 10).unwrap();
        let layout = Layout {
            environment: 0,
            placements: vec![[1, 0, 0]],
            paste_order: vec![0],
            turns: vec![umwelt_world::Turn::NONE],
        };
        let a = annotations(&sensor, &[], &layout, &[[2, 2, 2]], 0);
        let tops: Vec<f64> = a.points[1..].iter().map(|p| p.points[0].y).collect();
        assert_eq!(tops, [5.0, 10.0]);
    }
}
