//! Sweeps: definition files, sampling, the instance table, runs written batch by batch (resumable,
//! shardable) and their summaries. Data flows one way: a sweep file becomes an instance table, the
//! table becomes kernel batches, batches become rows.

pub mod check;
pub mod keys;
pub mod registry;
pub mod run;
pub mod sample;
mod sections;
pub mod spec;
pub mod summary;
pub mod table;

pub use run::{check_plan, merge, run_sweep, RunOptions, Shard};
pub use spec::{load, SweepError, SweepSpec};
