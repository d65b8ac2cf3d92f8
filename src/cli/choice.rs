//! Library enums as command-line values. The library knows nothing of clap: each enum is
//! offered under its serde name (so flags and JSON spell values alike) with a help line.

use clap::builder::{PossibleValue, TypedValueParser};
use clap::error::{ContextKind, ContextValue, ErrorKind};

/// An enum offered on the command line: every value with its name and help.
pub trait Choice: Copy + Send + Sync + 'static {
    const CHOICES: &'static [(Self, &'static str, &'static str)];
}

/// The value parser of a [`Choice`]: `#[arg(value_parser = choice::<Objective>())]`.
pub fn choice<T: Choice>() -> ChoiceParser<T> {
    ChoiceParser(T::CHOICES)
}

/// The paper's methods `vo`, `vs`, `mcl` as the objective each maximises
/// (`Objective::method_name`): `vlgloc track --method`.
pub fn method_choice() -> ChoiceParser<Objective> {
    const METHODS: &[(Objective, &str, &str)] = &[
        (
            Objective::Vision,
            Objective::Vision.method_name(),
            "vision: the labels alone",
        ),
        (
            Objective::Fused,
            Objective::Fused.method_name(),
            "vision + scan, fused",
        ),
        (
            Objective::Scan,
            Objective::Scan.method_name(),
            "scan alone (Monte Carlo localization)",
        ),
    ];
    ChoiceParser(METHODS)
}

/// Parses one of its values by name, and lists them with their help.
#[derive(Clone)]
pub struct ChoiceParser<T: 'static>(&'static [(T, &'static str, &'static str)]);

impl<T: Copy + Send + Sync + 'static> TypedValueParser for ChoiceParser<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let given = value.to_string_lossy();
        if let Some((v, _, _)) = self.0.iter().find(|(_, name, _)| *name == given) {
            return Ok(*v);
        }
        let mut e = clap::Error::new(ErrorKind::InvalidValue).with_cmd(cmd);
        if let Some(arg) = arg {
            e.insert(
                ContextKind::InvalidArg,
                ContextValue::String(arg.to_string()),
            );
        }
        e.insert(
            ContextKind::InvalidValue,
            ContextValue::String(given.into_owned()),
        );
        e.insert(
            ContextKind::ValidValue,
            ContextValue::Strings(self.0.iter().map(|c| c.1.to_string()).collect()),
        );
        Err(e)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(self.0.iter().map(|(_, name, help)| {
            PossibleValue::new(*name).help(*help)
        })))
    }
}

use vlgloc::eval::run::Method;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{ExcludeMode, Search, VisibilityBackend, VisionLikelihood};
use vlgloc::mcl::estimate::Estimator;
use vlgloc::ros2::node::RosDistro;
use vlgloc::sim::world::Env;
use vlgloc::vlm::{BackendKind, Detail, Structured};

impl Choice for Objective {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            Objective::Vision,
            "vision",
            "p(Z|x) alone (the paper's VLG-Loc VO)",
        ),
        (
            Objective::Scan,
            "scan",
            "p(Z_s|x) alone (scan-based global localization)",
        ),
        (
            Objective::Fused,
            "fused",
            "log p(Z|x) + (1/λ)·log p(Z_s|x) (the paper's VLG-Loc VS)",
        ),
    ];
}

impl Choice for Estimator {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            Estimator::Ties,
            "ties",
            "the average of the hypotheses tied at the maximum (the paper's)",
        ),
        (Estimator::Argmax, "argmax", "the best hypothesis"),
        (
            Estimator::Cluster,
            "cluster",
            "the centre of the strongest mode among the best hypotheses",
        ),
        (
            Estimator::Rescore,
            "rescore",
            "vision: the near-ties rescored with more rays, walls and what was not reported",
        ),
    ];
}

impl Choice for Search {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            Search::Sampled,
            "sampled",
            "the argmax of the uniform hypotheses and its own modes refined (the paper's; default)",
        ),
        (
            Search::Basins,
            "basins",
            "then the 16 strongest basins over the whole map refined too, and the answer's ambiguity weighed against them",
        ),
        (
            Search::BranchAndBound,
            "branch-and-bound",
            "then branch and bound over every cell × 2° heading finds the basins (the scan's bound exact, the vision's from the hypotheses), refined and weighed as with basins",
        ),
    ];
}

impl Choice for VisionLikelihood {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            VisionLikelihood::Score,
            "score",
            "log σ(α(S − μ_S)) over the rig's rays, as the global step (the paper's)",
        ),
        (
            VisionLikelihood::Detection,
            "detection",
            "the rescore estimator's camera model: more rays, walls, what was not reported (plus the extent term)",
        ),
    ];
}

impl Choice for VisibilityBackend {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            VisibilityBackend::Fast,
            "fast",
            "the precomputed table (default)",
        ),
        (
            VisibilityBackend::Exact,
            "exact",
            "exact ray casting against the polygons (reference; slower)",
        ),
    ];
}

impl Choice for ExcludeMode {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            ExcludeMode::Unlabel,
            "unlabel",
            "excluded labels' footprints stay and block the cameras, unlabeled (default)",
        ),
        (
            ExcludeMode::Remove,
            "remove",
            "excluded labels' footprints leave the map: rays pass to what lies behind",
        ),
    ];
}

impl Choice for Env {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            Env::UgUa,
            "ug-ua",
            "uniform geometry, uniform appearance: identical columns in a regular pattern",
        ),
        (
            Env::UgDa,
            "ug-da",
            "uniform geometry, distinct appearance: regular bookshelves, each with its own letter",
        ),
        (
            Env::DgUa,
            "dg-ua",
            "distinct geometry, uniform appearance: irregular furniture, repeated items",
        ),
        (
            Env::DgDa,
            "dg-da",
            "distinct geometry, distinct appearance: many varied objects",
        ),
        (Env::Retail, "retail", "the convenience store"),
        (
            Env::RetailSubst,
            "retail-subst",
            "the store with every label replaced by a distinct alphanumeric tile",
        ),
        (Env::Tiny, "tiny", "a small room for tests"),
        (
            Env::Supermarket,
            "supermarket",
            "a 120 m × 84 m supermarket (not one of the paper's six; --layout-seed varies it)",
        ),
    ];
}

impl Choice for Method {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            Method::Mcl,
            "mcl",
            "scan likelihood alone on the hypotheses, argmax",
        ),
        (
            Method::Cbgl,
            "cbgl",
            "CBGL: CAER ranking of panoramic virtual scans, ICP refinement",
        ),
        (Method::Vo, "vo", "VLG-Loc vision only"),
        (Method::Vs, "vs", "VLG-Loc vision + scan"),
        (
            Method::MclRefined,
            "mcl-refined",
            "MCL's argmax refined on the continuous pose (the scan-mode answer)",
        ),
        (
            Method::VoRescore,
            "vo-rescore",
            "vision only with the rescore estimator (the vision-mode answer)",
        ),
        (
            Method::VsRefined,
            "vs-refined",
            "VS's argmax refined on the continuous pose (the fused-mode answer)",
        ),
        (
            Method::TrackVo,
            "track-vo",
            "tracking over the drive with the vision likelihood (particle filter, odometry)",
        ),
        (
            Method::TrackVs,
            "track-vs",
            "tracking over the drive with vision and scan fused",
        ),
        (
            Method::TrackMcl,
            "track-mcl",
            "tracking over the drive with the scan alone (AMCL on the likelihood field)",
        ),
        (
            Method::TrackVoExt,
            "track-vo-ext",
            "tracking with the vision likelihood, each label's extent in the image too",
        ),
        (
            Method::TrackVsExt,
            "track-vs-ext",
            "tracking with vision (extents too) and scan fused",
        ),
        (
            Method::VoExt,
            "vo-ext",
            "VLG-Loc vision only, with each label's extent in the image",
        ),
        (
            Method::VsExt,
            "vs-ext",
            "VLG-Loc vision + scan, with each label's extent in the image",
        ),
    ];
}

impl Choice for BackendKind {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            BackendKind::Openai,
            "openai",
            "an OpenAI-compatible Chat Completions endpoint (OpenAI, Ollama, vLLM, llama.cpp, LM Studio)",
        ),
        (
            BackendKind::Ocr,
            "ocr",
            "Tesseract OCR, matched to labels (offline)",
        ),
        (BackendKind::Replay, "replay", "recorded detections"),
    ];
}

impl Choice for Detail {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (Detail::Low, "low", "low-resolution image parts"),
        (Detail::High, "high", "high-resolution image parts"),
        (Detail::Auto, "auto", "the endpoint decides"),
    ];
}

impl Choice for Structured {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            Structured::Auto,
            "auto",
            "ask for it; if the server rejects response_format, ask again without",
        ),
        (Structured::On, "on", "always ask for it"),
        (
            Structured::Off,
            "off",
            "never ask; parse the free-form answer",
        ),
    ];
}

/// `--ros-distro`: which layouts each value selects.
impl Choice for RosDistro {
    const CHOICES: &'static [(Self, &'static str, &'static str)] = &[
        (
            RosDistro::Humble,
            "humble",
            "Humble's visualization_msgs/Marker, without Iron's texture and mesh-file fields (also for ROS_DISTRO foxy, galactic)",
        ),
        (
            RosDistro::Jazzy,
            "jazzy",
            "Iron's and later's Marker, with texture_resource, texture, uv_coordinates, mesh_file (also for ROS_DISTRO iron, kilted, lyrical, rolling)",
        ),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value is offered, under the name its JSON uses.
    fn check<T: Choice + serde::Serialize + PartialEq + std::fmt::Debug>(count: usize) {
        assert_eq!(T::CHOICES.len(), count);
        for (v, name, _) in T::CHOICES {
            assert_eq!(serde_json::to_value(v).unwrap(), serde_json::json!(name));
        }
    }

    #[test]
    fn names_are_the_serde_names() {
        check::<Objective>(3);
        check::<Estimator>(4);
        check::<VisibilityBackend>(2);
        check::<Search>(3);
        check::<ExcludeMode>(2);
        check::<Env>(8);
        check::<Method>(14);
        check::<BackendKind>(3);
        check::<Detail>(3);
        check::<Structured>(3);
        check::<RosDistro>(2);
    }
}
