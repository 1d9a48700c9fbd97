//! The Parquet files every sink writes: zstd level 1, f64 columns in
//! BYTE_STREAM_SPLIT without dictionary, provenance in the key-value
//! metadata, float column orders every reader prunes with (`io::footer`),
//! and written atomically (`io::atomic`) one column chunk at a time.

use crate::error::{Error, Result};
use arrow_array::RecordBatch;
use arrow_schema::{DataType, Schema};
use parquet::arrow::arrow_writer::compute_leaves;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use std::path::Path;

/// Writer properties: zstd, dictionary off and BYTE_STREAM_SPLIT for the f64 columns.
pub fn properties(schema: &Schema, row_group: usize, kv: Vec<KeyValue>) -> WriterProperties {
    let mut b = WriterProperties::builder()
        // Level 1, not 3: a page of a part is some 40 kB, for which level 3
        // sets up 768 kB of match tables per column (their reset was a third
        // of the final part's serial write); level 1's files of a fresh
        // 5,000-row sweep are no larger (1,215,098 bytes against 1,219,063).
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(1).expect("valid zstd level")))
        .set_max_row_group_row_count(Some(row_group))
        .set_key_value_metadata(Some(kv));
    for f in schema.fields() {
        if f.data_type() == &DataType::Float64 {
            let p = ColumnPath::from(f.name().as_str());
            b = b.set_column_dictionary_enabled(p.clone(), false).set_column_encoding(p, Encoding::BYTE_STREAM_SPLIT);
        }
    }
    b.build()
}

/// Writes `batch` to `path` atomically: hidden temporary name, finish, fsync, rename.
///
/// The file is the one [`ArrowWriter`] writes for the batch (row groups of
/// `props`' row count, the Arrow schema in the metadata, byte for byte), but
/// its column chunks are encoded one at a time and each goes to the file as
/// soon as it is complete: the writer holds one column's pages and one zstd
/// context instead of every column's (measured at level 3: ~1 MB each, 55
/// contexts, 52 MB for a summary part).
pub fn write_atomic(path: &Path, batch: &RecordBatch, props: WriterProperties) -> Result<()> {
    super::atomic::replace_with(path, |tmp| {
        let out_err = |e: &dyn std::fmt::Display| Error::Output { path: tmp.to_path_buf(), message: e.to_string() };
        let f = std::fs::File::create(tmp).map_err(|e| Error::Io { path: tmp.to_path_buf(), source: e })?;
        let group_rows = props.max_row_group_row_count().unwrap_or(usize::MAX).max(1);
        let schema = batch.schema();
        let (mut w, columns) = ArrowWriter::try_new(f, schema.clone(), Some(props))
            .and_then(|w| w.into_serialized_writer())
            .map_err(|e| out_err(&e))?;
        let mut start = 0;
        while start < batch.num_rows() {
            let rows = batch.slice(start, group_rows.min(batch.num_rows() - start));
            let mut writers =
                columns.create_column_writers(w.flushed_row_groups().len()).map_err(|e| out_err(&e))?.into_iter();
            let mut group = w.next_row_group().map_err(|e| out_err(&e))?;
            for (field, array) in schema.fields().iter().zip(rows.columns()) {
                for leaf in compute_leaves(field, array).map_err(|e| out_err(&e))? {
                    let mut c = writers.next().ok_or_else(|| out_err(&"fewer column writers than leaves"))?;
                    c.write(&leaf)
                        .and_then(|()| c.close())
                        .and_then(|chunk| chunk.append_to_row_group(&mut group))
                        .map_err(|e| out_err(&e))?;
                }
            }
            group.close().map_err(|e| out_err(&e))?;
            start += rows.num_rows();
        }
        w.into_inner().map_err(|e| out_err(&e))?;
        // Float statistics every reader uses (see io::footer).
        super::footer::type_defined_float_order(tmp).map_err(|e| Error::Io { path: tmp.to_path_buf(), source: e })?;
        Ok(())
    })
}
