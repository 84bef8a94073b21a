//! Typed errors of the study layer: every message names the study file and the key path.

use std::path::PathBuf;

use ridesweep_core::ParamError;
use ridesweep_core::error::Shown;
use thiserror::Error;

/// A count as a message shows it: `u64::MAX` stands for a count that did not fit (a range of
/// 1e20 values, 2^64 - 1 Morris trajectories) and reads "2^64 or more".
struct Count(u64);

impl std::fmt::Display for Count {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0 == u64::MAX {
            f.write_str("2^64 or more")
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Why a study file cannot be used.
///
/// Every variant that concerns a study file carries the file's path; the key path (`road.amplitude_m`,
/// `sweep[0].grid.vehicle.k_tf`, ...) is the dotted path into the study document.
#[derive(Debug, Error)]
pub enum StudyError {
    /// The file could not be read.
    #[error("{}: cannot read the study file: {source}", .file.display())]
    Read {
        /// The study file.
        file: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The file is not valid JSON or TOML.
    #[error("{}: invalid {format} at line {line} column {column}: {message}; fix the {format} syntax", .file.display())]
    Syntax {
        /// The study file.
        file: PathBuf,
        /// `JSON` or `TOML` (by the file's extension).
        format: &'static str,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the JSON parser expected.
        message: String,
    },
    /// A study or vehicle file that is not UTF-8 text.
    #[error("{}: not UTF-8 text at line {line} (after byte {offset}): save the {what} file as UTF-8", .file.display())]
    NotUtf8 {
        /// The study file, or the vehicle file it names.
        file: PathBuf,
        /// `study` or `vehicle`.
        what: &'static str,
        /// Line of the first byte that is not UTF-8, from 1.
        line: usize,
        /// Bytes of valid text before it.
        offset: usize,
    },
    /// The JSON does not have the shape of a study: unknown key, wrong type, missing key,
    /// unknown road kind or sampling method.
    #[error("{}: {}{message}", .file.display(), key_prefix(.key))]
    Shape {
        /// The study file.
        file: PathBuf,
        /// Dotted key path of the offending value (empty for the top level).
        key: String,
        /// What was wrong and what was expected, as the deserialiser says it.
        message: String,
    },
    /// A key holds a value that has the right type but cannot be used.
    #[error("{}: {}{problem}", .file.display(), key_prefix(.key))]
    Invalid {
        /// The study file.
        file: PathBuf,
        /// Dotted key path of the offending value (empty for the top level).
        key: String,
        /// What is wrong with it.
        problem: Problem,
    },
    /// A sweep names an axis that is not a numeric parameter of the study.
    #[error("{}: {key}: `{axis}` is not a parameter that can be swept: {valid}", .file.display())]
    UnknownAxis {
        /// The study file.
        file: PathBuf,
        /// Key path of the axis, e.g. `sweep[0].grid.vehicle.k_tx`.
        key: String,
        /// The axis path as written.
        axis: String,
        /// What to use instead: `did you mean ...? Otherwise use one of ...` or `use one of ...`,
        /// the axis paths of this study most relevant to `axis` ([`crate::definition::path`]).
        valid: String,
    },
    /// The axes of a `zip` do not all have the same number of values.
    #[error("{}: {key}: zipped axes must have the same number of values, but `{first}` has {first_len} and `{other}` has {other_len}", .file.display())]
    ZipLengths {
        /// The study file.
        file: PathBuf,
        /// Key path of the zip, e.g. `sweep[0].zip`.
        key: String,
        /// The first axis of the zip.
        first: String,
        /// Its number of values.
        first_len: usize,
        /// The first axis whose length differs.
        other: String,
        /// Its number of values.
        other_len: usize,
    },
    /// The vehicle preset does not exist.
    #[error("{}: vehicle.preset: unknown vehicle preset `{preset}`: use one of {valid}", .file.display())]
    UnknownPreset {
        /// The study file.
        file: PathBuf,
        /// The preset name as written.
        preset: String,
        /// The presets that exist, comma separated.
        valid: String,
    },
    /// One expanded run has a non-physical value.
    #[error("{}: run {run_id}: {key} ({origin}): {source}", .file.display())]
    InvalidRun {
        /// The study file.
        file: PathBuf,
        /// Index of the run in expansion order.
        run_id: u64,
        /// Key path of the offending value, e.g. `speed_kmh` or `road.left.wavelength_m`.
        key: String,
        /// Where the value came from: `from sweep[0].grid` or `from the base study`.
        origin: String,
        /// The core's verdict, which names the parameter, its value and the admissible range
        /// (boxed to keep the error small).
        source: Box<ParamError>,
    },
    /// The data file of a measured road cannot be used.
    #[error("{}: {key}: {}: {problem}", .file.display(), .data_file.display())]
    Data {
        /// The study file.
        file: PathBuf,
        /// Key path of the file name, e.g. `road.file` or `road.parts[0].file`.
        key: String,
        /// The data file, as resolved against the study file's directory.
        data_file: PathBuf,
        /// What is wrong with it (boxed to keep the error small).
        problem: Box<DataProblem>,
    },
    /// A run id beyond the end of the study was asked for.
    #[error("{}: run {run_id} does not exist: the study has {run_count} runs (ids 0 to {})", .file.display(), .run_count.saturating_sub(1))]
    NoSuchRun {
        /// The study file.
        file: PathBuf,
        /// The id that was asked for.
        run_id: u64,
        /// Number of runs of the study.
        run_count: u64,
    },
    /// The vehicle file named by `vehicle.file` (or given to `vehicle show`, when `file` is
    /// the vehicle file itself) cannot be read.
    #[error("{}", vehicle_read(.file, .vehicle, .source))]
    VehicleRead {
        /// The study file (the vehicle file itself when it was given directly).
        file: PathBuf,
        /// The vehicle file, as resolved against the study file's directory.
        vehicle: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A `--set PATH=VALUE` option cannot be applied to the study document.
    #[error("{}: --set {option}: {message}", .file.display())]
    BadOverride {
        /// The study file.
        file: PathBuf,
        /// The option as given, `PATH=VALUE`.
        option: String,
        /// What is wrong and what to do.
        message: String,
    },
    /// The study is invalid at a key that a `--set` option gave.
    #[error("{source} (the value comes from the option --set {option})")]
    FromOverride {
        /// The option as given, `PATH=VALUE`.
        option: String,
        /// The error at the key it set.
        source: Box<StudyError>,
    },
}

impl StudyError {
    /// The dotted key path the error is about, if it names one.
    pub fn key(&self) -> Option<&str> {
        match self {
            StudyError::Shape { key, .. }
            | StudyError::Invalid { key, .. }
            | StudyError::UnknownAxis { key, .. }
            | StudyError::ZipLengths { key, .. }
            | StudyError::InvalidRun { key, .. }
            | StudyError::Data { key, .. } => Some(key),
            StudyError::UnknownPreset { .. } => Some("vehicle.preset"),
            StudyError::FromOverride { source, .. } => source.key(),
            _ => None,
        }
    }
}

/// The message of [`StudyError::VehicleRead`]: a vehicle file named by a study, or one given
/// directly (`file == vehicle`), which has no study to be relative to.
fn vehicle_read(
    file: &std::path::Path,
    vehicle: &std::path::Path,
    source: &std::io::Error,
) -> String {
    if file == vehicle {
        format!(
            "{}: cannot read the vehicle file: {source}; give the path of a vehicle file (JSON or TOML) or a preset name ({})",
            vehicle.display(),
            ridesweep_core::Vehicle::PRESETS.join(", ")
        )
    } else {
        format!(
            "{}: vehicle.file: cannot read the vehicle file {}: {source}; give a path relative to the study file",
            file.display(),
            vehicle.display()
        )
    }
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}

/// What is wrong with a value that has the right type.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Problem {
    /// A vehicle without a preset lacks parameters.
    #[error(
        "no `preset` and no value for {missing}: give a preset (one of {presets}) or every parameter"
    )]
    IncompleteVehicle {
        /// The missing symbols, comma separated.
        missing: String,
        /// The presets that exist, comma separated.
        presets: String,
    },
    /// A vehicle file names another vehicle file.
    #[error("a vehicle file cannot name another one: put its keys here")]
    NestedVehicleFile,
    /// Two keys that say the same thing are both given.
    #[error("both `{first}` and `{second}` are given: keep only one of them")]
    BothGiven {
        /// One key.
        first: &'static str,
        /// The other key.
        second: &'static str,
    },
    /// Neither of two alternative keys is given.
    #[error("missing: give `{first}` or `{second}`")]
    NeitherGiven {
        /// One key.
        first: &'static str,
        /// The other key.
        second: &'static str,
    },
    /// A road setting is given for neither both tracks nor each track.
    #[error(
        "missing: give `{road}.{field}` for both tracks, or `{road}.left.{field}` and `{road}.right.{field}`"
    )]
    MissingTrackField {
        /// Key path of the road object, e.g. `road` or `road.parts[1]`.
        road: String,
        /// The field, e.g. `amplitude_m`.
        field: &'static str,
    },
    /// A road object lacks a key its kind needs.
    #[error("missing: a `{kind}` road needs `{key}`")]
    MissingRoadKey {
        /// The road kind.
        kind: &'static str,
        /// The key it needs.
        key: &'static str,
    },
    /// A key that the road object's kind does not take.
    #[error("`{key}` is not a setting of a `{kind}` road: use {allowed}")]
    NotForKind {
        /// The key as written.
        key: &'static str,
        /// The road kind.
        kind: &'static str,
        /// The keys this kind takes, comma separated.
        allowed: String,
    },
    /// A setting of correlated random tracks given for other tracks.
    #[error(
        "`{key}` applies to correlated tracks only: set `tracks` to \"correlated\" or remove it"
    )]
    OnlyCorrelated {
        /// The key.
        key: &'static str,
    },
    /// A `sum` road without parts.
    #[error("a `sum` road needs at least one road object in `parts`")]
    NoParts,
    /// Sums nested deeper, or with more parts, than their settings can be addressed.
    #[error("sums nest at most {max_depth} deep with at most 256 parts each: flatten the sum")]
    SumTooLarge {
        /// The deepest nesting.
        max_depth: usize,
    },
    /// An axis has an empty list of values.
    #[error("no values: give at least one")]
    NoValues,
    /// Texts for a numeric axis.
    #[error(
        "\"{text}\" is text, but this axis takes numbers: give a list of numbers or a linspace, range or logspace"
    )]
    TextForNumber {
        /// The first text of the list.
        text: String,
    },
    /// Numbers for a text-valued axis.
    #[error("`{axis}` takes text, not numbers: give a list of {choices}")]
    NumberForText {
        /// The axis path.
        axis: String,
        /// The values it takes, e.g. `"A", "B", ...`.
        choices: String,
    },
    /// A text that is not one of the values of a text-valued axis.
    #[error("\"{text}\" is not a value of `{axis}`: use one of {choices}")]
    UnknownText {
        /// The text given.
        text: String,
        /// The axis path.
        axis: String,
        /// The values it takes.
        choices: String,
    },
    /// A text-valued axis in a sampled or centered design.
    #[error(
        "`{axis}` takes text: sample and centered designs vary numbers only, sweep it in a grid or zip"
    )]
    TextInDesign {
        /// The axis path.
        axis: String,
    },
    /// A linked axis mixing text-valued and numeric paths.
    #[error("`{axis}` takes {kind} and `{other}` does not: link paths of the same kind")]
    MixedLink {
        /// The first path.
        axis: String,
        /// `text` or `numbers`.
        kind: &'static str,
        /// The path of the other kind.
        other: String,
    },
    /// `linspace` or `logspace` with `n = 0`.
    #[error("`{form}` needs n >= 1 values, got {n}")]
    ZeroCount {
        /// `linspace` or `logspace`.
        form: &'static str,
        /// The count that was given.
        n: u64,
    },
    /// A `range` whose step is zero or points away from its stop.
    #[error(
        "range [{}, {}, {}] is empty or endless: give a non-zero step that goes from start towards stop",
        Shown(*start), Shown(*stop), Shown(*step)
    )]
    BadRange {
        /// Start value.
        start: f64,
        /// Stop value.
        stop: f64,
        /// Step.
        step: f64,
    },
    /// A `logspace` with a non-positive end.
    #[error(
        "logspace [{start}, {stop}, {count}] needs start and stop greater than zero (they are values, not exponents)"
    )]
    BadLogspace {
        /// Start value.
        start: f64,
        /// Stop value.
        stop: f64,
        /// Number of values.
        count: u64,
    },
    /// An axis or a sample would have more values than the study layer accepts.
    #[error(
        "{} values is more than the limit of {max}: use a coarser step or split the study",
        Count(*count)
    )]
    TooManyValues {
        /// How many values were asked for.
        count: u64,
        /// The limit.
        max: u64,
    },
    /// The study expands to more runs than the study layer accepts.
    #[error("the study expands to more than {max} runs: use coarser sweeps or split the study")]
    TooManyRuns {
        /// The limit.
        max: u64,
    },
    /// A `critical_speed` block that also sweeps the speed.
    #[error("a critical_speed block searches the speed itself: remove `{axis}` from its axes")]
    CriticalSpeedSwept {
        /// The speed axis found.
        axis: String,
    },
    /// A `critical_speed` block with an unusable range of speeds.
    #[error(
        "[{}, {}] is not a range of speeds to search: expected 0.001 <= speed_kmh[0] < speed_kmh[1] <= 500 km/h",
        Shown(*lo), Shown(*hi)
    )]
    CriticalSpeedRange {
        /// Lower end [km/h].
        lo: f64,
        /// Upper end [km/h].
        hi: f64,
    },
    /// A `critical_speed` tolerance not below the width of the searched interval.
    #[error(
        "tolerance_kmh {} is not below the search interval speed_kmh[1] - speed_kmh[0] = {} km/h: give a tolerance below {} km/h or widen speed_kmh",
        ridesweep_core::error::Shown(*tolerance),
        ridesweep_core::error::Shown(*width),
        ridesweep_core::error::Shown(*width)
    )]
    CriticalTolerance {
        /// Tolerance given [km/h].
        tolerance: f64,
        /// `hi - lo` [km/h].
        width: f64,
    },
    /// A sweep block with neither `grid`, `zip` nor `sample`.
    #[error("empty sweep block: give `grid`, `zip`, `sample` or `centered`")]
    EmptyBlock,
    /// A `grid`, `zip` or `sample.ranges` without any axis.
    #[error("no axes: give at least one axis path with its values, or leave `{section}` out")]
    NoAxes {
        /// `grid`, `zip` or `sample.ranges`.
        section: &'static str,
    },
    /// A `centered` block whose `center` names no parameter (it cannot be left out).
    #[error(
        "no parameters: give at least one parameter with its centre value, e.g. `\"center\": {{\"vehicle.k_tf\": 250000}}` (each is varied around it, the others held)"
    )]
    NoCenter,
    /// The same axis appears twice in one block.
    #[error("`{axis}` is swept twice in this block (also in `{other}`): sweep it once")]
    DuplicateAxis {
        /// The axis path.
        axis: String,
        /// The other section of the block that sweeps it.
        other: String,
    },
    /// Two axes of one block set the same quantity (`speed_kmh` and `speed_m_s`, or `start_s`
    /// and `start_m` of one track).
    #[error("`{axis}` and `{other}` set the same quantity: sweep only one of them in a block")]
    ConflictingAxes {
        /// One axis path.
        axis: String,
        /// The other.
        other: String,
    },
    /// A sample range `[lo, hi]` that is empty.
    #[error("sample range [{lo}, {hi}] is empty: give [lo, hi] with lo < hi")]
    BadSampleRange {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A sample with `n = 0` (or a Morris sample with `trajectories = 0`).
    #[error("a sample needs {what}, got 0: give at least 1")]
    ZeroSample {
        /// What it needs: `n >= 1 points` or `trajectories >= 1`.
        what: &'static str,
    },
    /// A sample lacks a key its method needs.
    #[error("missing: a `{method}` sample needs `{key}`")]
    MissingSampleKey {
        /// The method.
        method: &'static str,
        /// The key it needs.
        key: &'static str,
    },
    /// A key that the sample's method does not take.
    #[error("`{key}` is not a setting of a `{method}` sample: use {allowed}")]
    NotForMethod {
        /// The key.
        key: &'static str,
        /// The method.
        method: &'static str,
        /// The keys this method takes, comma separated.
        allowed: &'static str,
    },
    /// A sensitivity design shares its block with a grid or a zip.
    #[error(
        "a `{method}` sample is the whole block (its rows are the design): move `grid` and `zip` to a block of their own"
    )]
    DesignNotAlone {
        /// The method.
        method: &'static str,
    },
    /// A `centered` block with a zero (or non-finite) centre, which has no relative step.
    #[error(
        "centre {value} of `{axis}` has no relative step (step = step_fraction * |center|): give a centre away from zero, or sweep `{axis}` with a grid"
    )]
    ZeroCenter {
        /// The axis path.
        axis: String,
        /// The centre given.
        value: f64,
    },
    /// A `centered` block with `steps` out of range.
    #[error(
        "centered steps must be 1 to {max}, got {steps}: give the steps on each side of the centre"
    )]
    BadCenteredSteps {
        /// The steps given.
        steps: u64,
        /// The most allowed.
        max: u64,
    },
    /// A `centered` block with a step fraction outside `(0, 1]`.
    #[error(
        "centered step_fraction must be in (0, 1], got {fraction}: give e.g. 0.05 for steps of 5 % of the centre"
    )]
    BadStepFraction {
        /// The fraction given.
        fraction: f64,
    },
    /// A `centered` step so small that the runs' values round to the centre (or to values
    /// that are not the centre plus the step).
    #[error(
        "centre {} of `{axis}` ± step_fraction {} · |centre| rounds to values that are not the centre ± the step (to 1 part in 10^6), so its slopes would be 0 or rounding noise: give a step_fraction of at least 1e-9",
        ridesweep_core::error::Shown(*center),
        ridesweep_core::error::Shown(*fraction)
    )]
    StepBelowRounding {
        /// The axis path.
        axis: String,
        /// Its centre.
        center: f64,
        /// The step fraction given.
        fraction: f64,
    },
    /// A `centered` block beside a `critical_speed` search.
    #[error(
        "a `centered` block is the whole block (its rows are the design), and a critical_speed block searches instead of running its rows: move `centered` to a block of its own"
    )]
    CenteredWithCriticalSpeed,
    /// A whole number past its largest value, as written (before any rounding to f64).
    #[error("{value} is out of range: expected {expected}")]
    WholeOutOfRange {
        /// The integer as written.
        value: u64,
        /// The range, in words.
        expected: &'static str,
    },
    /// A `centered` block beside a grid, zip or sample.
    #[error(
        "a `centered` block is the whole block (its rows are the design): move `grid`, `zip` and `sample` to a block of their own"
    )]
    CenteredNotAlone,
    /// Morris levels that are odd or below 2.
    #[error("morris levels must be even and at least 2, got {levels}: use 4, 6 or 8")]
    BadLevels {
        /// The levels given.
        levels: u64,
    },
    /// A Sobol' design with more parameters than the direction table covers.
    #[error("a sobol sample takes at most {max} ranges, got {count}: screen with morris first")]
    TooManyParameters {
        /// Ranges given.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A vehicle parameter the model cannot use (a vehicle file given directly: no run).
    #[error("{0}")]
    Parameter(ParamError),
    /// A number outside its documented range (README, "Limits").
    #[error("{} is out of range: expected {expected}", ridesweep_core::error::Shown(*value))]
    OutOfRange {
        /// The value as read.
        value: f64,
        /// The range, in words.
        expected: &'static str,
    },
    /// A sample range `[lo, hi]` with an end outside the range of its axis.
    #[error(
        "sample range [{lo}, {hi}]: `{name}` = {value} is outside its range: expected {expected}"
    )]
    SampleRangeOutside {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
        /// The parameter.
        name: &'static str,
        /// The end that is outside.
        value: f64,
        /// The parameter's range, in words.
        expected: &'static str,
    },
}

/// What is wrong with the data file of a measured road.
#[derive(Debug, Error)]
pub enum DataProblem {
    /// The file could not be read.
    #[error("cannot read the data file: {0}")]
    Read(std::io::Error),
    /// The extension names no format that is read.
    #[error(
        "cannot tell the format from the extension `{extension}`: name the file .csv, .parquet or .pq"
    )]
    Format {
        /// The extension, lower case (empty when there is none).
        extension: String,
    },
    /// A CSV file that is not UTF-8.
    #[error("not UTF-8 text after byte {offset}: save the CSV file as UTF-8")]
    Text {
        /// Bytes of valid text before the problem.
        offset: usize,
    },
    /// A CSV file with no header line.
    #[error("no header line: start the file with `x_m,z_left_m,z_right_m`")]
    NoHeader,
    /// A CSV header that does not name the three columns.
    #[error(
        "line {line}: header `{found}`: expected the columns x_m, z_left_m and z_right_m (in any order)"
    )]
    Header {
        /// Line of the header, from 1.
        line: usize,
        /// The header as found.
        found: String,
    },
    /// A CSV line with another number of fields than three.
    #[error("line {line}: {count} fields: expected 3 (x_m, z_left_m, z_right_m)")]
    Fields {
        /// Line, from 1.
        line: usize,
        /// Fields found.
        count: usize,
    },
    /// A CSV field that is not a number.
    #[error("line {line}: `{column}` = `{text}` is not a number")]
    Number {
        /// Line, from 1.
        line: usize,
        /// The column.
        column: &'static str,
        /// The field as written.
        text: String,
    },
    /// The Parquet file could not be read.
    #[error("cannot read it as Parquet: {message}")]
    Parquet {
        /// What the Parquet reader said.
        message: String,
    },
    /// A Parquet file without one of the columns.
    #[error("no column `{column}`: give the columns x_m, z_left_m and z_right_m")]
    MissingColumn {
        /// The missing column.
        column: &'static str,
    },
    /// A Parquet column that does not hold floating-point numbers.
    #[error("column `{column}` has type {found}: store it as Float64 (or Float32)")]
    ColumnType {
        /// The column.
        column: &'static str,
        /// Its Arrow type.
        found: String,
    },
    /// A null in a Parquet column.
    #[error("row {row}: `{column}` is null: every sample needs a value")]
    Null {
        /// Row, from 1.
        row: usize,
        /// The column.
        column: &'static str,
    },
    /// Fewer than two samples.
    #[error("{count} sample{}: give at least two", if *.count == 1 { "" } else { "s" })]
    TooFew {
        /// Samples found.
        count: usize,
    },
    /// A sample that the profile cannot take (non-finite, out of order).
    #[error("{at}: {message}")]
    Samples {
        /// `line L` (CSV) or `row R` (Parquet).
        at: String,
        /// What is wrong.
        message: String,
    },
}
