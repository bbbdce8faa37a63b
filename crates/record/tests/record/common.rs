//! Small worlds and a helper that records one run.

use std::path::Path;

use umwelt_explore::{Agent, Algorithm, Counts, split};
use umwelt_record::{RecordOptions, RecordStats, Recorder};
use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};

/// A 1D world of 60 with one object of 15, a 3-cell sensor, the paper's filter.
pub fn world_1d() -> WorldSpec<1> {
    let filter = Filter::Paper1d.coefficients([3]).unwrap();
    WorldSpec {
        shape: [60],
        values: 10,
        objects: vec![[15]],
        sensor: [3],
        saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
        changes: 30,
        p_env: 0.05,
        placement_tries: 100,
        appearance: Appearance::default(),
    }
}

/// A 20×20 world with two 6×6 objects and the paper's 3×3 filter.
pub fn world_2d() -> WorldSpec<2> {
    let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
    WorldSpec {
        shape: [20, 20],
        values: 10,
        objects: vec![[6, 6]; 2],
        sensor: [3, 3],
        saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
        changes: 40,
        p_env: 0.05,
        placement_tries: 1000,
        appearance: Appearance::default(),
    }
}

/// An 8×8×6 world with one 4×4×3 object and a 3×3×3 centre–surround sensor.
pub fn world_3d() -> WorldSpec<3> {
    let filter = Filter::CenterSurround.coefficients([3, 3, 3]).unwrap();
    WorldSpec {
        shape: [8, 8, 6],
        values: 10,
        objects: vec![[4, 4, 3]],
        sensor: [3, 3, 3],
        saliency: Saliency::new(&filter, Rational::new(1, 5), Scale::MinMax, 10).unwrap(),
        changes: 20,
        p_env: 0.1,
        placement_tries: 100,
        appearance: Appearance::default(),
    }
}

/// Records `agent`'s whole run to `path` in batches of `batch` scenes on a pool
/// of `threads`; returns the merged counts and what was written.
pub fn record<const D: usize>(
    agent: &Agent<D>,
    path: &Path,
    batch: usize,
    threads: usize,
    options: RecordOptions,
) -> (Counts, RecordStats) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let recorder = Recorder::with_options(path, r#"{"test": true}"#, 7, agent, options).unwrap();
    let scenes = agent.plan.len();
    let batches = split(scenes, &[], batch);
    let explorer = agent.explorer(Algorithm::Fast);
    let mut explored = pool
        .install(|| explorer.explore_with(&batches, &[scenes], &|_| {}, |r| recorder.observer(r)));
    let counts = explored.counts.pop().expect("the counts after every scene");
    let stats = recorder.finish(&counts, r#"{"done": 1}"#).unwrap();
    (counts, stats)
}

/// The log `bytes` rewritten by a standard writer, with `edit` applied to each
/// message's data (by topic): a log whose every CRC checks out.
pub fn rewrite(bytes: &[u8], edit: impl Fn(&str, &mut Vec<u8>)) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = mcap::Writer::new(&mut out).unwrap();
    for message in mcap::MessageStream::new(bytes).unwrap() {
        let mut message = message.unwrap();
        let mut data = message.data.into_owned();
        edit(&message.channel.topic, &mut data);
        message.data = data.into();
        writer.write(&message).unwrap();
    }
    writer.finish().unwrap();
    drop(writer);
    out.into_inner()
}
