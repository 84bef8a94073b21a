//! Axis paths and the expansion of sweep blocks into runs by index, without materialising them.
//!
//! The runs of a block nest as sample (outermost), zip, grid (innermost). With `G` grid points
//! (the product of the grid axis lengths, the last axis varying fastest) and `Z` zip rows, the
//! local index `l` of a run within its block decomposes as
//! `l = (s * Z + z) * G + g`: sample point `s`, zip row `z`, grid point `g`.

use std::path::Path;

use ridesweep_core::Vehicle;

use crate::error::{Problem, StudyError};
use crate::file::BlockFile;
use crate::sample::Design;
use crate::spec::MAX_RUNS;
use crate::values::Values;

/// Which level of a road object a setting belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// The top of the road object: both tracks.
    Both = 0,
    /// `left`.
    Left = 1,
    /// `right`.
    Right = 2,
}

impl Level {
    fn suffix(self) -> &'static str {
        match self {
            Level::Both => ".",
            Level::Left => ".left.",
            Level::Right => ".right.",
        }
    }
}

/// A numeric road setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Field {
    Amplitude,
    Wavelength,
    Height,
    Length,
    Depth,
    StartS,
    StartM,
    GdN0,
    Exponent,
    BandLo,
    BandHi,
    Harmonics,
    Seed,
    TrackWidth,
}

impl Field {
    pub(crate) const COUNT: usize = 14;

    pub(crate) const ALL: [Field; Field::COUNT] = [
        Field::Amplitude,
        Field::Wavelength,
        Field::Height,
        Field::Length,
        Field::Depth,
        Field::StartS,
        Field::StartM,
        Field::GdN0,
        Field::Exponent,
        Field::BandLo,
        Field::BandHi,
        Field::Harmonics,
        Field::Seed,
        Field::TrackWidth,
    ];

    /// The last part of the axis path, e.g. `amplitude_m` or `band_cycles_per_m[1]`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Field::Amplitude => "amplitude_m",
            Field::Wavelength => "wavelength_m",
            Field::Height => "height_m",
            Field::Length => "length_m",
            Field::Depth => "depth_m",
            Field::StartS => "start_s",
            Field::StartM => "start_m",
            Field::GdN0 => "gd_n0_m3",
            Field::Exponent => "exponent",
            Field::BandLo => "band_cycles_per_m[0]",
            Field::BandHi => "band_cycles_per_m[1]",
            Field::Harmonics => "harmonics",
            Field::Seed => "seed",
            Field::TrackWidth => "track_width_m",
        }
    }

    /// The key of the road object that holds the field (`band_cycles_per_m` for both ends of
    /// the band).
    pub(crate) fn key(self) -> &'static str {
        match self {
            Field::BandLo | Field::BandHi => "band_cycles_per_m",
            f => f.name(),
        }
    }

    /// The field named `name` (as the core's errors name it), if any.
    pub(crate) fn named(name: &str) -> Option<Field> {
        Field::ALL.into_iter().find(|f| f.name() == name)
    }

    fn unit(self) -> &'static str {
        match self {
            Field::StartS => "s",
            Field::GdN0 => "m^3",
            Field::BandLo | Field::BandHi => "cycles/m",
            Field::Exponent | Field::Harmonics | Field::Seed => "1",
            _ => "m",
        }
    }
}

/// Deepest nesting of `sum` road objects whose parts can be swept.
pub(crate) const MAX_DEPTH: usize = 4;

/// Where in the road a numeric setting sits: the chain of `parts` indices from `road` down
/// to a road object, the level (both tracks, left, right) and the field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RoadAt {
    parts: [u8; MAX_DEPTH],
    depth: u8,
    pub(crate) level: Level,
    pub(crate) field: Field,
}

impl RoadAt {
    /// A setting of the top road object.
    pub(crate) fn top(level: Level, field: Field) -> Self {
        Self {
            parts: [0; MAX_DEPTH],
            depth: 0,
            level,
            field,
        }
    }

    /// A setting of the road object at `chain` (indices of `parts` from the top); `None` when
    /// the chain is deeper than [`MAX_DEPTH`] or an index exceeds 255.
    pub(crate) fn at(chain: &[usize], level: Level, field: Field) -> Option<Self> {
        if chain.len() > MAX_DEPTH {
            return None;
        }
        let mut parts = [0u8; MAX_DEPTH];
        for (p, &i) in parts.iter_mut().zip(chain) {
            *p = u8::try_from(i).ok()?;
        }
        Some(Self {
            parts,
            depth: chain.len() as u8,
            level,
            field,
        })
    }

    /// The `parts` indices from the top road object down to this one.
    pub(crate) fn chain(&self) -> &[u8] {
        &self.parts[..self.depth as usize]
    }

    /// The same place with another level and field.
    pub(crate) fn with(self, level: Level, field: Field) -> Self {
        Self {
            level,
            field,
            ..self
        }
    }
}

/// The key path of the road object at `chain`: `road`, `road.parts[1]`, ...
pub(crate) fn road_path(chain: &[u8]) -> String {
    let mut path = String::from("road");
    for i in chain {
        path.push_str(&format!(".parts[{i}]"));
    }
    path
}

/// What an axis path sets in the study document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Target {
    SpeedKmh,
    SpeedMS,
    TMax,
    Road(RoadAt),
    /// A vehicle parameter, by its (static) symbol.
    Vehicle(&'static str),
    /// `tyre.length_m`, the contact length of a `moving_average` tyre envelope.
    TyreLength,
    /// A solver setting (`solver.step_s`, ...).
    Solver(SolverKey),
}

/// A key of the study's `solver` object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum SolverKey {
    StepS,
    Nodes,
    PointsPerWavelength,
}

impl SolverKey {
    pub(crate) const ALL: [SolverKey; 3] = [
        SolverKey::StepS,
        SolverKey::Nodes,
        SolverKey::PointsPerWavelength,
    ];

    pub(crate) fn key(self) -> &'static str {
        match self {
            SolverKey::StepS => "step_s",
            SolverKey::Nodes => "nodes",
            SolverKey::PointsPerWavelength => "points_per_wavelength",
        }
    }
}

impl Target {
    /// The target of an axis path, `None` for a path that is not a numeric parameter of any
    /// study (whether it is one of a given study is [`Block::build`]'s check).
    pub(crate) fn parse(path: &str) -> Option<Target> {
        match path {
            "speed_kmh" => return Some(Target::SpeedKmh),
            "speed_m_s" => return Some(Target::SpeedMS),
            "t_max_s" => return Some(Target::TMax),
            "tyre.length_m" => return Some(Target::TyreLength),
            _ => {}
        }
        if let Some(name) = path.strip_prefix("vehicle.") {
            return Vehicle::parameter_names()
                .find(|n| *n == name)
                .map(Target::Vehicle);
        }
        if let Some(name) = path.strip_prefix("solver.") {
            return SolverKey::ALL
                .into_iter()
                .find(|k| k.key() == name)
                .map(Target::Solver);
        }
        let mut rest = path.strip_prefix("road.")?;
        let mut chain = Vec::new();
        while let Some(after) = rest.strip_prefix("parts[") {
            let (index, tail) = after.split_once("].")?;
            if index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            chain.push(index.parse::<usize>().ok()?);
            rest = tail;
        }
        let (level, field) = if let Some(f) = rest.strip_prefix("left.") {
            (Level::Left, f)
        } else if let Some(f) = rest.strip_prefix("right.") {
            (Level::Right, f)
        } else {
            (Level::Both, rest)
        };
        let field = Field::named(field)?;
        RoadAt::at(&chain, level, field).map(Target::Road)
    }

    /// Every axis path of the top road object and of the rest of the study, in documentation
    /// order (paths into `road.parts[i]` follow the same pattern).
    pub(crate) fn all() -> Vec<Target> {
        let mut all = vec![Target::SpeedKmh, Target::SpeedMS, Target::TMax];
        for level in [Level::Both, Level::Left, Level::Right] {
            all.extend(
                Field::ALL
                    .into_iter()
                    .filter(|f| level == Level::Both || f.per_track())
                    .map(|f| Target::Road(RoadAt::top(level, f))),
            );
        }
        all.extend(Vehicle::parameter_names().map(Target::Vehicle));
        all.push(Target::TyreLength);
        all.extend(SolverKey::ALL.map(Target::Solver));
        all
    }

    /// The paths in `valid` most relevant to a misspelt `path`, comma separated: vehicle
    /// paths for `vehicle.*`, road paths for `road.*`, all of them otherwise.
    pub(crate) fn suggestions(path: &str, valid: &[Target]) -> String {
        let wanted: Vec<String> = valid
            .iter()
            .filter(|t| match t {
                Target::Vehicle(_) => !path.starts_with("road."),
                Target::Road(..) => !path.starts_with("vehicle."),
                _ => !path.starts_with("road.") && !path.starts_with("vehicle."),
            })
            .map(Target::path)
            .collect();
        wanted.join(", ")
    }

    /// The axis path, e.g. `road.left.amplitude_m` or `road.parts[1].height_m`.
    pub(crate) fn path(&self) -> String {
        match *self {
            Target::SpeedKmh => "speed_kmh".into(),
            Target::SpeedMS => "speed_m_s".into(),
            Target::TMax => "t_max_s".into(),
            Target::Road(at) => format!(
                "{}{}{}",
                road_path(at.chain()),
                at.level.suffix(),
                at.field.name()
            ),
            Target::Vehicle(name) => format!("vehicle.{name}"),
            Target::TyreLength => "tyre.length_m".into(),
            Target::Solver(key) => format!("solver.{}", key.key()),
        }
    }

    /// SI unit of the values of this axis (`1` for a dimensionless number).
    pub(crate) fn unit(&self) -> &'static str {
        match *self {
            Target::SpeedKmh => "km/h",
            Target::SpeedMS => "m/s",
            Target::TMax => "s",
            Target::Road(at) => at.field.unit(),
            Target::Vehicle(name) => Vehicle::unit_of(name).unwrap_or(""),
            Target::TyreLength => "m",
            Target::Solver(SolverKey::StepS) => "s",
            Target::Solver(_) => "",
        }
    }

    /// Whether two different targets set the same quantity (and so conflict in one block).
    fn same_quantity(self, other: Target) -> bool {
        use Field::{StartM, StartS};
        match (self, other) {
            (Target::SpeedKmh, Target::SpeedMS) | (Target::SpeedMS, Target::SpeedKmh) => true,
            (Target::Road(a), Target::Road(b)) => {
                matches!((a.field, b.field), (StartS, StartM) | (StartM, StartS))
                    && a.chain() == b.chain()
                    && a.level == b.level
            }
            _ => false,
        }
    }
}

impl Field {
    /// Whether the field may be set per track (under `left` / `right`).
    pub(crate) fn per_track(self) -> bool {
        matches!(
            self,
            Field::Amplitude
                | Field::Wavelength
                | Field::Height
                | Field::Length
                | Field::Depth
                | Field::StartS
                | Field::StartM
        )
    }
}

/// Section of a block that sweeps an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Section {
    Sample,
    Zip,
    Grid,
    Centered,
}

impl Section {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Section::Sample => "sample",
            Section::Zip => "zip",
            Section::Grid => "grid",
            Section::Centered => "centered",
        }
    }
}

/// One swept axis of a block: what it sets and which output column it fills.
#[derive(Debug, Clone)]
pub(crate) struct Slot {
    pub(crate) target: Target,
    pub(crate) column: usize,
    pub(crate) section: Section,
}

/// The output columns: swept axes over all blocks, in first-appearance order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Columns {
    pub(crate) paths: Vec<String>,
    pub(crate) targets: Vec<Target>,
}

impl Columns {
    fn column_of(&mut self, target: Target) -> usize {
        if let Some(i) = self.targets.iter().position(|t| *t == target) {
            return i;
        }
        self.targets.push(target);
        self.paths.push(target.path());
        self.targets.len() - 1
    }
}

/// One expanded sweep block.
#[derive(Debug, Clone)]
pub(crate) struct Block {
    /// Position of the block in `sweep`.
    pub(crate) index: usize,
    sample: Option<(Design, Vec<Slot>)>,
    zip: Vec<(Slot, Vec<f64>)>,
    grid: Vec<(Slot, Vec<f64>)>,
    zip_len: u64,
    grid_count: u64,
    count: u64,
}

impl Block {
    /// Checks and expands block `index` of `sweep`, registering its axes as columns.
    pub(crate) fn build(
        index: usize,
        block: &BlockFile,
        file: &Path,
        columns: &mut Columns,
        valid: &[Target],
    ) -> Result<Block, StudyError> {
        let here = format!("sweep[{index}]");
        let invalid = |key: String, problem: Problem| StudyError::Invalid {
            file: file.to_owned(),
            key,
            problem,
        };
        if block.grid.is_none()
            && block.zip.is_none()
            && block.sample.is_none()
            && block.centered.is_none()
        {
            return Err(invalid(here, Problem::EmptyBlock));
        }
        // A path names a parameter of this study when it parses and this study's road has
        // that setting.
        let target_of = |key: &str, path: &str| {
            Target::parse(path)
                .filter(|t| valid.contains(t))
                .ok_or_else(|| StudyError::UnknownAxis {
                    file: file.to_owned(),
                    key: key.to_owned(),
                    axis: path.to_owned(),
                    valid: Target::suggestions(path, valid),
                })
        };

        // Every swept (key path, target, section), in column order, to check for repeats.
        let mut swept: Vec<(String, Target, Section)> = Vec::new();

        let mut sample_dims = Vec::new();
        if let Some(s) = &block.sample {
            crate::sample::check(s, block.grid.is_some() || block.zip.is_some())
                .map_err(|(key, p)| invalid(format!("{here}.sample{key}"), p))?;
            if s.ranges.0.is_empty() {
                return Err(invalid(
                    format!("{here}.sample.ranges"),
                    Problem::NoAxes {
                        section: "sample.ranges",
                    },
                ));
            }
            for (path, [lo, hi]) in &s.ranges.0 {
                let key = format!("{here}.sample.ranges.{path}");
                let target = target_of(&key, path)?;
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(invalid(key, Problem::BadSampleRange { lo: *lo, hi: *hi }));
                }
                swept.push((key, target, Section::Sample));
                sample_dims.push((path.as_str(), [*lo, *hi]));
            }
        }

        let mut centered_dims = Vec::new();
        if let Some(c) = &block.centered {
            if block.grid.is_some() || block.zip.is_some() || block.sample.is_some() {
                return Err(invalid(
                    format!("{here}.centered"),
                    Problem::CenteredNotAlone,
                ));
            }
            crate::centered::check(c)
                .map_err(|(key, p)| invalid(format!("{here}.centered{key}"), p))?;
            for (path, v) in &c.center.0 {
                let key = format!("{here}.centered.center.{path}");
                let target = target_of(&key, path)?;
                swept.push((key, target, Section::Centered));
                centered_dims.push((path.as_str(), [*v, *v]));
            }
        }

        let expand_axes = |section: Section,
                           axes: &[(String, Values)],
                           swept: &mut Vec<(String, Target, Section)>| {
            let mut out = Vec::with_capacity(axes.len());
            if axes.is_empty() {
                return Err(invalid(
                    format!("{here}.{}", section.name()),
                    Problem::NoAxes {
                        section: section.name(),
                    },
                ));
            }
            for (path, values) in axes {
                let key = format!("{here}.{}.{path}", section.name());
                let target = target_of(&key, path)?;
                let values = values.expand().map_err(|p| invalid(key.clone(), p))?;
                swept.push((key, target, section));
                out.push((target, values));
            }
            Ok(out)
        };
        let zip = match &block.zip {
            Some(z) => expand_axes(Section::Zip, &z.0, &mut swept)?,
            None => Vec::new(),
        };
        let grid = match &block.grid {
            Some(g) => expand_axes(Section::Grid, &g.0, &mut swept)?,
            None => Vec::new(),
        };

        for (i, (key, target, _)) in swept.iter().enumerate() {
            for (_, earlier, earlier_section) in &swept[..i] {
                if earlier == target {
                    let problem = Problem::DuplicateAxis {
                        axis: target.path(),
                        other: format!("{here}.{}", earlier_section.name()),
                    };
                    return Err(invalid(key.clone(), problem));
                }
                if target.same_quantity(*earlier) {
                    let problem = Problem::ConflictingAxes {
                        axis: target.path(),
                        other: earlier.path(),
                    };
                    return Err(invalid(key.clone(), problem));
                }
            }
        }

        if let Some((first, first_values)) = zip.first() {
            let zip_axes = &block.zip.as_ref().expect("zip present").0;
            for ((path, _), (_, values)) in zip_axes.iter().zip(&zip).skip(1) {
                if values.len() != first_values.len() {
                    return Err(StudyError::ZipLengths {
                        file: file.to_owned(),
                        key: format!("{here}.zip"),
                        first: first.path(),
                        first_len: first_values.len(),
                        other: path.clone(),
                        other_len: values.len(),
                    });
                }
            }
        }

        let mut slot = |target: Target, section: Section| Slot {
            target,
            column: columns.column_of(target),
            section,
        };
        let sample = block.sample.as_ref().map(|s| {
            let slots = sample_dims
                .iter()
                .map(|(path, _)| slot(Target::parse(path).expect("checked above"), Section::Sample))
                .collect();
            (Design::of(s, &sample_dims), slots)
        });
        let sample = sample.or_else(|| {
            let c = block.centered.as_ref()?;
            let slots = centered_dims
                .iter()
                .map(|(path, _)| {
                    slot(
                        Target::parse(path).expect("checked above"),
                        Section::Centered,
                    )
                })
                .collect();
            let design = crate::centered::Centered::of(c);
            Some((
                Design::structured(crate::sample::Structured::Centered(design), &centered_dims),
                slots,
            ))
        });
        let zip: Vec<(Slot, Vec<f64>)> = zip
            .into_iter()
            .map(|(t, v)| (slot(t, Section::Zip), v))
            .collect();
        let grid: Vec<(Slot, Vec<f64>)> = grid
            .into_iter()
            .map(|(t, v)| (slot(t, Section::Grid), v))
            .collect();

        let zip_len = zip.first().map_or(1, |(_, v)| v.len() as u64);
        let too_many = || invalid(here.clone(), Problem::TooManyRuns { max: MAX_RUNS });
        let mut grid_count: u64 = 1;
        for (_, v) in &grid {
            grid_count = grid_count
                .checked_mul(v.len() as u64)
                .filter(|&c| c <= MAX_RUNS)
                .ok_or_else(too_many)?;
        }
        let sample_n = sample.as_ref().map_or(1, |(d, _)| d.len());
        let count = sample_n
            .checked_mul(zip_len)
            .and_then(|c| c.checked_mul(grid_count))
            .filter(|&c| c <= MAX_RUNS)
            .ok_or_else(too_many)?;
        Ok(Block {
            index,
            sample,
            zip,
            grid,
            zip_len,
            grid_count,
            count,
        })
    }

    /// Number of runs of the block.
    pub(crate) fn count(&self) -> u64 {
        self.count
    }

    /// Calls `f` with every swept axis of run `local` (`< count`) of the block and its value.
    pub(crate) fn for_each_value(&self, local: u64, mut f: impl FnMut(&Slot, f64)) {
        debug_assert!(local < self.count);
        let mut g = local % self.grid_count;
        let rest = local / self.grid_count;
        for (slot, values) in self.grid.iter().rev() {
            let len = values.len() as u64;
            f(slot, values[(g % len) as usize]);
            g /= len;
        }
        let z = (rest % self.zip_len) as usize;
        for (slot, values) in &self.zip {
            f(slot, values[z]);
        }
        if let Some((design, slots)) = &self.sample {
            let s = rest / self.zip_len;
            for (k, slot) in slots.iter().enumerate() {
                f(slot, design.value(k, s));
            }
        }
    }

    /// The sample design of the block and the axis path of each of its dimensions.
    pub(crate) fn design(&self) -> Option<(&Design, Vec<String>)> {
        self.sample
            .as_ref()
            .map(|(d, slots)| (d, slots.iter().map(|s| s.target.path()).collect()))
    }

    /// The section of this block that sweeps `target`, if any.
    pub(crate) fn section_of(&self, target: Target) -> Option<Section> {
        let sample = self.sample.iter().flat_map(|(_, slots)| slots.iter());
        let fixed = self.zip.iter().chain(&self.grid).map(|(s, _)| s);
        sample
            .chain(fixed)
            .find(|s| s.target == target)
            .map(|s| s.section)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_target_round_trips_through_its_path() {
        for t in Target::all() {
            assert_eq!(Target::parse(&t.path()), Some(t), "{}", t.path());
        }
        assert_eq!(Target::all().len(), 3 + 14 + 2 * 7 + 19 + 1 + 3);
        for bad in [
            "vehicle.k_tx",
            "road.kind",
            "road.middle.amplitude_m",
            "speed",
            "vehicle.preset",
            "name",
            "",
            "road.parts[].height_m",
            "road.parts[x].height_m",
            "road.parts[1]height_m",
            "road.parts[300].height_m",
            "road.parts[0].parts[0].parts[0].parts[0].parts[0].height_m",
            "road.band_cycles_per_m",
            "road.band_cycles_per_m[2]",
            "road.left.parts[0].height_m",
        ] {
            assert_eq!(Target::parse(bad), None, "{bad}");
        }
        for path in [
            "road.parts[1].height_m",
            "road.parts[0].left.start_s",
            "road.parts[2].parts[0].seed",
            "road.band_cycles_per_m[1]",
        ] {
            let t = Target::parse(path).unwrap();
            assert_eq!(t.path(), path);
        }
        let Some(Target::Road(at)) = Target::parse("road.parts[2].parts[0].right.depth_m") else {
            panic!()
        };
        assert_eq!(
            (at.chain(), at.level, at.field),
            (&[2, 0][..], Level::Right, Field::Depth)
        );
        assert_eq!(
            Target::parse("road.band_cycles_per_m[0]").unwrap().unit(),
            "cycles/m"
        );
        assert_eq!(Target::parse("road.seed").unwrap().unit(), "1");
    }

    #[test]
    fn suggestions_stay_on_topic() {
        let all = Target::all();
        let v = Target::suggestions("vehicle.k_tx", &all);
        assert!(
            v.contains("vehicle.k_tf") && !v.contains("road.") && !v.contains("speed_kmh"),
            "{v}"
        );
        let r = Target::suggestions("road.amplitude", &all);
        assert!(
            r.contains("road.left.start_s") && !r.contains("vehicle."),
            "{r}"
        );
        let every = Target::suggestions("speed", &all);
        assert!(
            every.contains("speed_kmh")
                && every.contains("vehicle.c")
                && every.contains("road.start_m"),
            "{every}"
        );
    }

    fn block(json: &str) -> (Result<Block, StudyError>, Columns) {
        let file: BlockFile = serde_json::from_str(json).unwrap();
        let mut columns = Columns::default();
        (
            Block::build(0, &file, Path::new("x.json"), &mut columns, &Target::all()),
            columns,
        )
    }

    fn values_of(b: &Block, columns: &Columns, local: u64) -> Vec<f64> {
        let mut out = vec![f64::NAN; columns.paths.len()];
        b.for_each_value(local, |slot, v| out[slot.column] = v);
        out
    }

    #[test]
    fn grid_varies_its_last_axis_fastest() {
        let (b, c) = block(r#"{"grid": {"speed_kmh": [1, 2], "road.amplitude_m": [10, 20, 30]}}"#);
        let b = b.unwrap();
        assert_eq!(c.paths, ["speed_kmh", "road.amplitude_m"]);
        assert_eq!(b.count(), 6);
        let rows: Vec<Vec<f64>> = (0..6).map(|i| values_of(&b, &c, i)).collect();
        let want = [
            [1., 10.],
            [1., 20.],
            [1., 30.],
            [2., 10.],
            [2., 20.],
            [2., 30.],
        ];
        assert_eq!(rows, want.map(|r| r.to_vec()));
    }

    #[test]
    fn zip_takes_rows_and_crosses_them_with_the_grid() {
        let (b, c) = block(r#"{"zip": {"vehicle.k_tf": [1, 2, 3], "vehicle.c_tf": [4, 5, 6]}}"#);
        let b = b.unwrap();
        assert_eq!(b.count(), 3);
        assert_eq!(values_of(&b, &c, 1), [2., 5.]);

        let (b, c) = block(
            r#"{"grid": {"speed_kmh": [40, 50]}, "zip": {"vehicle.k_tf": [1, 2, 3], "vehicle.c_tf": [4, 5, 6]}}"#,
        );
        let b = b.unwrap();
        assert_eq!(c.paths, ["vehicle.k_tf", "vehicle.c_tf", "speed_kmh"]);
        assert_eq!(b.count(), 6);
        let rows: Vec<Vec<f64>> = (0..6).map(|i| values_of(&b, &c, i)).collect();
        let want = [
            [1., 4., 40.],
            [1., 4., 50.],
            [2., 5., 40.],
            [2., 5., 50.],
            [3., 6., 40.],
            [3., 6., 50.],
        ];
        assert_eq!(rows, want.map(|r| r.to_vec()));
    }

    #[test]
    fn sample_is_the_outermost_loop() {
        let (b, c) = block(
            r#"{"sample": {"n": 3, "method": "lhs", "seed": 1, "ranges": {"t_max_s": [1, 2]}}, "grid": {"speed_kmh": [40, 50]}}"#,
        );
        let b = b.unwrap();
        assert_eq!(c.paths, ["t_max_s", "speed_kmh"]);
        assert_eq!(b.count(), 6);
        let rows: Vec<Vec<f64>> = (0..6).map(|i| values_of(&b, &c, i)).collect();
        for pair in rows.chunks(2) {
            assert_eq!(pair[0][0], pair[1][0]);
            assert_eq!((pair[0][1], pair[1][1]), (40.0, 50.0));
        }
        assert_ne!(rows[0][0], rows[2][0]);
        assert_eq!(b.section_of(Target::TMax), Some(Section::Sample));
        assert_eq!(b.section_of(Target::SpeedKmh), Some(Section::Grid));
        assert_eq!(b.section_of(Target::SpeedMS), None);
    }

    #[test]
    fn a_centered_block_is_the_centre_then_one_parameter_at_a_time() {
        let (b, c) = block(
            r#"{"centered": {"center": {"t_max_s": 2, "speed_kmh": 40}, "steps": 1, "step_fraction": 0.25}}"#,
        );
        let b = b.unwrap();
        assert_eq!(c.paths, ["t_max_s", "speed_kmh"]);
        let rows: Vec<Vec<f64>> = (0..b.count()).map(|i| values_of(&b, &c, i)).collect();
        let want = [[2., 40.], [1.5, 40.], [2.5, 40.], [2., 30.], [2., 50.]];
        assert_eq!(rows, want.map(|r| r.to_vec()));
        assert_eq!(b.section_of(Target::SpeedKmh), Some(Section::Centered));
        let msg = |json: &str| block(json).0.unwrap_err().to_string();
        let m = msg(
            r#"{"centered": {"center": {"t_max_s": 2}, "steps": 1, "step_fraction": 0.1}, "grid": {"speed_kmh": [40]}}"#,
        );
        assert!(
            m.contains("sweep[0].centered") && m.contains("is the whole block"),
            "{m}"
        );
    }

    #[test]
    fn blocks_refuse_repeats_conflicts_and_ragged_zips() {
        let msg = |json: &str| block(json).0.unwrap_err().to_string();
        let m = msg(r#"{"grid": {"speed_kmh": [1]}, "zip": {"speed_kmh": [2]}}"#);
        assert!(
            m.contains("sweep[0].grid.speed_kmh")
                && m.contains("swept twice")
                && m.contains("sweep[0].zip"),
            "{m}"
        );
        let m = msg(r#"{"grid": {"speed_kmh": [1], "speed_m_s": [2]}}"#);
        assert!(
            m.contains("`speed_m_s` and `speed_kmh` set the same quantity"),
            "{m}"
        );
        let m = msg(r#"{"grid": {"road.left.start_s": [1], "road.left.start_m": [2]}}"#);
        assert!(m.contains("same quantity"), "{m}");
        let (ok, _) = block(r#"{"grid": {"road.left.start_s": [1], "road.right.start_m": [2]}}"#);
        assert!(ok.is_ok());
        let m = msg(r#"{"zip": {"vehicle.k_tf": [1, 2, 3], "vehicle.c_tf": [4, 5]}}"#);
        assert!(
            m.contains("`vehicle.k_tf` has 3 and `vehicle.c_tf` has 2"),
            "{m}"
        );
        let m = msg(r#"{}"#);
        assert!(m.contains("x.json: sweep[0]: empty sweep block"), "{m}");
        let m = msg(r#"{"grid": {}}"#);
        assert!(m.contains("sweep[0].grid: no axes"), "{m}");
        let m = msg(r#"{"grid": {"vehicle.k_tx": [1]}}"#);
        assert!(
            m.contains("sweep[0].grid.vehicle.k_tx: `vehicle.k_tx` is not a parameter"),
            "{m}"
        );
        let m = msg(r#"{"grid": {"speed_kmh": {"range": [0, 1, 0]}}}"#);
        assert!(
            m.contains("sweep[0].grid.speed_kmh: range [0, 1, 0]"),
            "{m}"
        );
        let m = msg(
            r#"{"sample": {"n": 3, "method": "lhs", "seed": 1, "ranges": {"t_max_s": [2, 1]}}}"#,
        );
        assert!(
            m.contains("sweep[0].sample.ranges.t_max_s: sample range [2, 1] is empty"),
            "{m}"
        );
        let m = msg(
            r#"{"sample": {"n": 0, "method": "uniform", "seed": 1, "ranges": {"t_max_s": [1, 2]}}}"#,
        );
        assert!(m.contains("sweep[0].sample.n"), "{m}");
        let m = msg(
            r#"{"grid": {"speed_kmh": {"linspace": [1, 2, 10000]}, "t_max_s": {"linspace": [1, 2, 10000]}, "vehicle.c": {"linspace": [1, 2, 10000]}}}"#,
        );
        assert!(m.contains("more than 100000000 runs"), "{m}");
    }
}
