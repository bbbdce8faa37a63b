//! End-to-end tests of umwelt-record: round trips in 1, 2 and 3 dimensions,
//! noisy sensors and tolerant matching, damaged logs, and reading logs with
//! generic MCAP and protobuf readers.

mod common;
mod damage;
mod foxglove;
mod learning;
mod noise;
mod python;
mod readers;
mod round_trip;
mod turning;
