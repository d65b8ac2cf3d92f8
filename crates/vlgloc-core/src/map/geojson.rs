//! `footprints.geojson`: an RFC 7946 FeatureCollection whose coordinates are local map
//! metres (not WGS 84). Each Feature is one footprint with a Polygon or MultiPolygon and the
//! properties `id` (unique) and `label`. Everything else in the file is preserved verbatim.
//!
//! Parsing walks a `serde_json::Value` by hand so that every error names the feature
//! (`feature #i` is `features[i]`, 0-based), its id, and the ring or field at fault.

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::geometry::Aabb;
use crate::limits::Limits;
use crate::limits::caps::{MAX_COORDINATE_M, MAX_MAP_EXTENT_M, too_many};
use crate::map::footprints::{Footprint, FootprintMap, Polygon};
use crate::map::ring::validate_ring;
use serde_json::{Map, Value};
use std::collections::HashMap;
use std::path::Path;

pub fn load_footprints(path: &Path) -> Result<FootprintMap> {
    load_footprints_with(path, &Limits::default())
}

/// Load within `limits`: a file larger than `max_map_bytes` is refused before it is read.
pub fn load_footprints_with(path: &Path, limits: &Limits) -> Result<FootprintMap> {
    let text = crate::files::read_text_within(path, limits.max_map_bytes, "--max-map-bytes")?;
    parse_footprints_with(&text, &path.display().to_string(), limits)
}

/// Write `map` as indented JSON with each position on one line. The text is parsed back
/// before writing, so a footprint built in memory that the loader would refuse (e.g. a NaN
/// vertex) is an error, not a bad file.
pub fn save_footprints(map: &FootprintMap, path: &Path) -> Result<()> {
    let text = footprints_to_text(map);
    parse_footprints(&text, &path.display().to_string())?;
    write_atomic(path, text.as_bytes())
}

/// The text of a footprints file: indented, each position on one line (see
/// [`save_footprints`]), ending in a newline.
pub fn footprints_to_text(map: &FootprintMap) -> String {
    let mut text = String::new();
    write_indented(&mut text, &footprints_to_geojson(map), 0);
    text.push('\n');
    text
}

/// Pretty JSON as `serde_json::to_string_pretty` writes it, except that arrays of numbers
/// (positions, `bbox`) stay on one line: a 1000-vertex footprint is 1000 lines, not 4000.
fn write_indented(out: &mut String, value: &Value, depth: usize) {
    const INDENT: &str = "  ";
    let scalar = |v: &Value| serde_json::to_string(v).expect("a JSON value serialises");
    match value {
        Value::Array(items) if !items.is_empty() && items.iter().all(Value::is_number) => {
            let items: Vec<String> = items.iter().map(scalar).collect();
            out.push('[');
            out.push_str(&items.join(", "));
            out.push(']');
        }
        Value::Array(items) if !items.is_empty() => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                out.push_str(if i == 0 { "\n" } else { ",\n" });
                out.push_str(&INDENT.repeat(depth + 1));
                write_indented(out, item, depth + 1);
            }
            out.push('\n');
            out.push_str(&INDENT.repeat(depth));
            out.push(']');
        }
        Value::Object(members) if !members.is_empty() => {
            out.push('{');
            for (i, (key, member)) in members.iter().enumerate() {
                out.push_str(if i == 0 { "\n" } else { ",\n" });
                out.push_str(&INDENT.repeat(depth + 1));
                out.push_str(&scalar(&Value::String(key.clone())));
                out.push_str(": ");
                write_indented(out, member, depth + 1);
            }
            out.push('\n');
            out.push_str(&INDENT.repeat(depth));
            out.push('}');
        }
        // Scalars and empty containers.
        other => out.push_str(&scalar(other)),
    }
}

/// Parse the text of a footprints file within the default [`Limits`]; `location` names it
/// in errors.
pub fn parse_footprints(text: &str, location: &str) -> Result<FootprintMap> {
    parse_footprints_with(text, location, &Limits::default())
}

/// Parse within `limits`: bytes, features, vertices (counted before any ring is
/// validated), and the length of ids and labels.
pub fn parse_footprints_with(text: &str, location: &str, limits: &Limits) -> Result<FootprintMap> {
    if text.len() > limits.max_map_bytes {
        return Err(Error::format(
            location,
            too_many(text.len(), "bytes", limits.max_map_bytes, "--max-map-bytes"),
        ));
    }
    let (root, non_finite) = parse_json(text, location)?;
    let map = footprints_from_value(&root, location, limits)?;
    // A non-finite number outside any coordinate (e.g. in a property) is still invalid JSON.
    if let Some(first) = non_finite.first() {
        return Err(first.error(location));
    }
    Ok(map)
}

// ---------------------------------------------------------------------------------------
// JSON text with non-finite numbers
// ---------------------------------------------------------------------------------------

/// serde_json refuses `NaN`, `Infinity` and numbers out of f64 range (`1e999`) with a bare
/// "expected value at line 7 column 20". To say which feature and ring holds such a number,
/// each one is replaced by a marker string and the text parsed again; the coordinate parser
/// then reports the marker in context.
const NON_FINITE_MARKER: &str = "\u{1}non-finite:";
/// Beyond this many the file is hopeless; report the first one without context.
const MAX_NON_FINITE: usize = 64;

struct NonFinite {
    line: usize,
    literal: String,
}

impl NonFinite {
    fn marker(&self) -> String {
        // Written as a JSON string literal; `literal` holds only [A-Za-z0-9.+-].
        format!("\"\\u0001non-finite:{}:{}\"", self.line, self.literal)
    }

    fn from_marker(s: &str) -> Option<NonFinite> {
        let (line, literal) = s.strip_prefix(NON_FINITE_MARKER)?.split_once(':')?;
        Some(NonFinite {
            line: line.parse().ok()?,
            literal: literal.to_string(),
        })
    }

    fn describe(&self) -> String {
        format!(
            "{} (line {}) is not a finite number; JSON numbers must be finite",
            self.literal, self.line
        )
    }

    fn error(&self, location: &str) -> Error {
        Error::format(location, self.describe())
    }
}

/// Whether a string value is a stand-in for a non-finite number rather than text.
fn is_marker(s: &str) -> bool {
    s.starts_with(NON_FINITE_MARKER)
}

fn parse_json(text: &str, location: &str) -> Result<(Value, Vec<NonFinite>)> {
    let mut text = std::borrow::Cow::Borrowed(text);
    let mut found: Vec<NonFinite> = Vec::new();
    loop {
        let err = match serde_json::from_str::<Value>(&text) {
            Ok(value) => return Ok((value, found)),
            Err(err) => err,
        };
        let literal = non_finite_literal_at(&text, err.line(), err.column());
        match literal {
            Some(range) if found.len() < MAX_NON_FINITE => {
                let non_finite = NonFinite {
                    line: err.line(),
                    literal: text[range.clone()].to_string(),
                };
                // Same line count after the replacement, so later line numbers stay true.
                text.to_mut().replace_range(range, &non_finite.marker());
                found.push(non_finite);
            }
            // Report the first problem in the file; after a replacement the columns of a
            // later syntax error on the same line would be off.
            _ => match found.first() {
                Some(first) => return Err(first.error(location)),
                None => return Err(Error::format(location, format!("not valid JSON: {err}"))),
            },
        }
    }
}

/// The byte range of a non-finite number literal (`NaN`, `-Infinity`, `1e999`) at a
/// serde_json error position (1-based line, column of the offending byte), if there is one.
fn non_finite_literal_at(text: &str, line: usize, column: usize) -> Option<std::ops::Range<usize>> {
    let line_start = if line <= 1 {
        0
    } else {
        text.match_indices('\n').nth(line - 2)?.0 + 1
    };
    let bytes = text.as_bytes();
    let at = (line_start + column.saturating_sub(1)).min(bytes.len().checked_sub(1)?);
    let is_literal_byte = |b: u8| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'+' | b'-');
    if !is_literal_byte(bytes[at]) {
        return None;
    }
    let start = (0..at)
        .rev()
        .take_while(|&i| is_literal_byte(bytes[i]))
        .last()
        .unwrap_or(at);
    let end = (at..bytes.len())
        .find(|&i| !is_literal_byte(bytes[i]))
        .unwrap_or(bytes.len());
    // Rust's parser reads NaN/inf/infinity (any case) and overflows 1e999 to infinity;
    // anything else at the error position (`2a`, `nul`) is an ordinary syntax error.
    let value: f64 = text[start..end].parse().ok()?;
    (!value.is_finite()).then_some(start..end)
}

// ---------------------------------------------------------------------------------------
// Value → FootprintMap
// ---------------------------------------------------------------------------------------

/// A short description of a JSON value for error messages.
fn describe(value: &Value) -> String {
    match value {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => match NonFinite::from_marker(s) {
            Some(non_finite) => non_finite.literal,
            // Errors never repeat more than a little of a (possibly huge) string.
            None if s.chars().count() > 60 => {
                format!("{:?}…", s.chars().take(60).collect::<String>())
            }
            None => format!("{s:?}"),
        },
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

fn footprints_from_value(root: &Value, location: &str, limits: &Limits) -> Result<FootprintMap> {
    let bad = |detail: String| Error::format(location, detail);
    let Value::Object(collection) = root else {
        return Err(bad(format!(
            "expected a GeoJSON FeatureCollection object, got {}",
            describe(root)
        )));
    };
    match collection.get("type") {
        Some(Value::String(t)) if t == "FeatureCollection" => {}
        Some(other) => {
            return Err(bad(format!(
                "`type` must be \"FeatureCollection\", got {}",
                describe(other)
            )));
        }
        None => return Err(bad("missing `type`; expected \"FeatureCollection\"".into())),
    }
    let features = match collection.get("features") {
        Some(Value::Array(features)) => features,
        Some(other) => {
            return Err(bad(format!(
                "`features` must be an array, got {}",
                describe(other)
            )));
        }
        None => return Err(bad("missing `features` array".into())),
    };

    if features.len() > limits.max_features {
        return Err(bad(too_many(
            features.len(),
            "features",
            limits.max_features,
            "--max-features",
        )));
    }
    let mut footprints = Vec::with_capacity(features.len());
    let mut first_use_of_id: HashMap<String, usize> = HashMap::new();
    let mut budget = VertexBudget {
        used: 0,
        limit: limits.max_vertices,
    };
    let mut extent = Aabb::empty();
    for (index, feature) in features.iter().enumerate() {
        let footprint = parse_feature(feature, index, location, limits, &mut budget)?;
        let named = || feature_location(location, index, Some(&footprint.id));
        if let Some(&earlier) = first_use_of_id.get(&footprint.id) {
            return Err(Error::format(
                named(),
                format!(
                    "id {:?} is already used by feature #{earlier}; ids must be unique",
                    footprint.id
                ),
            ));
        }
        extent = extent.union(&footprint.aabb());
        check_extent(&extent).map_err(|e| Error::format(named(), e))?;
        first_use_of_id.insert(footprint.id.clone(), index);
        footprints.push(footprint);
    }
    Ok(FootprintMap {
        footprints,
        extra: foreign_members(collection, &["type", "features"]),
    })
}

/// The footprints' bounding box so far within [`MAX_MAP_EXTENT_M`] on each side; the
/// caller names the feature that stretched it.
fn check_extent(extent: &Aabb) -> Detail<()> {
    let (w, h) = (extent.width(), extent.height());
    if w > MAX_MAP_EXTENT_M || h > MAX_MAP_EXTENT_M {
        let mm = |v: f64| (v * 1000.0).round() / 1000.0;
        return Err(format!(
            "stretches the footprints' bounding box to {} × {} m; a map's footprints must fit \
             in {MAX_MAP_EXTENT_M} × {MAX_MAP_EXTENT_M} m (MAX_MAP_EXTENT_M)",
            mm(w),
            mm(h)
        ));
    }
    Ok(())
}

fn feature_location(location: &str, index: usize, id: Option<&str>) -> String {
    match id {
        Some(id) => format!("{location}: feature #{index} (id {id:?})"),
        None => format!("{location}: feature #{index}"),
    }
}

fn foreign_members(object: &Map<String, Value>, known: &[&str]) -> Map<String, Value> {
    object
        .iter()
        .filter(|(key, _)| !known.contains(&key.as_str()))
        .map(|(key, value)| (key.clone(), value.clone()))
        .collect()
}

/// Vertices of the map so far against `--max-vertices`.
struct VertexBudget {
    used: usize,
    limit: usize,
}

impl VertexBudget {
    /// Whether `n` more vertices would still fit.
    fn room_for(&self, n: usize) -> Detail<()> {
        let total = self.used.saturating_add(n);
        if total > self.limit {
            return Err(format!(
                "brings the map to {}",
                too_many(total, "vertices", self.limit, "--max-vertices")
            ));
        }
        Ok(())
    }

    fn take(&mut self, n: usize) -> Detail<()> {
        self.room_for(n)?;
        self.used += n;
        Ok(())
    }
}

fn parse_feature(
    value: &Value,
    index: usize,
    location: &str,
    limits: &Limits,
    budget: &mut VertexBudget,
) -> Result<Footprint> {
    let unnamed = feature_location(location, index, None);
    let bad = |detail: String| Error::format(&unnamed, detail);
    let Value::Object(feature) = value else {
        return Err(bad(format!(
            "expected a Feature object, got {}",
            describe(value)
        )));
    };
    match feature.get("type") {
        Some(Value::String(t)) if t == "Feature" => {}
        Some(other) => {
            return Err(bad(format!(
                "`type` must be \"Feature\", got {}",
                describe(other)
            )));
        }
        None => return Err(bad("missing `type`; expected \"Feature\"".into())),
    }
    let properties = match feature.get("properties") {
        Some(Value::Object(properties)) => properties,
        Some(Value::Null) | None => {
            return Err(bad(
                "has no `properties`; a footprint needs the properties `id` and `label`".into(),
            ));
        }
        Some(other) => {
            return Err(bad(format!(
                "`properties` must be an object, got {}",
                describe(other)
            )));
        }
    };
    let id = required_text(properties, "id", limits)
        .map_err(bad)?
        .to_string();
    let named = feature_location(location, index, Some(&id));
    let bad = |detail: String| Error::format(&named, detail);
    let label = required_text(properties, "label", limits)
        .map_err(bad)?
        .to_string();
    let (polygons, multi) = parse_geometry(feature.get("geometry"), budget).map_err(bad)?;
    Ok(Footprint {
        id,
        label,
        polygons,
        multi,
        properties: foreign_members(properties, &["id", "label"]),
        extra: foreign_members(feature, &["type", "geometry", "properties"]),
    })
}

/// Errors below the feature level are plain strings; the caller adds the feature's name.
type Detail<T> = std::result::Result<T, String>;

/// A property that must be a string with something other than whitespace in it.
fn required_text<'a>(
    properties: &'a Map<String, Value>,
    key: &str,
    limits: &Limits,
) -> Detail<&'a str> {
    if let Some(Value::String(text)) = properties.get(key) {
        limits.check_text(&format!("property `{key}`"), text)?;
    }
    match properties.get(key) {
        Some(Value::String(text)) if !is_marker(text) && text.trim().is_empty() => {
            Err(format!("property `{key}` is empty"))
        }
        Some(Value::String(text)) if !is_marker(text) => Ok(text),
        Some(other) => Err(format!(
            "property `{key}` must be a string, got {}",
            describe(other)
        )),
        None => Err(format!("property `{key}` is missing")),
    }
}

fn parse_geometry(
    geometry: Option<&Value>,
    budget: &mut VertexBudget,
) -> Detail<(Vec<Polygon>, bool)> {
    const NEED: &str = "a footprint needs a Polygon or MultiPolygon";
    let geometry = match geometry {
        Some(Value::Object(geometry)) => geometry,
        Some(Value::Null) | None => return Err(format!("has no geometry; {NEED}")),
        Some(other) => {
            return Err(format!(
                "`geometry` must be an object, got {}",
                describe(other)
            ));
        }
    };
    let kind = match geometry.get("type") {
        Some(Value::String(kind)) => kind.as_str(),
        Some(other) => {
            return Err(format!(
                "geometry `type` must be a string, got {}",
                describe(other)
            ));
        }
        None => return Err(format!("geometry has no `type`; {NEED}")),
    };
    if kind != "Polygon" && kind != "MultiPolygon" {
        return Err(format!(
            "geometry type {} is not supported; {NEED}",
            describe(&Value::String(kind.to_string()))
        ));
    }
    let Some(coordinates) = geometry.get("coordinates") else {
        return Err(format!("{kind} has no `coordinates`"));
    };
    if kind == "Polygon" {
        return Ok((vec![parse_polygon(coordinates, None, budget)?], false));
    }
    let parts = as_array(coordinates, "MultiPolygon coordinates")?;
    if parts.is_empty() {
        return Err("MultiPolygon has no polygons".into());
    }
    let polygons = parts
        .iter()
        .enumerate()
        .map(|(k, part)| parse_polygon(part, Some(k), budget))
        .collect::<Detail<Vec<_>>>()?;
    Ok((polygons, true))
}

fn as_array<'a>(value: &'a Value, what: &str) -> Detail<&'a Vec<Value>> {
    match value {
        Value::Array(items) => Ok(items),
        other => Err(format!("{what} must be an array, got {}", describe(other))),
    }
}

/// `part` is the polygon's index within a MultiPolygon.
fn parse_polygon(value: &Value, part: Option<usize>, budget: &mut VertexBudget) -> Detail<Polygon> {
    let name = part.map_or_else(|| "Polygon".to_string(), |k| format!("polygon {k}"));
    let rings = as_array(value, &format!("{name} coordinates"))?;
    if rings.is_empty() {
        return Err(format!("{name} has no rings"));
    }
    let ring_prefix = part.map(|k| format!("polygon {k} ")).unwrap_or_default();
    let mut parsed = Vec::with_capacity(rings.len().min(1024));
    for (r, ring) in rings.iter().enumerate() {
        parsed.push(parse_ring(ring, &format!("{ring_prefix}ring {r}"), budget)?);
    }
    let mut parsed = parsed.into_iter();
    let exterior = parsed.next().expect("at least one ring");
    Ok(Polygon {
        exterior,
        holes: parsed.collect(),
    })
}

fn parse_ring(value: &Value, name: &str, budget: &mut VertexBudget) -> Detail<Vec<[f64; 2]>> {
    let positions = as_array(value, name)?;
    // Refused before anything is allocated or validated when even the fewest vertices the
    // positions can make (a closing point is no vertex) exceed the budget.
    budget
        .room_for(positions.len().saturating_sub(1))
        .map_err(|e| format!("{name} {e}"))?;
    let mut ring = positions
        .iter()
        .enumerate()
        .map(|(i, position)| parse_position(position).map_err(|e| format!("{name} point {i}: {e}")))
        .collect::<Detail<Vec<_>>>()?;
    // A point repeating its predecessor adds no edge; the closing point repeats the first.
    ring.dedup();
    while ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    budget.take(ring.len()).map_err(|e| format!("{name} {e}"))?;
    validate_ring(&ring).map_err(|e| format!("{name} {e}"))?;
    Ok(ring)
}

fn parse_position(value: &Value) -> Detail<[f64; 2]> {
    let numbers = as_array(value, "a position")?;
    if numbers.len() < 2 {
        return Err(format!(
            "a position needs x and y, got {} number(s)",
            numbers.len()
        ));
    }
    // A third coordinate (height) is allowed and ignored.
    let coordinate = |v: &Value| match v {
        Value::Number(n) => match n.as_f64().filter(|x| x.is_finite()) {
            Some(x) if x.abs() <= MAX_COORDINATE_M => Ok(x),
            Some(_) => Err(format!(
                "{n} is out of range: coordinates are map metres within ±{MAX_COORDINATE_M} m \
                 (MAX_COORDINATE_M: poses are f32, kept to 1 mm)"
            )),
            None => Err(format!("{n} is not a finite number")),
        },
        Value::String(s) => match NonFinite::from_marker(s) {
            Some(non_finite) => Err(non_finite.describe()),
            None => Err(format!("coordinates must be numbers, got {s:?}")),
        },
        other => Err(format!(
            "coordinates must be numbers, got {}",
            describe(other)
        )),
    };
    Ok([coordinate(&numbers[0])?, coordinate(&numbers[1])?])
}

// ---------------------------------------------------------------------------------------
// FootprintMap → Value
// ---------------------------------------------------------------------------------------

/// The GeoJSON document: collection foreign members first, then the features; in each
/// feature its foreign members, then `properties` (`id`, `label`, then the preserved ones)
/// and `geometry` with closed rings in the stored orientation.
pub fn footprints_to_geojson(map: &FootprintMap) -> Value {
    let mut collection = Map::new();
    collection.insert("type".into(), "FeatureCollection".into());
    extend_skipping(&mut collection, &map.extra, &["type", "features"]);
    collection.insert(
        "features".into(),
        map.footprints.iter().map(feature_to_value).collect(),
    );
    Value::Object(collection)
}

fn extend_skipping(
    target: &mut Map<String, Value>,
    source: &Map<String, Value>,
    reserved: &[&str],
) {
    for (key, value) in source {
        if !reserved.contains(&key.as_str()) {
            target.insert(key.clone(), value.clone());
        }
    }
}

fn feature_to_value(footprint: &Footprint) -> Value {
    let mut properties = Map::new();
    properties.insert("id".into(), footprint.id.clone().into());
    properties.insert("label".into(), footprint.label.clone().into());
    extend_skipping(&mut properties, &footprint.properties, &["id", "label"]);

    let geometry = if footprint.multi || footprint.polygons.len() != 1 {
        let polygons: Vec<Value> = footprint.polygons.iter().map(polygon_to_value).collect();
        serde_json::json!({"type": "MultiPolygon", "coordinates": polygons})
    } else {
        serde_json::json!({"type": "Polygon", "coordinates": polygon_to_value(&footprint.polygons[0])})
    };

    let mut feature = Map::new();
    feature.insert("type".into(), "Feature".into());
    extend_skipping(
        &mut feature,
        &footprint.extra,
        &["type", "geometry", "properties"],
    );
    feature.insert("properties".into(), Value::Object(properties));
    feature.insert("geometry".into(), geometry);
    Value::Object(feature)
}

fn polygon_to_value(polygon: &Polygon) -> Value {
    polygon
        .rings()
        .map(|ring| {
            let closing = ring.first().into_iter();
            ring.iter()
                .chain(closing)
                .map(|p| serde_json::json!([p[0], p[1]]))
                .collect::<Value>()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: &str = "[[0,0],[1,0],[1,1],[0,1],[0,0]]";

    fn collection(features: &str) -> String {
        format!(r#"{{"type":"FeatureCollection","features":[{features}]}}"#)
    }

    fn feature(id: &str, coordinates: &str) -> String {
        format!(
            r#"{{"type":"Feature","properties":{{"id":"{id}","label":"shelf"}},"geometry":{{"type":"Polygon","coordinates":[{coordinates}]}}}}"#
        )
    }

    fn ring_error(ring: &str) -> String {
        parse_footprints(&collection(&feature("f", ring)), "fp.geojson")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn closed_and_open_rings_are_the_same() {
        let open =
            parse_footprints(&collection(&feature("a", "[[0,0],[1,0],[1,1],[0,1]]")), "x").unwrap();
        let closed = parse_footprints(&collection(&feature("a", SQUARE)), "x").unwrap();
        assert_eq!(open, closed);
        assert_eq!(open.footprints[0].polygons[0].exterior.len(), 4);
    }

    #[test]
    fn ring_errors_name_the_feature_and_ring() {
        assert_eq!(
            ring_error("[[0,0],[1,0],[0,0]]"),
            r#"fp.geojson: feature #0 (id "f"): ring 0 has 2 distinct points, a polygon needs at least 3"#
        );
        assert!(ring_error("[[0,0],[1,1],[2,2]]").contains("ring 0 has zero area"));
        let bowtie = ring_error("[[0,0],[1,1],[1,0],[0,1]]");
        assert!(
            bowtie.contains("ring 0 self-intersects: edge 0"),
            "{bowtie}"
        );
        let spike = ring_error("[[0,0],[2,0],[1,0],[1,1]]");
        assert!(spike.contains("self-intersects"), "{spike}");
        assert!(
            ring_error("[[0,0],[1,0],[1,\"a\"]]")
                .contains("ring 0 point 2: coordinates must be numbers")
        );
    }

    #[test]
    fn non_finite_literals_are_located() {
        for literal in ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"] {
            let text = collection(&feature("f", &format!("[[0,0],[1,0],[1,{literal}],[0,1]]")));
            let e = parse_footprints(&text, "fp.geojson")
                .unwrap_err()
                .to_string();
            assert_eq!(
                e,
                format!(
                    r#"fp.geojson: feature #0 (id "f"): ring 0 point 2: {literal} (line 1) is not a finite number; JSON numbers must be finite"#
                ),
            );
        }
        let text = collection(&feature("f", SQUARE))
            .replace(r#""label":"shelf""#, "\"label\":\"shelf\",\n\"h\":NaN");
        let e = parse_footprints(&text, "fp.geojson")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "fp.geojson: NaN (line 2) is not a finite number; JSON numbers must be finite"
        );
        let e = parse_footprints("[1, 2a]", "fp.geojson")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("fp.geojson: not valid JSON: "), "{e}");
    }

    #[test]
    fn indented_text_is_the_same_json() {
        let value = serde_json::json!({"a": [1, 2.5, -3e-7], "b": {"c\"\n": [], "d": {}, "e": [[0.0, 1.0], "x", null]}});
        let mut text = String::new();
        write_indented(&mut text, &value, 0);
        assert_eq!(serde_json::from_str::<Value>(&text).unwrap(), value);
        assert!(text.contains("\"a\": [1, 2.5, -3e-7],\n"), "{text}");
        assert!(text.contains("[0.0, 1.0]"), "{text}");
    }

    #[test]
    fn footprints_must_fit_the_coordinate_bound_and_the_map_extent() {
        let square = |x: f64, y: f64, side: f64| {
            format!(
                "[[{x},{y}],[{},{y}],[{},{}],[{x},{}]]",
                x + side,
                x + side,
                y + side,
                y + side
            )
        };
        let parse = |features: &[(&str, String)]| {
            let features: Vec<String> = features.iter().map(|(id, r)| feature(id, r)).collect();
            parse_footprints(&collection(&features.join(",")), "fp.geojson")
        };
        // A 50 km square: its far corner is past what f32 poses hold to 1 mm.
        let e = parse(&[("huge", square(0.0, 0.0, 50_000.0))])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(r#"fp.geojson: feature #0 (id "huge"): ring 0 point 1: 50000"#)
                && e.contains("±10000 m"),
            "{e}"
        );
        // Two small squares 5 km apart: the second stretches the box past the cap.
        let e = parse(&[
            ("a", square(-4000.0, 0.0, 1.0)),
            ("b", square(999.0, 0.0, 1.0)),
        ])
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with(r#"fp.geojson: feature #1 (id "b"): "#)
                && e.contains("5000 × 1 m")
                && e.contains("2000 × 2000 m (MAX_MAP_EXTENT_M)"),
            "{e}"
        );
        assert!(parse(&[("a", square(-1000.0, -1000.0, 2000.0))]).is_ok());
    }

    #[test]
    fn caps_are_enforced_before_any_ring_is_validated() {
        let limits = Limits {
            max_features: 2,
            max_vertices: 10,
            max_label_chars: 5,
            ..Limits::default()
        };
        let parse = |text: &str| {
            parse_footprints_with(text, "fp.geojson", &limits)
                .unwrap_err()
                .to_string()
        };
        let three = collection(&[SQUARE; 3].map(|r| feature("a", r)).join(","));
        assert!(parse(&three).contains("3 features; at most 2 are allowed (--max-features)"));
        let big = (0..11)
            .map(|i| format!("[{i},{}]", i % 2))
            .collect::<Vec<_>>()
            .join(",");
        let e = parse(&collection(&feature("f", &format!("[{big}]"))));
        assert!(
            e.contains("vertices; at most 10 are allowed (--max-vertices)"),
            "{e}"
        );
        let e = parse(&collection(&feature("f", SQUARE)).replace("shelf", "shelves"));
        assert!(
            e.contains("property `label` is 7 characters long; at most 5"),
            "{e}"
        );
        assert!(!e.contains("shelves"), "the label is not repeated: {e}");
        let e = ring_error("[[0,0],[1,0],[1,1e12]]");
        assert!(e.contains("out of range"), "{e}");
        // Two squares of 4 vertices fit in 10; the closing points do not count.
        let two = collection(&[feature("a", SQUARE), feature("b", SQUARE)].join(","));
        assert!(parse_footprints_with(&two, "fp.geojson", &limits).is_ok());
    }
}
