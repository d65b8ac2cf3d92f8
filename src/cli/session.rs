//! The tracking session's flags, defined once for every command that tracks (`vlgloc
//! track`, `vlgloc ros2`): the request a client of the server would send
//! (`POST /api/maps/{name}/sessions`).

use super::choice::method_choice;
use super::model::ExtentArgs;
use clap::Args;
use vlgloc::likelihood::Objective;
use vlgloc::localizer::{SessionRequest, SessionStart};
use vlgloc::mcl::particle_filter::MotionNoise;

#[derive(Args, Debug, Clone)]
pub struct SessionArgs {
    /// The likelihood: vo (vision), vs (vision + scan), mcl (scan).
    #[arg(long, default_value = "vs", value_parser = method_choice())]
    pub method: Objective,
    /// Seed of the filter.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Particles at the start (by default as many as the global step's hypotheses), and the
    /// most KLD-sampling may use.
    #[arg(long, default_value_t = 1_000_000)]
    pub particles: usize,
    /// The fewest particles once converged.
    #[arg(long, default_value_t = 2_000)]
    pub min_particles: usize,
    /// α, the slope of the vision likelihood σ(α(S − μ_S)).
    #[arg(long, default_value_t = vlgloc::likelihood::vision::DEFAULT_ALPHA)]
    pub alpha: f64,
    /// λ of the fused likelihood log p_v + (1/λ) log p_s. Default: the tracking filter's 30,
    /// not the global step's 1500: there the scan only breaks ties among the best label
    /// scores, which is all an argmax needs, but a filter multiplies weights and a
    /// tie-breaker weighs nothing.
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Another mode takes the estimate from the one the robot is being tracked in only when
    /// it outweighs it this many times (1: the heaviest mode every frame).
    #[arg(long, default_value_t = vlgloc::localizer::TrackingOptions::default().mode_switch_ratio)]
    pub mode_switch_ratio: f64,
    /// The odometry motion model's noise, nav2's alpha1…alpha4 (rotation from rotation,
    /// rotation from translation, translation from translation, translation from rotation;
    /// variances per squared increment). Default: the dataset's declared odometry noise (a
    /// simulated drive declares its own), else nav2's 0.2 each; stderr says which.
    #[arg(long, value_name = "A1,A2,A3,A4")]
    pub odom_alpha: Option<vlgloc::mcl::particle_filter::MotionNoise>,
    /// When the filter is lost (AMCL's w_fast below w_slow), the global hypotheses it
    /// injects are drawn by the frame's likelihood from this many uniform ones (sensor
    /// resetting); 0 draws them uniformly, as AMCL.
    #[arg(long, value_name = "N", default_value_t = vlgloc::mcl::particle_filter::RecoveryParams::default().proposals)]
    pub recovery_proposals: usize,
    /// How the vision term weighs the reported label sets: `detection` (the `rescore`
    /// estimator's camera model: 30 rays per camera, walls occluding, a label close in view
    /// that was not reported counting against the pose) or `score` (log σ(α(S − μ_S)), the
    /// paper's). With extents, score weighs T = D·S + E + C in place of S and detection adds
    /// the extent term (α/D)(E − μ_E). Default: detection for vo; score for vs (the scan
    /// makes it precise, at a tenth of the cost or less). Detection costs about 5 µs a
    /// particle: a global start from 10⁶ particles takes seconds for its first frame, after
    /// which the count falls.
    #[arg(long, value_parser = super::choice::choice::<vlgloc::localizer::VisionLikelihood>())]
    pub vision_likelihood: Option<vlgloc::localizer::VisionLikelihood>,
    /// The temperature T of the camera model (`--vision-likelihood detection`, vo's
    /// default): each frame's log L is divided by T, because a label's report, and whatever
    /// makes it wrong at a pose, persists over consecutive frames. The default suits frames
    /// about a metre apart (docs/results.md, Discussion: "the camera model tempered by
    /// T = 3"); raise it for a higher frame rate. 1: untempered.
    #[arg(long, value_name = "T", default_value_t = vlgloc::localizer::tracker::DETECTION_TEMPERATURE)]
    pub detection_temperature: f64,
    /// Where in the image each label was seen (the detections' extents, when they carry
    /// them): scored as the global step scores them, T = D·S + E + C.
    #[command(flatten)]
    pub extent: ExtentArgs,
    /// Labels removed from the detections. Repeatable.
    #[arg(long = "exclude-label", value_name = "LABEL")]
    pub exclude_labels: Vec<String>,
}

impl SessionArgs {
    /// The session these flags ask for, with the motion noise and the start resolved by
    /// the command. Every field is set, so a field the request gains is a compile error
    /// here until the flags say what it is.
    pub fn request(
        &self,
        motion_noise: MotionNoise,
        start: Option<SessionStart>,
    ) -> SessionRequest {
        SessionRequest {
            method: Some(self.method),
            particles: Some(self.particles),
            min_particles: Some(self.min_particles),
            seed: Some(self.seed),
            alpha: Some(self.alpha),
            lambda: self.lambda,
            mode_switch_ratio: Some(self.mode_switch_ratio),
            motion_noise: Some(motion_noise),
            extent: Some(self.extent.params()),
            recovery_proposals: Some(self.recovery_proposals),
            vision_likelihood: self.vision_likelihood,
            detection_temperature: Some(self.detection_temperature),
            exclude_labels: Some(self.exclude_labels.clone()),
            start,
        }
    }
}
