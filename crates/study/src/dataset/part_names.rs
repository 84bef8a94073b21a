//! File names of the summary's parts: whole parts `part-NNNNN.parquet`, pieces
//! `part-NNNNN-rFFFFFFFFFFFF-nCCCCCCCC.parquet` and the temporary names they are written under
//! (see [`crate::dataset::output`] for the commit protocol). Fixed widths, so that names sort in
//! run order and a block's pieces before its whole part.

/// File name of part `index`: `part-NNNNN.parquet`.
pub fn part_file_name(index: u64) -> String {
    format!("part-{index:05}.parquet")
}

/// File name of a piece of block `index`: `rows` runs from `first_run_id`,
/// `part-NNNNN-rFFFFFFFFFFFF-nCCCCCCCC.parquet` (fixed widths, so that names sort in run order
/// and before the block's whole part).
pub fn piece_file_name(index: u64, first_run_id: u64, rows: u64) -> String {
    format!("part-{index:05}-r{first_run_id:012}-n{rows:08}.parquet")
}

/// Temporary name of part `index` while it is written: `.part-NNNNN.parquet.tmp`.
pub fn temp_file_name(index: u64) -> String {
    format!(".{}.tmp", part_file_name(index))
}

fn digits(s: &str, min_len: usize) -> Option<u64> {
    if s.len() >= min_len && s.bytes().all(|b| b.is_ascii_digit()) {
        s.parse().ok()
    } else {
        None
    }
}

/// What a summary file name says: a whole part or a piece of one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct PartName {
    /// The block (global part index).
    pub index: u64,
    /// For a piece: its first run id and its number of runs; `None` for a whole part.
    pub piece: Option<(u64, u64)>,
}

/// Parses `part-NNNNN.parquet` or `part-NNNNN-rFFFFFFFFFFFF-nCCCCCCCC.parquet`.
pub fn parse_part_file_name(name: &str) -> Option<PartName> {
    let stem = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    match stem.split_once("-r") {
        None => Some(PartName {
            index: digits(stem, 5)?,
            piece: None,
        }),
        Some((index, rest)) => {
            let (first, rows) = rest.split_once("-n")?;
            Some(PartName {
                index: digits(index, 5)?,
                piece: Some((digits(first, 12)?, digits(rows, 8)?)),
            })
        }
    }
}

/// The part index in a committed whole part's name, `None` for anything else (pieces too).
pub fn parse_part_name(name: &str) -> Option<u64> {
    parse_part_file_name(name)
        .filter(|n| n.piece.is_none())
        .map(|n| n.index)
}

/// The block index in a temporary part or piece name, `None` for anything else.
pub fn parse_temp_name(name: &str) -> Option<u64> {
    parse_part_file_name(name.strip_prefix('.')?.strip_suffix(".tmp")?).map(|n| n.index)
}
