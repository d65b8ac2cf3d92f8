//! File formats of a map directory: ROS `map.yaml` + PGM/PNG, `footprints.geojson`, and
//! `MapDir::load` over them.

use std::path::Path;
use vlgloc::map::check::check_map;
use vlgloc::map::geojson::{
    footprints_to_geojson, load_footprints, parse_footprints, save_footprints,
};
use vlgloc::map::ros::{MapMode, load_ros_map, occupancy_to_png_bytes, save_ros_map};
use vlgloc::map::{MapDir, OccupancyGrid};

const YAML_KEYS: &str =
    "resolution: 0.1\norigin: [-1.0, 2.0, 0.0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) {
    std::fs::write(dir.join(name), bytes).unwrap();
}

/// A `map.yaml` for `image` with the common keys plus `extra` lines.
fn write_yaml(dir: &Path, image: &str, extra: &str) {
    write(
        dir,
        "map.yaml",
        format!("image: {image}\n{YAML_KEYS}{extra}"),
    );
}

fn load(dir: &Path) -> OccupancyGrid {
    load_ros_map(&dir.join("map.yaml")).unwrap().0
}

/// Rows from the top (highest y) down, as they appear in the image.
fn rows_top_down(grid: &OccupancyGrid) -> Vec<Vec<i8>> {
    grid.cells
        .chunks(grid.width)
        .rev()
        .map(<[i8]>::to_vec)
        .collect()
}

#[test]
fn ros_round_trip_keeps_cells_resolution_and_origin() {
    let dir = tempfile::tempdir().unwrap();
    let mut grid = OccupancyGrid::new_filled(7, 4, 0.05, [-3.25, 1.5, 0.125], 0);
    for (i, cell) in grid.cells.iter_mut().enumerate() {
        *cell = [-1, 0, 100][i * 7 % 3];
    }
    save_ros_map(&grid, dir.path(), "store").unwrap();
    let (back, meta) = load_ros_map(&dir.path().join("map.yaml")).unwrap();
    assert_eq!(back, grid);
    assert_eq!(meta.image, "store.pgm");
    assert_eq!(meta.mode, MapMode::Trinary);
    assert!(!meta.negate);
    let pgm = std::fs::read(dir.path().join("store.pgm")).unwrap();
    assert!(pgm.starts_with(b"P5\n7 4\n255\n"));
}

#[test]
fn ros_round_trip_of_scale_values_is_lossless() {
    let dir = tempfile::tempdir().unwrap();
    let mut grid = OccupancyGrid::new_filled(5, 3, 0.1, [0.5, -0.5, 0.0], -1);
    grid.cells[..8].copy_from_slice(&[0, 1, 17, 49, 50, 98, 99, 100]);
    save_ros_map(&grid, dir.path(), "scaled").unwrap();
    let (back, meta) = load_ros_map(&dir.path().join("map.yaml")).unwrap();
    assert_eq!(meta.mode, MapMode::Raw);
    assert_eq!(back, grid);
}

#[test]
fn top_image_row_becomes_the_highest_grid_row() {
    let dir = tempfile::tempdir().unwrap();
    // 3 × 2 image; top row: black, white, gray 205; bottom row: white, white, black.
    let mut pgm = b"P5\n3 2\n255\n".to_vec();
    pgm.extend_from_slice(&[0, 254, 205, 254, 254, 0]);
    write(dir.path(), "binary.pgm", pgm);
    write_yaml(dir.path(), "binary.pgm", "negate: 0\n");
    let grid = load(dir.path());
    assert_eq!((grid.width, grid.height), (3, 2));
    assert_eq!(
        grid.cells[grid.index(0, 1)],
        100,
        "top-left pixel is grid row height-1"
    );
    assert_eq!(
        rows_top_down(&grid),
        vec![vec![100, 0, -1], vec![0, 0, 100]]
    );
    assert_eq!(grid.origin, [-1.0, 2.0, 0.0]);
    assert_eq!(grid.resolution_m, 0.1);

    // The same picture as ASCII P2 with maxval 255 loads the same.
    write(
        dir.path(),
        "ascii.pgm",
        "P2\n# comment\n3 2\n255\n0 254 205\n254 254 0\n",
    );
    write_yaml(dir.path(), "ascii.pgm", "negate: false\n");
    assert_eq!(load(dir.path()).cells, grid.cells);
}

#[test]
fn negate_swaps_black_and_white() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "m.pgm", "P2\n3 1\n255\n0 255 128\n");
    write_yaml(dir.path(), "m.pgm", "negate: 1\n");
    // occ = v / 255: 0 → free, 1 → occupied, 0.502 → unknown.
    assert_eq!(load(dir.path()).cells, vec![0, 100, -1]);
    write_yaml(dir.path(), "m.pgm", "negate: true\n");
    assert_eq!(load(dir.path()).cells, vec![0, 100, -1]);
    write_yaml(dir.path(), "m.pgm", "negate: 0\n");
    assert_eq!(load(dir.path()).cells, vec![100, 0, -1]);
}

#[test]
fn scale_mode_interpolates_between_the_thresholds() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "m.pgm", "P2\n4 1\n255\n255 0 128 180\n");
    write_yaml(dir.path(), "m.pgm", "negate: 0\nmode: scale\n");
    let scaled = |v: f64| {
        let occ = (255.0 - v) / 255.0;
        (99.0 * (occ - 0.196) / (0.65 - 0.196)).round() as i8
    };
    assert_eq!(
        load(dir.path()).cells,
        vec![0, 100, scaled(128.0), scaled(180.0)]
    );
    assert_eq!(scaled(128.0), 66);

    write_yaml(dir.path(), "m.pgm", "negate: 0\nmode: raw\n");
    assert_eq!(load(dir.path()).cells, vec![-1, 0, -1, -1]);
}

#[test]
fn png_alpha_zero_is_unknown() {
    let dir = tempfile::tempdir().unwrap();
    // 2 × 2 RGBA: opaque white, transparent white / opaque black, opaque red (mean 85).
    let pixels: [u8; 16] = [
        255, 255, 255, 255, 255, 255, 255, 0, 0, 0, 0, 255, 255, 0, 0, 255,
    ];
    image::save_buffer(
        dir.path().join("m.png"),
        &pixels,
        2,
        2,
        image::ExtendedColorType::Rgba8,
    )
    .unwrap();
    write_yaml(dir.path(), "m.png", "negate: 0\n");
    assert_eq!(
        rows_top_down(&load(dir.path())),
        vec![vec![0, -1], vec![100, 100]]
    );
    write_yaml(dir.path(), "m.png", "negate: 0\nmode: scale\n");
    assert_eq!(
        rows_top_down(&load(dir.path())),
        vec![vec![0, -1], vec![100, 100]]
    );
}

#[test]
fn absolute_image_paths_are_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let image_dir = tempfile::tempdir().unwrap();
    let image = image_dir.path().join("elsewhere.pgm");
    std::fs::write(&image, "P2\n1 1\n255\n0\n").unwrap();
    write_yaml(dir.path(), &image.display().to_string(), "negate: 0\n");
    assert_eq!(load(dir.path()).cells, vec![100]);
}

#[test]
fn yaml_errors_name_the_file_and_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = dir.path().join("map.yaml");
    write(dir.path(), "map.yaml", format!("image: m.pgm\n{YAML_KEYS}"));
    let e = load_ros_map(&yaml).unwrap_err().to_string();
    assert!(
        e.contains(&yaml.display().to_string()) && e.contains("`negate`"),
        "{e}"
    );

    write_yaml(dir.path(), "m.pgm", "negate: 0\nresolution: 0\n");
    let e = load_ros_map(&yaml).unwrap_err().to_string();
    assert!(e.contains("map.yaml") && e.contains("resolution"), "{e}");

    write_yaml(dir.path(), "missing.pgm", "negate: 0\n");
    let e = load_ros_map(&yaml).unwrap_err().to_string();
    assert!(e.contains("map.yaml") && e.contains("missing.pgm"), "{e}");

    write(dir.path(), "junk.pgm", "not an image");
    write_yaml(dir.path(), "junk.pgm", "negate: 0\n");
    let e = load_ros_map(&yaml).unwrap_err().to_string();
    assert!(e.contains("junk.pgm") && e.contains("cannot decode"), "{e}");
}

#[test]
fn png_bytes_put_the_highest_row_on_top() {
    let mut grid = OccupancyGrid::new_filled(2, 3, 0.1, [0.0; 3], 0);
    let (top_right, bottom_left) = (grid.index(1, 2), grid.index(0, 0));
    grid.cells[top_right] = 100;
    grid.cells[bottom_left] = -1;
    let png = image::load_from_memory(&occupancy_to_png_bytes(&grid))
        .unwrap()
        .to_luma8();
    assert_eq!(png.dimensions(), (2, 3));
    assert_eq!(png.as_raw(), &vec![254, 0, 254, 254, 205, 254]);
}

// ---------------------------------------------------------------------------------------
// footprints.geojson
// ---------------------------------------------------------------------------------------

fn feature(id: &str, label: &str, geometry: &str) -> String {
    format!(
        r#"{{"type":"Feature","properties":{{"id":"{id}","label":"{label}"}},"geometry":{geometry}}}"#
    )
}

fn polygon(ring: &str) -> String {
    format!(r#"{{"type":"Polygon","coordinates":[{ring}]}}"#)
}

const SQUARE: &str = "[[0,0],[1,0],[1,1],[0,1],[0,0]]";

fn collection(features: &[String]) -> String {
    format!(
        r#"{{"type":"FeatureCollection","features":[{}]}}"#,
        features.join(",\n")
    )
}

fn parse_error(text: &str) -> String {
    parse_footprints(text, "footprints.geojson")
        .unwrap_err()
        .to_string()
}

#[test]
fn malformed_geojson_errors_name_the_feature() {
    let good = feature("shelf-1", "snack", &polygon(SQUARE));
    assert!(parse_error("{not json").starts_with("footprints.geojson: not valid JSON"));
    assert!(parse_error(r#"{"type":"Feature"}"#).contains(r#"`type` must be "FeatureCollection""#));
    assert!(parse_error("[]").contains("expected a GeoJSON FeatureCollection"));

    let point = feature("lamp", "lamp", r#"{"type":"Point","coordinates":[1,2]}"#);
    assert_eq!(
        parse_error(&collection(&[good.clone(), point])),
        r#"footprints.geojson: feature #1 (id "lamp"): geometry type "Point" is not supported; a footprint needs a Polygon or MultiPolygon"#
    );

    let two_points = feature("shelf-2", "snack", &polygon("[[0,0],[1,0],[0,0]]"));
    assert_eq!(
        parse_error(&collection(&[
            good.clone(),
            good.replace("shelf-1", "x"),
            good.replace("shelf-1", "y"),
            two_points
        ])),
        r#"footprints.geojson: feature #3 (id "shelf-2"): ring 0 has 2 distinct points, a polygon needs at least 3"#
    );

    let overflow = feature("big", "snack", &polygon("[[0,0],[1e999,0],[1,1]]"));
    let e = parse_error(&collection(&[good.clone(), overflow]));
    assert!(
        e.starts_with(
            r#"footprints.geojson: feature #1 (id "big"): ring 0 point 1: 1e999 (line 2)"#
        ),
        "{e}"
    );
    assert!(e.contains("not a finite number"), "{e}");
    let nan = feature("nan", "snack", &polygon("[[0,0],[1,NaN],[1,1]]"));
    let e = parse_error(&collection(&[nan]));
    assert!(
        e.contains(r#"feature #0 (id "nan"): ring 0 point 1: NaN"#),
        "{e}"
    );

    let e = parse_error(&collection(&[good.clone(), good.clone()]));
    assert!(
        e.contains(r#"feature #1 (id "shelf-1"): id "shelf-1" is already used by feature #0"#),
        "{e}"
    );

    let blank = feature("b", "  ", &polygon(SQUARE));
    assert!(
        parse_error(&collection(&[blank]))
            .contains(r#"feature #0 (id "b"): property `label` is empty"#)
    );
    let no_id = good.replace(r#""id":"shelf-1","#, "");
    assert!(parse_error(&collection(&[no_id])).contains("feature #0: property `id` is missing"));

    let bowtie = feature("bow", "snack", &polygon("[[0,0],[1,1],[1,0],[0,1],[0,0]]"));
    assert!(
        parse_error(&collection(&[bowtie]))
            .contains(r#"feature #0 (id "bow"): ring 0 self-intersects"#)
    );
    let flat = feature("flat", "snack", &polygon("[[0,0],[1,0],[2,0],[0,0]]"));
    assert!(parse_error(&collection(&[flat])).contains("ring 0 has zero area"));
    let hole = r#"{"type":"Polygon","coordinates":[[[0,0],[4,0],[4,4],[0,4]],[[1,1],[2,1]]]}"#;
    assert!(
        parse_error(&collection(&[feature("h", "snack", hole)]))
            .contains(r#"(id "h"): ring 1 has 2 distinct"#)
    );
    let multi = r#"{"type":"MultiPolygon","coordinates":[[[[0,0],[1,0],[1,1]]],[[[5,5],[6,5]]]]}"#;
    assert!(
        parse_error(&collection(&[feature("m", "snack", multi)]))
            .contains("polygon 1 ring 0 has 2 distinct")
    );
}

const RICH: &str = r#"{
  "type": "FeatureCollection",
  "name": "store-a",
  "crs": {"type": "name", "properties": {"name": "local-metres"}},
  "features": [
    {
      "type": "Feature",
      "id": 17,
      "bbox": [0, 0, 2, 1],
      "properties": {"zone": "A", "label": "snack", "height_m": 1.8, "id": "shelf-1", "tags": ["x", {"y": null}]},
      "geometry": {"type": "Polygon", "coordinates": [[[0, 0, 0.5], [2, 0, 0.5], [2, 1, 0.5], [0, 1, 0.5]]]}
    },
    {
      "type": "Feature",
      "properties": {"id": "fridges", "label": "drink"},
      "geometry": {"type": "MultiPolygon", "coordinates": [
        [[[5, 5], [5, 6], [6, 6], [6, 5], [5, 5]], [[5.2, 5.2], [5.8, 5.2], [5.8, 5.8], [5.2, 5.8], [5.2, 5.2]]],
        [[[8, 0], [9, 0], [9, 1], [8, 0.0000001]]]
      ]}
    }
  ]
}"#;

#[test]
fn unknown_properties_and_foreign_members_survive_save_and_load() {
    let map = parse_footprints(RICH, "rich.geojson").unwrap();
    let shelf = &map.footprints[0];
    assert_eq!(
        (shelf.id.as_str(), shelf.label.as_str(), shelf.multi),
        ("shelf-1", "snack", false)
    );
    assert_eq!(
        shelf.properties.keys().collect::<Vec<_>>(),
        ["zone", "height_m", "tags"]
    );
    assert_eq!(shelf.extra.keys().collect::<Vec<_>>(), ["id", "bbox"]);
    assert_eq!(
        shelf.polygons[0].exterior,
        vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
    );
    let fridges = &map.footprints[1];
    assert!(fridges.multi);
    assert_eq!(
        (fridges.polygons.len(), fridges.polygons[0].holes.len()),
        (2, 1)
    );
    assert_eq!(map.extra.keys().collect::<Vec<_>>(), ["name", "crs"]);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("footprints.geojson");
    save_footprints(&map, &path).unwrap();
    let back = load_footprints(&path).unwrap();
    assert_eq!(back, map);

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let properties = json["features"][0]["properties"].as_object().unwrap();
    assert_eq!(
        properties.keys().collect::<Vec<_>>(),
        ["id", "label", "zone", "height_m", "tags"]
    );
    assert_eq!(json["features"][0]["bbox"], serde_json::json!([0, 0, 2, 1]));
    assert_eq!(json["crs"]["properties"]["name"], "local-metres");
    let ring = &json["features"][1]["geometry"]["coordinates"][0][0];
    assert_eq!(
        ring.as_array().unwrap().len(),
        5,
        "rings are written closed"
    );
    assert_eq!(ring[0], ring[4]);
    assert_eq!(footprints_to_geojson(&back), json);
}

/// serde_json's default float parser may be off by one ulp on long literals, so that
/// parse → save → parse changes such a coordinate (about 3 % of 17-digit values near 1e-3).
#[test]
fn full_precision_coordinates_round_trip() {
    let ring = "[[0.30000000000000004,-27.270852887090882],[1.2345678901234567,0.00097138138926573889],[0.7,1.000000000000001]]";
    let map = parse_footprints(
        &collection(&[feature("p", "snack", &polygon(ring))]),
        "p.geojson",
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("footprints.geojson");
    save_footprints(&map, &path).unwrap();
    assert_eq!(load_footprints(&path).unwrap(), map);
}

// ---------------------------------------------------------------------------------------
// MapDir
// ---------------------------------------------------------------------------------------

#[test]
fn map_dir_with_neither_file_is_an_empty_map() {
    let dir = tempfile::tempdir().unwrap();
    let e = MapDir::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("empty map"), "{e}");
    // An empty footprint collection alone is still empty.
    write(
        dir.path(),
        "footprints.geojson",
        r#"{"type":"FeatureCollection","features":[]}"#,
    );
    let e = MapDir::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("empty map"), "{e}");
}

#[test]
fn map_dir_loads_and_checks() {
    let dir = tempfile::tempdir().unwrap();
    let grid = OccupancyGrid::new_filled(40, 20, 0.25, [0.0, 0.0, 0.0], 0);
    save_ros_map(&grid, dir.path(), "map").unwrap();
    write(dir.path(), "footprints.geojson", RICH);
    let map = MapDir::load(dir.path()).unwrap();
    assert_eq!(map.occupancy.as_ref(), Some(&grid));
    assert_eq!(map.footprints.footprints.len(), 2);
    assert!(!map.rig_from_file);

    let report = check_map(&map);
    assert_eq!(
        report.labels,
        vec![("drink".to_string(), 1), ("snack".to_string(), 1)]
    );
    // The grid spans 10 × 5 m: one fridge part (5..6, 5..6) is off it, the other on it.
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);
    assert!(
        report.warnings[0].contains(r#"footprint "fridges" (label "drink") lies partly outside"#),
        "{:?}",
        report.warnings
    );
    let text = report.to_string();
    assert!(
        text.contains("40 × 20 cells") && text.contains(r#""drink""#),
        "{text}"
    );
}
