//! Rendered camera images: determinism, size, what a camera facing a shelf shows, and the
//! demo store's frames. (Render speed is measured by `cargo bench --bench render`, not here.)

mod common;

use vlgloc::Pose2;
use vlgloc::rig::Rig;
use vlgloc::sim::demo_store::{self, DemoStoreParams};
use vlgloc::sim::render::{RenderConfig, World, default_style};

fn hsv(p: [u8; 3]) -> (f64, f64, f64) {
    let [r, g, b] = p.map(|c| c as f64 / 255.0);
    let (mx, mn) = (r.max(g).max(b), r.min(g).min(b));
    let d = mx - mn;
    let h = if d == 0.0 {
        0.0
    } else if mx == r {
        60.0 * (((g - b) / d).rem_euclid(6.0))
    } else if mx == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, if mx == 0.0 { 0.0 } else { d / mx }, mx)
}

fn same_hue(a: [u8; 3], b: [u8; 3]) -> bool {
    let (ha, sa, _) = hsv(a);
    let (hb, sb, _) = hsv(b);
    let dh = (ha - hb).abs().min(360.0 - (ha - hb).abs());
    dh < 8.0 && (sa - sb).abs() < 0.12
}

/// A snack shelf 2 m ahead of a camera at the origin looking along +x, a drink shelf behind it.
fn shelf_world() -> World {
    let map = common::boxes(&[
        ("snack", [2.0, -1.5], [2.4, 1.5]),
        ("drink", [-3.0, -1.5], [-2.6, 1.5]),
    ]);
    World::new(&map, None).unwrap()
}

#[test]
fn rendering_is_deterministic_and_sized() {
    let world = shelf_world();
    let cfg = RenderConfig::default();
    let pose = Pose2::new(0.1, 0.2, 0.3);
    let a = world.render(pose, 87f64.to_radians(), &cfg).unwrap();
    let b = world.render(pose, 87f64.to_radians(), &cfg).unwrap();
    assert_eq!((a.width(), a.height()), (640, 480));
    assert_eq!(a.as_raw(), b.as_raw(), "same inputs, same pixels");
    let small = RenderConfig {
        width: 320,
        height: 240,
        supersample: 1,
        ..Default::default()
    };
    let c = world.render(pose, 87f64.to_radians(), &small).unwrap();
    assert_eq!((c.width(), c.height()), (320, 240));
    let rig = world.render_rig(pose, &Rig::default(), &cfg).unwrap();
    assert_eq!(rig.len(), 3);
    assert!(rig.iter().all(|i| (i.width(), i.height()) == (640, 480)));
}

#[test]
fn a_camera_facing_a_shelf_sees_its_colour_in_the_centre_column() {
    let world = shelf_world();
    let cfg = RenderConfig::default();
    let snack = world.label_color("snack").unwrap();
    let drink = world.label_color("drink").unwrap();
    assert!(!same_hue(snack, drink), "labels get distinct colours");
    let column = |img: &image::RgbImage| -> Vec<[u8; 3]> {
        (0..img.height())
            .map(|y| img.get_pixel(img.width() / 2, y).0)
            .collect()
    };
    // Facing the snack shelf.
    let img = world
        .render(Pose2::new(0.0, 0.0, 0.0), 87f64.to_radians(), &cfg)
        .unwrap();
    let col = column(&img);
    let snack_rows = col.iter().filter(|p| same_hue(**p, snack)).count();
    let drink_rows = col.iter().filter(|p| same_hue(**p, drink)).count();
    assert!(
        snack_rows > col.len() / 5,
        "{snack_rows} of {} centre-column pixels have the snack colour {snack:?}",
        col.len()
    );
    assert_eq!(drink_rows, 0);
    // Turned around, the drink shelf.
    let img = world
        .render(
            Pose2::new(0.0, 0.0, std::f64::consts::PI),
            87f64.to_radians(),
            &cfg,
        )
        .unwrap();
    let col = column(&img);
    assert!(col.iter().filter(|p| same_hue(**p, drink)).count() > col.len() / 5);
    assert_eq!(col.iter().filter(|p| same_hue(**p, snack)).count(), 0);
    // The shelf's sign plate: near-white pixels with dark text in the middle of the image.
    let (w, h) = (img.width(), img.height());
    let centre: Vec<[u8; 3]> = (h / 3..2 * h / 3)
        .flat_map(|y| (w / 3..2 * w / 3).map(move |x| (x, y)))
        .map(|(x, y)| img.get_pixel(x, y).0)
        .collect();
    assert!(
        centre.iter().any(|p| p.iter().all(|&c| c > 225)),
        "a white sign plate"
    );
    assert!(
        centre.iter().any(|p| p.iter().all(|&c| c < 60)),
        "dark sign text"
    );
}

#[test]
fn nothing_in_view_is_floor_and_ceiling() {
    let world = World::new(&common::boxes(&[("gum", [5.0, 5.0], [6.0, 6.0])]), None).unwrap();
    let img = world
        .render(
            Pose2::new(0.0, 0.0, std::f64::consts::PI),
            60f64.to_radians(),
            &RenderConfig::default(),
        )
        .unwrap();
    let gum = world.label_color("gum").unwrap();
    assert!(img.pixels().all(|p| !same_hue(p.0, gum)));
    // Ceiling above the horizon is lighter than the floor below it.
    let top = img.get_pixel(320, 10).0;
    let bottom = img.get_pixel(320, 470).0;
    assert!(
        top.iter().map(|&c| c as u32).sum::<u32>() > bottom.iter().map(|&c| c as u32).sum::<u32>()
    );
}

#[test]
fn heights_follow_what_the_label_names() {
    assert_eq!(default_style("snack").height_m, 1.6);
    assert_eq!(default_style("staff-only door").height_m, 2.0);
    let mw = default_style("microwave oven");
    assert!((mw.height_m - mw.base_m - 0.4).abs() < 1e-9, "{mw:?}");
    assert!(default_style("register").height_m < 1.1);
}

#[test]
fn demo_store_frames_render_the_walls_and_the_seen_shelves() {
    let store = demo_store::generate(&DemoStoreParams::default());
    let world = World::new(&store.footprints, Some(&store.occupancy)).unwrap();
    let cfg = RenderConfig::default();
    let (mut strong, mut total) = (0, 0);
    for frame in &store.frames {
        let images = world.render_rig(frame.pose, &store.rig, &cfg).unwrap();
        for (cam, (img, seen)) in images.iter().zip(&frame.detections.cameras).enumerate() {
            // Every label the (perfect) recognizer reports for this camera shows its colour
            // in the image (frame-01's deliberate misrecognition excepted); a ray at the
            // very edge of the field of view may see only a sliver.
            for label in seen {
                if frame.id == demo_store::MISRECOGNIZED_FRAME && cam == 0 {
                    continue;
                }
                let c = world.label_color(label).unwrap();
                let n = img.pixels().filter(|p| same_hue(p.0, c)).count();
                assert!(n > 0, "{} camera {cam}: no pixel of {label}", frame.id);
                total += 1;
                strong += usize::from(n > 1000);
            }
        }
    }
    assert!(
        strong * 10 >= total * 9,
        "{strong} of {total} seen labels cover > 1000 pixels"
    );
}
