//! `vlgloc`: the command line over the library. Each command parses its arguments and
//! prints in its own file under `src/cli/`; the method lives in the library.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "vlgloc",
    version,
    about = "VLG-Loc: global localization from camera label detections (and a 2-D scan) on a labeled footprint map"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Find the robot's global pose from detections and/or a scan.
    Localize(cli::localize::LocalizeArgs),
    /// Print the likelihood terms at given poses as CSV (why does this pose score as it does?).
    ///
    /// A header, then one row per pose with the columns x, y, theta, S,
    /// vision_log_likelihood, scan_log_likelihood, cam0, cam1, …: camI is camera I's
    /// simulated labels at the pose, sorted and joined by `|`, and μ_S of log σ(α(S − μ_S))
    /// is the mean S over the given poses.
    Score(cli::score::ScoreArgs),
    /// Ask a recognizer which map labels each camera image shows; prints the detections JSON.
    Recognize(cli::recognize::RecognizeArgs),
    /// Validate and summarise a map directory.
    CheckMap(cli::check_map::CheckMapArgs),
    /// Serve the browser editor and its JSON API.
    Serve(cli::serve::ServeArgs),
    /// Write the demo store (map, footprints, rig, sample frames); seed 42 is the bundled one.
    DemoStore(cli::demo_store::DemoStoreArgs),
    /// Generate an evaluation world and a dataset along a trajectory through it.
    Sim(cli::sim::SimArgs),
    /// Follow the robot through a dataset's frames with a particle filter and its odometry.
    Track(cli::track::TrackArgs),
    /// Track the robot live as a ROS 2 node: scans, odometry and detections in, its pose out.
    ///
    /// Speaks the DDS wire ROS 2 speaks, with no ROS installation; honours ROS_DOMAIN_ID and
    /// ROS_LOCALHOST_ONLY=1 / ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. Publishes
    /// /vlgloc/pose, /vlgloc/particlecloud, /map (transient local), /diagnostics, and with
    /// --seed-nav2 /initialpose; listens to /initialpose (restart around it) and
    /// /vlgloc/reinitialize_global_localization (std_msgs/Empty: over the whole map again).
    Ros2(cli::ros2::Ros2Args),
    /// Run MCL, CBGL, VLG-Loc VO and VS on a dataset and write the paper's table and plots.
    Eval(cli::eval::EvalArgs),
    /// Tracking on the simulated worlds and the real logs: the tracking section of docs/results.md.
    ///
    /// Each run from the global hypotheses, again from its first frame's ground truth (nav2's
    /// initial covariance), and one kidnapped run per dataset and method.
    EvalTracking(cli::eval_tracking::EvalTrackingArgs),
    /// Turn recorded data into an evaluation dataset, or a store plan into a map's footprints.
    #[command(subcommand)]
    Import(cli::import::ImportCommand),
    /// Remove each label in turn, rerun VO, and rank labels by how their removal changes the error.
    Ablate(cli::ablate::AblateArgs),
    /// The whole evaluation (six worlds, real logs, ablation) written to docs/results.md.
    EvalAll(cli::eval_all::EvalAllArgs),
    /// Where on a map the robot will be lost, and which label edits fix it.
    Advise(cli::advise::AdviseArgs),
    /// Write a map's occupancy grid (map.yaml + image) for nav2's map_server, unchanged.
    ExportRosMap(cli::export_ros_map::ExportRosMapArgs),
}

fn main() {
    let command = Cli::parse().command;
    if !matches!(command, Command::Serve(_)) {
        exit_quietly_on_a_closed_pipe();
    }
    cli::logging::install(match command {
        Command::Serve(_) => "info",
        // RustDDS warns of every peer it cannot reach yet while discovery settles.
        Command::Ros2(_) => "warn,rustdds=error,ros2_client=error",
        _ => "warn",
    });
    let result = match command {
        Command::Localize(args) => cli::localize::run(args),
        Command::Score(args) => cli::score::run(args),
        Command::Recognize(args) => cli::recognize::run(args),
        Command::CheckMap(args) => cli::check_map::run(args),
        Command::Serve(args) => cli::serve::run(args),
        Command::DemoStore(args) => cli::demo_store::run(args),
        Command::Sim(args) => cli::sim::run(&args),
        Command::Track(args) => cli::track::run(&args),
        Command::Ros2(args) => cli::ros2::run(&args),
        Command::Eval(args) => cli::eval::run(&args),
        Command::EvalTracking(args) => cli::eval_tracking::run(&args),
        Command::Import(cmd) => cli::import::run(&cmd),
        Command::Ablate(args) => cli::ablate::run(&args),
        Command::EvalAll(args) => cli::eval_all::run(&args),
        Command::ExportRosMap(args) => cli::export_ros_map::run(&args),
        Command::Advise(args) => cli::advise::run(&args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// `vlgloc track … | head` ends as `cat` does when `head` stops reading (SIGPIPE's default),
/// not with a panic: Rust ignores SIGPIPE, so every print would then fail. The server keeps
/// it ignored (a client that goes away is an error to handle, not a reason to exit).
fn exit_quietly_on_a_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: called first thing in `main`, before any thread starts; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
