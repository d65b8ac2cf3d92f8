//! The prepared geometry on disk, so a second process or a restarted server skips the
//! build: [`PreparedStore`] keeps one file per (map geometry, rig, options, left-out
//! footprints, format, crate version) under a cache directory ([`default_dir`]).
//!
//! A file holds what is costly to build — the visibility table, the hypothesis region and
//! the boundary segments (with walls taken from the grid, those take a while too) — as
//! little-endian arrays with a CRC-32 ([`crate::files::binary`]); the casting trees and
//! the likelihood field are rebuilt from them in milliseconds. The key is a SHA-256 of
//! what [`super::geometry_key`] hashes, so labels are not in it and a relabel reads the
//! same file. Files are written atomically; a damaged, truncated or foreign file is
//! reported as a warning, ignored and rewritten. The directory is kept under a byte budget,
//! the least recently used files removed first.

use super::prepared::{PrepareOptions, PrepareTimings, PreparedMap, timed};
use crate::error::{Error, Result};
use crate::files::binary::{BinReader, BinWriter};
use crate::likelihood::scan::LikelihoodField;
use crate::map::{FootprintIndex, MapDir};
use crate::mcl::hypotheses::HypothesisSpace;
use crate::visibility::RigRays;
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::{Scene, Segment};
use crate::visibility::table::VisibilityTable;
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Bumped whenever the file layout or what is stored changes; part of the key.
pub const FORMAT_VERSION: u32 = 1;
const MAGIC: &[u8; 8] = b"VLGPREP\0";
const EXTENSION: &str = "vlgprep";
/// Default budget of the directory: a supermarket's file is about 0.7 GB.
pub const DEFAULT_MAX_BYTES: u64 = 8 << 30;

/// The default directory: `$VLGLOC_PREPARED_CACHE`, else `$XDG_CACHE_HOME/vlgloc/prepared`,
/// else `$HOME/.cache/vlgloc/prepared`; `None` when none is set or `VLGLOC_NO_CACHE` is set
/// (and not `0`), as for the recognizers' answer cache.
pub fn default_dir() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    if var("VLGLOC_NO_CACHE").is_some_and(|v| v != "0") {
        return None;
    }
    var("VLGLOC_PREPARED_CACHE")
        .map(PathBuf::from)
        .or_else(|| var("XDG_CACHE_HOME").map(|d| Path::new(&d).join("vlgloc/prepared")))
        .or_else(|| var("HOME").map(|h| Path::new(&h).join(".cache/vlgloc/prepared")))
}

/// Hex SHA-256 of everything a prepared map depends on, the file format and the crate
/// version included.
pub fn cache_key(map: &MapDir, options: &PrepareOptions, removed: &[FootprintIndex]) -> String {
    struct Sha(Sha256);
    impl std::hash::Hasher for Sha {
        fn write(&mut self, bytes: &[u8]) {
            self.0.update(bytes);
        }
        fn finish(&self) -> u64 {
            0
        }
    }
    let mut h = Sha(Sha256::new());
    h.0.update(format!(
        "vlgloc-prepared-v{FORMAT_VERSION}-{}",
        env!("CARGO_PKG_VERSION")
    ));
    super::prepared::hash_geometry(map, options, &mut h);
    let mut removed: Vec<u16> = removed.iter().map(|f| f.0).collect();
    removed.sort_unstable();
    removed.dedup();
    std::hash::Hash::hash(&removed, &mut h);
    h.0.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Where a prepared map came from, and its file.
#[derive(Clone, Debug, PartialEq)]
pub struct StoreReport {
    pub path: PathBuf,
    /// Read from the file (else built).
    pub hit: bool,
    /// The file's size, when it exists (read, or written after the build).
    pub file_bytes: Option<u64>,
    /// What went wrong and was worked around: a damaged file rebuilt, a write that failed.
    pub warnings: Vec<String>,
}

/// A directory of prepared maps.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedStore {
    pub dir: PathBuf,
    /// Bytes the directory may hold; older files are removed past it.
    pub max_bytes: u64,
}

impl PreparedStore {
    pub fn new(dir: PathBuf) -> PreparedStore {
        PreparedStore {
            dir,
            max_bytes: DEFAULT_MAX_BYTES,
        }
    }

    pub fn path_of(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.{EXTENSION}"))
    }

    /// The prepared map from its file, else built and written.
    pub fn prepare(
        &self,
        map: &MapDir,
        options: &PrepareOptions,
        removed: &[FootprintIndex],
    ) -> Result<(PreparedMap, StoreReport)> {
        let (loaded, mut report) = self.load(map, options, removed);
        if let Some(p) = loaded {
            return Ok((p, report));
        }
        let p = PreparedMap::with_removed(map, options, removed)?;
        match self.save(&report.path, &p) {
            Ok(bytes) => report.file_bytes = Some(bytes),
            Err(e) => report
                .warnings
                .push(format!("the prepared map was not cached: {e}")),
        }
        Ok((p, report))
    }

    /// The prepared map from its file, if there is a sound one; a damaged one is a warning.
    pub fn load(
        &self,
        map: &MapDir,
        options: &PrepareOptions,
        removed: &[FootprintIndex],
    ) -> (Option<PreparedMap>, StoreReport) {
        let key = cache_key(map, options, removed);
        let mut report = StoreReport {
            path: self.path_of(&key),
            hit: false,
            file_bytes: None,
            warnings: vec![],
        };
        let file = match std::fs::File::open(&report.path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return (None, report),
            Err(e) => {
                report
                    .warnings
                    .push(format!("{}: {e}; rebuilding", report.path.display()));
                return (None, report);
            }
        };
        match read_file(file, &report.path, &key, map, options, removed) {
            Ok((p, bytes)) => {
                report.hit = true;
                report.file_bytes = Some(bytes);
                // Touched so the budget removes the least recently used first.
                let _ = std::fs::File::options()
                    .write(true)
                    .open(&report.path)
                    .and_then(|f| f.set_modified(std::time::SystemTime::now()));
                (Some(p), report)
            }
            Err(e) => {
                report.warnings.push(format!(
                    "ignoring a damaged prepared-map file ({e}); rebuilding it"
                ));
                (None, report)
            }
        }
    }

    /// Write `prepared` (built for `map`, `options`, `removed`) to its file, then keep the
    /// directory within budget; the file's size.
    pub fn save_for(
        &self,
        map: &MapDir,
        options: &PrepareOptions,
        removed: &[FootprintIndex],
        prepared: &PreparedMap,
    ) -> Result<u64> {
        self.save(&self.path_of(&cache_key(map, options, removed)), prepared)
    }

    /// Write `prepared` to `path` (a [`StoreReport::path`] of this store), then keep the
    /// directory within budget; the file's size.
    pub fn save(&self, path: &Path, prepared: &PreparedMap) -> Result<u64> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        let key = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut bytes = 0;
        crate::files::write_atomic_streamed(path, |w| {
            bytes = write_prepared(w, &key, prepared)?;
            Ok(())
        })?;
        self.keep_within_budget(path);
        Ok(bytes)
    }

    /// Remove the least recently used files past the budget, never `keep`.
    fn keep_within_budget(&self, keep: &Path) {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        let mut files: Vec<(std::time::SystemTime, u64, PathBuf)> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == EXTENSION) && p != keep)
            .filter_map(|p| {
                let m = std::fs::metadata(&p).ok()?;
                Some((m.modified().ok()?, m.len(), p))
            })
            .collect();
        files.sort_by_key(|f| std::cmp::Reverse(f.0));
        let mut total = std::fs::metadata(keep).map_or(0, |m| m.len());
        for (_, len, p) in files {
            total += len;
            if total > self.max_bytes {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}

fn write_scene<W: Write>(w: &mut BinWriter<W>, scene: Option<&Scene>) -> std::io::Result<()> {
    let segments = scene.map_or(&[][..], |s| &s.segments[..]);
    w.u32(scene.is_some() as u32)?;
    w.u64(scene.map_or(0, |s| s.n_footprints) as u64)?;
    let ends: Vec<f64> = segments
        .iter()
        .flat_map(|s| [s.a[0], s.a[1], s.b[0], s.b[1]])
        .collect();
    w.f64s(&ends)?;
    w.u16s(&segments.iter().map(|s| s.owner).collect::<Vec<_>>())
}

fn read_scene<R: Read>(r: &mut BinReader<R>, field: &str) -> Result<Option<Scene>> {
    let present = r.u32(field)? != 0;
    let n_footprints = r.count(field, u16::MAX as usize)?;
    let ends = r.f64s(field)?;
    let owners = r.u16s(field)?;
    if ends.len() != owners.len() * 4 {
        return Err(Error::invalid(format!(
            "stored {field}: {} ends for {} segments",
            ends.len(),
            owners.len()
        )));
    }
    let segments = (ends.chunks_exact(4).zip(owners))
        .map(|(e, owner)| Segment {
            a: [e[0], e[1]],
            b: [e[2], e[3]],
            owner,
        })
        .collect();
    Ok(present.then_some(Scene {
        segments,
        n_footprints,
    }))
}

/// The file's content; its size.
fn write_prepared(out: &mut dyn Write, key: &str, p: &PreparedMap) -> std::io::Result<u64> {
    let mut w = BinWriter::new(out);
    w.bytes(MAGIC)?;
    w.u32(FORMAT_VERSION)?;
    w.u8s(key.as_bytes())?;
    write_scene(&mut w, p.scenes[0].as_ref())?;
    write_scene(&mut w, p.scenes[1].as_ref())?;
    p.space.write_to(&mut w)?;
    w.u32(p.table.is_some() as u32)?;
    if let Some(t) = &p.table {
        t.write_to(&mut w)?;
    }
    w.finish()
}

/// The prepared map of a file, checked against `key`; its size.
fn read_file(
    file: std::fs::File,
    path: &Path,
    key: &str,
    map: &MapDir,
    options: &PrepareOptions,
    removed: &[FootprintIndex],
) -> Result<(PreparedMap, u64)> {
    let t0 = Instant::now();
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let input = std::io::BufReader::with_capacity(1 << 20, file);
    let mut r = BinReader::new(input, len, path.display().to_string())?;
    let mut magic = [0; 8];
    r.bytes("magic", &mut magic)?;
    let version = r.u32("format version")?;
    let stored_key = r.u8s("key")?;
    if &magic != MAGIC || version != FORMAT_VERSION || stored_key != key.as_bytes() {
        return Err(Error::invalid(format!(
            "{}: not a prepared map of format {FORMAT_VERSION} for this key",
            path.display()
        )));
    }
    let mut timings = PrepareTimings::default();
    let scene = read_scene(&mut r, "scene")?
        .ok_or_else(|| Error::invalid(format!("{}: no scene", path.display())))?;
    let occluded_scene = read_scene(&mut r, "occluded scene")?;
    let space = HypothesisSpace::read_from(&mut r, &map.footprints)?;
    let exact = timed(&mut timings.exact_ms, || {
        Arc::new(ExactVisibility::new(&scene))
    });
    let table = match r.u32("table present")? {
        0 => None,
        _ => Some(VisibilityTable::read_from(&mut r, &scene, exact.clone())?),
    };
    r.finish()?;
    timings.load_ms = t0.elapsed().as_secs_f64() * 1e3 - timings.exact_ms;
    let field = timed(&mut timings.field_ms, || {
        (map.occupancy.as_ref()).map(|g| LikelihoodField::new(g, options.max_occ_dist_m))
    });
    let occluded = timed(&mut timings.occluded_ms, || {
        match (&options.walls, &occluded_scene) {
            (Some(_), _) if map.occupancy.is_some() => Some(exact.clone()),
            (_, Some(s)) => Some(Arc::new(ExactVisibility::new(s))),
            _ => None,
        }
    });
    let mut removed = removed.to_vec();
    removed.sort();
    removed.dedup();
    let prepared = PreparedMap {
        rig: map.rig.clone(),
        rays: RigRays::from(&map.rig),
        exact,
        occluded,
        table,
        field,
        bounds: match &map.occupancy {
            Some(g) => g.extent(),
            None => map.footprints.aabb(),
        },
        space,
        n_footprints: map.footprints.footprints.len(),
        removed,
        prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
        timings,
        scenes: [Some(scene), occluded_scene],
        last_hypotheses: Default::default(),
        last_pyramid: Default::default(),
    };
    Ok((prepared, len))
}
