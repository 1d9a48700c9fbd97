//! The sinks of a run's parts: the summary table, the members' table of the
//! space model (`DIR/girders/`) and the time histories (`DIR/histories/`),
//! each one Parquet file per part, named as the summary part. The runner
//! holds the sinks its sweep needs as a list of [`PartSink`]s, fills each
//! part through all of them, writes them in list order and asks them all
//! whether a part on disk is complete; adding an output is adding a sink.

use super::summary::{self, GirderColumns, Row, SummaryColumns};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::solver::History;
use arrow_schema::Schema;
use parquet::file::metadata::KeyValue;
use std::path::{Path, PathBuf};

/// One output of a run, written one part file at a time (after arrow-rs'
/// `RecordBatchWriter`, with a part opened, filled and written).
pub trait PartSink {
    /// The directory this sink writes its parts into.
    fn dir(&self) -> &Path;
    /// Starts a part of `rows` scenarios (its room reserved up front).
    fn open(&mut self, rows: usize);
    /// Appends one solved scenario to the open part; a sink that keeps
    /// histories takes `history`.
    fn push(&mut self, row: &Row, history: &mut Option<(Model, History)>);
    /// Writes the open part, as filled so far, to `dir()/name`, atomically.
    fn write(&mut self, name: &str) -> Result<()>;
    /// Whether `dir()/name` holds the complete part of `rows` scenarios.
    fn complete(&self, name: &str, rows: u64) -> bool;
}

/// The summary table: one row per scenario.
pub struct SummarySink {
    dir: PathBuf,
    swept: Vec<(String, bool)>,
    schema: Schema,
    row_group: usize,
    kv: Vec<KeyValue>,
    columns: Option<SummaryColumns>,
}

impl SummarySink {
    /// Parts in `dir` with the swept columns `swept`, row groups of
    /// `row_group` rows and the key-value provenance `kv`.
    pub fn new(dir: PathBuf, swept: Vec<(String, bool)>, row_group: usize, kv: Vec<KeyValue>) -> Self {
        let schema = summary::schema(&swept);
        SummarySink { dir, swept, schema, row_group, kv, columns: None }
    }
}

impl PartSink for SummarySink {
    fn dir(&self) -> &Path {
        &self.dir
    }

    fn open(&mut self, rows: usize) {
        self.columns = Some(SummaryColumns::new(&self.swept, rows));
    }

    fn push(&mut self, row: &Row, _: &mut Option<(Model, History)>) {
        self.columns.as_mut().expect("a part is open").push(row);
    }

    fn write(&mut self, name: &str) -> Result<()> {
        let mut columns = self.columns.take().expect("a part is open");
        let batch = columns.finish().map_err(|e| Error::Output { path: self.dir.clone(), message: e.to_string() })?;
        super::parquet::write_atomic(
            &self.dir.join(name),
            &batch,
            super::parquet::properties(&self.schema, self.row_group, self.kv.clone()),
        )
    }

    /// Complete when its footer counts every scenario of the part.
    fn complete(&self, name: &str, rows: u64) -> bool {
        part_rows(&self.dir.join(name)) == Some(rows)
    }
}

/// Number of rows of a complete part file (None if unreadable).
fn part_rows(path: &Path) -> Option<u64> {
    let f = std::fs::File::open(path).ok()?;
    let r = parquet::file::serialized_reader::SerializedFileReader::new(f).ok()?;
    use parquet::file::reader::FileReader;
    Some(r.metadata().file_metadata().num_rows() as u64)
}

/// The members' table of the space model: one row per (scenario, member).
pub struct GirderSink {
    dir: PathBuf,
    row_group: usize,
    kv: Vec<KeyValue>,
    /// Scenarios of the open part.
    rows: usize,
    /// Made on the first scenario that has members, with room for all of the part's.
    columns: Option<GirderColumns>,
}

impl GirderSink {
    /// Parts in `dir` with row groups of `row_group` rows and the key-value provenance `kv`.
    pub fn new(dir: PathBuf, row_group: usize, kv: Vec<KeyValue>) -> Self {
        GirderSink { dir, row_group, kv, rows: 0, columns: None }
    }
}

impl PartSink for GirderSink {
    fn dir(&self) -> &Path {
        &self.dir
    }

    fn open(&mut self, rows: usize) {
        self.rows = rows;
        self.columns = None;
    }

    fn push(&mut self, row: &Row, _: &mut Option<(Model, History)>) {
        let members = row.summary.as_ref().map_or(0, |s| s.girders.len());
        self.columns.get_or_insert_with(|| GirderColumns::new(self.rows * members)).push(row);
    }

    fn write(&mut self, name: &str) -> Result<()> {
        let batch = self
            .columns
            .take()
            .unwrap_or_else(|| GirderColumns::new(0))
            .finish()
            .map_err(|e| Error::Output { path: self.dir.clone(), message: e.to_string() })?;
        super::parquet::write_atomic(
            &self.dir.join(name),
            &batch,
            super::parquet::properties(&summary::girders_schema(), self.row_group, self.kv.clone()),
        )
    }

    /// Complete when present (written atomically).
    fn complete(&self, name: &str, _: u64) -> bool {
        self.dir.join(name).exists()
    }
}

/// The time histories in long format, one row per (scenario, output step).
pub struct HistorySink {
    dir: PathBuf,
    kv: Vec<KeyValue>,
    hists: Vec<(u64, (Model, History))>,
}

impl HistorySink {
    /// Parts in `dir` with the key-value provenance `kv`.
    pub fn new(dir: PathBuf, kv: Vec<KeyValue>) -> Self {
        HistorySink { dir, kv, hists: Vec::new() }
    }
}

impl PartSink for HistorySink {
    fn dir(&self) -> &Path {
        &self.dir
    }

    fn open(&mut self, _: usize) {
        self.hists = Vec::new();
    }

    fn push(&mut self, row: &Row, history: &mut Option<(Model, History)>) {
        if let Some(h) = history.take() {
            self.hists.push((row.id, h));
        }
    }

    fn write(&mut self, name: &str) -> Result<()> {
        let hists = std::mem::take(&mut self.hists);
        super::history::write_long(&self.dir.join(name), &hists, &self.kv)
    }

    /// Complete when present (written atomically).
    fn complete(&self, name: &str, _: u64) -> bool {
        self.dir.join(name).exists()
    }
}
