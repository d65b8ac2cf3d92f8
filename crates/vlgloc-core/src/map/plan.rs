//! Store plans from planogram and CAD tools: a CSV file of one row per fixture, turned into
//! the map's labeled footprints (`vlgloc import plan`, `POST /api/maps/{name}/plan`).
//!
//! The header names the columns `id,x,y,length_m,depth_m,angle_deg,front,back`, in any
//! order; any other column is kept, cell by cell, as a string property of the fixture's
//! footprints (an empty cell adds none). A row is a rectangle: its centre (`x`, `y`, map
//! metres), its `length_m` along its long side, whose direction is `angle_deg` (degrees
//! counter-clockwise from the map's +x), and its `depth_m` across it. `front` holds the
//! labels of the face on the left of that direction, `back` those of the other face, each as
//! labels joined by `|`, one per equal segment along the length, in the direction of the
//! long side; an empty field is no face there, an empty label an unlabeled segment (no
//! footprint: the cameras see through it to whatever lies behind).
//!
//! A fixture with both faces becomes one footprint per segment of each face, half the depth
//! each (a gondola's two sides, meeting on its centre line); a fixture with one face becomes
//! one footprint per segment of the full depth (a wall counter, an end cap, a checkout).
//! Footprint ids are `<id>-front-<k>` and `<id>-back-<k>`, k = 1, 2, … along the length.
//! Rings are counter-clockwise, their coordinates rounded to the micrometre.
//!
//! Importing replaces the map's footprints with the plan's, or with [`PlanOptions::merge`]
//! only the footprints of the plan's fixtures (those whose id starts with `<id>-front-` or
//! `<id>-back-` for an id of the plan), keeping every other footprint. The result is
//! validated as a save would be and saved through [`super::versions`] (a new version, a stale
//! base refused), and [`PlanSummary`] says what was added, replaced, left unchanged and
//! removed; a dry run computes the same and writes nothing. A bad row is an error naming its
//! line and column, and nothing is written.

use super::footprints::{Footprint, FootprintMap, Polygon, changes_beyond_labels};
use super::versions::{self, BasedOn, SaveOutcome, SavePolicy};
use super::{FOOTPRINTS_FILE, MAP_YAML, check, geojson, ros};
use crate::limits::caps::{check_coordinate, too_many};
use crate::limits::{Limits, MAX_MAP_EXTENT_M};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// The columns every plan has.
pub const PLAN_COLUMNS: [&str; 8] = [
    "id",
    "x",
    "y",
    "length_m",
    "depth_m",
    "angle_deg",
    "front",
    "back",
];

/// Column names that cannot be kept as properties (the footprint's own).
const RESERVED_COLUMNS: [&str; 1] = ["label"];

/// Coordinates are rounded to 1 / this metres (a micrometre: far below any grid's cell, and
/// it keeps `cos 90°` out of the files). Dividing the rounded count by it gives the double
/// nearest the decimal, so 7.6 is written `7.6`.
const COORDINATE_STEPS_PER_M: f64 = 1e6;

/// One of a fixture's two faces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Face {
    /// On the left of the long side's direction.
    Front,
    Back,
}

impl Face {
    pub fn name(self) -> &'static str {
        match self {
            Face::Front => "front",
            Face::Back => "back",
        }
    }
}

/// One row of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Fixture {
    pub id: String,
    /// The line of the plan its row starts on (the header is line 1 when it comes first).
    pub line: usize,
    pub centre: [f64; 2],
    pub length_m: f64,
    pub depth_m: f64,
    pub angle_deg: f64,
    /// The front face's segments, `None` for an unlabeled one; empty: no front face.
    pub front: Vec<Option<String>>,
    /// The back face's segments, as `front`.
    pub back: Vec<Option<String>>,
    /// The other columns' non-empty cells, by column name.
    pub properties: Map<String, Value>,
}

impl Fixture {
    fn segments(&self, face: Face) -> &[Option<String>] {
        match face {
            Face::Front => &self.front,
            Face::Back => &self.back,
        }
    }

    /// The id of the footprint of segment `k` (1-based) of `face`.
    pub fn footprint_id(&self, face: Face, k: usize) -> String {
        format!("{}-{}-{k}", self.id, face.name())
    }

    /// Whether `footprint_id` is one of this fixture's (`<id>-front-…`, `<id>-back-…`).
    pub fn owns(&self, footprint_id: &str) -> bool {
        fixture_of(footprint_id).any(|id| id == self.id)
    }

    /// A point of the fixture's frame: `s` along the long side from the centre, `t` across
    /// it towards the front.
    fn point(&self, s: f64, t: f64) -> [f64; 2] {
        let (sin, cos) = self.angle_deg.to_radians().sin_cos();
        // `+ 0.0` turns −0 into 0.
        let round = |v: f64| (v * COORDINATE_STEPS_PER_M).round() / COORDINATE_STEPS_PER_M + 0.0;
        [
            round(self.centre[0] + s * cos - t * sin),
            round(self.centre[1] + s * sin + t * cos),
        ]
    }

    /// The rectangle `s0..s1` along, `t0..t1` across, counter-clockwise.
    fn rectangle(&self, (s0, s1): (f64, f64), (t0, t1): (f64, f64)) -> Polygon {
        Polygon {
            exterior: vec![
                self.point(s0, t0),
                self.point(s1, t0),
                self.point(s1, t1),
                self.point(s0, t1),
            ],
            holes: vec![],
        }
    }

    /// The fixture's outline (its four corners).
    fn outline(&self) -> Polygon {
        let (l, d) = (self.length_m / 2.0, self.depth_m / 2.0);
        self.rectangle((-l, l), (-d, d))
    }

    /// The fixture's footprints: front segments, then back segments, along the length.
    pub fn footprints(&self) -> Vec<Footprint> {
        let two_faced = !self.front.is_empty() && !self.back.is_empty();
        let (l, d) = (self.length_m / 2.0, self.depth_m / 2.0);
        let mut out = vec![];
        for face in [Face::Front, Face::Back] {
            let across = match (face, two_faced) {
                (_, false) => (-d, d),
                (Face::Front, true) => (0.0, d),
                (Face::Back, true) => (-d, 0.0),
            };
            let segments = self.segments(face);
            let n = segments.len() as f64;
            for (i, label) in segments.iter().enumerate() {
                let Some(label) = label else { continue };
                let along = (
                    -l + self.length_m * i as f64 / n,
                    -l + self.length_m * (i + 1) as f64 / n,
                );
                let mut f = Footprint::new(
                    self.footprint_id(face, i + 1),
                    label.clone(),
                    self.rectangle(along, across),
                );
                f.properties = self.properties.clone();
                out.push(f);
            }
        }
        out
    }
}

/// The fixture ids a footprint id may belong to: every `P` such that the id starts with
/// `P-front-` or `P-back-`.
fn fixture_of(footprint_id: &str) -> impl Iterator<Item = &str> {
    ["-front-", "-back-"].into_iter().flat_map(move |marker| {
        footprint_id
            .match_indices(marker)
            .map(move |(at, _)| &footprint_id[..at])
    })
}

/// A parsed plan: its fixtures in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub fixtures: Vec<Fixture>,
    /// The columns beyond [`PLAN_COLUMNS`], in file order.
    pub extra_columns: Vec<String>,
}

/// How a plan is imported.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanOptions {
    /// Replace only the plan's fixtures' footprints and keep the others (default: the map's
    /// footprints become exactly the plan's).
    pub merge: bool,
    /// Compute and report the changes; write nothing.
    pub dry_run: bool,
}

/// What an import changes (or, in a dry run, would change). Footprint ids in map order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanChanges {
    /// Footprints the map did not have.
    pub added: Vec<String>,
    /// Footprints the plan gives another shape, label or properties.
    pub replaced: Vec<String>,
    /// Footprints the plan makes exactly as they are.
    pub unchanged: Vec<String>,
    /// Footprints that go: all those the plan does not make, or with `merge` those of the
    /// plan's fixtures that it no longer makes.
    pub removed: Vec<String>,
    /// Footprints of other fixtures, kept as they are (`merge` only).
    pub kept: usize,
}

/// The answer of an import, printed by `vlgloc import plan --json` and returned by
/// `POST /api/maps/{name}/plan`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// Rows of the plan.
    pub fixtures: usize,
    /// Footprints the plan makes.
    pub plan_footprints: usize,
    pub merge: bool,
    pub dry_run: bool,
    /// The version the changes were computed against: the import of a dry run's changes
    /// sends it as `If-Match`, so a save made in between is not overwritten.
    pub based_on: String,
    /// The map's version after the import (the same as `based_on` when nothing changed);
    /// `None` in a dry run.
    pub version: Option<String>,
    /// Whether a new version was written.
    pub written: bool,
    pub footprints_before: usize,
    pub footprints_after: usize,
    #[serde(flatten)]
    pub changes: PlanChanges,
    /// The resulting map against its occupancy grid (footprints outside it), as a save warns.
    pub warnings: Vec<String>,
}

/// What [`import_plan`] did.
#[derive(Clone, Debug, PartialEq)]
pub enum PlanOutcome {
    /// Imported, or in a dry run computed.
    Done(PlanSummary),
    /// The map is at `current`, which the caller's base does not accept; nothing written.
    Conflict { current: String },
    /// A [`SavePolicy::LabelsOnly`] import that changes more than labels; nothing written.
    Refused {
        current: String,
        changes: Vec<String>,
    },
}

impl Plan {
    /// Every fixture's footprints, in plan order.
    pub fn footprints(&self) -> Vec<Footprint> {
        self.fixtures.iter().flat_map(Fixture::footprints).collect()
    }

    /// The map after importing into `current`, and what changes.
    pub fn apply(&self, current: &FootprintMap, merge: bool) -> (FootprintMap, PlanChanges) {
        let made: Vec<Vec<Footprint>> = self.fixtures.iter().map(Fixture::footprints).collect();
        let mut changes = PlanChanges::default();
        let old: HashMap<&str, &Footprint> = current
            .footprints
            .iter()
            .map(|f| (f.id.as_str(), f))
            .collect();
        let mut footprints = Vec::new();
        let mut replaced_scope: Vec<&Footprint> = Vec::new();
        if merge {
            let index: HashMap<&str, usize> = self
                .fixtures
                .iter()
                .enumerate()
                .map(|(i, f)| (f.id.as_str(), i))
                .collect();
            let mut emitted = vec![false; made.len()];
            // A fixture's new footprints take the place of its first old one.
            for f in &current.footprints {
                match fixture_of(&f.id).find_map(|id| index.get(id).copied()) {
                    Some(i) => {
                        replaced_scope.push(f);
                        if !emitted[i] {
                            emitted[i] = true;
                            footprints.extend(made[i].iter().cloned());
                        }
                    }
                    None => {
                        changes.kept += 1;
                        footprints.push(f.clone());
                    }
                }
            }
            for (i, m) in made.iter().enumerate() {
                if !emitted[i] {
                    footprints.extend(m.iter().cloned());
                }
            }
        } else {
            replaced_scope.extend(current.footprints.iter());
            footprints.extend(made.into_iter().flatten());
        }
        let new_ids: HashSet<&str> = footprints.iter().map(|f| f.id.as_str()).collect();
        let scope_ids: HashSet<&str> = replaced_scope.iter().map(|f| f.id.as_str()).collect();
        for f in &footprints {
            match old.get(f.id.as_str()) {
                None => changes.added.push(f.id.clone()),
                Some(_) if !scope_ids.contains(f.id.as_str()) => {}
                Some(o) if *o == f => changes.unchanged.push(f.id.clone()),
                Some(_) => changes.replaced.push(f.id.clone()),
            }
        }
        changes.removed = replaced_scope
            .iter()
            .filter(|f| !new_ids.contains(f.id.as_str()))
            .map(|f| f.id.clone())
            .collect();
        let map = FootprintMap {
            footprints,
            extra: current.extra.clone(),
        };
        (map, changes)
    }
}

/// Read a plan from its bytes (UTF-8, optionally with a byte order mark; quoted cells,
/// CRLF line ends and blank lines are accepted; spaces around cells are ignored).
/// `location` names it in errors: `plan.csv line 7, column depth_m: "abc" is not a number`.
pub fn parse_plan(bytes: &[u8], location: &str, limits: &Limits) -> Result<Plan> {
    if bytes.len() > limits.max_map_bytes {
        return Err(Error::format(
            location,
            too_many(
                bytes.len(),
                "bytes",
                limits.max_map_bytes,
                "--max-map-bytes",
            ),
        ));
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut header: Option<Header> = None;
    let mut rows = Rows::new(location, limits);
    for record in reader.byte_records() {
        let record = record.map_err(|e| {
            let line = line_of(bytes, e.position());
            Error::format(format!("{location} line {line}"), e.to_string())
        })?;
        if record.iter().all(<[u8]>::is_empty) {
            continue; // a line of spaces
        }
        let line = line_of(bytes, record.position());
        let cells = utf8_cells(&record, header.as_ref(), location, line)?;
        match &header {
            None => header = Some(Header::parse(&cells, location, line)?),
            Some(h) => rows.push(h, &cells, line)?,
        }
    }
    let Some(header) = header else {
        return Err(Error::format(
            location,
            format!(
                "empty file: expected the header `{}`",
                PLAN_COLUMNS.join(",")
            ),
        ));
    };
    Ok(Plan {
        fixtures: rows.fixtures,
        extra_columns: header.extra.into_iter().map(|(_, name)| name).collect(),
    })
}

/// The line a record starts on (the csv crate's own line numbers skip blank lines).
fn line_of(bytes: &[u8], at: Option<&csv::Position>) -> usize {
    let mut byte = at.map_or(0, |p| p.byte() as usize).min(bytes.len());
    while matches!(bytes.get(byte), Some(b'\n' | b'\r')) {
        byte += 1;
    }
    1 + bytes[..byte].iter().filter(|&&b| b == b'\n').count()
}

/// A record's cells as text; invalid UTF-8 names its line and column.
fn utf8_cells(
    record: &csv::ByteRecord,
    header: Option<&Header>,
    location: &str,
    line: usize,
) -> Result<Vec<String>> {
    record
        .iter()
        .enumerate()
        .map(|(i, cell)| {
            std::str::from_utf8(cell).map(str::to_string).map_err(|e| {
                let column = header
                    .and_then(|h| h.names.get(i))
                    .map_or_else(|| format!("{}", i + 1), |n| n.clone());
                Error::format(
                    format!("{location} line {line}, column {column}"),
                    format!(
                        "not UTF-8 text (byte {}); save the plan as UTF-8 CSV",
                        e.valid_up_to()
                    ),
                )
            })
        })
        .collect()
}

/// The header: where each of [`PLAN_COLUMNS`] is, and the other columns.
struct Header {
    names: Vec<String>,
    /// Index of `PLAN_COLUMNS[k]` in the row.
    at: [usize; PLAN_COLUMNS.len()],
    /// (index, name) of the other columns.
    extra: Vec<(usize, String)>,
}

impl Header {
    fn parse(cells: &[String], location: &str, line: usize) -> Result<Header> {
        let at_line = format!("{location} line {line}");
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, name) in cells.iter().enumerate() {
            if name.is_empty() {
                return Err(Error::format(
                    &at_line,
                    format!("the header's column {} has no name", i + 1),
                ));
            }
            if let Some(first) = seen.insert(name, i) {
                return Err(Error::format(
                    &at_line,
                    format!(
                        "the header names column {name:?} twice (columns {} and {})",
                        first + 1,
                        i + 1
                    ),
                ));
            }
            if RESERVED_COLUMNS.contains(&name.as_str()) {
                return Err(Error::format(
                    format!("{at_line}, column {name}"),
                    "is reserved: a footprint's label comes from `front` and `back`; rename the column",
                ));
            }
        }
        let missing: Vec<&str> = PLAN_COLUMNS
            .iter()
            .copied()
            .filter(|c| !seen.contains_key(c))
            .collect();
        if !missing.is_empty() {
            let semicolons = cells.len() == 1 && cells[0].contains(';');
            return Err(Error::format(
                &at_line,
                format!(
                    "the header lacks the column{} {}; a plan's header is `{}` (more columns are kept as properties){}",
                    if missing.len() == 1 { "" } else { "s" },
                    missing.join(", "),
                    PLAN_COLUMNS.join(","),
                    if semicolons {
                        "; this one looks separated by semicolons: export the plan with commas"
                    } else {
                        ""
                    }
                ),
            ));
        }
        let at = PLAN_COLUMNS.map(|c| seen[c]);
        let extra = cells
            .iter()
            .enumerate()
            .filter(|(_, n)| !PLAN_COLUMNS.contains(&n.as_str()))
            .map(|(i, n)| (i, n.clone()))
            .collect();
        Ok(Header {
            names: cells.to_vec(),
            at,
            extra,
        })
    }
}

/// The rows read so far, with what is checked across rows (ids, footprint count, extent).
struct Rows<'a> {
    location: &'a str,
    limits: &'a Limits,
    fixtures: Vec<Fixture>,
    line_of_id: HashMap<String, usize>,
    footprints: usize,
    extent: crate::geometry::Aabb,
}

impl<'a> Rows<'a> {
    fn new(location: &'a str, limits: &'a Limits) -> Self {
        Rows {
            location,
            limits,
            fixtures: vec![],
            line_of_id: HashMap::new(),
            footprints: 0,
            extent: crate::geometry::Aabb::empty(),
        }
    }

    fn push(&mut self, header: &Header, cells: &[String], line: usize) -> Result<()> {
        let at_line = format!("{} line {line}", self.location);
        if cells.len() != header.names.len() {
            return Err(Error::format(
                at_line,
                format!(
                    "{} cells; the header has {} columns (a cell with a comma in it needs quotes)",
                    cells.len(),
                    header.names.len()
                ),
            ));
        }
        if self.fixtures.len() >= self.limits.max_features {
            return Err(Error::format(
                at_line,
                format!(
                    "the plan has more than {} fixtures; at most {} are allowed (--max-features)",
                    self.limits.max_features, self.limits.max_features
                ),
            ));
        }
        let fixture = Cells {
            header,
            cells,
            at_line: &at_line,
            limits: self.limits,
        }
        .fixture(line)?;
        if let Some(first) = self.line_of_id.get(&fixture.id) {
            return Err(Error::format(
                format!("{at_line}, column id"),
                format!(
                    "{:?} is already the id of the fixture on line {first}; ids must be unique",
                    fixture.id
                ),
            ));
        }
        self.footprints += fixture.footprints().len();
        if self.footprints > self.limits.max_features {
            return Err(Error::format(
                at_line,
                format!(
                    "the plan makes more than {} footprints by this row; at most {} are allowed (--max-features)",
                    self.limits.max_features, self.limits.max_features
                ),
            ));
        }
        let outline = fixture.outline();
        for (p, axis) in outline
            .exterior
            .iter()
            .flat_map(|p| [(p[0], "x"), (p[1], "y")])
        {
            check_coordinate(axis, p).map_err(|e| {
                Error::format(
                    &at_line,
                    format!("a corner of the fixture is out of range: {e}"),
                )
            })?;
        }
        self.extent = self.extent.union(&outline.aabb());
        let (w, h) = (self.extent.width(), self.extent.height());
        if w > MAX_MAP_EXTENT_M || h > MAX_MAP_EXTENT_M {
            return Err(Error::format(
                at_line,
                format!(
                    "stretches the plan's bounding box to {w:.3} × {h:.3} m; a map's footprints must fit in {MAX_MAP_EXTENT_M} × {MAX_MAP_EXTENT_M} m (MAX_MAP_EXTENT_M)"
                ),
            ));
        }
        self.line_of_id.insert(fixture.id.clone(), line);
        self.fixtures.push(fixture);
        Ok(())
    }
}

/// One row's cells, read by column name.
struct Cells<'a> {
    header: &'a Header,
    cells: &'a [String],
    at_line: &'a str,
    limits: &'a Limits,
}

impl Cells<'_> {
    fn cell(&self, column: usize) -> &str {
        &self.cells[self.header.at[column]]
    }

    fn error(&self, column: usize, detail: String) -> Error {
        Error::format(
            format!("{}, column {}", self.at_line, PLAN_COLUMNS[column]),
            detail,
        )
    }

    fn number(&self, column: usize) -> Result<f64> {
        let cell = self.cell(column);
        let shown = shown(cell);
        if cell.is_empty() {
            return Err(self.error(column, "is empty; expected a number".into()));
        }
        match cell.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.error(column, format!("{shown} is not a finite number"))),
            Err(_) => Err(self.error(column, format!("{shown} is not a number"))),
        }
    }

    fn size(&self, column: usize) -> Result<f64> {
        let v = self.number(column)?;
        if v <= 0.0 || v > MAX_MAP_EXTENT_M {
            return Err(self.error(
                column,
                format!(
                    "{} must be more than 0 and at most {MAX_MAP_EXTENT_M} metres",
                    shown(self.cell(column))
                ),
            ));
        }
        Ok(v)
    }

    fn face(&self, column: usize) -> Result<Vec<Option<String>>> {
        let cell = self.cell(column);
        if cell.is_empty() {
            return Ok(vec![]);
        }
        cell.split('|')
            .enumerate()
            .map(|(k, label)| {
                let label = label.trim();
                self.limits
                    .check_text(&format!("the label of segment {}", k + 1), label)
                    .map_err(|e| self.error(column, e))?;
                Ok((!label.is_empty()).then(|| label.to_string()))
            })
            .collect()
    }

    fn fixture(&self, line: usize) -> Result<Fixture> {
        let id = self.cell(0).to_string();
        if id.is_empty() {
            return Err(self.error(0, "is empty; every fixture needs an id".into()));
        }
        let fixture = Fixture {
            line,
            centre: [self.number(1)?, self.number(2)?],
            length_m: self.size(3)?,
            depth_m: self.size(4)?,
            angle_deg: self.number(5)?,
            front: self.face(6)?,
            back: self.face(7)?,
            properties: self
                .header
                .extra
                .iter()
                .filter(|(i, _)| !self.cells[*i].is_empty())
                .map(|(i, name)| (name.clone(), Value::String(self.cells[*i].clone())))
                .collect(),
            id,
        };
        for (k, axis) in [(1, "x"), (2, "y")] {
            check_coordinate(axis, fixture.centre[k - 1]).map_err(|e| self.error(k, e))?;
        }
        // The longest footprint id it makes must be an id a map may hold.
        let longest = [Face::Front, Face::Back]
            .map(|f| fixture.footprint_id(f, fixture.segments(f).len().max(1)));
        for id in longest {
            self.limits
                .check_text("a footprint id made from it", &id)
                .map_err(|e| self.error(0, e))?;
        }
        Ok(fixture)
    }
}

/// A cell as quoted in a message, cut at 60 characters.
fn shown(cell: &str) -> String {
    if cell.chars().count() > 60 {
        format!("{:?}…", cell.chars().take(60).collect::<String>())
    } else {
        format!("{cell:?}")
    }
}

/// Import `plan` into the map directory `map_dir`: the changes against the footprints on
/// disk, validated as a save is, then (unless a dry run) saved through
/// [`versions::save_with_policy`] based on exactly the version the changes were computed
/// against. `based_on` is the caller's precondition (`If-Match`; [`BasedOn::Any`] from the
/// command line); `policy` the caller's role, checked in a dry run too.
pub fn import_plan(
    map_dir: &Path,
    plan: &Plan,
    options: PlanOptions,
    based_on: &BasedOn,
    limits: &Limits,
    policy: SavePolicy,
) -> Result<PlanOutcome> {
    if !map_dir.is_dir() {
        return Err(Error::invalid(format!(
            "{}: not a map directory",
            map_dir.display()
        )));
    }
    let (bytes, current_version) = versions::current_within(map_dir, limits)?;
    if !based_on.matches(&current_version) {
        return Ok(PlanOutcome::Conflict {
            current: current_version,
        });
    }
    let location = map_dir.join(FOOTPRINTS_FILE).display().to_string();
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        Error::format(
            &location,
            format!("not UTF-8 text (byte {})", e.valid_up_to()),
        )
    })?;
    let current = geojson::parse_footprints_with(text, &location, limits)?;
    let (map, changes) = plan.apply(&current, options.merge);
    // What a save would refuse, refused now (a dry run too).
    geojson::parse_footprints_with(&geojson::footprints_to_text(&map), FOOTPRINTS_FILE, limits)?;
    if policy == SavePolicy::LabelsOnly {
        let beyond = changes_beyond_labels(&current, &map);
        if !beyond.is_empty() {
            return Ok(PlanOutcome::Refused {
                current: current_version,
                changes: beyond,
            });
        }
    }
    let yaml = map_dir.join(MAP_YAML);
    let mut warnings = if yaml.exists() {
        let grid = ros::load_ros_map_within(&yaml, limits)?.0;
        check::validate_footprints_against_grid(&map, &grid)
    } else {
        vec![]
    };
    check::cap_warnings(&mut warnings, limits.max_warnings);
    let mut summary = PlanSummary {
        fixtures: plan.fixtures.len(),
        plan_footprints: map.footprints.len() - changes.kept,
        merge: options.merge,
        dry_run: options.dry_run,
        based_on: current_version.clone(),
        version: None,
        written: false,
        footprints_before: current.footprints.len(),
        footprints_after: map.footprints.len(),
        changes,
        warnings,
    };
    if options.dry_run {
        return Ok(PlanOutcome::Done(summary));
    }
    let base = BasedOn::version(&current_version);
    match versions::save_with_policy(map_dir, &map, &base, limits, policy)? {
        SaveOutcome::Saved { version, unchanged } => {
            summary.version = Some(version);
            summary.written = !unchanged;
            Ok(PlanOutcome::Done(summary))
        }
        SaveOutcome::Conflict { current } => Ok(PlanOutcome::Conflict { current }),
        SaveOutcome::Refused { current, changes } => Ok(PlanOutcome::Refused { current, changes }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::footprints::signed_area;

    fn plan(text: &str) -> Result<Plan> {
        parse_plan(text.as_bytes(), "plan.csv", &Limits::default())
    }

    const HEADER: &str = "id,x,y,length_m,depth_m,angle_deg,front,back";

    #[test]
    fn a_gondola_has_two_half_depth_faces_on_the_correct_sides() {
        let p = plan(&format!("{HEADER}\ng1,5,2,4,1,0,a|b,c\n")).unwrap();
        let f = p.footprints();
        let ids: Vec<&str> = f.iter().map(|f| f.id.as_str()).collect();
        assert_eq!(ids, ["g1-front-1", "g1-front-2", "g1-back-1"]);
        // Along +x, the front is the +y side.
        assert_eq!(
            f[0].polygons[0].exterior,
            vec![[3.0, 2.0], [5.0, 2.0], [5.0, 2.5], [3.0, 2.5]]
        );
        assert_eq!(f[1].polygons[0].aabb().min, [5.0, 2.0]);
        assert_eq!(
            f[2].polygons[0].exterior,
            vec![[3.0, 1.5], [7.0, 1.5], [7.0, 2.0], [3.0, 2.0]]
        );
        assert!(f.iter().all(|f| signed_area(&f.polygons[0].exterior) > 0.0));
    }

    #[test]
    fn footprint_ids_name_their_fixture() {
        let p = plan(&format!("{HEADER}\na,0,0,1,1,0,x,\n")).unwrap();
        let a = &p.fixtures[0];
        assert!(a.owns("a-front-1") && a.owns("a-back-7"));
        assert!(!a.owns("ab-front-1") && !a.owns("a-side-1"));
        let ids: Vec<&str> = fixture_of("x-front-y-back-2").collect();
        assert_eq!(ids, ["x", "x-front-y"]);
    }

    #[test]
    fn bad_cells_name_their_line_and_column() {
        let e = plan(&format!("{HEADER}\n\ng1,5,2,4,abc,0,a,b\n")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "plan.csv line 3, column depth_m: \"abc\" is not a number"
        );
    }
}
