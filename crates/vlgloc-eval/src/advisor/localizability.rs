//! [`Localizability`]: how well VLG-Loc's vision-only estimate (the mean of the hypotheses
//! tied at the maximum S) would find each evaluation pose x*:
//!
//! - with *perfect detections* (each camera reports exactly L̄_i(x*)): the tie set, its
//!   spread and modes, and the error of its mean — one tie set per distinct label signature
//!   of the grid, answered from the grouped population ([`LabelGroups::ties`]);
//! - with a *confusion model* ([`Outcomes`]): the expected error over `samples` draws of
//!   what the cameras report at x*, and the share of draws within [`COVERED_M`]; every
//!   distinct draw is answered once.
//!
//! `coverage` is the share of grid poses whose expected error is at most [`COVERED_M`].
//!
//! [`localizability_in_bands`] computes the perfect-detection values in [`LAYER_BANDS`]
//! bands of grid positions, saying after each what is known so far (the editor paints the
//! layer as it fills); the answers do not depend on the bands.

use super::groups::{LabelGroups, Ties};
use super::outcomes::Outcomes;
use super::signatures::FootprintSignatures;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::time::Instant;
use vlgloc_core::Result;
use vlgloc_core::limits::Cancel;

/// Bands of grid positions the perfect-detection layer is computed in.
pub const LAYER_BANDS: usize = 10;

/// A pose counts as covered when its expected error is at most this, metres.
pub const COVERED_M: f64 = 0.5;

/// One evaluation pose's prediction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PoseValue {
    /// Error of the estimate with perfect detections, metres and radians.
    pub perfect_error_m: f32,
    pub perfect_error_rad: f32,
    /// RMS spread of the tied positions and their modes, with perfect detections.
    pub spread_m: f32,
    pub modes: u16,
    /// Expected error under the confusion model (the perfect one without a model).
    pub expected_error_m: f32,
    pub expected_error_rad: f32,
    /// Share of the model's draws whose error is at most [`COVERED_M`].
    pub within: f32,
}

/// Averages over a set of poses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub poses: usize,
    /// Share of poses whose expected error is at most [`COVERED_M`].
    pub coverage: f64,
    pub mean_expected_error_m: f64,
    pub mean_expected_error_rad: f64,
    /// With perfect detections.
    pub perfect_coverage: f64,
    pub mean_perfect_error_m: f64,
    /// Share of poses whose perfect-detection tie set has more than one mode.
    pub multimodal_share: f64,
}

impl PoseValue {
    /// Not computed yet (drawn transparent).
    pub const UNKNOWN: PoseValue = PoseValue {
        perfect_error_m: f32::NAN,
        perfect_error_rad: f32::NAN,
        spread_m: f32::NAN,
        modes: 0,
        expected_error_m: f32::NAN,
        expected_error_rad: f32::NAN,
        within: f32::NAN,
    };
}

impl Summary {
    fn of(values: &[PoseValue]) -> Summary {
        let n = values.len().max(1) as f64;
        let share =
            |f: &dyn Fn(&PoseValue) -> bool| values.iter().filter(|v| f(v)).count() as f64 / n;
        let mean = |f: &dyn Fn(&PoseValue) -> f64| values.iter().map(f).sum::<f64>() / n;
        Summary {
            poses: values.len(),
            coverage: share(&|v| v.expected_error_m as f64 <= COVERED_M),
            mean_expected_error_m: mean(&|v| v.expected_error_m as f64),
            mean_expected_error_rad: mean(&|v| v.expected_error_rad as f64),
            perfect_coverage: share(&|v| v.perfect_error_m as f64 <= COVERED_M),
            mean_perfect_error_m: mean(&|v| v.perfect_error_m as f64),
            multimodal_share: share(&|v| v.modes > 1),
        }
    }
}

/// The prediction for every evaluation pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Localizability {
    /// Over the grid poses.
    pub grid: Summary,
    /// Over the probes, when there are any.
    pub probes: Option<Summary>,
    /// Grid poses, then probes ([`FootprintSignatures::pose`]).
    #[serde(skip)]
    pub values: Vec<PoseValue>,
    /// Whether a confusion model was applied (else every value is for perfect detections).
    pub with_model: bool,
    pub samples: usize,
    /// Label groups of the population, distinct label signatures of the poses, distinct draws.
    pub groups: usize,
    pub queries: usize,
    pub draws: usize,
    pub ms: f64,
}

/// Predict every evaluation pose of `sigs` under `groups` (one labeling), with the
/// confusion model `outcomes` when given (`samples` draws per pose).
pub fn localizability(
    sigs: &FootprintSignatures,
    groups: &LabelGroups,
    outcomes: Option<&Outcomes>,
    samples: usize,
) -> Localizability {
    localizability_in_bands(
        sigs,
        groups,
        outcomes,
        samples,
        &Cancel::never(),
        &mut |_, _| {},
    )
    .expect("never cancelled")
}

/// [`localizability`], its perfect-detection values computed in [`LAYER_BANDS`] bands of
/// grid positions (the probes with the last): after each, `on_band(bands done, values)`
/// with [`PoseValue::UNKNOWN`] where nothing is known yet. Stopped by `cancel` between
/// bands.
pub fn localizability_in_bands(
    sigs: &FootprintSignatures,
    groups: &LabelGroups,
    outcomes: Option<&Outcomes>,
    samples: usize,
    cancel: &Cancel,
    on_band: &mut dyn FnMut(usize, &[PoseValue]),
) -> Result<Localizability> {
    let t0 = Instant::now();
    let mut values = vec![PoseValue::UNKNOWN; sigs.poses()];
    perfect_in_bands(sigs, groups, &mut values, cancel, on_band)?;
    let poses: Vec<usize> = (0..values.len()).collect();
    let draws = outcomes.map_or(0, |o| {
        apply_model(sigs, groups, o, samples.max(1), &poses, &mut values)
    });
    Ok(Localizability::of_values(
        sigs, values, groups, outcomes, samples, draws, t0,
    ))
}

/// [`localizability`] of a labeling whose answers can differ from `base`'s (another
/// labeling of the same signatures, under the same model and samples) only at the
/// evaluation poses `changed`: those are computed under `groups` and `outcomes`, the others
/// keep `base`'s values ([`mod@super::reassess`] says which poses an edit can change).
pub fn localizability_changed_at(
    sigs: &FootprintSignatures,
    groups: &LabelGroups,
    outcomes: Option<&Outcomes>,
    samples: usize,
    base: &Localizability,
    changed: &[usize],
) -> Localizability {
    let t0 = Instant::now();
    let mut values = base.values.clone();
    let mut perfect = vec![None; groups.queries()];
    perfect_values(sigs, groups, changed, &mut perfect, &mut values);
    let draws = outcomes.map_or(0, |o| {
        apply_model(sigs, groups, o, samples.max(1), changed, &mut values)
    });
    Localizability::of_values(sigs, values, groups, outcomes, samples, draws, t0)
}

impl Localizability {
    fn of_values(
        sigs: &FootprintSignatures,
        values: Vec<PoseValue>,
        groups: &LabelGroups,
        outcomes: Option<&Outcomes>,
        samples: usize,
        draws: usize,
        t0: Instant,
    ) -> Localizability {
        let (n, g) = (values.len(), sigs.grid.len());
        Localizability {
            grid: Summary::of(&values[..g]),
            probes: (n > g).then(|| Summary::of(&values[g..])),
            values,
            with_model: outcomes.is_some(),
            samples: if outcomes.is_some() {
                samples.max(1)
            } else {
                0
            },
            groups: groups.groups(),
            queries: groups.queries(),
            draws,
            ms: t0.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// The perfect-detection values, band after band (see [`localizability_in_bands`]): one
/// tie set per distinct label signature, each computed in the first band that needs it.
fn perfect_in_bands(
    sigs: &FootprintSignatures,
    groups: &LabelGroups,
    values: &mut [PoseValue],
    cancel: &Cancel,
    on_band: &mut dyn FnMut(usize, &[PoseValue]),
) -> Result<()> {
    let n = values.len();
    let h = sigs.grid.headings.len().max(1);
    let positions = sigs.grid.len() / h;
    let mut perfect: Vec<Option<Ties>> = vec![None; groups.queries()];
    for band in 0..LAYER_BANDS {
        cancel.check("the localizability layer")?;
        let start = band * positions / LAYER_BANDS * h;
        let end = if band + 1 == LAYER_BANDS {
            n
        } else {
            (band + 1) * positions / LAYER_BANDS * h
        };
        let poses: Vec<usize> = (start..end).collect();
        perfect_values(sigs, groups, &poses, &mut perfect, values);
        on_band(band + 1, values);
    }
    Ok(())
}

/// The perfect-detection values of the evaluation poses `poses`, each query's tie set
/// computed once (`perfect` keeps those computed so far, by query).
fn perfect_values(
    sigs: &FootprintSignatures,
    groups: &LabelGroups,
    poses: &[usize],
    perfect: &mut [Option<Ties>],
    values: &mut [PoseValue],
) {
    let mut needed: Vec<usize> = poses
        .iter()
        .map(|&k| groups.pose_query(k))
        .filter(|&q| perfect[q].is_none())
        .collect();
    needed.sort_unstable();
    needed.dedup();
    let ties: Vec<Ties> = needed
        .par_iter()
        .map_init(
            || groups.scratch(),
            |s, &q| groups.ties(groups.query(q), true, s),
        )
        .collect();
    for (q, t) in needed.into_iter().zip(ties) {
        perfect[q] = Some(t);
    }
    let computed: Vec<PoseValue> = poses
        .par_iter()
        .map(|&k| {
            let t = perfect[groups.pose_query(k)].expect("computed above");
            let (e, r) = t.moments.error_of_mean(sigs.pose(k));
            PoseValue {
                perfect_error_m: e as f32,
                perfect_error_rad: r as f32,
                spread_m: t.moments.spread_m() as f32,
                modes: t.modes.min(u16::MAX as u32) as u16,
                expected_error_m: e as f32,
                expected_error_rad: r as f32,
                within: if e <= COVERED_M { 1.0 } else { 0.0 },
            }
        })
        .collect();
    for (&k, v) in poses.iter().zip(computed) {
        values[k] = v;
    }
}

/// The expected errors of the evaluation poses `poses` under the confusion model `o`,
/// `samples` draws per pose, every distinct draw answered once; the number of distinct
/// draws.
fn apply_model(
    sigs: &FootprintSignatures,
    groups: &LabelGroups,
    o: &Outcomes,
    samples: usize,
    poses: &[usize],
    values: &mut [PoseValue],
) -> usize {
    let stride = groups.n_cameras * groups.words;
    let observed: Vec<u64> = (0..poses.len() * samples)
        .into_par_iter()
        .flat_map_iter(|i| {
            let mut out = vec![0u64; stride];
            let mut classes = vec![];
            o.draw(
                sigs,
                poses[i / samples],
                (i % samples) as u64,
                &mut classes,
                &mut out,
            );
            out
        })
        .collect();
    let mut distinct: HashMap<&[u64], u32> = HashMap::new();
    let mut keys: Vec<&[u64]> = vec![];
    let draw_of: Vec<u32> = observed
        .chunks(stride)
        .map(|obs| {
            *distinct.entry(obs).or_insert_with(|| {
                keys.push(obs);
                (keys.len() - 1) as u32
            })
        })
        .collect();
    let answers: Vec<Ties> = keys
        .par_iter()
        .map_init(|| groups.scratch(), |s, obs| groups.ties(obs, false, s))
        .collect();
    let expected: Vec<(f32, f32, f32)> = poses
        .par_iter()
        .enumerate()
        .map(|(i, &k)| {
            let truth = sigs.pose(k);
            let (mut e, mut r, mut within) = (0.0, 0.0, 0usize);
            for j in 0..samples {
                let t = &answers[draw_of[i * samples + j] as usize];
                let (ej, rj) = t.moments.error_of_mean(truth);
                e += ej;
                r += rj;
                within += (ej <= COVERED_M) as usize;
            }
            let n = samples as f64;
            (
                (e / n) as f32,
                (r / n) as f32,
                within as f32 / samples as f32,
            )
        })
        .collect();
    for (&k, (e, r, within)) in poses.iter().zip(expected) {
        let v = &mut values[k];
        v.expected_error_m = e;
        v.expected_error_rad = r;
        v.within = within;
    }
    keys.len()
}
