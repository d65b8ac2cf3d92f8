//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod plans;
pub mod server;

use std::path::{Path, PathBuf};
use vlgloc::map::{Footprint, FootprintMap, MapDir, Polygon};
use vlgloc::rig::Rig;

/// `vlgloc advise` options that keep a test quick: a coarse grid, a small population, few draws.
pub const ADVISE_FAST: [&str; 8] = [
    "--grid-step",
    "0.5",
    "--headings",
    "8",
    "--population",
    "60000",
    "--samples",
    "8",
];

pub fn demo_store_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/demo-store")
}

pub fn demo_store() -> MapDir {
    MapDir::load(&demo_store_dir()).expect("the bundled demo store loads")
}

pub fn boxes(specs: &[(&str, [f64; 2], [f64; 2])]) -> FootprintMap {
    FootprintMap::new(
        specs
            .iter()
            .enumerate()
            .map(|(i, (label, min, max))| {
                Footprint::new(format!("f{i}"), *label, Polygon::rectangle(*min, *max))
            })
            .collect(),
    )
}

/// A footprint-only map (no occupancy grid) with the paper's rig.
pub fn footprint_map(footprints: FootprintMap) -> MapDir {
    MapDir {
        dir: PathBuf::from("in-memory"),
        occupancy: None,
        footprints,
        rig: Rig::default(),
        rig_from_file: false,
    }
}

/// Copy a directory tree (maps into a scratch directory).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// Run the `vlgloc` binary and insist that it succeeds; its output.
pub fn vlgloc_ok<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Output {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "vlgloc {:?}: {}",
        args.iter().map(|a| a.as_ref()).collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
