//! What a study is: its sweeps and their points, and the manifest that
//! resuming and merging check.
//!
//! ```
//! use umwelt::study::sweep::Sweep;
//! let sweep = Sweep::parse("sensor.shape=[3],[5]").unwrap();
//! assert_eq!(sweep.values, ["[3]", "[5]"]);
//! ```

use anyhow::{Result, anyhow, bail};
use serde::{Deserialize, Serialize};

use crate::config::{Config, set};

/// One swept key and its values (TOML texts).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sweep {
    /// The dotted key.
    pub key: String,
    /// Its values, as written.
    pub values: Vec<String>,
}

impl Sweep {
    /// Parses `KEY=V1,V2,...`; commas inside brackets or quotes do not split.
    pub fn parse(text: &str) -> Result<Self> {
        let (key, values) = text
            .split_once('=')
            .ok_or_else(|| anyhow!("--sweep `{text}`: expected KEY=V1,V2,..."))?;
        let mut parts = vec![String::new()];
        let (mut depth, mut quoted) = (0i32, false);
        for c in values.chars() {
            match c {
                '"' => quoted = !quoted,
                '[' | '{' if !quoted => depth += 1,
                ']' | '}' if !quoted => depth -= 1,
                ',' if depth == 0 && !quoted => {
                    parts.push(String::new());
                    continue;
                }
                _ => {}
            }
            parts.last_mut().expect("never empty").push(c);
        }
        let values: Vec<String> = parts.iter().map(|v| v.trim().to_string()).collect();
        if key.trim().is_empty() || values.iter().any(String::is_empty) {
            bail!("--sweep `{text}`: expected KEY=V1,V2,... with no empty value");
        }
        Ok(Self {
            key: key.trim().to_string(),
            values,
        })
    }
}

/// What identifies a study: resuming or merging checks that it is the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// umwelt's version.
    pub version: String,
    /// The preset or file.
    pub source: String,
    /// The base config, after `--set` and `--seed`.
    pub config: Config,
    /// The sweeps.
    pub sweeps: Vec<Sweep>,
    /// Agents per point.
    pub agents: usize,
    /// Agents per block.
    pub block: usize,
}

impl Manifest {
    /// The sweep points: one value index per sweep, first sweep slowest.
    pub fn points(&self) -> Vec<Vec<usize>> {
        self.sweeps.iter().fold(vec![vec![]], |points, sweep| {
            points
                .iter()
                .flat_map(|p| {
                    (0..sweep.values.len()).map(move |v| {
                        let mut p = p.clone();
                        p.push(v);
                        p
                    })
                })
                .collect()
        })
    }

    /// Number of blocks of the whole study.
    pub fn blocks(&self) -> usize {
        (self.points().len() * self.agents).div_ceil(self.block)
    }

    /// The config of sweep point `point`.
    pub fn point_config(&self, point: &[usize]) -> Result<Config> {
        let mut table: toml::Table = toml::Table::try_from(&self.config)?;
        for (sweep, &v) in self.sweeps.iter().zip(point) {
            set(&mut table, &format!("{}={}", sweep.key, sweep.values[v]))?;
        }
        let config = Config::from_table(table)?;
        config.validate()?;
        Ok(config)
    }
}
