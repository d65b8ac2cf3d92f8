//! The world as the renderer holds it: every boundary segment of the walls and of the
//! extruded footprints as a face, with its shading and its sign plates, and each footprint's
//! style.

use super::sign::{Plate, SignBitmap, Signs};
use super::style::{ObjectStyle, map_styles};
use vlgloc_core::error::Result;
use vlgloc_core::map::{FootprintMap, MapDir, OccupancyGrid};
use vlgloc_core::visibility::HIT_WALL;
use vlgloc_core::visibility::scene::{Scene, Segment, WallOcclusion};

/// A boundary segment with what is needed to draw it.
pub(super) struct Face {
    pub(super) seg: Segment,
    pub(super) len: f64,
    /// Brightness factor from the face orientation (fixed light from the south-west).
    pub(super) shade: f32,
    pub(super) plates: Vec<Plate>,
}

pub(super) struct Object {
    pub(super) style: ObjectStyle,
}

/// A world ready to be photographed: walls and extruded footprints with their signs.
pub struct World {
    pub(super) faces: Vec<Face>,
    pub(super) objects: Vec<Object>,
    pub(super) signs: Vec<SignBitmap>,
    labels: Vec<String>,
}

impl World {
    /// The world of a map directory: its footprints, and walls from its occupancy grid when
    /// it has one.
    pub fn from_map(map: &MapDir) -> Result<World> {
        World::new(&map.footprints, map.occupancy.as_ref())
    }

    /// Footprints extruded with [`default_style`](super::default_style) (or their `height_m` / `base_m`
    /// properties), and the grid's occupied cells outside every footprint as walls.
    pub fn new(footprints: &FootprintMap, occupancy: Option<&OccupancyGrid>) -> Result<World> {
        let scene = match occupancy {
            Some(grid) => Scene::with_walls(footprints, grid, WallOcclusion { margin_m: 0.0 })?,
            None => Scene::from_footprints(footprints)?,
        };
        let mut signs = Signs::new()?;
        let objects: Vec<Object> = map_styles(footprints)
            .into_iter()
            .map(|style| Object { style })
            .collect();
        let mut faces = Vec::with_capacity(scene.segments.len());
        for seg in scene.segments {
            let object = (seg.owner != HIT_WALL).then(|| {
                let fp = &footprints.footprints[seg.owner as usize];
                (fp.label.as_str(), &objects[seg.owner as usize].style)
            });
            faces.extend(Face::new(seg, object, &mut signs));
        }
        Ok(World {
            faces,
            objects,
            signs: signs.into_bitmaps(),
            labels: footprints
                .footprints
                .iter()
                .map(|f| f.label.clone())
                .collect(),
        })
    }

    /// The colour faces of `label` are drawn with (before shading), if a footprint has it.
    pub fn label_color(&self, label: &str) -> Option<[u8; 3]> {
        self.labels
            .iter()
            .position(|l| l == label)
            .map(|i| self.objects[i].style.color)
    }

    /// The style footprint `index` is drawn with.
    pub fn style(&self, index: usize) -> Option<&ObjectStyle> {
        self.objects.get(index).map(|o| &o.style)
    }

    /// Labels of the footprints, by footprint index.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }
}

impl Face {
    /// The face of `seg`, with the sign plates of its object (label and style) when it is
    /// not a wall; `None` for a degenerate segment.
    fn new(seg: Segment, object: Option<(&str, &ObjectStyle)>, signs: &mut Signs) -> Option<Face> {
        let e = [seg.b[0] - seg.a[0], seg.b[1] - seg.a[1]];
        let len = e[0].hypot(e[1]);
        if len < 1e-9 {
            return None;
        }
        let dir = [e[0] / len, e[1] / len];
        // Outward normal is the right-hand side of a → b (the solid is on the left).
        let n = [dir[1], -dir[0]];
        let light = [-0.6f64, -0.8];
        let shade = (0.78 + 0.22 * (n[0] * light[0] + n[1] * light[1])) as f32;
        let plates = match object {
            Some((label, style)) => signs.plates(label, &style.sign_rows_m, len),
            None => vec![],
        };
        Some(Face {
            seg,
            len,
            shade,
            plates,
        })
    }
}
