//! `vlgloc eval-all`: the whole evaluation (six worlds, real logs, ablation) written to
//! docs/results.md; with `--env supermarket`, that world's section alone.

use super::progress::progress_bar;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct EvalAllArgs {
    /// The results file; figures go to a folder of the same name beside it.
    #[arg(long, default_value = "docs/results.md")]
    pub out: PathBuf,
    /// Working directory for the datasets and per-dataset outputs.
    #[arg(long, default_value = "target/eval-all")]
    pub work: PathBuf,
    /// Frames simulated per world.
    #[arg(long, default_value_t = 200)]
    pub sim_frames: usize,
    /// Frames evaluated per dataset (evenly spaced).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    #[arg(long, default_value_t = 1_000_000)]
    pub hypotheses: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Directory with intel.log.gz and csail.log.gz (default: ../shared/data/radish of the
    /// source tree); skipped when absent.
    #[arg(long)]
    pub carmen_dir: Option<PathBuf>,
    /// Evaluate only this world beyond the paper's six (`supermarket`: the paper's methods
    /// and the answers) and rewrite only its section of the results file; without it, the
    /// paper's evaluation runs and that section is kept.
    #[arg(long, value_parser = super::choice::choice::<vlgloc::sim::world::Env>())]
    pub env: Option<vlgloc::sim::world::Env>,
}

pub fn run(args: &EvalAllArgs) -> anyhow::Result<()> {
    let carmen_dir = args.carmen_dir.clone().or_else(default_carmen_dir);
    let mut command = format!(
        "vlgloc eval-all --frames {} --hypotheses {} --seed {}",
        args.frames, args.hypotheses, args.seed
    );
    if args.sim_frames != 200 {
        command.push_str(&format!(" --sim-frames {}", args.sim_frames));
    }
    let opts = vlgloc::eval::EvalAllOptions {
        out: args.out.clone(),
        work: args.work.clone(),
        sim_frames: args.sim_frames,
        frames: args.frames,
        hypotheses: args.hypotheses,
        seed: args.seed,
        carmen_dir,
        sweep: vec![0.0, 0.3, 0.6, 0.9],
        command,
    };
    if let Some(env) = args.env {
        return run_beyond_paper(&opts, env);
    }
    let bar = progress_bar(0, "");
    let t0 = std::time::Instant::now();
    let current = std::sync::Mutex::new((String::new(), std::time::Instant::now()));
    // Without a terminal the bar is hidden: say when each step ends instead.
    let finish_step = |name: &str, since: std::time::Instant| {
        let line = format!("{name}: {:.0} s", since.elapsed().as_secs_f64());
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    };
    vlgloc::eval::eval_all(&opts, &|step, done, total| {
        let mut c = current.lock().expect("lock");
        if c.0 != step {
            if !c.0.is_empty() {
                finish_step(&c.0, c.1);
            }
            *c = (step.to_string(), std::time::Instant::now());
            bar.reset();
            bar.set_prefix(step.to_string());
        }
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    let c = current.lock().expect("lock");
    if !c.0.is_empty() {
        finish_step(&c.0, c.1);
    }
    bar.finish_and_clear();
    println!(
        "wrote {} in {:.1} min",
        args.out.display(),
        t0.elapsed().as_secs_f64() / 60.0
    );
    Ok(())
}

/// `eval-all --env`: one world beyond the paper's six, its section alone rewritten.
fn run_beyond_paper(
    opts: &vlgloc::eval::EvalAllOptions,
    env: vlgloc::sim::world::Env,
) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let last = std::sync::Mutex::new(std::time::Instant::now());
    vlgloc::eval::beyond_paper(opts, env, &|step, done, total| {
        // One line every 10 s at most: this world's frames take long.
        let mut l = last.lock().expect("lock");
        if done == total || l.elapsed().as_secs() >= 10 {
            eprintln!(
                "[{:.0} s] {step}: {done}/{total}",
                t0.elapsed().as_secs_f64()
            );
            *l = std::time::Instant::now();
        }
    })?;
    println!(
        "wrote the {env} section of {} in {:.1} min",
        opts.out.display(),
        t0.elapsed().as_secs_f64() / 60.0
    );
    Ok(())
}

/// Where the CARMEN logs are when `--carmen-dir` is not given: `../shared/data/radish` of the
/// source tree (skipped when absent).
pub fn default_carmen_dir() -> Option<PathBuf> {
    Some(PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/radish"
    )))
}
