//! Recording the map advisor's answer for the Rerun viewer (`vlgloc advise --rerun`): the
//! map, the localizability layer over it, and the suggestions with their predicted effect.

use super::VizError;
#[cfg(feature = "rerun")]
use super::record::{image_placement, log_map, open_recording, recording_name};
#[cfg(feature = "rerun")]
use std::fmt::Write as _;
use vlgloc_core::map::MapDir;
use vlgloc_eval::advisor::Advice;

/// The entity of the localizability layer.
pub const LOCALIZABILITY_ENTITY: &str = "advisor/localizability";
/// The entity of the suggestions' text.
pub const SUGGESTIONS_ENTITY: &str = "advisor/suggestions";

/// Record `advice` on `map` as its own recording `recording_id`; `layer_png` is the
/// localizability layer ([`vlgloc_eval::advisor::render::to_png`]) of the advice's grid.
#[cfg(feature = "rerun")]
pub fn record_advice(
    target: &super::RerunTarget,
    recording_id: &str,
    map: &MapDir,
    advice: &Advice,
    layer_png: Vec<u8>,
) -> Result<(), VizError> {
    let rec = open_recording(target, recording_id, &recording_name(map, "advice"))?;
    log_map(&rec, map)?;
    let g = &advice.grid;
    let top = g.origin[1] + g.rows as f64 * g.step_m;
    rec.log_static(
        LOCALIZABILITY_ENTITY,
        &[
            &rerun::EncodedImage::from_file_contents(layer_png)
                .with_media_type("image/png")
                .with_opacity(0.6)
                .with_draw_order(5.0) as &dyn rerun::AsComponents,
            &image_placement([g.origin[0], top], g.step_m),
        ],
    )?;
    rec.log_static(
        SUGGESTIONS_ENTITY,
        &rerun::TextDocument::from_markdown(suggestions_markdown(advice)),
    )?;
    rec.flush_blocking()
        .map_err(|e| VizError::Rerun(e.to_string()))
}

/// Without the `rerun` feature: a clear error.
#[cfg(not(feature = "rerun"))]
pub fn record_advice(
    _target: &super::RerunTarget,
    _recording_id: &str,
    _map: &MapDir,
    _advice: &Advice,
    _layer_png: Vec<u8>,
) -> Result<(), VizError> {
    Err(VizError::NotBuilt)
}

/// The advice as the viewer's text panel shows it.
#[cfg(feature = "rerun")]
fn suggestions_markdown(a: &Advice) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "**Localizability** ({}): coverage {:.0}% within {} m, mean expected error {:.2} m\n",
        a.model,
        100.0 * a.coverage,
        a.covered_m,
        a.mean_expected_error_m
    );
    if a.suggestions.is_empty() {
        s.push_str("No suggested edit helps.\n");
    }
    for x in &a.suggestions {
        let _ = writeln!(
            s,
            "{}. **{}** {} — coverage {:.0}% → {:.0}%, error {:.2} → {:.2} m. {}",
            x.rank,
            x.kind,
            x.labels.join(" / "),
            100.0 * a.coverage,
            100.0 * x.coverage_after,
            a.mean_expected_error_m,
            x.mean_expected_error_m_after,
            x.sentence
        );
    }
    s
}
