//! What several benchmarks start from.

use umwelt::agent::AgentRun;
use umwelt::config::Config;
use umwelt::explore::{Algorithm, Counts};
use umwelt::run::{batches, snapshot_ends};

/// The sim2 preset's counts (seed 1, 327 entries, `C = counts / scenes`),
/// explored as `umwelt run sim2` explores them.
pub fn sim2_counts() -> Counts {
    let config = Config::preset("sim2", &[]).expect("the sim2 preset");
    let mut run = AgentRun::<2>::new(&config, 0).expect("the sim2 agent");
    let scenes = run.agent.plan.len();
    let ends = snapshot_ends(scenes);
    let mut history = run.explore(
        &batches(scenes, &ends),
        &ends,
        Algorithm::Fast,
        &|_| {},
        None,
    );
    history.pop().expect("every scene").1
}
