//! Record → replay round trips: the three rebuilt counts equal the explorer's.

use umwelt_explore::{Agent, Algorithm, Counts, split};
use umwelt_record::{RecordOptions, Recorder, replay};

use crate::common::{record, world_1d, world_2d, world_3d};

#[test]
fn a_1d_run_replays_to_the_explorers_counts() {
    let agent = Agent::new(world_1d(), 11, 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("1d.mcap");
    let (counts, stats) = record(&agent, &path, 64, 1, RecordOptions::default());
    let scenes = agent.plan.len();
    assert_eq!(
        counts,
        agent.explorer(Algorithm::Literal).batch(0..scenes, |_| {})
    );
    assert_eq!((stats.scenes, stats.entries), (31, agent.memory.len()));
    let environments = agent
        .plan
        .iter()
        .enumerate()
        .filter(|(k, l)| l.environment == *k)
        .count();
    assert_eq!(stats.messages as usize, 3 + 5 * scenes + environments + 2);
    assert_eq!(stats.bytes, std::fs::metadata(&path).unwrap().len());

    let replayed = replay(&path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.from_outcomes, counts);
    assert_eq!(replayed.rederived, counts);
    assert_eq!(replayed.logged, counts);
    assert_eq!((replayed.dimension, replayed.scenes), (1, scenes));
    assert_eq!(replayed.memory_size, agent.memory.len());
    assert_eq!(replayed.seed, 7);
    assert_eq!(replayed.config_json, r#"{"test": true}"#);
    assert_eq!(replayed.summary_json, r#"{"done": 1}"#);
}

#[test]
fn a_2d_run_in_parallel_batches_replays_to_the_explorers_counts() {
    let agent = Agent::new(world_2d(), 5, 0).unwrap();
    assert!(agent.memory.len() > 10, "{} entries", agent.memory.len());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("2d.mcap");
    let (counts, _) = record(&agent, &path, 3, 2, RecordOptions::default());
    let scenes = agent.plan.len();
    assert_eq!(
        counts,
        agent.explorer(Algorithm::Fast).batch(0..scenes, |_| {})
    );
    let replayed = replay(&path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.logged, counts);
    assert_eq!((replayed.dimension, replayed.scenes), (2, 41));
}

/// Scene indices in the order their messages lie in the file.
fn scene_order(path: &std::path::Path) -> Vec<u64> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene")
        .map(|m| m.log_time)
        .collect()
}

#[test]
fn scenes_written_out_of_order_replay_the_same() {
    let agent = Agent::new(world_2d(), 8, 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("reversed.mcap");
    let recorder = Recorder::create(&path, "{}", 8, &agent).unwrap();
    let mut batches = split(agent.plan.len(), &[], 4);
    batches.reverse();
    let explorer = agent.explorer(Algorithm::Fast);
    let mut counts = Counts::zeros(agent.memory.len(), agent.plan.len() as u32);
    for range in &batches {
        counts.merge(&explorer.batch(range.clone(), recorder.observer(range)));
    }
    recorder.finish(&counts, "{}").unwrap();
    let order = scene_order(&path);
    assert_eq!(order.len(), agent.plan.len());
    assert!(order.windows(2).any(|w| w[0] > w[1]), "{order:?}");
    let replayed = replay(&path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.logged, counts);
}

#[test]
fn recording_does_not_change_the_counts() {
    let agent = Agent::new(world_2d(), 3, 0).unwrap();
    let scenes = agent.plan.len();
    let ends = [1, 5, 20, scenes];
    let batches = split(scenes, &ends, 4);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let explorer = agent.explorer(Algorithm::Fast);
    let plain = pool.install(|| explorer.explore(&batches, &ends, &|_| {}));
    let dir = tempfile::tempdir().unwrap();
    let recorder = Recorder::create(&dir.path().join("c.mcap"), "{}", 3, &agent).unwrap();
    let recorded =
        pool.install(|| explorer.explore_with(&batches, &ends, &|_| {}, |r| recorder.observer(r)));
    assert_eq!(plain.counts, recorded.counts);
    recorder.finish(&recorded.counts[3], "{}").unwrap();
}

#[test]
fn a_3d_run_replays_to_the_explorers_counts() {
    let agent = Agent::new(world_3d(), 2, 0).unwrap();
    assert!(agent.memory.len() > 5, "{} entries", agent.memory.len());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("3d.mcap");
    let (counts, _) = record(&agent, &path, 5, 2, RecordOptions::default());
    let scenes = agent.plan.len();
    assert_eq!(
        counts,
        agent.explorer(Algorithm::Literal).batch(0..scenes, |_| {})
    );
    let replayed = replay(&path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.logged, counts);
    assert_eq!((replayed.dimension, replayed.scenes), (3, 21));
}

/// The fast explorer logs each scene's outcomes as its offset cliques, the
/// literal one (which has none) as the words of the validity matrix: both
/// logs replay to the same counts.
#[test]
fn fast_runs_log_cliques_literal_runs_words_and_both_replay_the_same() {
    use prost::Message;
    let agent = Agent::new(world_2d(), 5, 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let scenes = agent.plan.len();
    let mut logged = Vec::new();
    for algorithm in [Algorithm::Fast, Algorithm::Literal] {
        let path = dir.path().join(format!("{algorithm:?}.mcap"));
        let recorder = Recorder::create(&path, "{}", 5, &agent).unwrap();
        let batches = split(scenes, &[], 8);
        let explorer = agent.explorer(algorithm);
        let mut explored =
            explorer.explore_with(&batches, &[scenes], &|_| {}, |r| recorder.observer(r));
        let counts = explored.counts.pop().expect("the counts after every scene");
        recorder.finish(&counts, "{}").unwrap();
        let replayed = replay(&path).unwrap();
        assert!(replayed.agrees(), "{algorithm:?}");
        assert_eq!(replayed.from_outcomes, counts, "{algorithm:?}");
        // Scenes whose outcomes hold cliques, and scenes whose hold words.
        let bytes = std::fs::read(&path).unwrap();
        let (mut cliques, mut words) = (0, 0);
        for message in mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
        {
            if message.channel.topic == "/outcomes" {
                let outcomes = umwelt_record::schema::Outcomes::decode(&message.data[..]).unwrap();
                cliques += usize::from(!outcomes.clique_sizes.is_empty());
                words += usize::from(!outcomes.words.is_empty());
            }
        }
        logged.push((counts, cliques, words));
    }
    let ((fast, cliques, none), (literal, no_cliques, words)) = (&logged[0], &logged[1]);
    assert_eq!(fast, literal);
    assert!(*cliques > scenes / 2, "{cliques} of {scenes} scenes");
    assert_eq!((*none, *no_cliques), (0, 0));
    assert_eq!(cliques, words, "the same scenes hold a valid triplet");
}
