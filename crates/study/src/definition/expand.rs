//! Axis paths and the expansion of sweep blocks into runs by index, without materialising them.
//!
//! The runs of a block nest as sample (outermost), zip, grid (innermost). With `G` grid points
//! (the product of the grid axis lengths, the last axis varying fastest) and `Z` zip rows, the
//! local index `l` of a run within its block decomposes as
//! `l = (s * Z + z) * G + g`: sample point `s`, zip row `z`, grid point `g`.

use std::path::Path;

use crate::definition::error::{Problem, StudyError};
use crate::definition::file::BlockFile;
use crate::definition::path::Target;
use crate::definition::sample::Design;
use crate::definition::spec::limits::MAX_RUNS;
use crate::definition::values::AxisValues;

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

/// The value of one axis in one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Cell {
    /// A numeric axis.
    Number(f64),
    /// A text-valued axis: one of its target's choices.
    Text(&'static str),
}

/// The values of one grid or zip axis (all numbers or all texts).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Cells {
    Numbers(Vec<f64>),
    Texts(Vec<&'static str>),
}

impl Cells {
    fn len(&self) -> usize {
        match self {
            Cells::Numbers(v) => v.len(),
            Cells::Texts(v) => v.len(),
        }
    }

    fn get(&self, i: usize) -> Cell {
        match self {
            Cells::Numbers(v) => Cell::Number(v[i]),
            Cells::Texts(v) => Cell::Text(v[i]),
        }
    }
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

/// A value (or zip row) given more than once in one axis of a block ([`Block::repeats`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Repeat {
    /// Key path of the axis (`sweep[0].grid.speed_kmh`) or of the zip (`sweep[0].zip`).
    pub(crate) key: String,
    /// The first repeated value as written in messages (`40`, `"C"`, `the row a = 1, b = 2`).
    pub(crate) value: String,
    /// How many times it is given.
    pub(crate) times: usize,
    /// How many other values of the axis are given more than once.
    pub(crate) others: usize,
}

/// One expanded sweep block.
#[derive(Debug, Clone)]
pub(crate) struct Block {
    /// Position of the block in `sweep`.
    pub(crate) index: usize,
    sample: Option<(Design, Vec<Slot>)>,
    /// Each zip or grid axis: the slots it sets (more than one when linked) and its values.
    zip: Vec<(Vec<Slot>, Cells)>,
    grid: Vec<(Vec<Slot>, Cells)>,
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
        let target_of =
            |key: &str, path: &str| {
                Target::parse(path)
                .filter(|t| valid.contains(t))
                .ok_or_else(|| StudyError::UnknownAxis {
                    file: file.to_owned(),
                    key: key.to_owned(),
                    axis: path.to_owned(),
                    valid: if Target::parse(path) == Some(Target::TyreLength) {
                        // The length of an envelope this study's point tyre does not have.
                        "it is the contact length of the moving-average envelope, and this \
                         study's tyre is a point contact: give it \
                         `\"tyre\": {\"envelope\": \"moving_average\", \"length_m\": 0.3}`"
                            .to_owned()
                    } else if Target::parse(path)
                        == Some(Target::Text(crate::definition::path::TextTarget::TyreEnvelope))
                    {
                        // The runs with a moving average need its length, which a study
                        // without a tyre block lacks.
                        "its moving-average runs take the study's contact length, and this study \
                         has none (its tyre is a point contact): give it \
                         `\"tyre\": {\"envelope\": \"moving_average\", \"length_m\": 0.3}` \
                         (the runs with \"point\" ignore the length)"
                            .to_owned()
                    } else if matches!(Target::parse(path), Some(Target::Ride(_))) {
                        // A setting of the ride metrics, which a study without them lacks.
                        "it is a setting of the ride metrics, and this study has none: give it \
                         `\"ride\": {\"seat_x_m\": 1.1, \"seat_y_m\": 0.45, \"settle_s\": 2.0}`"
                            .to_owned()
                    } else {
                        Target::suggestions(path, valid)
                    },
                })
            };

        // Every swept (key path, target, section), in column order, to check for repeats.
        let mut swept: Vec<(String, Target, Section)> = Vec::new();

        let mut sample_dims = Vec::new();
        if let Some(s) = &block.sample {
            crate::definition::sample::check(s, block.grid.is_some() || block.zip.is_some())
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
                if target.is_text() {
                    return Err(invalid(key, Problem::TextInDesign { axis: path.clone() }));
                }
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
                if target.is_text() {
                    return Err(invalid(key, Problem::TextInDesign { axis: path.clone() }));
                }
                swept.push((key, target, Section::Centered));
                centered_dims.push((path.as_str(), [*v, *v]));
            }
        }

        let expand_axes = |section: Section,
                           axes: &[(String, AxisValues)],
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
            for (path, axis) in axes {
                let key = format!("{here}.{}.{path}", section.name());
                let mut targets = vec![target_of(&key, path)?];
                for (i, other) in axis.link.iter().enumerate() {
                    targets.push(target_of(&format!("{key}.link[{i}]"), other)?);
                }
                let first = targets[0];
                if let Some(other) = targets.iter().find(|t| t.is_text() != first.is_text()) {
                    let kind = if first.is_text() { "text" } else { "numbers" };
                    let problem = Problem::MixedLink {
                        axis: first.path(),
                        kind,
                        other: other.path(),
                    };
                    return Err(invalid(format!("{key}.link"), problem));
                }
                let cells = if first.is_text() {
                    Cells::Texts(
                        text_values(&targets, &axis.values).map_err(|p| invalid(key.clone(), p))?,
                    )
                } else {
                    Cells::Numbers(axis.values.expand().map_err(|p| invalid(key.clone(), p))?)
                };
                for (i, t) in targets.iter().enumerate() {
                    let at = match i {
                        0 => key.clone(),
                        _ => format!("{key}.link[{}]", i - 1),
                    };
                    swept.push((at, *t, section));
                }
                out.push((targets, cells));
            }
            Ok(out)
        };
        // A grid past the run limit is refused from its axes' lengths, before their values
        // are built (16 axes of 1e7 values took 1.3 GB and 2 s to be refused).
        if let Some(g) = &block.grid {
            let product = g.0.iter().try_fold(1u64, |acc, (_, axis)| {
                let n = axis.values.len().unwrap_or(1);
                acc.checked_mul(n).filter(|&c| c <= MAX_RUNS)
            });
            if product.is_none() {
                return Err(invalid(
                    here.clone(),
                    Problem::TooManyRuns { max: MAX_RUNS },
                ));
            }
        }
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
                        first: first[0].path(),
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
        let zip: Vec<(Vec<Slot>, Cells)> = zip
            .into_iter()
            .map(|(ts, v)| (ts.into_iter().map(|t| slot(t, Section::Zip)).collect(), v))
            .collect();
        let grid: Vec<(Vec<Slot>, Cells)> = grid
            .into_iter()
            .map(|(ts, v)| (ts.into_iter().map(|t| slot(t, Section::Grid)).collect(), v))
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

    /// Calls `f` with every swept axis of run `local` (`< count`) of the block and its value:
    /// the text-valued axes first (a `vehicle.preset` resets the vehicle under the numbers),
    /// then the numeric ones.
    pub(crate) fn for_each_value(&self, local: u64, mut f: impl FnMut(&Slot, Cell)) {
        debug_assert!(local < self.count);
        let mut g = local % self.grid_count;
        let rest = local / self.grid_count;
        let z = (rest % self.zip_len) as usize;
        let mut picks: Vec<(&[Slot], Cell)> = Vec::with_capacity(self.grid.len() + self.zip.len());
        for (slots, values) in self.grid.iter().rev() {
            let len = values.len() as u64;
            picks.push((slots, values.get((g % len) as usize)));
            g /= len;
        }
        for (slots, values) in &self.zip {
            picks.push((slots, values.get(z)));
        }
        for text in [true, false] {
            for (slots, cell) in &picks {
                if matches!(cell, Cell::Text(_)) == text {
                    for slot in slots.iter() {
                        f(slot, *cell);
                    }
                }
            }
        }
        if let Some((design, slots)) = &self.sample {
            let s = rest / self.zip_len;
            for (k, slot) in slots.iter().enumerate() {
                f(slot, Cell::Number(design.value(k, s)));
            }
        }
    }

    /// The sample design of the block and the axis path of each of its dimensions.
    pub(crate) fn design(&self) -> Option<(&Design, Vec<String>)> {
        self.sample
            .as_ref()
            .map(|(d, slots)| (d, slots.iter().map(|s| s.target.path()).collect()))
    }

    /// Values given more than once in one grid axis, and rows given more than once in the
    /// zip (which repeat runs): one per axis (or zip), in axis order, naming the first value
    /// repeated. Repeats are exact (`==`, so `-0` repeats `0`).
    pub(crate) fn repeats(&self) -> Vec<Repeat> {
        use std::collections::HashMap;
        /// A cell as a hashable key: a number by its bits (`-0` as `0`), a text itself.
        #[derive(PartialEq, Eq, Hash)]
        enum Key {
            Number(u64),
            Text(&'static str),
        }
        let key = |cell: Cell| match cell {
            Cell::Number(v) => Key::Number((v + 0.0).to_bits()),
            Cell::Text(t) => Key::Text(t),
        };
        let shown = |cell: Cell| match cell {
            Cell::Number(v) => ridesweep_core::error::Shown(v).to_string(),
            Cell::Text(t) => format!("\"{t}\""),
        };
        // Rows `0..len` of `row` keyed by `row_key`: the first repeated row, its count, and
        // how many distinct rows repeat.
        fn first_repeat<K: Eq + std::hash::Hash>(
            len: usize,
            row_key: impl Fn(usize) -> K,
        ) -> Option<(usize, usize, usize)> {
            let mut seen: HashMap<K, (usize, usize)> = HashMap::with_capacity(len);
            for i in 0..len {
                seen.entry(row_key(i)).or_insert((i, 0)).1 += 1;
            }
            let mut repeated: Vec<(usize, usize)> =
                seen.into_values().filter(|&(_, n)| n > 1).collect();
            repeated.sort_unstable();
            let &(first, times) = repeated.first()?;
            Some((first, times, repeated.len()))
        }
        let here = format!("sweep[{}]", self.index);
        let mut out = Vec::new();
        for (slots, cells) in &self.grid {
            if let Some((i, times, values)) = first_repeat(cells.len(), |i| key(cells.get(i))) {
                out.push(Repeat {
                    key: format!("{here}.grid.{}", slots[0].target.path()),
                    value: shown(cells.get(i)),
                    times,
                    others: values - 1,
                });
            }
        }
        if let Some((_, first)) = self.zip.first() {
            let row = |i: usize| {
                self.zip
                    .iter()
                    .map(|(_, c)| key(c.get(i)))
                    .collect::<Vec<_>>()
            };
            if let Some((i, times, rows)) = first_repeat(first.len(), row) {
                let (key, value) = if self.zip.len() == 1 {
                    let path = self.zip[0].0[0].target.path();
                    (format!("{here}.zip.{path}"), shown(first.get(i)))
                } else {
                    let row: Vec<String> = self
                        .zip
                        .iter()
                        .map(|(slots, c)| {
                            format!("{} = {}", slots[0].target.path(), shown(c.get(i)))
                        })
                        .collect();
                    (format!("{here}.zip"), format!("the row {}", row.join(", ")))
                };
                out.push(Repeat {
                    key,
                    value,
                    times,
                    others: rows - 1,
                });
            }
        }
        out
    }

    /// The section of this block that sweeps `target`, if any.
    pub(crate) fn section_of(&self, target: Target) -> Option<Section> {
        let sample = self.sample.iter().flat_map(|(_, slots)| slots.iter());
        let fixed = self.zip.iter().chain(&self.grid).flat_map(|(s, _)| s);
        sample
            .chain(fixed)
            .find(|s| s.target == target)
            .map(|s| s.section)
    }
}

/// The values of a text-valued axis setting `targets` (all text-valued): texts that are
/// choices of every target.
fn text_values(
    targets: &[Target],
    values: &crate::definition::values::Values,
) -> Result<Vec<&'static str>, Problem> {
    use crate::definition::values::Values;
    let Target::Text(first) = targets[0] else {
        unreachable!("called for text-valued targets")
    };
    let Values::Text(texts) = values else {
        return Err(match values.len() {
            Err(p) => p,
            Ok(_) => Problem::NumberForText {
                axis: targets[0].path(),
                choices: first.choices_text(),
            },
        });
    };
    if texts.is_empty() {
        return Err(Problem::NoValues);
    }
    texts
        .iter()
        .map(|text| {
            for t in targets {
                let Target::Text(tt) = *t else {
                    unreachable!("checked: all text-valued")
                };
                if tt.choice(text).is_none() {
                    return Err(Problem::UnknownText {
                        text: text.clone(),
                        axis: t.path(),
                        choices: tt.choices_text(),
                    });
                }
            }
            Ok(first.choice(text).expect("checked above"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(json: &str) -> (Result<Block, StudyError>, Columns) {
        let file: BlockFile = serde_json::from_str(json).unwrap();
        let mut columns = Columns::default();
        let mut valid = Target::all();
        valid.push(Target::parse("road.parts[0].class").unwrap());
        (
            Block::build(0, &file, Path::new("x.json"), &mut columns, &valid),
            columns,
        )
    }

    fn values_of(b: &Block, columns: &Columns, local: u64) -> Vec<f64> {
        let mut out = vec![f64::NAN; columns.paths.len()];
        b.for_each_value(local, |slot, v| match v {
            Cell::Number(v) => out[slot.column] = v,
            Cell::Text(t) => panic!("text {t} in a numeric test"),
        });
        out
    }

    fn cells_of(b: &Block, columns: &Columns, local: u64) -> Vec<String> {
        let mut out = vec![String::new(); columns.paths.len()];
        b.for_each_value(local, |slot, v| {
            out[slot.column] = match v {
                Cell::Number(v) => v.to_string(),
                Cell::Text(t) => t.to_owned(),
            }
        });
        out
    }

    #[test]
    fn repeated_values_of_an_axis_are_found_exactly() {
        let repeats = |json: &str| block(json).0.unwrap().repeats();
        assert_eq!(
            repeats(r#"{"grid": {"t_max_s": [1, 2], "speed_kmh": [40, 50, 40, 50, 40]}}"#),
            [Repeat {
                key: "sweep[0].grid.speed_kmh".into(),
                value: "40".into(),
                times: 3,
                others: 1,
            }]
        );
        // Values that differ by round-off, and a zip whose rows differ, repeat nothing.
        assert!(repeats(r#"{"grid": {"speed_kmh": [40, 40.000000000000007]}}"#).is_empty());
        assert!(repeats(r#"{"zip": {"speed_kmh": [40, 40], "t_max_s": [1, 2]}}"#).is_empty());
        let r = repeats(r#"{"zip": {"speed_kmh": [40, 40], "road.class": ["C", "C"]}}"#);
        assert_eq!(
            (r[0].key.as_str(), r[0].value.as_str(), r[0].times),
            (
                "sweep[0].zip",
                "the row speed_kmh = 40, road.class = \"C\"",
                2
            )
        );
        let r = repeats(r#"{"zip": {"road.class": ["D", "C", "D"]}}"#);
        assert_eq!(
            (r[0].key.as_str(), r[0].value.as_str()),
            ("sweep[0].zip.road.class", "\"D\"")
        );
    }

    #[test]
    fn text_axes_expand_in_grids_and_zips() {
        let (b, c) = block(r#"{"grid": {"road.class": ["C", "D"], "speed_kmh": [40, 60]}}"#);
        let b = b.unwrap();
        assert_eq!(c.paths, ["road.class", "speed_kmh"]);
        assert!(c.targets[0].is_text() && !c.targets[1].is_text());
        let rows: Vec<Vec<String>> = (0..b.count()).map(|i| cells_of(&b, &c, i)).collect();
        let want = [["C", "40"], ["C", "60"], ["D", "40"], ["D", "60"]];
        assert_eq!(rows, want.map(|r| r.map(String::from).to_vec()));
        let (b, c) = block(r#"{"zip": {"contact": ["always", "unilateral"], "t_max_s": [1, 2]}}"#);
        let b = b.unwrap();
        assert_eq!(b.count(), 2);
        assert_eq!(cells_of(&b, &c, 1), ["unilateral", "2"]);
    }

    #[test]
    fn linked_axes_are_one_factor_with_a_column_per_path() {
        let (b, c) = block(
            r#"{"grid": {"vehicle.k_lf": {"values": [1, 2, 3], "link": ["vehicle.k_lr"]}, "speed_kmh": [40, 60]}}"#,
        );
        let b = b.unwrap();
        assert_eq!(c.paths, ["vehicle.k_lf", "vehicle.k_lr", "speed_kmh"]);
        assert_eq!(b.count(), 6);
        let rows: Vec<Vec<f64>> = (0..6).map(|i| values_of(&b, &c, i)).collect();
        let want = [
            [1., 1., 40.],
            [1., 1., 60.],
            [2., 2., 40.],
            [2., 2., 60.],
            [3., 3., 40.],
            [3., 3., 60.],
        ];
        assert_eq!(rows, want.map(|r| r.to_vec()));
        // In a zip: one row per value, the length checked against the other zip axes.
        let (b, c) = block(
            r#"{"zip": {"vehicle.k_tf": {"values": {"linspace": [1, 3, 3]}, "link": ["vehicle.k_tr", "vehicle.c_tf"]}, "t_max_s": [4, 5, 6]}}"#,
        );
        let b = b.unwrap();
        assert_eq!(
            c.paths,
            ["vehicle.k_tf", "vehicle.k_tr", "vehicle.c_tf", "t_max_s"]
        );
        assert_eq!(b.count(), 3);
        assert_eq!(values_of(&b, &c, 2), [3., 3., 3., 6.]);
        // Text axes link too.
        let (b, c) = block(
            r#"{"grid": {"road.class": {"values": ["A", "B"], "link": ["road.parts[0].class"]}}}"#,
        );
        let b = b.unwrap();
        assert_eq!(cells_of(&b, &c, 1), ["B", "B"]);
    }

    #[test]
    fn text_and_linked_axes_refuse_what_they_cannot_set() {
        let msg = |json: &str| block(json).0.unwrap_err().to_string();
        assert_eq!(
            msg(r#"{"grid": {"road.class": ["C", "Z"]}}"#),
            "x.json: sweep[0].grid.road.class: \"Z\" is not a value of `road.class`: use one of \"A\", \"B\", \"C\", \"D\", \"E\", \"F\", \"G\", \"H\""
        );
        assert_eq!(
            msg(r#"{"grid": {"contact": [1, 2]}}"#),
            "x.json: sweep[0].grid.contact: `contact` takes text, not numbers: give a list of \"unilateral\", \"always\""
        );
        assert_eq!(
            msg(r#"{"grid": {"speed_kmh": ["fast"]}}"#),
            "x.json: sweep[0].grid.speed_kmh: \"fast\" is text, but this axis takes numbers: give a list of numbers or a linspace, range or logspace"
        );
        assert_eq!(
            msg(
                r#"{"sample": {"n": 3, "method": "lhs", "seed": 1, "ranges": {"road.class": [1, 2]}}}"#
            ),
            "x.json: sweep[0].sample.ranges.road.class: `road.class` takes text: sample and centered designs vary numbers only, sweep it in a grid or zip"
        );
        assert_eq!(
            msg(r#"{"grid": {"vehicle.k_lf": {"values": [1], "link": ["contact"]}}}"#),
            "x.json: sweep[0].grid.vehicle.k_lf.link: `vehicle.k_lf` takes numbers and `contact` does not: link paths of the same kind"
        );
        let m = msg(
            r#"{"grid": {"vehicle.k_lf": {"values": [1], "link": ["vehicle.k_lr"]}, "vehicle.k_lr": [2]}}"#,
        );
        assert!(
            m.contains("sweep[0].grid.vehicle.k_lr") && m.contains("swept twice"),
            "{m}"
        );
        let m = msg(r#"{"grid": {"vehicle.k_lf": {"values": [1], "link": ["vehicle.k_lrr"]}}}"#);
        assert!(
            m.starts_with("x.json: sweep[0].grid.vehicle.k_lf.link[0]: `vehicle.k_lrr` is not a parameter that can be swept: did you mean `vehicle.k_lr`?"),
            "{m}"
        );
        let m = msg(r#"{"grid": {"road.class": ["C"], "road.gd_n0_m3": [1e-4]}}"#);
        assert!(m.contains("set the same quantity"), "{m}");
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
