//! The visibility table's build holds about one table's worth of heap, not two: it used to
//! sweep every cell into an array of segment ids as large as the table, then derive the
//! entries into a second one (a supermarket's build peaked at 1.7 GB for a 0.65 GB table).
//! Counted with an allocator that records the peak of live heap bytes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use vlgloc_core::geometry::Aabb;
use vlgloc_core::map::{Footprint, FootprintMap, Polygon};
use vlgloc_core::visibility::exact::ExactVisibility;
use vlgloc_core::visibility::scene::Scene;
use vlgloc_core::visibility::table::{TableConfig, VisibilityTable};

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

struct Counting;

impl Counting {
    fn grew(by: usize) {
        let now = LIVE.fetch_add(by, Ordering::Relaxed) + by;
        PEAK.fetch_max(now, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged; only counted.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            Counting::grew(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            Counting::grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
            Counting::grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn the_build_holds_one_table_not_two() {
    // Shelves in rows over 30 × 30 m; 0.1 m cells and 360 bins: about 60 MB of entries.
    let footprints = (0..40)
        .map(|i| {
            let (x, y) = (2.0 + (i % 8) as f64 * 3.4, 2.0 + (i / 8) as f64 * 5.5);
            let name = format!("shelf-{i}");
            Footprint::new(&name, &name, Polygon::rectangle([x, y], [x + 1.0, y + 3.0]))
        })
        .collect();
    let map = FootprintMap::new(footprints);
    let scene = Scene::from_footprints(&map).unwrap();
    let exact = Arc::new(ExactVisibility::new(&scene));
    let bounds = Aabb {
        min: [0.0, 0.0],
        max: [30.0, 30.0],
    };
    let region = |p: [f64; 2]| !map.contains(p);
    let config = TableConfig {
        cell_m: 0.1,
        angle_bins: 360,
        ..TableConfig::default()
    };
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let table = VisibilityTable::build(&scene, exact, bounds, &region, 10.0, config).unwrap();
    let peak = PEAK.load(Ordering::Relaxed) - before;
    let held = table.memory_bytes();
    assert!(held > 50 << 20, "a table of {held} bytes");
    // The rest of the peak: the cells, the segment tiles, a band's swept ids and keys.
    assert!(
        peak < held + held / 2,
        "the build peaked at {peak} bytes for a table of {held}"
    );
}
