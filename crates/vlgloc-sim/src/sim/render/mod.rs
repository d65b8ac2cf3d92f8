//! Rendered camera images: what each camera of the rig would photograph in a world made of
//! an occupancy grid (walls) and labeled footprints (objects).
//!
//! Every footprint is extruded from its true polygon to a height that depends on what it is
//! ([`default_style`]: 1.6 m shelves, a 0.4 m microwave oven on a 0.9 m counter, 2.0 m doors
//! and refrigerators, a 1.0 m register counter; a footprint property `height_m` / `base_m`
//! overrides it). Walls are the occupied grid cells outside every footprint, 2.5 m high.
//! Each object face has its label's colour ([`label_color`]) and carries the label as sign
//! text: black capitals on a white plate at about camera height, repeated along long faces
//! and shrunk to fit narrow ones, so that OCR (Tesseract) and vision-language models can read
//! which objects a camera sees.
//!
//! The renderer is a ray caster with one ray per image column (as in the paper's camera
//! model, which casts K rays across the horizontal field of view): the column's ray is
//! intersected with every boundary segment, objects are drawn front to back with a per-column
//! occlusion row, and the floor (0.5 m tiles) and ceiling fill the rest. Columns are spaced as
//! in a pinhole camera (`atan((c_x − u) / f)`), with square pixels. Rendering is deterministic:
//! the same world, pose and configuration give the same pixels.
//!
//! The sign font is DejaVu Sans Bold (subset to ASCII, embedded; see `assets/fonts/`).
//!
//! By concern (the files are private; everything public is re-exported here):
//! - `config`: [`RenderConfig`], the image and camera geometry;
//! - `style`: [`ObjectStyle`] — each footprint's height, cabinet base, rows of sign plates
//!   and colour ([`default_style`], [`label_color`], [`palette_color`]);
//! - `sign`: sign text laid out and rasterised in the embedded font ([`SIGN_FONT_TTF`]),
//!   with mip levels, and the plates placed along each face;
//! - `scene`: the [`World`] — walls and footprint faces with their shading and plates;
//! - `ray_cast`: the images ([`World::render`], [`World::render_rig`]), column by column.

mod config;
mod ray_cast;
mod scene;
mod sign;
mod style;

pub use config::RenderConfig;
pub use scene::World;
pub use sign::SIGN_FONT_TTF;
pub use style::{ObjectStyle, SIGN_PLATE_M, default_style, label_color, palette_color};
