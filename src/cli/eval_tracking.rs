//! `vlgloc eval-tracking`: track-vo, track-vs and track-mcl on the simulated worlds and the
//! CARMEN logs, from the global hypotheses and from the truth, written as the tracking
//! section of docs/results.md.

use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct EvalTrackingArgs {
    /// The results file (only its tracking section is rewritten); figures go to a folder of
    /// the same name beside it.
    #[arg(long, default_value = "docs/results.md")]
    pub out: PathBuf,
    /// Working directory for the datasets (those of `eval-all` are reused when present).
    #[arg(long, default_value = "target/eval-all")]
    pub work: PathBuf,
    #[arg(long, default_value_t = 200)]
    pub sim_frames: usize,
    /// Runs per dataset.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Frames per run.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Particles at the global start (and at most).
    #[arg(long, default_value_t = 200_000)]
    pub particles: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The kidnap: after this frame index, to --kidnap-skip frames further along.
    #[arg(long, default_value_t = 14)]
    pub kidnap_at: usize,
    #[arg(long, default_value_t = 40)]
    pub kidnap_skip: usize,
    /// λ of fused tracking (default: the tracking filter's, see `localizer::tracker`).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// The estimate's mode-switch ratio (default: the tracking filter's).
    #[arg(long)]
    pub mode_switch_ratio: Option<f64>,
    /// The motion noise on every dataset, nav2's alpha1…alpha4 (default: each dataset's
    /// declared odometry noise, else nav2's 0.2 each; see `vlgloc track --help`).
    #[arg(long, value_name = "A1,A2,A3,A4")]
    pub odom_alpha: Option<vlgloc::mcl::particle_filter::MotionNoise>,
    /// Global hypotheses a lost filter scores by the frame's likelihood to draw the
    /// injected ones from (default: the tracking filter's; 0: uniformly, as AMCL; see
    /// `vlgloc track --help`).
    #[arg(long, value_name = "N")]
    pub recovery_proposals: Option<usize>,
    /// The vision likelihood of every vision method (default: each method's; see `vlgloc
    /// track --help`).
    #[arg(long, value_parser = super::choice::choice::<vlgloc::localizer::VisionLikelihood>())]
    pub vision_likelihood: Option<vlgloc::localizer::VisionLikelihood>,
    /// The camera model's temperature T in vision-only tracking, log L/T (default: the
    /// tracking filter's; see `vlgloc track --help`).
    #[arg(long, value_name = "T")]
    pub detection_temperature: Option<f64>,
    /// Simulated worlds, comma-separated (default: the paper's six). A world beyond the
    /// paper's (`supermarket`) is tracked into its own block after its section (see
    /// `eval-all --env`); the tracking section is rewritten only when another world is listed.
    #[arg(long, value_delimiter = ',', value_parser = super::choice::choice::<vlgloc::sim::world::Env>())]
    pub worlds: Vec<vlgloc::sim::world::Env>,
    /// Directory with intel.log.gz and csail.log.gz (default: ../shared/data/radish of the
    /// source tree); skipped when absent.
    #[arg(long)]
    pub carmen_dir: Option<PathBuf>,
    /// Tracking methods on the simulated worlds, comma-separated (default: all five; the
    /// logs are tracked with track-mcl when it is listed). A subset is for a quick check
    /// written to another `--out`: docs/results.md's tables have every method.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = super::choice::choice::<vlgloc::eval::run::Method>()
    )]
    pub methods: Vec<vlgloc::eval::run::Method>,
}

pub fn run(args: &EvalTrackingArgs) -> anyhow::Result<()> {
    let carmen_dir = args
        .carmen_dir
        .clone()
        .or_else(super::eval_all::default_carmen_dir);
    let worlds = if args.worlds.is_empty() {
        vlgloc::sim::world::Env::PAPER.to_vec()
    } else {
        args.worlds.clone()
    };
    let command = format!(
        "vlgloc eval-tracking --runs {} --frames {} --particles {} --seed {} --kidnap-at {} --kidnap-skip {}{}{}{}{}{}{}{}{}",
        args.runs,
        args.frames,
        args.particles,
        args.seed,
        args.kidnap_at,
        args.kidnap_skip,
        args.lambda
            .map_or(String::new(), |l| format!(" --lambda {l}")),
        args.mode_switch_ratio
            .map_or(String::new(), |r| format!(" --mode-switch-ratio {r}")),
        args.odom_alpha.map_or(String::new(), |n| {
            let [a1, a2, a3, a4] = n.alphas();
            format!(" --odom-alpha {a1},{a2},{a3},{a4}")
        }),
        args.recovery_proposals
            .map_or(String::new(), |m| format!(" --recovery-proposals {m}")),
        args.vision_likelihood
            .map_or(String::new(), |v| format!(" --vision-likelihood {v}")),
        args.detection_temperature
            .map_or(String::new(), |t| format!(" --detection-temperature {t}")),
        if args.methods.is_empty() {
            String::new()
        } else {
            format!(
                " --methods {}",
                args.methods
                    .iter()
                    .map(|m| m.name())
                    .collect::<Vec<_>>()
                    .join(",")
            )
        },
        if args.worlds.is_empty() {
            String::new()
        } else {
            format!(
                " --worlds {}",
                worlds
                    .iter()
                    .map(|w| w.name())
                    .collect::<Vec<_>>()
                    .join(",")
            )
        }
    );
    let opts = vlgloc::eval::TrackingResultsOptions {
        out: args.out.clone(),
        work: args.work.clone(),
        sim_frames: args.sim_frames,
        runs: args.runs,
        frames: args.frames,
        particles: args.particles,
        seed: args.seed,
        kidnap_at: args.kidnap_at,
        kidnap_skip: args.kidnap_skip,
        lambda: args.lambda,
        mode_switch_ratio: args.mode_switch_ratio,
        odometry_noise: args.odom_alpha,
        recovery_proposals: args.recovery_proposals,
        vision_likelihood: args.vision_likelihood,
        detection_temperature: args.detection_temperature,
        carmen_dir,
        worlds,
        methods: if args.methods.is_empty() {
            vlgloc::eval::run::Method::TRACKING.to_vec()
        } else {
            args.methods.clone()
        },
        command,
    };
    let t0 = std::time::Instant::now();
    vlgloc::eval::tracking_results(&opts, &|line| {
        eprintln!("[{:.0} s] {line}", t0.elapsed().as_secs_f64())
    })?;
    println!(
        "wrote the tracking section of {} in {:.1} min",
        args.out.display(),
        t0.elapsed().as_secs_f64() / 60.0
    );
    Ok(())
}
