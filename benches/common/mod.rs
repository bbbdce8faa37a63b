//! What several benchmarks start from.

use ndarray::Array2;
use umwelt::agent::AgentRun;
use umwelt::config::Config;
use umwelt::explore::Algorithm;
use umwelt::run::{batches, snapshot_ends};

/// The sim2 preset's C (seed 1, 327 entries), explored as `umwelt run sim2`
/// explores it.
pub fn sim2_c() -> Array2<f64> {
    let config = Config::preset("sim2", &[]).expect("the sim2 preset");
    let mut run = AgentRun::<2>::new(&config, 0).expect("the sim2 agent");
    let scenes = run.agent.plan.len();
    let ends = snapshot_ends(scenes);
    let history = run.explore(
        &batches(scenes, &ends),
        &ends,
        Algorithm::Fast,
        &|_| {},
        None,
    );
    history.last().expect("every scene").1.probability()
}
