//! The topics for viewers, decoded by the `mcap` crate and prost with the
//! descriptors logged in the file: every scene as a `foxglove.RawImage`, its
//! salient positions and object boxes as `foxglove.ImageAnnotations`, its
//! counts on `/scene/stats`, all on a time axis of `record.scene_period`; and
//! every element's value of every scene rebuilt from `/environment`, `/world`
//! and `/scene` alone.

use std::collections::BTreeMap;
use std::time::Duration;

use prost::Message as _;
use prost_reflect::{DescriptorPool, DynamicMessage, ReflectMessage, Value};
use umwelt_explore::Agent;
use umwelt_record::schema::{Environment, Scene, SceneStats, World};
use umwelt_record::{RecordOptions, foxglove, replay};
use umwelt_world::{Grid, SceneBuffer};

use crate::common::{record, world_1d, world_2d, world_3d};

const PERIOD: Duration = Duration::from_millis(250);

/// A recorded log's messages, decoded by their logged descriptors: topic →
/// (log time, message) in log-time order.
struct Decoded {
    messages: BTreeMap<String, Vec<(u64, DynamicMessage)>>,
    bytes: Vec<u8>,
}

fn recorded<const D: usize>(agent: &Agent<D>) -> Decoded {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("view.mcap");
    let options = RecordOptions {
        scene_period: PERIOD,
        ..RecordOptions::default()
    };
    record(agent, &path, 5, 2, options);
    assert_eq!(replay(&path).unwrap().scene_period, PERIOD);
    let bytes = std::fs::read(&path).unwrap();
    let mut messages: BTreeMap<String, Vec<(u64, DynamicMessage)>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let schema = message.channel.schema.as_ref().unwrap();
        let pool = DescriptorPool::decode(schema.data.as_ref()).unwrap();
        let descriptor = pool.get_message_by_name(&schema.name).unwrap();
        let decoded = DynamicMessage::decode(descriptor, message.data.as_ref()).unwrap();
        messages
            .entry(message.channel.topic.clone())
            .or_default()
            .push((message.log_time, decoded));
    }
    for list in messages.values_mut() {
        list.sort_by_key(|(time, _)| *time);
    }
    Decoded { messages, bytes }
}

fn field(message: &DynamicMessage, name: &str) -> Value {
    message.get_field_by_name(name).unwrap().into_owned()
}

fn number(value: &Value) -> f64 {
    match value {
        Value::U32(v) => f64::from(*v),
        Value::I32(v) => f64::from(*v),
        Value::I64(v) => *v as f64,
        Value::F64(v) => *v,
        other => panic!("not a number: {other:?}"),
    }
}

/// A message field of `message` as a list of messages.
fn messages(message: &DynamicMessage, name: &str) -> Vec<DynamicMessage> {
    match field(message, name) {
        Value::List(list) => list
            .into_iter()
            .map(|v| v.as_message().unwrap().clone())
            .collect(),
        other => panic!("{name} is not a list: {other:?}"),
    }
}

/// The log time of a `google.protobuf.Timestamp` field, in nanoseconds.
fn stamp(message: &DynamicMessage) -> u64 {
    let timestamp = field(message, "timestamp");
    let timestamp = timestamp.as_message().unwrap();
    assert_eq!(
        timestamp.descriptor().full_name(),
        "google.protobuf.Timestamp"
    );
    number(&field(timestamp, "seconds")) as u64 * 1_000_000_000
        + number(&field(timestamp, "nanos")) as u64
}

/// The agent's own scenes.
fn scenes<const D: usize>(agent: &Agent<D>) -> Vec<Grid<D>> {
    let mut buffer = SceneBuffer::new(&agent.world);
    agent
        .plan
        .iter()
        .map(|l| buffer.render(l).clone())
        .collect()
}

/// Checks the image and annotation topics of a log of `agent`; returns the
/// decoded log.
fn check_images<const D: usize>(agent: &Agent<D>) -> Decoded {
    let log = recorded(agent);
    let spec = agent.world.spec();
    let (images, annotations) = (
        &log.messages["/scene/image"],
        &log.messages["/scene/annotations"],
    );
    let stats = &log.messages["/scene/stats"];
    let period = PERIOD.as_nanos() as u64;
    let (width, height) = (
        spec.shape[D - 1],
        spec.shape[..D - 1].iter().product::<usize>(),
    );
    for (k, scene) in scenes(agent).iter().enumerate() {
        let (time, image) = &images[k];
        assert_eq!(image.descriptor().full_name(), "foxglove.RawImage");
        assert_eq!(
            (*time, stamp(image)),
            (k as u64 * period, k as u64 * period)
        );
        assert_eq!(field(image, "encoding"), Value::String("mono8".into()));
        assert_eq!(field(image, "frame_id"), Value::String("world".into()));
        let size = [
            number(&field(image, "width")),
            number(&field(image, "height")),
            number(&field(image, "step")),
        ];
        assert_eq!(size, [width as f64, height as f64, width as f64]);
        let Value::Bytes(pixels) = field(image, "data") else {
            panic!("data is bytes")
        };
        assert_eq!(
            foxglove::values_of(&pixels, spec.values).as_deref(),
            Some(scene.values()),
            "scene {k}"
        );

        let (time, annotation) = &annotations[k];
        assert_eq!(
            annotation.descriptor().full_name(),
            "foxglove.ImageAnnotations"
        );
        assert_eq!(
            (*time, stamp(annotation)),
            (k as u64 * period, k as u64 * period)
        );
        let points = messages(annotation, "points");
        let salient: Vec<DynamicMessage> = messages(&points[0], "points");
        let expected = agent
            .world
            .sensor()
            .salient_map(scene, agent.world.saliency())
            .iter()
            .filter(|&&s| s)
            .count();
        assert_eq!(salient.len(), expected, "scene {k}");
        let (_, stat) = &stats[k];
        assert_eq!(number(&field(stat, "salient_readings")) as usize, expected);
        // Every salient point lies inside the image.
        for p in &salient {
            let (x, y) = (number(&field(p, "x")), number(&field(p, "y")));
            assert!(x > 0.0 && x < width as f64 && y > 0.0 && y < height as f64);
        }
        let slices: usize = spec
            .objects
            .iter()
            .map(|o| o[..D.saturating_sub(2)].iter().product::<usize>())
            .sum();
        assert_eq!(points.len(), 1 + slices);
        for outline in &points[1..] {
            assert_eq!(messages(outline, "points").len(), 4);
        }
    }
    log
}

#[test]
fn every_2d_scene_is_a_mono8_image_with_its_salient_positions_and_object_boxes() {
    let agent = Agent::new(world_2d(), 6, 0).unwrap();
    let log = check_images(&agent);
    // The first object's box in scene 3 surrounds it at its placement.
    let (_, annotation) = &log.messages["/scene/annotations"][3];
    let boxed = messages(&messages(annotation, "points")[1], "points");
    let [row, col] = agent.plan[3].placements[0];
    let corner = (
        number(&field(&boxed[0], "x")),
        number(&field(&boxed[0], "y")),
    );
    assert_eq!(corner, (col as f64, row as f64));
    let far = (
        number(&field(&boxed[2], "x")),
        number(&field(&boxed[2], "y")),
    );
    assert_eq!(far, ((col + 6) as f64, (row + 6) as f64));
}

#[test]
fn scenes_in_1d_and_3d_are_images_too() {
    check_images(&Agent::new(world_1d(), 2, 0).unwrap());
    check_images(&Agent::new(world_3d(), 2, 0).unwrap());
}

#[test]
fn scene_stats_count_valid_triplets_and_moved_objects_for_plotting() {
    let agent = Agent::new(world_2d(), 9, 0).unwrap();
    let log = recorded(&agent);
    let period = PERIOD.as_nanos() as u64;
    let outcomes = &log.messages["/outcomes"];
    for (k, (time, stat)) in log.messages["/scene/stats"].iter().enumerate() {
        assert_eq!(*time, k as u64 * period);
        assert_eq!(
            field(stat, "valid_triplets"),
            field(&outcomes[k].1, "valid_count")
        );
        let moved = k.checked_sub(1).map_or(0, |before| {
            let (now, then) = (&agent.plan[k].placements, &agent.plan[before].placements);
            now.iter().zip(then).filter(|(a, b)| a != b).count()
        });
        assert_eq!(number(&field(stat, "objects_moved")) as usize, moved);
    }
    // The counts of the last scene come one period after it.
    let (time, _) = &log.messages["/counts"][0];
    assert_eq!(*time, agent.plan.len() as u64 * period);
}

#[test]
fn every_element_of_every_scene_is_rebuilt_from_environment_world_and_scene() {
    let agent = Agent::new(world_2d(), 4, 0).unwrap();
    let log = recorded(&agent);
    // The typed messages, read back from the file by topic.
    let typed = |topic: &str| -> Vec<Vec<u8>> {
        mcap::MessageStream::new(&log.bytes)
            .unwrap()
            .map(Result::unwrap)
            .filter(|m| m.channel.topic == topic)
            .map(|m| m.data.into_owned())
            .collect()
    };
    let world = World::decode(typed("/world")[0].as_slice()).unwrap();
    let environments: BTreeMap<u32, Vec<u8>> = typed("/environment")
        .iter()
        .map(|d| Environment::decode(d.as_slice()).unwrap())
        .map(|e| (e.id, e.values))
        .collect();
    let shape = [world.shape[0] as usize, world.shape[1] as usize];
    let objects: Vec<Grid<2>> = world
        .object_shapes
        .chunks(2)
        .scan(0, |at, s| {
            let extent = [s[0] as usize, s[1] as usize];
            let size = extent[0] * extent[1];
            *at += size;
            Some(Grid::from_values(
                extent,
                world.object_values[*at - size..*at].to_vec(),
            ))
        })
        .collect();
    let mut rebuilt = BTreeMap::new();
    for data in typed("/scene") {
        let scene = Scene::decode(data.as_slice()).unwrap();
        let mut grid = Grid::from_values(shape, environments[&scene.environment].clone());
        for &k in &scene.paste_order {
            let origin = &scene.placements[2 * k as usize..][..2];
            grid.paste(
                &objects[k as usize],
                [origin[0] as usize, origin[1] as usize],
            );
        }
        rebuilt.insert(scene.index, grid);
    }
    assert_eq!(rebuilt.into_values().collect::<Vec<_>>(), scenes(&agent));
    // One environment per id: fewer than scenes, as p_env < 1.
    assert!(environments.len() < agent.plan.len());
    assert_eq!(
        typed("/scene/stats").len(),
        agent.plan.len(),
        "{:?}",
        SceneStats::decode(typed("/scene/stats")[0].as_slice())
    );
}

#[test]
fn the_shipped_foxglove_layout_shows_the_logged_topics_and_fields() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/foxglove/umwelt-layout.json"
    );
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let image = &panels["Image!umwelt-scene"]["imageMode"];
    assert_eq!(image["imageTopic"], foxglove::IMAGE_TOPIC);
    assert_eq!(
        image["annotations"][foxglove::ANNOTATIONS_TOPIC]["visible"],
        true
    );
    let stats = umwelt_record::schema::message("SceneStats").unwrap();
    let plotted: Vec<&str> = panels["Plot!umwelt-counts"]["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["value"].as_str().unwrap())
        .collect();
    let fields: Vec<String> = stats.fields[1..]
        .iter()
        .map(|f| format!("{}.{}", stats.topic, f.name))
        .collect();
    assert_eq!(plotted, fields);
    for raw in ["RawMessages!umwelt-stats", "RawMessages!umwelt-scene"] {
        let topic = panels[raw]["topicPath"].as_str().unwrap();
        assert!(
            umwelt_record::schema::MESSAGES
                .iter()
                .any(|m| m.topic == topic),
            "{topic}"
        );
    }
    // Every panel of the configuration is placed in the layout tree.
    let tree = layout["layout"].to_string();
    assert!(panels.keys().all(|id| tree.contains(id.as_str())));
}
