//! # umwelt
//!
//! Sensorimotor object discovery after Laflaquière & Hemion (ICDL 2015): a naive
//! agent explores simulated worlds, stores the sensorimotor transitions of its
//! first scene, re-checks them in every later scene and discovers objects as
//! networks of transitions that stay valid.
//!
//! This crate is the command line and its facade: configuration, presets and
//! the dispatch on the world's dimension ([`config`]), one agent's pipeline
//! ([`agent`]), `run` and its outputs ([`run`], [`panels`], [`output`]),
//! Monte Carlo studies ([`study`]), their distribution over MPI ranks ([`mpi`]), block metrics ([`metrics`]), memory
//! estimates ([`budget`]), exit codes ([`error`]) and where the time goes
//! ([`profile`]). The worlds live in [`umwelt_world`], the agent's
//! exploration in [`umwelt_explore`].
//!
//! ```
//! use umwelt::run::{RunOptions, run};
//! let dir = std::env::temp_dir().join("umwelt-lib-doc");
//! let summary = run(&RunOptions {
//!     source: "sim1".into(),
//!     out: Some(dir.clone()),
//!     sets: vec!["scenes.changes=5".into()],
//!     ..RunOptions::default()
//! })
//! .unwrap();
//! assert!(summary.findings.memory_size > 0);
//! assert!(dir.join("summary.json").exists());
//! ```

pub mod agent;
pub mod budget;
pub mod config;
pub mod error;
pub mod metrics;
pub mod mpi;
pub mod output;
pub mod panels;
pub mod profile;
pub mod run;
pub mod study;

pub use umwelt_explore as explore;
pub use umwelt_world as world;
