//! The log read by generic readers: the `mcap` crate's summary and message
//! stream, and a protobuf reader that knows only the logged descriptors.

use std::collections::BTreeMap;

use prost::Message as _;
use prost_reflect::{DescriptorPool, DynamicMessage, Value};
use umwelt_explore::Agent;
use umwelt_record::schema::{self, MESSAGES};
use umwelt_record::{DEFAULT_SCENE_PERIOD, RecordOptions};

use crate::common::{record, world_2d};

fn recorded_log() -> (Vec<u8>, Agent<2>) {
    let agent = Agent::new(world_2d(), 5, 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("generic.mcap");
    record(&agent, &path, 8, 2, RecordOptions::default());
    (std::fs::read(&path).unwrap(), agent)
}

#[test]
fn every_channel_has_a_protobuf_schema_and_every_message_is_indexed() {
    let (bytes, agent) = recorded_log();
    let scenes = agent.plan.len();
    let environments = agent
        .plan
        .iter()
        .enumerate()
        .filter(|(k, l)| l.environment == *k)
        .count();
    assert!(environments > 1 && environments < scenes, "{environments}");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: BTreeMap<&str, &str> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().expect("every channel has a schema");
            assert_eq!(schema.encoding, "protobuf");
            assert_eq!(c.message_encoding, "protobuf");
            (c.topic.as_str(), schema.name.as_str())
        })
        .collect();
    let mut expected: BTreeMap<&str, String> =
        MESSAGES.iter().map(|m| (m.topic, m.full_name())).collect();
    expected.insert("/scene/image", "foxglove.RawImage".into());
    expected.insert("/scene/annotations", "foxglove.ImageAnnotations".into());
    assert_eq!(topics.len(), expected.len());
    for (topic, name) in &expected {
        assert_eq!(topics[topic], name);
    }
    let period = DEFAULT_SCENE_PERIOD.as_nanos() as u64;
    let stats = summary.stats.unwrap();
    assert_eq!(
        stats.message_count as usize,
        3 + 5 * scenes + environments + 2
    );
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(stats.message_end_time, scenes as u64 * period);

    let mut per_topic: BTreeMap<String, usize> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.log_time, u64::from(message.sequence) * period);
        *per_topic.entry(message.channel.topic.clone()).or_default() += 1;
    }
    let expected: BTreeMap<String, usize> = expected
        .keys()
        .map(|&topic| {
            let count = match topic {
                "/environment" => environments,
                "/scene" | "/scene/stats" | "/outcomes" | "/scene/image" | "/scene/annotations" => {
                    scenes
                }
                _ => 1,
            };
            (topic.to_string(), count)
        })
        .collect();
    assert_eq!(per_topic, expected);
}

/// A typed field as the value a descriptor-driven decoder should find.
trait AsValue {
    fn as_value(&self) -> Value;
}

impl AsValue for u32 {
    fn as_value(&self) -> Value {
        Value::U32(*self)
    }
}

impl AsValue for u64 {
    fn as_value(&self) -> Value {
        Value::U64(*self)
    }
}

impl AsValue for i32 {
    fn as_value(&self) -> Value {
        Value::I32(*self)
    }
}

impl AsValue for i64 {
    fn as_value(&self) -> Value {
        Value::I64(*self)
    }
}

impl AsValue for f64 {
    fn as_value(&self) -> Value {
        Value::F64(*self)
    }
}

impl AsValue for String {
    fn as_value(&self) -> Value {
        Value::String(self.clone())
    }
}

impl AsValue for Vec<u8> {
    fn as_value(&self) -> Value {
        Value::Bytes(self.clone().into())
    }
}

macro_rules! repeated {
    ($($t:ty),*) => {$(
        impl AsValue for Vec<$t> {
            fn as_value(&self) -> Value {
                Value::List(self.iter().map(AsValue::as_value).collect())
            }
        }
    )*};
}
repeated!(u32, u64, i32);

/// Decodes `data` both ways and compares every field by name.
macro_rules! compare {
    ($pool:expr, $data:expr, $ty:ident { $($field:ident),* $(,)? }) => {{
        let typed = schema::$ty::decode($data).unwrap();
        let descriptor = $pool.get_message_by_name(&format!("umwelt.record.{}", stringify!($ty))).unwrap();
        let dynamic = DynamicMessage::decode(descriptor.clone(), $data).unwrap();
        assert_eq!(dynamic.unknown_fields().count(), 0, stringify!($ty));
        let names = [$(stringify!($field)),*];
        assert_eq!(descriptor.fields().count(), names.len(), stringify!($ty));
        $(
            assert_eq!(
                *dynamic.get_field_by_name(stringify!($field)).unwrap(),
                typed.$field.as_value(),
                "{}.{}", stringify!($ty), stringify!($field)
            );
        )*
    }};
}

#[test]
fn the_logged_descriptors_decode_every_message_as_the_recorder_encoded_it() {
    let (bytes, _) = recorded_log();
    let mut seen = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let schema = message.channel.schema.as_ref().unwrap();
        let pool = DescriptorPool::decode(schema.data.as_ref()).unwrap();
        let data = message.data.as_ref();
        match schema.name.as_str() {
            "umwelt.record.Config" => compare!(
                pool,
                data,
                Config {
                    config_json,
                    seed,
                    version,
                    scene_period_ns
                }
            ),
            "umwelt.record.World" => compare!(
                pool,
                data,
                World {
                    dimension,
                    shape,
                    sensor,
                    motor_shape,
                    values,
                    weights,
                    bound,
                    object_shapes,
                    object_values,
                    scenes,
                    noise_p,
                    noise_kind,
                    noise_agent,
                    matching_cells,
                    matching_delta,
                    matching_rotations,
                }
            ),
            "umwelt.record.Memory" => compare!(
                pool,
                data,
                Memory {
                    entries,
                    cells,
                    motors,
                    positions,
                    states,
                    acquired,
                    max_entries
                }
            ),
            "umwelt.record.Scene" => compare!(
                pool,
                data,
                Scene {
                    index,
                    environment,
                    placements,
                    paste_order,
                    turns
                }
            ),
            "umwelt.record.Environment" => compare!(pool, data, Environment { id, values }),
            "umwelt.record.SceneStats" => compare!(
                pool,
                data,
                SceneStats {
                    index,
                    valid_triplets,
                    salient_readings,
                    objects_moved
                }
            ),
            // Decoded by their published descriptors in the foxglove tests.
            "foxglove.RawImage" | "foxglove.ImageAnnotations" => {}
            "umwelt.record.Outcomes" => compare!(
                pool,
                data,
                Outcomes {
                    index,
                    entries,
                    valid_count,
                    word_index,
                    words,
                    clique_sizes,
                    clique_steps
                }
            ),
            "umwelt.record.Counts" => compare!(
                pool,
                data,
                Counts {
                    scenes,
                    entries,
                    valid,
                    first_row
                }
            ),
            "umwelt.record.Summary" => compare!(pool, data, Summary { summary_json }),
            other => panic!("unexpected schema {other}"),
        }
        *seen.entry(schema.name.clone()).or_insert(0) += 1;
    }
    assert_eq!(seen.len(), MESSAGES.len() + 2);
    // The weights of the paper's 2D filter are negative around the centre.
    let world = schema::World::decode(
        mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .find(|m| m.channel.topic == "/world")
            .unwrap()
            .data
            .as_ref(),
    )
    .unwrap();
    assert!(world.weights.iter().any(|&w| w < 0) && world.bound != 0);
}

#[test]
fn the_proto_file_shows_the_schemas_as_the_recorder_writes_them() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/proto/umwelt/record.proto");
    // `UMWELT_BLESS=1 cargo test` rewrites the file after a schema change.
    if std::env::var_os("UMWELT_BLESS").is_some() {
        std::fs::write(path, schema::proto_source()).unwrap();
    }
    let proto = std::fs::read_to_string(path).unwrap();
    assert!(
        proto == schema::proto_source(),
        "{path} differs from schema::proto_source():\n{}",
        schema::proto_source()
    );
}
