//! Output sinks: what leaves the engine, kept apart from the physics.

pub mod atomic;
pub mod footer;
pub mod history;
pub mod limits;
pub mod parquet;
pub mod plot;
pub mod report;
pub mod robust;
pub mod sensitivity;
pub mod sink;
pub mod summary;
