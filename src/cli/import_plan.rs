//! `vlgloc import plan`: a store plan (CSV, one row per fixture) as a map's footprints.

use clap::Args;
use std::path::PathBuf;
use vlgloc::limits::Limits;
use vlgloc::map::plan::{self, PlanOptions, PlanOutcome, PlanSummary};
use vlgloc::map::versions::{BasedOn, SavePolicy};

#[derive(Args, Debug, Clone)]
pub struct PlanArgs {
    /// The plan: CSV with the header `id,x,y,length_m,depth_m,angle_deg,front,back` (more
    /// columns are kept as the footprints' properties). One row per fixture: its centre in
    /// map metres, its length and depth, the direction of its long side (degrees
    /// counter-clockwise from +x); `front` the labels of the face on the left of that
    /// direction, `back` those of the other face, joined by `|`, one per equal segment
    /// along the length. Both faces: two footprints per segment, half the depth each; one
    /// face: one footprint per segment, the full depth. Ids `<id>-front-<k>`, `<id>-back-<k>`.
    pub plan: PathBuf,
    /// The map directory whose footprints.geojson the plan replaces (saved as a new
    /// version in its .history/).
    #[arg(long)]
    pub map: PathBuf,
    /// Replace only the footprints of the plan's fixtures (ids starting `<id>-front-` or
    /// `<id>-back-` for an id of the plan) and keep every other footprint; by default the
    /// map's footprints become exactly the plan's.
    #[arg(long)]
    pub merge: bool,
    /// List what would be added, replaced and removed; write nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Print the summary as JSON (every id).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &PlanArgs) -> anyhow::Result<()> {
    let limits = Limits::command_line();
    let bytes = vlgloc::files::read_within(&a.plan, limits.max_map_bytes, "--max-map-bytes")?;
    let plan = plan::parse_plan(&bytes, &a.plan.display().to_string(), &limits)?;
    let options = PlanOptions {
        merge: a.merge,
        dry_run: a.dry_run,
    };
    let outcome = plan::import_plan(
        &a.map,
        &plan,
        options,
        &BasedOn::Any,
        &limits,
        SavePolicy::Any,
    )?;
    let summary = match outcome {
        PlanOutcome::Done(s) => s,
        PlanOutcome::Conflict { current } => anyhow::bail!(
            "{}: saved by someone else while importing (now at version {current}); nothing written, run the import again",
            a.map.display()
        ),
        PlanOutcome::Refused { changes, .. } => {
            anyhow::bail!("refused: the import {}", changes.join("; "))
        }
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(a, &summary);
    }
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}

fn print_summary(a: &PlanArgs, s: &PlanSummary) {
    let scope = if s.merge {
        format!("replacing the plan's fixtures in {}", a.map.display())
    } else {
        format!("replacing every footprint of {}", a.map.display())
    };
    println!(
        "{}: {} fixtures → {} footprints, {scope} ({} footprints before, {} after)",
        a.plan.display(),
        s.fixtures,
        s.plan_footprints,
        s.footprints_before,
        s.footprints_after
    );
    let c = &s.changes;
    for (what, ids) in [
        ("added", &c.added),
        ("replaced", &c.replaced),
        ("removed", &c.removed),
    ] {
        println!("  {what} {}{}", ids.len(), listed(ids));
    }
    println!("  unchanged {}", c.unchanged.len());
    if s.merge {
        println!("  kept (not in the plan) {}", c.kept);
    }
    match (&s.version, s.written) {
        _ if s.dry_run => println!(
            "dry run: nothing written (the map is at version {})",
            s.based_on
        ),
        (Some(v), true) => println!("saved as version {v} (was {})", s.based_on),
        (Some(v), false) => println!("nothing to save: the map already is the plan (version {v})"),
        (None, _) => {}
    }
}

/// `: a, b, c`, wrapped at about 100 columns, every id.
fn listed(ids: &[String]) -> String {
    if ids.is_empty() {
        return String::new();
    }
    let mut out = String::from(":");
    let mut width = 100;
    for (i, id) in ids.iter().enumerate() {
        let piece = if i + 1 < ids.len() {
            format!("{id},")
        } else {
            id.clone()
        };
        if width + piece.len() + 1 > 100 {
            out.push_str("\n     ");
            width = 5;
        } else {
            out.push(' ');
            width += 1;
        }
        width += piece.len();
        out.push_str(&piece);
    }
    out
}
