//! The swept columns keep the type of their key: whole-number keys
//! (`deck.girder`, `deck.girders`, `bridge.modes`) are UInt32 like the
//! `girder` result column, in the summary and in limits.parquet alike;
//! every other number stays Float64. Through the binary.

mod common;
use arrow_array::{Array, RecordBatch, UInt32Array};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::Path;
use std::process::Command;

fn batches(file: &Path) -> Vec<RecordBatch> {
    ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(file).unwrap())
        .unwrap()
        .build()
        .unwrap()
        .map(|b| b.unwrap())
        .collect()
}

fn bs(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(args).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn integer_swept_keys_are_uint32_columns() {
    let dir = tempfile::tempdir().unwrap();
    // The girder as a list of integers, the modes as a range (floats in the plan).
    let text = format!(
        "{}\n[sweep]\n\"deck.girder\" = [1, 2]\n\"bridge.modes\" = {{ from = 8, to = 10, step = 1 }}\n\
         \"bump.lateral\" = [1.1, 1.9]\n\"bump.height\" = [0.0, 0.1]\n[limit]\nbracket = [0.0, 0.3]\ntolerance = 1e-3\n",
        common::TBEAM
    );
    let file = dir.path().join("ints.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    bs(&["run", f, "--out", o, "--quiet"]);
    bs(&["limit", f, "--out", o]);
    let parts: Vec<_> = std::fs::read_dir(out.join("summary"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("part-"))
        .collect();
    assert_eq!(parts.len(), 1);
    let summary = batches(&parts[0]);
    let limits = batches(&out.join("limits.parquet"));
    for (what, b) in [("summary", &summary[0]), ("limits", &limits[0])] {
        let ty =
            |k: &str| b.schema().field_with_name(k).unwrap_or_else(|_| panic!("{what}: no {k}")).data_type().clone();
        assert_eq!(ty("deck.girder"), DataType::UInt32, "{what}");
        assert_eq!(ty("bridge.modes"), DataType::UInt32, "{what}");
        assert_eq!(ty("bump.lateral"), DataType::Float64, "{what}");
    }
    assert_eq!(summary[0].schema().field_with_name("bump.height").unwrap().data_type(), &DataType::Float64);
    // The values: deck.girder is the girder the row reports, the modes 8, 9, 10.
    let b = &summary[0];
    let col = |k: &str| b.column_by_name(k).unwrap().as_any().downcast_ref::<UInt32Array>().unwrap().clone();
    let (swept, girder, modes) = (col("deck.girder"), col("girder"), col("bridge.modes"));
    assert_eq!(b.num_rows(), 2 * 3 * 2 * 2);
    for i in 0..b.num_rows() {
        assert!(swept.is_valid(i));
        assert_eq!(swept.value(i), girder.value(i), "row {i}");
        assert_eq!(modes.value(i), col("modes").value(i), "row {i}");
    }
    let mut seen: Vec<u32> = (0..b.num_rows()).map(|i| modes.value(i)).collect();
    seen.sort();
    seen.dedup();
    assert_eq!(seen, [8, 9, 10]);
    let l = &limits[0];
    let lg = l.column_by_name("deck.girder").unwrap().as_any().downcast_ref::<UInt32Array>().unwrap();
    assert_eq!((0..l.num_rows()).map(|i| lg.value(i)).collect::<Vec<_>>(), [1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2]);
}
