//! Axis paths of a study file: the keys an axis may sweep (`speed_kmh`, `road.parts[1].height_m`,
//! `vehicle.m_s_kg`, `solver.step_s`, ...), parsed into typed targets. A leaf: it uses no other
//! module of the study crate.

use ridesweep_core::Vehicle;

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

/// A text-valued setting of a road object (its level is always both tracks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TextField {
    /// `iso8608`: `class`, `A` to `H`.
    Class,
    /// `iso8608`: `tracks`.
    Tracks,
    /// `iso8608`: `coherence`.
    Coherence,
    /// `pothole`: `shape`.
    Shape,
    /// `measured`: `interpolation`.
    Interpolation,
}

impl TextField {
    pub(crate) const ALL: [TextField; 5] = [
        TextField::Class,
        TextField::Tracks,
        TextField::Coherence,
        TextField::Shape,
        TextField::Interpolation,
    ];

    /// The key of the road object.
    pub(crate) fn key(self) -> &'static str {
        match self {
            TextField::Class => "class",
            TextField::Tracks => "tracks",
            TextField::Coherence => "coherence",
            TextField::Shape => "shape",
            TextField::Interpolation => "interpolation",
        }
    }
}

/// What a text-valued axis path sets: a setting named by one of a fixed set of texts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TextTarget {
    /// `contact`: `unilateral` or `always`.
    Contact,
    /// `tyre.envelope`: `point` or `moving_average` (the study's `tyre.length_m` is the length).
    TyreEnvelope,
    /// `vehicle.preset`: the preset under the study's vehicle overrides.
    VehiclePreset,
    /// A text setting of the road object at `at` (whose level and field are unused).
    Road(RoadAt, TextField),
}

impl TextTarget {
    /// The texts this setting takes, as the study file spells them.
    pub(crate) fn choices(self) -> &'static [&'static str] {
        match self {
            TextTarget::Contact => &["unilateral", "always"],
            TextTarget::TyreEnvelope => &["point", "moving_average"],
            TextTarget::VehiclePreset => Vehicle::PRESETS,
            TextTarget::Road(_, TextField::Class) => &["A", "B", "C", "D", "E", "F", "G", "H"],
            TextTarget::Road(_, TextField::Tracks) => &["identical", "independent", "correlated"],
            TextTarget::Road(_, TextField::Coherence) => &["isotropic"],
            TextTarget::Road(_, TextField::Shape) => &["rectangular", "cosine"],
            TextTarget::Road(_, TextField::Interpolation) => &["linear", "cubic"],
        }
    }

    /// The choices quoted and comma separated: `"A", "B", ...`.
    pub(crate) fn choices_text(self) -> String {
        let quoted: Vec<String> = self.choices().iter().map(|c| format!("\"{c}\"")).collect();
        quoted.join(", ")
    }

    /// The static spelling of `text` if it is one of [`Self::choices`].
    pub(crate) fn choice(self, text: &str) -> Option<&'static str> {
        self.choices().iter().copied().find(|c| *c == text)
    }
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
    /// A key of the study's `ride` block (`ride.seat_x_m`, ...).
    Ride(RideKey),
    /// A text-valued setting (`road.class`, `contact`, ...).
    Text(TextTarget),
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

/// A key of the study's `ride` object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum RideKey {
    SeatX,
    SeatY,
    Settle,
}

impl RideKey {
    pub(crate) const ALL: [RideKey; 3] = [RideKey::SeatX, RideKey::SeatY, RideKey::Settle];

    pub(crate) fn key(self) -> &'static str {
        match self {
            RideKey::SeatX => "seat_x_m",
            RideKey::SeatY => "seat_y_m",
            RideKey::Settle => "settle_s",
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
            "contact" => return Some(Target::Text(TextTarget::Contact)),
            "tyre.envelope" => return Some(Target::Text(TextTarget::TyreEnvelope)),
            "vehicle.preset" => return Some(Target::Text(TextTarget::VehiclePreset)),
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
        if let Some(name) = path.strip_prefix("ride.") {
            return RideKey::ALL
                .into_iter()
                .find(|k| k.key() == name)
                .map(Target::Ride);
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
        if let Some(text) = TextField::ALL.into_iter().find(|f| f.key() == rest) {
            return RoadAt::at(&chain, Level::Both, Field::Amplitude)
                .map(|at| Target::Text(TextTarget::Road(at, text)));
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
        let top = RoadAt::top(Level::Both, Field::Amplitude);
        all.extend(TextField::ALL.map(|f| Target::Text(TextTarget::Road(top, f))));
        all.extend(Vehicle::parameter_names().map(Target::Vehicle));
        all.push(Target::Text(TextTarget::VehiclePreset));
        all.push(Target::TyreLength);
        all.push(Target::Text(TextTarget::TyreEnvelope));
        all.push(Target::Text(TextTarget::Contact));
        all.extend(SolverKey::ALL.map(Target::Solver));
        all.extend(RideKey::ALL.map(Target::Ride));
        all
    }

    /// Whether the axis takes text rather than numbers.
    pub(crate) fn is_text(&self) -> bool {
        matches!(self, Target::Text(_))
    }

    /// The paths in `valid` most relevant to a misspelt `path`, comma separated: vehicle
    /// paths for `vehicle.*`, road paths for `road.*`, all of them otherwise; led by `did you
    /// mean ...?` when one is close ([`did_you_mean`]).
    pub(crate) fn suggestions(path: &str, valid: &[Target]) -> String {
        let wanted: Vec<String> = valid
            .iter()
            .filter(|t| match t {
                Target::Vehicle(_) | Target::Text(TextTarget::VehiclePreset) => {
                    !path.starts_with("road.")
                }
                Target::Road(..) | Target::Text(TextTarget::Road(..)) => {
                    !path.starts_with("vehicle.")
                }
                _ => !path.starts_with("road.") && !path.starts_with("vehicle."),
            })
            .map(Target::path)
            .collect();
        let all: Vec<String> = valid.iter().map(Target::path).collect();
        let list = wanted.join(", ");
        match did_you_mean(path, all.iter().map(String::as_str)) {
            Some(near) => format!("did you mean `{near}`? Otherwise use one of {list}"),
            None => format!("use one of {list}"),
        }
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
            Target::Ride(key) => format!("ride.{}", key.key()),
            Target::Text(TextTarget::Contact) => "contact".into(),
            Target::Text(TextTarget::TyreEnvelope) => "tyre.envelope".into(),
            Target::Text(TextTarget::VehiclePreset) => "vehicle.preset".into(),
            Target::Text(TextTarget::Road(at, f)) => {
                format!("{}.{}", road_path(at.chain()), f.key())
            }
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
            Target::Ride(RideKey::Settle) => "s",
            Target::Ride(_) => "m",
            Target::Solver(_) | Target::Text(_) => "",
        }
    }

    /// Whether two different targets set the same quantity (and so conflict in one block).
    pub(crate) fn same_quantity(self, other: Target) -> bool {
        use Field::{StartM, StartS};
        match (self, other) {
            (Target::SpeedKmh, Target::SpeedMS) | (Target::SpeedMS, Target::SpeedKmh) => true,
            (Target::Road(a), Target::Road(b)) => {
                matches!((a.field, b.field), (StartS, StartM) | (StartM, StartS))
                    && a.chain() == b.chain()
                    && a.level == b.level
            }
            // `class` and `gd_n0_m3` both set the spectrum level.
            (Target::Road(a), Target::Text(TextTarget::Road(b, TextField::Class)))
            | (Target::Text(TextTarget::Road(b, TextField::Class)), Target::Road(a)) => {
                a.field == Field::GdN0 && a.chain() == b.chain()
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

/// Edit distance between `a` and `b`, by character: insertions, deletions, substitutions and
/// swaps of two neighbours (`k_ft` for `k_tf`), each counting 1 (the optimal string alignment
/// distance: Levenshtein's with transpositions).
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    // Three rows of the table: two back (for swaps), one back, and this one.
    let mut before: Vec<usize> = vec![0; b.len() + 1];
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut row: Vec<usize> = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        row[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut d = (prev[j] + 1).min(row[j - 1] + 1).min(prev[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d = d.min(before[j - 2] + 1);
            }
            row[j] = d;
        }
        std::mem::swap(&mut before, &mut prev);
        std::mem::swap(&mut prev, &mut row);
    }
    prev[b.len()]
}

/// The candidate nearest to a misspelt `given`, when it is near enough to be meant: an edit
/// distance of at most a third of the longer name (at least 1); the first of equals.
pub(crate) fn did_you_mean<'a>(
    given: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(given, c);
        let limit = (given.chars().count().max(c.chars().count()) / 3).max(1);
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances_and_near_names() {
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("amplitud_m", "amplitude_m"), 1);
        assert_eq!(edit_distance("k_tx", "k_tf"), 1);
        assert_eq!(edit_distance("same", "same"), 0);
        // A swap of two neighbours is one edit: `k_ft` was 2 from `k_tf`, beyond the limit
        // of a four-letter name, and got no suggestion.
        assert_eq!(edit_distance("k_ft", "k_tf"), 1);
        assert_eq!(edit_distance("ab", "ba"), 1);
        assert_eq!(edit_distance("abc", "ca"), 3);
        assert_eq!(did_you_mean("k_ft", ["k_lf", "k_tf", "c_tf"]), Some("k_tf"));
        let keys = ["amplitude_m", "wavelength_m", "start_s", "start_m"];
        assert_eq!(did_you_mean("amplitud_m", keys), Some("amplitude_m"));
        assert_eq!(did_you_mean("start_x", keys), Some("start_s"));
        assert_eq!(did_you_mean("height_m", keys), None);
    }

    #[test]
    fn text_paths_parse_and_print() {
        for path in [
            "contact",
            "tyre.envelope",
            "vehicle.preset",
            "road.class",
            "road.tracks",
            "road.parts[1].shape",
            "road.parts[0].interpolation",
        ] {
            let t = Target::parse(path).unwrap();
            assert!(t.is_text(), "{path}");
            assert_eq!(t.path(), path);
        }
        assert_eq!(Target::parse("road.left.class"), None);
        let Some(Target::Text(class)) = Target::parse("road.class") else {
            panic!()
        };
        assert_eq!(class.choice("D"), Some("D"));
        assert_eq!(class.choice("Z"), None);
        assert!(
            Target::parse("road.gd_n0_m3")
                .unwrap()
                .same_quantity(Target::parse("road.class").unwrap())
        );
    }

    #[test]
    fn every_target_round_trips_through_its_path() {
        for t in Target::all() {
            assert_eq!(Target::parse(&t.path()), Some(t), "{}", t.path());
        }
        assert_eq!(
            Target::all().len(),
            3 + 14 + 2 * 7 + 5 + 19 + 1 + 1 + 2 + 3 + 3
        );
        assert_eq!(
            Target::parse("ride.settle_s"),
            Some(Target::Ride(RideKey::Settle))
        );
        assert_eq!(Target::parse("ride.seat_z_m"), None);
        for bad in [
            "vehicle.k_tx",
            "road.kind",
            "road.middle.amplitude_m",
            "speed",
            "vehicle.file",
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
}
