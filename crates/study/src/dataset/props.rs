//! The one place that says how ridesweep writes Parquet: zstd compression at a level per kind
//! of table, and the key-value metadata (study, hash, version, ...) in the file footer.

use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

/// zstd level of the summary and audit parts: large tables written while the sweep runs, so
/// the fast level.
pub const SUMMARY_ZSTD_LEVEL: i32 = 1;

/// zstd level of the smaller tables written once (time series, critical speeds, runs).
pub const TABLE_ZSTD_LEVEL: i32 = 3;

/// Writer properties of every ridesweep table: zstd at `level` and `metadata` as the file's
/// key-value metadata, in the order given.
pub fn writer_properties(level: i32, metadata: &[(&str, &str)]) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(level).expect("ridesweep's zstd levels are valid"),
        ))
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new((*k).to_owned(), (*v).to_owned()))
                .collect(),
        ))
        .build()
}
