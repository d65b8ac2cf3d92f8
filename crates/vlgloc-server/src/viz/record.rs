//! Logging to a Rerun recording (feature `rerun`). Everything here converts results the
//! library already computed into archetypes; no localization math lives here.

use super::{LocalizationRecord, RerunTarget, VizError, to_view};
use rerun::RecordingStream;
use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial2DView, StateTimelineView, TextDocumentView,
    TimeSeriesView, Vertical,
};
use vlgloc_core::geometry::Pose2;
use vlgloc_core::likelihood::Objective;
use vlgloc_core::localizer::extents::{ExtentRay, ReportedExtent};
use vlgloc_core::localizer::{Layers, Localization};
use vlgloc_core::map::MapDir;
use vlgloc_core::mcl::heatmap::{Heatmap, colour_ramp};
use vlgloc_core::visibility::{RayHit, RayTrace};
use vlgloc_eval::eval::run::EvalReport;

/// Application id of every vlgloc recording.
pub const APPLICATION_ID: &str = "vlgloc";
/// Opacity of the heatmap layers over the map, 0–255.
const HEATMAP_ALPHA: u8 = 170;
const ARROW_LENGTH_M: f32 = 0.6;

impl From<rerun::RecordingStreamError> for VizError {
    fn from(e: rerun::RecordingStreamError) -> Self {
        VizError::Rerun(e.to_string())
    }
}

/// Record one localization as its own recording `recording_id` on `target`, flushed
/// before returning.
pub fn record_localization(
    target: &RerunTarget,
    recording_id: &str,
    record: &LocalizationRecord,
) -> Result<(), VizError> {
    let name = recording_name(record.map, &format!("localize {}", record.result.objective));
    let rec = open_recording(target, recording_id, &name)?;
    log_localization(&rec, record)?;
    rec.flush_blocking()
        .map_err(|e| VizError::Rerun(e.to_string()))
}

/// Record a whole `vlgloc eval` run.
pub fn record_eval(
    target: &RerunTarget,
    recording_id: &str,
    map: &MapDir,
    report: &EvalReport,
) -> Result<(), VizError> {
    let rec = open_recording(
        target,
        recording_id,
        &recording_name(map, &format!("eval {}", report.title)),
    )?;
    log_eval(&rec, map, report)?;
    rec.flush_blocking()
        .map_err(|e| VizError::Rerun(e.to_string()))
}

/// A recording's name as the viewer lists it: the map, what ran, and when (UTC), e.g.
/// `demo-store · localize fused · Fri, 25 Dec 2026 07:20:00 GMT`.
pub fn recording_name(map: &MapDir, what: &str) -> String {
    format!(
        "{} · {what} · {}",
        map.name(),
        httpdate::fmt_http_date(std::time::SystemTime::now())
    )
}

/// Open a recording with its own `recording_id` and `name` on `target` (`web` is the
/// server's job: it connects each recording to the gRPC server it hosts).
///
/// rerun 0.36's `recording_id()` turns off sending the recording's properties (its name
/// among them), so the viewer would list every recording as `<unknown>`; they are sent
/// explicitly here. Every vlgloc recording has an id of its own, so no two processes send
/// properties for one recording.
pub fn open_recording(
    target: &RerunTarget,
    recording_id: &str,
    name: &str,
) -> Result<RecordingStream, VizError> {
    let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(recording_id)
        .recording_name(name)
        .send_properties(true);
    Ok(match target {
        RerunTarget::Save(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .map_err(|e| VizError::Rerun(format!("{}: {e}", dir.display())))?;
            }
            builder.save(path)?
        }
        RerunTarget::Connect(url) => builder.connect_grpc_opts(url.clone())?,
        RerunTarget::Web => {
            return Err(VizError::Rerun(
                "`web` is for `vlgloc serve`; use save:FILE.rrd or connect here".into(),
            ));
        }
    })
}

/// The default layout: the map with every layer, the camera images, settings and errors.
pub fn blueprint(camera_names: &[String], with_eval: bool) -> Blueprint {
    let map = Spatial2DView::new("map").with_origin("/").with_contents([
        "+ /map/**",
        "+ /localization/**",
        "+ /eval/poses/**",
    ]);
    // Per camera: its image above what it recognized and what the map predicts.
    let cameras: Vec<ContainerLike> = camera_names
        .iter()
        .map(|n| {
            Vertical::new([
                Spatial2DView::new(n.clone())
                    .with_origin(format!("/cameras/{n}/image"))
                    .into(),
                TextDocumentView::new(format!("{n}: labels"))
                    .with_origin(format!("/cameras/{n}/labels"))
                    .into(),
            ])
            .into()
        })
        .collect();
    let mut right: Vec<ContainerLike> = vec![];
    if !cameras.is_empty() {
        right.push(Horizontal::new(cameras).into());
        right.push(
            TextDocumentView::new("settings")
                .with_origin("/settings")
                .into(),
        );
    }
    if with_eval {
        right.push(
            TimeSeriesView::new("error per method")
                .with_origin("/eval/error")
                .into(),
        );
    }
    Blueprint::new(Horizontal::new([
        ContainerLike::from(map),
        Vertical::new(right).into(),
    ]))
}

/// A tracking run's layout: the map with the particles, estimate, truth and ellipse; beside
/// it the tracking state over the frames (converged / ambiguous / recovering / lost), the
/// error, the particle counts and the settings.
pub fn tracking_blueprint() -> Blueprint {
    let map = Spatial2DView::new("map").with_origin("/").with_contents([
        "+ /map/**",
        "+ /tracking/**",
        "- /tracking/state",
        "- /tracking/settings",
        "- /tracking/error/**",
        "- /tracking/particles_count",
        "- /tracking/injected_count",
    ]);
    let counts = TimeSeriesView::new("particles")
        .with_origin("/tracking")
        .with_contents(["+ /tracking/particles_count", "+ /tracking/injected_count"]);
    let right: Vec<ContainerLike> = vec![
        StateTimelineView::new("tracking state")
            .with_origin("/tracking/state")
            .into(),
        TimeSeriesView::new("error [m]")
            .with_origin("/tracking/error")
            .into(),
        counts.into(),
        TextDocumentView::new("settings")
            .with_origin("/tracking/settings")
            .into(),
    ];
    Blueprint::new(Horizontal::new([
        ContainerLike::from(map),
        Vertical::new(right).into(),
    ]))
}

pub(super) fn send_blueprint(rec: &RecordingStream, b: &Blueprint) -> Result<(), VizError> {
    let activation = rerun::blueprint::BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    Ok(b.send(rec, activation)?)
}

/// The map: occupancy grid and footprints, static (they hold for the whole recording).
pub fn log_map(rec: &RecordingStream, map: &MapDir) -> Result<(), VizError> {
    if let Some(grid) = &map.occupancy {
        let png = vlgloc_core::map::ros::occupancy_to_png_bytes(grid);
        let top = grid.origin[1] + grid.height as f64 * grid.resolution_m;
        rec.log_static(
            "map/occupancy",
            &[
                &rerun::EncodedImage::from_file_contents(png).with_media_type("image/png")
                    as &dyn rerun::AsComponents,
                &image_placement([grid.origin[0], top], grid.resolution_m),
            ],
        )?;
    }
    let mut strips: Vec<Vec<[f32; 2]>> = vec![];
    let mut labels = vec![];
    for f in &map.footprints.footprints {
        for poly in &f.polygons {
            for ring in std::iter::once(&poly.exterior).chain(&poly.holes) {
                let mut strip: Vec<[f32; 2]> = ring.iter().map(|&p| to_view(p)).collect();
                if let Some(&first) = strip.first() {
                    strip.push(first);
                }
                strips.push(strip);
                labels.push(f.label.clone());
            }
        }
    }
    rec.log_static(
        "map/footprints",
        &rerun::LineStrips2D::new(strips)
            .with_labels(labels)
            .with_colors([rerun::Color::from_rgb(40, 110, 220)])
            .with_radii([0.02f32])
            .with_draw_order(20.0),
    )?;
    Ok(())
}

/// Transform placing an image whose top-left pixel corner is `top_left` (map frame) and
/// whose pixels are `cell_m` wide.
pub(super) fn image_placement(top_left: [f64; 2], cell_m: f64) -> rerun::Transform3D {
    let [x, y] = to_view(top_left);
    rerun::Transform3D::from_translation_scale([x, y, 0.0], rerun::Scale3D::uniform(cell_m as f32))
}

/// Log one localization (its own recording): map, layers, poses, rays, cameras, settings
/// and the blueprint.
pub fn log_localization(rec: &RecordingStream, r: &LocalizationRecord) -> Result<(), VizError> {
    let names: Vec<String> = r.map.rig.cameras.iter().map(|c| c.name.clone()).collect();
    send_blueprint(rec, &blueprint(&names, false))?;
    log_map(rec, r.map)?;
    if let Some(layers) = &r.result.layers {
        log_layers(rec, layers)?;
    }
    log_poses(rec, r)?;
    log_all_rays(rec, r)?;
    log_cameras(rec, r, &names)?;
    rec.log(
        "settings",
        &rerun::TextDocument::from_markdown(settings_markdown(r)),
    )?;
    Ok(())
}

/// The layers asked for: the heatmaps, and the best hypotheses
/// (`localization/particles`) coloured by their log-likelihood from the worst to the best.
fn log_layers(rec: &RecordingStream, layers: &Layers) -> Result<(), VizError> {
    for (objective, heatmap) in &layers.heatmaps {
        log_heatmap(rec, &heatmap_entity(*objective), heatmap)?;
    }
    let best = layers.top_hypotheses.first().map_or(0.0, |t| t.1);
    let worst = layers.top_hypotheses.last().map_or(0.0, |t| t.1);
    let span = (best - worst).max(1e-9);
    rec.log(
        "localization/particles",
        &rerun::Points2D::new(
            layers
                .top_hypotheses
                .iter()
                .map(|(p, _)| to_view([p.x, p.y])),
        )
        .with_colors(layers.top_hypotheses.iter().map(|(_, ll)| {
            let [r, g, b] = colour_ramp((ll - worst) / span);
            rerun::Color::from_rgb(r, g, b)
        }))
        .with_radii([0.03f32])
        .with_draw_order(30.0),
    )?;
    Ok(())
}

/// The estimate, the global step's pose when it was refined, the uncertainty and modes,
/// and the ground truth when known.
fn log_poses(rec: &RecordingStream, r: &LocalizationRecord) -> Result<(), VizError> {
    log_pose(
        rec,
        "localization/estimate",
        r.result.pose(),
        "estimate",
        [230, 40, 40],
    )?;
    if r.result.refinement.is_some() {
        log_pose(
            rec,
            "localization/global_estimate",
            r.result.global_pose(),
            "global (before refinement)",
            [240, 150, 150],
        )?;
    }
    log_uncertainty(rec, r)?;
    if let Some(gt) = r.explanation.ground_truth {
        log_pose(
            rec,
            "localization/ground_truth",
            gt,
            "ground truth",
            [20, 170, 60],
        )?;
    }
    Ok(())
}

/// The rig's rays at the estimate and at the ground truth, then the extent rays at both.
fn log_all_rays(rec: &RecordingStream, r: &LocalizationRecord) -> Result<(), VizError> {
    log_rays(
        rec,
        "localization/rays/estimate",
        &r.explanation.rays_at_estimate,
        &r.result.recognized,
    )?;
    if let Some(rays) = &r.explanation.rays_at_ground_truth {
        log_rays(
            rec,
            "localization/rays/ground_truth",
            rays,
            &r.result.recognized,
        )?;
    }
    if let Some(x) = &r.explanation.extents {
        log_extent_rays(
            rec,
            "localization/rays/extents/estimate",
            &x.rays_at_estimate,
        )?;
        if let Some(rays) = &x.rays_at_ground_truth {
            log_extent_rays(rec, "localization/rays/extents/ground_truth", rays)?;
        }
    }
    Ok(())
}

/// Per camera (`names`, in rig order): its image with the reported extents over it, and
/// the labels it recognized beside those the map predicts.
fn log_cameras(
    rec: &RecordingStream,
    r: &LocalizationRecord,
    names: &[String],
) -> Result<(), VizError> {
    let reported = r.result.extent.as_ref().map(|x| &x.reported);
    for (i, name) in names.iter().enumerate() {
        if let Some(Some(bytes)) = r.images.get(i) {
            rec.log(
                format!("cameras/{name}/image"),
                &rerun::EncodedImage::from_file_contents(bytes.clone()),
            )?;
            if let Some(extents) = reported.and_then(|x| x.get(i)).filter(|x| !x.is_empty()) {
                log_image_extents(
                    rec,
                    &format!("cameras/{name}/image/extents"),
                    bytes,
                    extents,
                )?;
            }
        }
        rec.log(
            format!("cameras/{name}/labels"),
            &rerun::TextDocument::from_markdown(camera_markdown(r, i, name)),
        )?;
    }
    Ok(())
}

/// A covariance ellipse as Rerun's `Ellipses2D`, centred on the entity's origin and placed
/// by the entity's transform (0.36's ellipses have no rotation of their own): translated to
/// `centre`, turned by the ellipse's angle (negated: [`to_view`] flips y). Static when
/// `once` (it holds for the whole recording).
pub(super) fn log_ellipse(
    rec: &RecordingStream,
    entity: &str,
    (centre, e): (Pose2, &vlgloc_core::mcl::covariance::Ellipse),
    shape: rerun::Ellipses2D,
    once: bool,
) -> Result<(), VizError> {
    let [x, y] = to_view([centre.x, centre.y]);
    let turn = rerun::RotationAxisAngle::new(
        [0.0, 0.0, 1.0],
        rerun::Angle::from_radians(-(e.angle_rad as f32)),
    );
    let placed = rerun::Transform3D::from_translation_rotation([x, y, 0.0], turn);
    let shape = shape.with_half_sizes([[e.semi_major_m as f32, e.semi_minor_m as f32]]);
    let parts = [&placed as &dyn rerun::AsComponents, &shape];
    if once {
        rec.log_static(entity, &parts)?;
    } else {
        rec.log(entity, &parts)?;
    }
    Ok(())
}

/// The answer's 3-σ covariance ellipse (`localization/uncertainty`) and the modes among the
/// best hypotheses (`localization/modes`, sized by their share, the chosen one labelled).
fn log_uncertainty(rec: &RecordingStream, r: &LocalizationRecord) -> Result<(), VizError> {
    let res = r.result;
    let sigmas = vlgloc_core::mcl::covariance::ELLIPSE_SIGMAS;
    let cov = res.covariance();
    let ellipse = cov.ellipse_xy(sigmas);
    let sd = cov.std_devs();
    let colour = if res.ambiguous() {
        rerun::Color::from_rgb(245, 140, 20)
    } else {
        rerun::Color::from_rgb(230, 40, 40)
    };
    log_ellipse(
        rec,
        "localization/uncertainty",
        (res.pose(), &ellipse),
        rerun::Ellipses2D::from_centers_and_half_sizes([[0.0, 0.0]], [[1.0, 1.0]])
            .with_colors([colour])
            .with_labels([format!(
                "{sigmas:.0}σ: {:.2} × {:.2} m, σθ {:.1}°{}",
                ellipse.semi_major_m,
                ellipse.semi_minor_m,
                sd[2].to_degrees(),
                if res.ambiguous() { " (ambiguous)" } else { "" }
            )])
            .with_line_radii([0.015f32])
            .with_draw_order(38.0),
        false,
    )?;
    let modes = &res.estimate.modes;
    let chosen = res.chosen_mode();
    rec.log(
        "localization/modes",
        &rerun::Points2D::new(modes.iter().map(|m| to_view([m.pose.x, m.pose.y])))
            .with_radii(modes.iter().map(|m| 0.06 + 0.25 * m.weight.sqrt() as f32))
            .with_colors(modes.iter().enumerate().map(|(k, _)| {
                if Some(k) == chosen {
                    rerun::Color::from_unmultiplied_rgba(230, 40, 40, 140)
                } else {
                    rerun::Color::from_unmultiplied_rgba(245, 140, 20, 120)
                }
            }))
            .with_labels(modes.iter().enumerate().map(|(k, m)| {
                format!(
                    "mode {}: {:.0}%{}",
                    k + 1,
                    100.0 * m.weight,
                    if Some(k) == chosen { " (answer)" } else { "" }
                )
            }))
            .with_draw_order(36.0),
    )?;
    Ok(())
}

fn log_heatmap(rec: &RecordingStream, entity: &str, heatmap: &Heatmap) -> Result<(), VizError> {
    let mut rgba = heatmap.to_rgba();
    for px in rgba.pixels_mut() {
        if px.0[3] != 0 {
            px.0[3] = HEATMAP_ALPHA;
        }
    }
    let top = heatmap.origin[1] + heatmap.rows as f64 * heatmap.cell_m;
    rec.log(
        entity,
        &[
            &rerun::Image::from_rgba32(rgba.into_raw(), [heatmap.cols as u32, heatmap.rows as u32])
                .with_draw_order(10.0) as &dyn rerun::AsComponents,
            &image_placement([heatmap.origin[0], top], heatmap.cell_m),
        ],
    )?;
    Ok(())
}

fn log_pose(
    rec: &RecordingStream,
    entity: &str,
    pose: Pose2,
    label: &str,
    rgb: [u8; 3],
) -> Result<(), VizError> {
    rec.log(entity, &pose_arrow(pose, label, rgb))?;
    Ok(())
}

pub(super) fn pose_arrow(pose: Pose2, label: &str, [r, g, b]: [u8; 3]) -> rerun::Arrows2D {
    let [dx, dy] = to_view([pose.theta.cos(), pose.theta.sin()]);
    rerun::Arrows2D::from_vectors([[dx * ARROW_LENGTH_M, dy * ARROW_LENGTH_M]])
        .with_origins([to_view([pose.x, pose.y])])
        .with_colors([rerun::Color::from_rgb(r, g, b)])
        .with_labels([label.to_string()])
        .with_radii([0.04f32])
        .with_draw_order(40.0)
}

/// Rays coloured by what they hit: a label that camera recognized (green), a label it did
/// not report (orange), a wall or nothing (grey).
fn log_rays(
    rec: &RecordingStream,
    entity: &str,
    rays: &[RayTrace],
    recognized: &[Vec<String>],
) -> Result<(), VizError> {
    let colour = |t: &RayTrace| match (&t.label, t.hit) {
        (Some(l), _) if recognized.get(t.camera).is_some_and(|r| r.contains(l)) => {
            rerun::Color::from_rgb(30, 180, 70)
        }
        (Some(_), _) => rerun::Color::from_rgb(245, 140, 20),
        (None, RayHit::Wall) => rerun::Color::from_unmultiplied_rgba(120, 120, 120, 160),
        (None, _) => rerun::Color::from_unmultiplied_rgba(160, 160, 160, 90),
    };
    rec.log(
        entity,
        &rerun::LineStrips2D::new(rays.iter().map(|t| [to_view(t.from), to_view(t.to)]))
            .with_colors(rays.iter().map(colour))
            .with_labels(rays.iter().map(|t| t.label.clone().unwrap_or_default()))
            .with_radii([0.012f32])
            .with_draw_order(35.0),
    )?;
    Ok(())
}

/// The extent rays, coloured by whether what they hit agrees with the reported extents:
/// green where the camera said the label is, red where it said the label is elsewhere, grey
/// where they say nothing.
fn log_extent_rays(
    rec: &RecordingStream,
    entity: &str,
    rays: &[ExtentRay],
) -> Result<(), VizError> {
    let colour = |r: &ExtentRay| match r.agreement {
        1.. => rerun::Color::from_rgb(30, 180, 70),
        ..=-1 => rerun::Color::from_rgb(220, 40, 40),
        0 => rerun::Color::from_unmultiplied_rgba(150, 150, 150, 110),
    };
    rec.log(
        entity,
        &rerun::LineStrips2D::new(rays.iter().map(|t| [to_view(t.from), to_view(t.to)]))
            .with_colors(rays.iter().map(colour))
            .with_labels(rays.iter().map(|t| {
                let expected = t.expected.join("|");
                match &t.label {
                    Some(l) if expected.is_empty() => l.clone(),
                    Some(l) => format!("{l} (extent: {expected})"),
                    None => expected,
                }
            }))
            .with_radii([0.008f32])
            .with_draw_order(36.0),
    )?;
    Ok(())
}

/// Each reported extent as a box over the camera image, the full image height, labelled.
fn log_image_extents(
    rec: &RecordingStream,
    entity: &str,
    jpeg: &[u8],
    extents: &[ReportedExtent],
) -> Result<(), VizError> {
    let Ok((w, h)) = image::ImageReader::new(std::io::Cursor::new(jpeg))
        .with_guessed_format()
        .map_err(|_| ())
        .and_then(|r| r.into_dimensions().map_err(|_| ()))
    else {
        return Ok(());
    };
    let (w, h) = (w as f32, h as f32);
    rec.log(
        entity,
        &rerun::Boxes2D::from_mins_and_sizes(
            extents.iter().map(|e| [e.extent.u0 as f32 * w, 0.0]),
            extents
                .iter()
                .map(|e| [(e.extent.width() as f32 * w).max(1.0), h]),
        )
        .with_labels(extents.iter().map(|e| e.label.clone()))
        .with_colors(extents.iter().map(|e| {
            let [r, g, b] = vlgloc_sim::sim::render::label_color(&e.label);
            rerun::Color::from_rgb(r, g, b)
        }))
        .with_radii([2.0f32]),
    )?;
    Ok(())
}

fn list(labels: Option<&Vec<String>>) -> String {
    match labels {
        Some(l) if !l.is_empty() => l.join(", "),
        _ => "—".into(),
    }
}

fn camera_markdown(r: &LocalizationRecord, i: usize, name: &str) -> String {
    let res = r.result;
    let mut md = format!(
        "### {name}\n\n- recognized (L_i): {}\n- predicted at the estimate (L̄_i): {}\n",
        list(res.recognized.get(i)),
        list(res.simulated_at_estimate.get(i)),
    );
    if let Some(gt) = &r.explanation.predicted_at_ground_truth {
        md.push_str(&format!(
            "- predicted at the ground truth: {}\n",
            list(gt.get(i))
        ));
    }
    md.push_str(&format!(
        "- unmatched (not map labels): {}\n- excluded: {}\n",
        list(res.unmatched.get(i)),
        list(res.excluded.get(i)),
    ));
    if let Some(reported) = res.extent.as_ref().and_then(|x| x.reported.get(i))
        && !reported.is_empty()
    {
        let items: Vec<String> = reported
            .iter()
            .map(|e| {
                format!(
                    "{} [{:.2}, {:.2}] ({:.1}° to {:.1}°)",
                    e.label,
                    e.extent.u0,
                    e.extent.u1,
                    e.yaw_rad[0].to_degrees(),
                    e.yaw_rad[1].to_degrees()
                )
            })
            .collect();
        md.push_str(&format!(
            "- extents (image fraction, 0 = left edge; robot-frame bearings): {}\n",
            items.join("; ")
        ));
    }
    md
}

fn settings_markdown(r: &LocalizationRecord) -> String {
    let (q, res) = (r.query, r.result);
    let p = res.pose();
    let t = &res.timings;
    let mut md = format!(
        "### Localization\n\n| setting | value |\n|---|---|\n\
         | objective | {} |\n| hypotheses | {} |\n| seed | {} |\n| excluded labels | {} |\n\
         | recognizer | {} |\n| estimator | {:?} |\n| α | {} |\n| λ | {} |\n\n\
         **Estimate** x = {:.3} m, y = {:.3} m, θ = {:.1}°; {} hypotheses tied at the maximum \
         (spread {:.2} m)\n\n",
        res.objective,
        res.hypotheses,
        res.seed,
        if q.exclude_labels.is_empty() {
            "none".to_string()
        } else {
            q.exclude_labels.join(", ")
        },
        r.recognizer,
        res.estimate.estimator,
        q.alpha,
        q.lambda,
        p.x,
        p.y,
        p.theta.to_degrees(),
        res.estimate.ties,
        res.estimate.tie_spread_m,
    );
    if let (Some(s), Some(m)) = (res.max_score, res.mean_score) {
        md.push_str(&format!("max S = {s}, mean S = {m:.3}"));
        if let Some(gt) = r.explanation.score_at_ground_truth {
            md.push_str(&format!(", S at the ground truth = {gt}"));
        }
        md.push_str("\n\n");
    }
    if let Some(x) = &res.extent {
        md.push_str(&format!(
            "**Extents** τ = {}°, {} rays per camera, D = {}: max S + E/D = {:.2} (mean {:.2}), E at the estimate = {}",
            x.params.tolerance_deg,
            x.rays_per_camera.first().copied().unwrap_or(0),
            x.params.rays_per_label,
            x.max_score,
            x.mean_score,
            x.extent_score_at_estimate
        ));
        if let Some(e) = r
            .explanation
            .extents
            .as_ref()
            .and_then(|e| e.extent_score_at_ground_truth)
        {
            md.push_str(&format!(", at the ground truth = {e}"));
        }
        md.push_str("\n\n");
    }
    if let Some(e) = r.explanation.error_m {
        md.push_str(&format!("error {e:.3} m\n\n"));
    }
    if res.refinement.is_some() {
        let g = res.global_pose();
        md.push_str(&format!(
            "**Refined** from the global step's x = {:.3} m, y = {:.3} m, θ = {:.1}°\n\n",
            g.x,
            g.y,
            g.theta.to_degrees()
        ));
    }
    let sd = res.covariance().std_devs();
    md.push_str(&format!(
        "**Uncertainty** σx = {:.3} m, σy = {:.3} m, σθ = {:.2}°; {} modes{}\n\n",
        sd[0],
        sd[1],
        sd[2].to_degrees(),
        res.estimate.mode_count,
        if res.ambiguous() {
            " — **ambiguous**: another objective carries a sizeable share"
        } else {
            ""
        }
    ));
    md.push_str(&search_line(res));
    for w in &res.warnings {
        md.push_str(&format!("⚠ {w}\n\n"));
    }
    md.push_str(&format!(
        "**Timings (ms)** sample {:.1} · vision {:.1} · scan {:.1} · estimate {:.1} · search {:.1} · refine {:.1} · heatmap {:.1} · layers {:.1} · total {:.1}\n",
        t.sample_ms, t.vision_ms, t.scan_ms, t.estimate_ms, t.basins_ms, t.refine_ms, t.heatmap_ms, t.layers_ms, t.total_ms
    ));
    md
}

/// Which search found the answer's competitors, and what branch and bound did.
fn search_line(res: &Localization) -> String {
    match &res.branch_bound {
        Some(b) => format!(
            "**Search** {}: {} roots, {} nodes expanded, {} lattice poses scored (best mass score {:.2})\n\n",
            res.search, b.roots, b.expanded, b.leaves, b.best_mass_score
        ),
        None => format!("**Search** {}\n\n", res.search),
    }
}

/// `vlgloc eval`: the map, then per frame (timeline `frame`) the ground truth, each method's
/// estimate and its translation / rotation error as Scalars.
pub fn log_eval(rec: &RecordingStream, map: &MapDir, report: &EvalReport) -> Result<(), VizError> {
    send_blueprint(rec, &blueprint(&[], true))?;
    log_map(rec, map)?;
    let mut frames: Vec<usize> = report.frames.iter().map(|f| f.index).collect();
    frames.dedup();
    for idx in frames {
        rec.set_time_sequence("frame", idx as i64);
        let mut gt_logged = false;
        for f in report.frames.iter().filter(|f| f.index == idx) {
            if !gt_logged {
                rec.log(
                    "eval/poses/ground_truth",
                    &pose_arrow(f.ground_truth, "ground truth", [20, 170, 60]),
                )?;
                gt_logged = true;
            }
            let m = f.method.name();
            rec.log(
                format!("eval/poses/{m}"),
                &pose_arrow(f.estimate, m, method_colour(f.method.name())),
            )?;
            rec.log(
                format!("eval/error/translation_m/{m}"),
                &rerun::Scalars::single(f.e_trans),
            )?;
            rec.log(
                format!("eval/error/rotation_deg/{m}"),
                &rerun::Scalars::single(f.e_rot.to_degrees()),
            )?;
        }
    }
    Ok(())
}

fn method_colour(name: &str) -> [u8; 3] {
    // Stable, distinct colours from the name.
    let h = name
        .bytes()
        .fold(7u32, |h, b| h.wrapping_mul(31).wrapping_add(b as u32));
    colour_ramp((h % 1000) as f64 / 1000.0)
}

/// The entity of a term's heatmap.
pub fn heatmap_entity(objective: Objective) -> String {
    format!("localization/heatmap/{objective}")
}

/// `--rerun web`: a gRPC server that every localization's recording connects to, and the
/// Rerun web viewer (prebuilt in the crate) pointed at it. Both stop when this is dropped.
pub struct HostedViewer {
    /// What recordings connect to, on this machine.
    pub proxy_url: String,
    pub grpc_port: u16,
    pub web_port: u16,
    _grpc: RecordingStream,
    /// The web viewer's server (its type is not exported by the SDK); dropping stops it.
    _web: Box<dyn std::any::Any + Send + Sync>,
}

impl std::fmt::Debug for HostedViewer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HostedViewer")
            .field("proxy_url", &self.proxy_url)
            .field("web_port", &self.web_port)
            .finish()
    }
}

/// Host the gRPC server on `bind_ip:grpc_port` (with `cors_origins` allowed besides
/// localhost) and the web viewer on `bind_ip:web_port`.
pub fn host_web_viewer(
    bind_ip: &str,
    grpc_port: u16,
    web_port: u16,
    cors_origins: Vec<String>,
) -> Result<HostedViewer, VizError> {
    let options = rerun::ServerOptions {
        cors_allowed_origins: cors_origins,
        ..Default::default()
    };
    // The host stream only keeps the server alive; localizations are their own recordings.
    let grpc = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id("vlgloc-server")
        .serve_grpc_opts(bind_ip, grpc_port, options)?;
    let proxy_url = format!("rerun+http://127.0.0.1:{grpc_port}/proxy");
    let web = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
        bind_ip: bind_ip.to_string(),
        web_port: web_port.into(),
        connect_to: vec![proxy_url.clone()],
        open_browser: false,
        ..Default::default()
    })
    .map_err(|e| VizError::Rerun(format!("web viewer on port {web_port}: {e}")))?;
    Ok(HostedViewer {
        proxy_url,
        grpc_port,
        web_port,
        _grpc: grpc,
        _web: Box::new(web),
    })
}
