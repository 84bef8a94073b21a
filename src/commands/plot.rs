//! `ridesweep plot` and `ridesweep report`: figures and the HTML page of a result directory.
//!
//! `ridesweep plot DIR [--metric COL ...] [--x AXIS] [--by AXIS] [--wheel J] [--filter
//! AXIS=VALUE ...] [--heatmap]`: sweep figures of any summary metric.

use std::path::PathBuf;

use clap::Args;
use ridesweep_study::plot::{PlotRequest, Summary, Table, metric_plots};

use crate::exit::Result;
use crate::{Exit, UsageError, tables};

/// The arguments of `ridesweep plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The output directory of `ridesweep run`
    pub dir: PathBuf,
    /// A summary column (`t_lc_1_s`, `dlc_2`, `wk_rms_seat_m_per_s2`) or a per-wheel metric
    /// (`t_lc`, `r_max`, `dlc`, `lift_offs`: one panel per wheel), or `critical_speed`;
    /// repeat for several figures (default: t_lc, the critical speeds and the sensitivity
    /// tables)
    #[arg(long, value_name = "COL", value_parser = non_empty)]
    pub metric: Vec<String>,
    /// The x axis (a swept axis path; default from the design)
    #[arg(long, value_name = "AXIS")]
    pub x: Option<String>,
    /// One curve per value of this axis (the y axis of a heat map or scatter plot)
    #[arg(long, value_name = "AXIS")]
    pub by: Option<String>,
    /// Only wheel J (1 front-left, 2 front-right, 3 rear-left, 4 rear-right)
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u8).range(1..=4))]
    pub wheel: Option<u8>,
    /// Only runs with AXIS at VALUE; repeat for several axes
    #[arg(long, value_name = "AXIS=VALUE")]
    pub filter: Vec<String>,
    /// A heat map of --x and --by instead of curves
    #[arg(long)]
    pub heatmap: bool,
    /// The table the metrics come from: summary (default), critical (critical_speed per
    /// wheel against the block's axes), audit (tight setting minus run, per audited run) or
    /// sensitivity (st, s1, mu_star, sigma, elasticity ... over the text axes parameter and
    /// output); `--metric TABLE.COL` picks the table for one metric
    #[arg(long, value_name = "TABLE")]
    pub table: Option<String>,
}

/// Draws what `args` asks for; with no option, every default figure.
pub fn plot(args: PlotArgs) -> Result<Exit> {
    let dir = &args.dir;
    if let (Some(x), Some(by)) = (&args.x, &args.by)
        && x == by
    {
        return Err(UsageError(format!(
            "--x and --by are both `{x}`: give --by another axis (one curve per its value), or leave it out"
        ))
        .into());
    }
    let summary = Summary::read(dir)?;
    let table = match args.table.as_deref() {
        None => None,
        Some(t) => Some(Table::parse(t).ok_or_else(|| {
            UsageError(format!(
                "invalid --table `{t}`: expected summary, critical, audit or sensitivity"
            ))
        })?),
    };
    let request = PlotRequest {
        metrics: args.metric.clone(),
        x: args.x.clone(),
        by: args.by.clone(),
        wheel: args.wheel.map(usize::from),
        filters: args.filter.clone(),
        heatmap: args.heatmap,
        table,
    };
    let mut plots = if request == PlotRequest::default() {
        let mut p = ridesweep_study::plot::sweep_plots(&summary)?;
        let s = ridesweep_study::sensitivity_plots::sensitivity_plots(dir, &summary.study_name())?;
        p.files.extend(s.files);
        p.skipped.extend(s.skipped);
        p
    } else {
        metric_plots(&summary, &request)?
    };
    warn_if_unfinished(dir, "the figures show", "plot")?;
    let mut lines: Vec<String> = plots
        .files
        .drain(..)
        .map(|f| format!("wrote {}", f.display()))
        .collect();
    lines.extend(plots.skipped.iter().map(|s| format!("skipped {s}")));
    tables::print_lines(lines)
}

/// Figures and reports of a sweep still being computed show the runs and searches that are
/// done; says so on stderr, as `export` does, so that a partial figure is not taken for the
/// study's (`shown`: "the figures show"; `again`: the command to run again).
fn warn_if_unfinished(dir: &std::path::Path, shown: &str, again: &str) -> Result<()> {
    let Some(st) = ridesweep_study::manifest::dir_status_with(dir, false)? else {
        return Ok(());
    };
    // A sharded sweep is finished shard by shard (`status` names the shards not done).
    let sharded = st.shares.iter().any(|s| !s.shard.is_all());
    let resume = if sharded {
        format!(
            "finish them with `ridesweep run STUDY --out {} --shard K/N --resume` for each shard that is not done (`ridesweep status {}` lists them), and {again} again",
            dir.display(),
            dir.display()
        )
    } else {
        format!(
            "finish them with `ridesweep run STUDY --out {} --resume`, and {again} again",
            dir.display()
        )
    };
    if st.missing > 0 {
        say!(
            "ridesweep: warning: {}: {} of the study's {} runs are not computed yet; {shown} the {} that are done ({resume})",
            dir.display(),
            st.missing,
            st.study_runs,
            st.done,
        );
    }
    if st.critical_old_cut {
        say!(
            "ridesweep: warning: {}: the critical-speed table is in the parts of an earlier version; run `ridesweep run STUDY --out {} --resume` to search it in the current cut, and {again} again",
            dir.display(),
            dir.display()
        );
    }
    if !st.critical_missing.is_empty() {
        say!(
            "ridesweep: warning: {}: {} parts of the critical-speed table are not computed yet; {shown} the searches that are done ({resume})",
            dir.display(),
            st.critical_missing.len(),
        );
    }
    Ok(())
}

pub fn report(dir: &std::path::Path) -> Result<Exit> {
    let out = ridesweep_study::report::write_report(dir)?;
    warn_if_unfinished(dir, "the report shows", "report")?;
    let mut lines: Vec<String> = out
        .plots
        .iter()
        .map(|f| format!("wrote {}", f.display()))
        .collect();
    lines.push(format!("wrote {}", out.index.display()));
    tables::print_lines(lines)
}

/// A `--metric` that names something (`--metric ''` drew the default `t_lc` as if asked).
fn non_empty(text: &str) -> std::result::Result<String, String> {
    if text.trim().is_empty() {
        Err("expected a metric name, e.g. `t_lc` or `r_max_1_n`, not an empty one".to_owned())
    } else {
        Ok(text.to_owned())
    }
}
