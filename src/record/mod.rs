//! Run records (`vibrotwin-run/1`): the crash-safe writer the bench records with, and the
//! validating reader the twin and diagnosis load runs with.

pub mod check;
pub mod reader;
pub mod run_toml;
pub mod writer;

pub use reader::{read_run, Gap, ReadError, RunRecord, Torn};
pub use run_toml::{RunToml, FORMAT};
pub use writer::{RecordWriter, Recorder, WriteError};

/// The CSV headers of the spec, one per file.
pub const DISPLACEMENT_HEADER: [&str; 2] = ["t_s", "x_mm"];
pub const HEAP_HEADER: [&str; 2] = ["t_s", "h_mm"];
pub const EVENTS_HEADER: [&str; 3] = ["t_s", "kind", "detail"];
