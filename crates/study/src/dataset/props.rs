//! The one place that says how ridesweep writes Parquet: zstd compression at a level per kind
//! of table, and the key-value metadata (study, hash, version, ...) in the file footer.

use std::sync::Arc;

use arrow_schema::{Schema, SchemaRef};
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

/// The schema and writer properties of a table whose footer records `metadata`: the entries go
/// into the file's key-value metadata and into the schema's own metadata, because pyarrow's
/// `read_table(...).schema.metadata` shows the schema stored in `ARROW:schema` and not the
/// file's other key-value entries (DuckDB's `parquet_kv_metadata` shows the latter).
pub fn stamped(
    schema: Schema,
    level: i32,
    metadata: &[(&str, &str)],
) -> (SchemaRef, WriterProperties) {
    let schema = schema.with_metadata(
        metadata
            .iter()
            .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
            .collect::<arrow_schema::Metadata>(),
    );
    (Arc::new(schema), writer_properties(level, metadata))
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_schema::{DataType, Field};

    /// The entries go into both places: pyarrow showed None for the tables whose schema
    /// lacked them (`critical/`, `sensitivity/`, the long table), `tests/interop.py` and
    /// `tests/sensitivity_salib.py` read them back with pyarrow.
    #[test]
    fn stamped_tables_carry_their_entries_in_the_schema_and_the_footer() {
        let schema = Schema::new(vec![Field::new("x", DataType::Float64, false)]);
        let (schema, props) = stamped(schema, TABLE_ZSTD_LEVEL, &[("k", "v"), ("a", "b")]);
        assert_eq!(schema.metadata().get("k").map(String::as_str), Some("v"));
        assert_eq!(schema.metadata().len(), 2);
        let kv = props.key_value_metadata().unwrap();
        let pairs: Vec<(&str, Option<&str>)> = kv
            .iter()
            .map(|e| (e.key.as_str(), e.value.as_deref()))
            .collect();
        assert_eq!(pairs, [("k", Some("v")), ("a", Some("b"))]);
    }
}
