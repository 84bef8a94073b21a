//! The static HTML report of an output directory, `DIR/report/index.html`.
//!
//! One self-contained page: the PNG plots are inlined as `data:` URIs (with links to the SVGs
//! beside them in `DIR/plots/`), there is no script and nothing is fetched, so the page opens
//! from disk, from a copy or from an e-mail attachment. It shows what ran (run counts, failures
//! grouped by their reason), the modal frequencies of the vehicle, the sweep plots, the road
//! reactions of the runs that have a time series, the runs with the longest loss of contact and
//! the study file itself.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ridesweep_core::Vehicle;
use ridesweep_core::model::{COORDINATES, WHEEL_NAMES};
use serde_json::Value;

use crate::Study;
use crate::dataset::manifest::dir_status_with;
use crate::dataset::output::{OutputError, write_atomic};
use crate::dataset::timeseries::{list_partitions, read_file};
use crate::view::plot::{
    PLOTS_DIR, PlotError, ReactionView, Summary, SummaryRow, reaction_plot, road_description,
    short, sweep_plots,
};

pub use crate::dataset::REPORT_DIR;
/// Runs listed in the table of the longest loss of contact.
const LONGEST_ROWS: usize = 15;
/// Metrics drawn in the report beside `T_LC`.
const MAIN_METRICS: [&str; 2] = ["r_max", "dlc"];
/// Time series drawn in the report at most.
const MAX_SERIES: usize = 6;

/// What [`write_report`] wrote.
#[derive(Debug, Clone)]
pub struct ReportOutput {
    /// `DIR/report/index.html`.
    pub index: PathBuf,
    /// Plot files written on the way (SVG and PNG).
    pub plots: Vec<PathBuf>,
    /// Plots not drawn, and why.
    pub skipped: Vec<String>,
}

/// `1 run`, `2 runs`.
fn runs(n: usize) -> String {
    format!("{n} run{}", if n == 1 { "" } else { "s" })
}

/// `<`, `>`, `&` and quotes escaped for HTML text and attributes.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(A[(n >> 18) as usize & 63] as char);
        out.push(A[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

/// The study of the summary's document, rebuilt from its stored text (axis maps in file
/// order) to get its vehicle.
fn study_of(summary: &Summary, text: Option<&str>) -> Result<Study, String> {
    let (Some(doc), Some(text)) = (&summary.document, text) else {
        return Err("the summary parts carry no study document".into());
    };
    let path = summary.dir.join("summary");
    match Study::from_json_str(text, &path) {
        Ok(s) => Ok(s),
        Err(first) => {
            // A study with keys this build's parser does not know (e.g. `outputs`): the vehicle
            // does not depend on them.
            let mut doc = doc.clone();
            if let Some(o) = doc.as_object_mut() {
                o.remove("outputs");
            }
            let text = serde_json::to_string_pretty(&doc).expect("a JSON value serialises");
            Study::from_json_str(&text, &path).map_err(|_| first.to_string())
        }
    }
}

fn modes_section(html: &mut String, summary: &Summary, study_text: Option<&str>) {
    html.push_str("<section id=\"modes\"><h2>Modal frequencies of the vehicle</h2>\n");
    let study = match study_of(summary, study_text) {
        Ok(s) => s,
        Err(e) => {
            let _ = writeln!(
                html,
                "<p class=\"warn\">Not available: {}</p></section>",
                escape(&e)
            );
            return;
        }
    };
    // Run 0, or for a study of critical-speed searches only, its first combination.
    let first_critical = || {
        study
            .critical_blocks()
            .first()
            .and_then(|b| b.combination(0).ok())
    };
    let (vehicle, note): (Vehicle, &str) = match study.run(0) {
        Ok(spec) => {
            let swept = study.axes().iter().any(|a| a.starts_with("vehicle."));
            (
                spec.vehicle,
                if swept {
                    "Vehicle of run 0; the vehicle varies across the runs of this study."
                } else {
                    "All runs of this study use this vehicle."
                },
            )
        }
        Err(_) if first_critical().is_some() => (
            first_critical().expect("checked").vehicle,
            "Vehicle of the first critical-speed search.",
        ),
        Err(e) => {
            let _ = writeln!(
                html,
                "<p class=\"warn\">Not available: {}</p></section>",
                escape(&e.to_string())
            );
            return;
        }
    };
    let m = ridesweep_core::modes::modes(&vehicle);
    let _ = writeln!(
        html,
        "<p>All four wheels on the road (linear model). {note}</p>\n<div class=\"row\"><table>\n<caption>Undamped</caption>\n<tr><th>#</th><th>mode</th><th>frequency [Hz]</th><th>dominant coordinate (share of modal kinetic energy)</th></tr>"
    );
    for (i, u) in m.undamped.iter().enumerate() {
        let (k, share) = u.dominant_coordinate(&vehicle);
        let (name, unit) = COORDINATES[k];
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td class=\"num\">{:.3}</td><td>{name} [{unit}], {:.0} %</td></tr>",
            i + 1,
            ridesweep_core::modes::mode_name(k),
            u.frequency_hz,
            100.0 * share
        );
    }
    html.push_str("</table>\n<table>\n<caption>Damped (one line per complex pair; a real root is an overdamped mode)</caption>\n<tr><th>#</th><th>mode</th><th>frequency [Hz]</th><th>damping ratio [-]</th><th>decay rate [1/s]</th></tr>\n");
    for (i, d) in m.damped.iter().enumerate() {
        let (freq, zeta) = if d.overdamped {
            ("overdamped".to_owned(), "-".to_owned())
        } else {
            (
                format!("{:.3}", d.frequency_hz),
                format!("{:.3}", d.damping_ratio),
            )
        };
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td class=\"num\">{freq}</td><td class=\"num\">{zeta}</td><td class=\"num\">{:.2}</td></tr>",
            i + 1,
            d.name(),
            d.decay_rate_per_s
        );
    }
    html.push_str("</table></div></section>\n");
}

fn runs_section(html: &mut String, summary: &Summary) -> Result<(), OutputError> {
    let rows = &summary.rows;
    let ok = rows.iter().filter(|r| r.status == "ok").count() as u64;
    let failed = rows.len() as u64 - ok;
    let st = dir_status_with(&summary.dir, false)?;
    let sharded = st
        .as_ref()
        .is_some_and(|s| s.shares.iter().any(|share| !share.shard.is_all()));
    let (total, missing, shares) = match &st {
        Some(s) => (s.study_runs, s.missing, s.shares.len()),
        None => (rows.len() as u64, 0, 0),
    };
    html.push_str("<section id=\"runs\"><h2>Runs</h2>\n<table class=\"counts\"><tr><th>in the study</th><th>done</th><th>ok</th><th>failed</th><th>missing</th></tr>\n");
    let _ = writeln!(
        html,
        "<tr><td class=\"num\">{total}</td><td class=\"num\">{}</td><td class=\"num\">{ok}</td><td class=\"num{}\">{failed}</td><td class=\"num{}\">{missing}</td></tr></table>",
        rows.len(),
        if failed > 0 { " bad" } else { "" },
        if missing > 0 { " bad" } else { "" },
    );
    if shares > 1 {
        let _ = writeln!(html, "<p>{shares} shards wrote into this directory.</p>");
    }
    if missing > 0 {
        let _ = writeln!(
            html,
            "<p class=\"warn\">{} not computed yet: finish them with <code>ridesweep run STUDY --out DIR {}--resume</code>{}. The plots show the runs that are done.</p>",
            if missing == 1 {
                "1 run is".to_owned()
            } else {
                format!("{missing} runs are")
            },
            if sharded { "--shard K/N " } else { "" },
            if sharded {
                " for each shard that is not done (<code>ridesweep status DIR</code> lists them)"
            } else {
                ""
            }
        );
    }
    audit_lines(html, &summary.dir)?;
    if let Some(c) = &summary.critical {
        let combos = c.rows.len() / 4;
        let bad: Vec<&str> = c
            .rows
            .iter()
            .filter(|r| r.status != "ok")
            .map(|r| r.status.as_str())
            .collect();
        let _ = writeln!(
            html,
            "<p>Critical-speed searches: {combos} combinations in <code>critical/</code>{}.</p>",
            if bad.is_empty() {
                ", none failed".to_owned()
            } else {
                format!(
                    ", {} wheel searches failed (first reason: {})",
                    bad.len(),
                    escape(bad[0])
                )
            }
        );
    }
    if rows.is_empty() {
        // Nothing to say about runs that do not exist.
    } else if failed == 0 {
        html.push_str("<p>No run failed.</p>\n");
    } else {
        let mut by_reason: BTreeMap<&str, Vec<u64>> = BTreeMap::new();
        for r in rows.iter().filter(|r| r.status != "ok") {
            let reason = r.status.strip_prefix("failed: ").unwrap_or(&r.status);
            by_reason.entry(reason).or_default().push(r.run_id);
        }
        let _ = writeln!(
            html,
            "<table class=\"failures\"><caption>Failed runs by reason (from the <code>status</code> column)</caption>\n<tr><th>reason</th><th>runs</th><th>run ids</th></tr>"
        );
        for (reason, ids) in &by_reason {
            let shown: Vec<String> = ids.iter().take(20).map(u64::to_string).collect();
            let more = if ids.len() > 20 {
                format!(" and {} more", ids.len() - 20)
            } else {
                String::new()
            };
            let _ = writeln!(
                html,
                "<tr><td>{}</td><td class=\"num\">{}</td><td>{}{more}</td></tr>",
                escape(reason),
                ids.len(),
                shown.join(", ")
            );
        }
        html.push_str("</table>\n");
    }
    html.push_str("</section>\n");
    Ok(())
}

/// A figure with the PNG inlined and a link to the SVG (relative to the report).
fn figure(html: &mut String, png: &Path, alt: &str, caption: &str) -> Result<(), OutputError> {
    let bytes = std::fs::read(png).map_err(OutputError::io(png))?;
    let svg_name = png
        .with_extension("svg")
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let _ = writeln!(
        html,
        "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{} <a href=\"../{PLOTS_DIR}/{}\">SVG</a></figcaption></figure>",
        escape(alt),
        base64(&bytes),
        escape(caption),
        escape(&svg_name)
    );
    Ok(())
}

fn longest_section(html: &mut String, summary: &Summary) {
    let mut rows: Vec<&SummaryRow> = summary
        .rows
        .iter()
        .filter(|r| r.status == "ok" && r.t_lc_max_s().is_some())
        .collect();
    rows.sort_by(|a, b| {
        b.t_lc_max_s()
            .unwrap_or(0.0)
            .total_cmp(&a.t_lc_max_s().unwrap_or(0.0))
            .then(a.run_id.cmp(&b.run_id))
    });
    rows.retain(|r| r.t_lc_max_s().unwrap_or(0.0) > 0.0);
    html.push_str("<section id=\"longest\"><h2>Runs with the longest loss of contact</h2>\n");
    if summary.rows.is_empty() && summary.critical.is_some() {
        html.push_str("<p>The study has no sweep runs, only critical-speed searches: where each wheel loses contact is in their table and figure above.</p></section>\n");
        return;
    }
    if rows.is_empty() {
        html.push_str("<p>No wheel of any run lost contact with the road.</p></section>\n");
        return;
    }
    let _ = writeln!(
        html,
        "<p>{} with the largest total time of loss of contact <code>T_LC</code> of any wheel, of {} in which a wheel left the road.</p>",
        match rows.len().min(LONGEST_ROWS) {
            1 => "The run".to_owned(),
            n => format!("The {n} runs"),
        },
        runs(rows.len())
    );
    html.push_str("<table class=\"longest\"><tr><th>run_id</th>");
    for a in &summary.axes {
        let unit = if a.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", escape(&a.unit))
        };
        let _ = write!(html, "<th>{}{unit}</th>", escape(&a.path));
    }
    for (j, name) in WHEEL_NAMES.iter().enumerate() {
        let _ = write!(html, "<th>T_LC{} [s]<br><small>{name}</small></th>", j + 1);
    }
    html.push_str("<th>longest flight, any wheel [s]</th><th>lift-offs, all wheels</th></tr>\n");
    for r in rows.iter().take(LONGEST_ROWS) {
        let _ = write!(html, "<tr><td class=\"num\">{}</td>", r.run_id);
        for (a, v) in summary.axes.iter().zip(&r.axes) {
            let _ = write!(
                html,
                "<td class=\"num\">{}</td>",
                escape(&v.map_or_else(|| "-".to_owned(), |v| a.text(v)))
            );
        }
        for v in &r.t_lc_s {
            let _ = write!(
                html,
                "<td class=\"num\">{}</td>",
                v.map_or_else(|| "-".to_owned(), |x| format!("{x:.4}"))
            );
        }
        let longest = r
            .longest_flight_s
            .iter()
            .flatten()
            .copied()
            .fold(0.0, f64::max);
        let lifts: u32 = r.lift_offs.iter().flatten().sum();
        let _ = writeln!(
            html,
            "<td class=\"num\">{longest:.4}</td><td class=\"num\">{lifts}</td></tr>"
        );
    }
    html.push_str("</table></section>\n");
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;margin:2em auto;max-width:1250px;padding:0 1em;color:#222;line-height:1.4}
h1{margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
.meta{color:#555}nav a{margin-right:1em}
table{border-collapse:collapse;margin:.6em 1.5em .6em 0}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}td.bad{color:#b00;font-weight:bold}
caption{text-align:left;font-weight:bold;padding:.3em 0}.row{display:flex;flex-wrap:wrap;align-items:flex-start}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}figcaption{color:#555;font-size:.9em}
pre{background:#f7f7f7;border:1px solid #ddd;padding:1em;overflow:auto;font-size:.85em}
.warn{color:#8a4b00}ul.skipped{color:#555}";

/// Writes `dir/report/index.html`, drawing the sweep plots into `dir/plots/` on the way.
pub fn write_report(dir: &Path) -> Result<ReportOutput, PlotError> {
    let summary = Summary::read(dir)?;
    let mut plots = sweep_plots(&summary)?;
    // The main metrics beside T_LC: peak road reaction and dynamic load coefficient.
    if !summary.axes.is_empty() && summary.rows.iter().any(|r| r.status == "ok") {
        let request = crate::view::plot::PlotRequest {
            metrics: MAIN_METRICS.iter().map(|m| (*m).to_owned()).collect(),
            ..Default::default()
        };
        if let Ok(more) = crate::view::plot::metric_plots(&summary, &request) {
            plots.files.extend(more.files);
            plots.skipped.extend(more.skipped);
        }
    }
    let mut files = plots.files.clone();
    let name = summary.study_name();
    let sensitivity = crate::sensitivity_plots::sensitivity_plots(dir, &name)?;
    files.extend(sensitivity.files.iter().cloned());
    let road = summary.road_and_speed();
    let doc = summary.document.clone().unwrap_or(Value::Null);
    // The summary's document in file order; a study of critical-speed searches only has no
    // summary part, and its document (keys sorted) comes from the critical-speed table.
    let ordered = crate::dataset::output::stored_study_text(dir)?;
    let in_file_order = ordered.is_some();
    let study_text = ordered.or_else(|| {
        summary
            .document
            .as_ref()
            .map(|d| serde_json::to_string_pretty(d).expect("a JSON value serialises"))
    });
    let description = doc
        .get("description")
        .and_then(Value::as_str)
        .unwrap_or("")
        .to_owned();
    let hash = dir_status_with(dir, false)?
        .map(|s| s.study_hash)
        .unwrap_or_default();

    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>ridesweep report: {}</title>\n<style>\n{STYLE}\n</style>\n</head>\n<body>\n",
        escape(&name)
    );
    let _ = writeln!(html, "<header><h1>{}</h1>", escape(&name));
    if !description.is_empty() {
        let _ = writeln!(html, "<p>{}</p>", escape(&description));
    }
    let _ = writeln!(
        html,
        "<p class=\"meta\">{}<br>Study hash <code>{}</code>; written by ridesweep {} from <code>{}</code>.</p>",
        escape(&road),
        escape(&hash[..hash.len().min(16)]),
        env!("CARGO_PKG_VERSION"),
        escape(&dir.display().to_string())
    );
    let _ = write!(
        html,
        "<nav><a href=\"#findings\">Findings</a><a href=\"#tables\">Tables</a><a href=\"#runs\">Runs</a><a href=\"#modes\">Modes</a><a href=\"#plots\">Plots</a>{}<a href=\"#series\">Time series</a><a href=\"#longest\">Longest loss of contact</a><a href=\"#study\">Study file</a></nav></header>\n<main>\n",
        if sensitivity.files.is_empty() {
            ""
        } else {
            "<a href=\"#sensitivity\">Sensitivity</a>"
        }
    );

    let study_runs = dir_status_with(dir, false)?.map(|s| s.study_runs);
    findings_section(&mut html, &summary, study_runs);
    runs_section(&mut html, &summary)?;
    modes_section(&mut html, &summary, study_text.as_deref());

    html.push_str("<section id=\"plots\"><h2>Plots</h2>\n");
    let pngs: Vec<&PathBuf> = plots
        .files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    for png in &pngs {
        let stem = png
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let (alt, caption) = match stem.as_str() {
            "t_lc_curves" => (
                "T_LC per wheel against the first swept axis",
                "Total time of loss of contact per wheel against the first swept axis, one curve per value of the second.",
            ),
            s if s.starts_with("critical_speed") => (
                "critical speed per wheel",
                "Critical speed per wheel: the lowest speed of the searched range at which the wheel lost contact (upper end of the final bisection bracket).",
            ),
            "t_lc_heatmap" => (
                "T_LC per wheel over the first two swept axes",
                "Total time of loss of contact per wheel over the first two swept axes; grey: the wheel never left the road.",
            ),
            "t_lc_scatter" => (
                "T_LC per wheel of the sampled runs",
                "Total time of loss of contact per wheel, each sampled run a point coloured by T_LC.",
            ),
            "r_max_curves" | "r_max_heatmap" | "r_max_scatter" => (
                "peak road reaction per wheel",
                "Peak road reaction force R_max per wheel (column r_max_j_n).",
            ),
            "dlc_curves" | "dlc_heatmap" | "dlc_scatter" => (
                "dynamic load coefficient per wheel",
                "Dynamic load coefficient per wheel: RMS dynamic tyre load over the static load (column dlc_j).",
            ),
            _ => ("plot", ""),
        };
        figure(&mut html, png, alt, caption)?;
    }
    if !plots.skipped.is_empty() {
        html.push_str("<ul class=\"skipped\">\n");
        for s in &plots.skipped {
            let _ = writeln!(html, "<li>Not drawn: {}</li>", escape(s));
        }
        html.push_str("</ul>\n");
    }
    html.push_str("</section>\n");

    if !sensitivity.files.is_empty() {
        html.push_str("<section id=\"sensitivity\"><h2>Sensitivity</h2>\n<p>From the tables of <code>ridesweep analyze</code> in <code>sensitivity/</code>.</p>\n");
        for (png, alt, caption) in crate::sensitivity_plots::captions(&sensitivity.files) {
            figure(&mut html, &png, alt, caption)?;
        }
        if !sensitivity.skipped.is_empty() {
            html.push_str("<ul class=\"skipped\">\n");
            for s in &sensitivity.skipped {
                let _ = writeln!(html, "<li>Not drawn: {}</li>", escape(s));
            }
            html.push_str("</ul>\n");
        }
        html.push_str("</section>\n");
    }

    html.push_str("<section id=\"series\"><h2>Time series</h2>\n");
    let partitions = list_partitions(dir)?;
    if partitions.is_empty() {
        html.push_str("<p>This sweep has no time series. Ask for some with <code>\"outputs\": {\"time_series\": {\"runs\": [0, 5]}}</code> in the study, or plot one run with <code>ridesweep simulate STUDY --run N</code>.</p>\n");
    } else {
        let _ = writeln!(
            html,
            "<p>{} a time series in <code>timeseries/run_id=N/</code>{}. Flights are shaded from the located lift-off and touch-down times.</p>",
            match partitions.len() {
                1 => "1 run has".to_owned(),
                n => format!("{n} runs have"),
            },
            if partitions.len() > MAX_SERIES {
                format!("; the first {MAX_SERIES} are drawn")
            } else {
                String::new()
            }
        );
        let plots_dir = dir.join(PLOTS_DIR);
        for (run_id, path) in partitions.iter().take(MAX_SERIES) {
            let file = read_file(path)?;
            let values: BTreeMap<String, String> = file
                .run
                .axes
                .iter()
                .filter_map(|(p, v)| Some((p.clone(), short((*v)?))))
                .collect();
            let road = road_description(&doc, &values);
            let title = vec![
                format!("{name}, run {run_id}: road reactions"),
                format!("{road}; at {} km/h", short(file.run.speed_kmh)),
            ];
            let view = ReactionView::of_file(&file, title, &[0, 1, 2, 3]);
            let written =
                reaction_plot(&plots_dir, &format!("run-{run_id}-reaction_forces"), &view)?;
            if let Some(png) = written
                .iter()
                .find(|p| p.extension().is_some_and(|e| e == "png"))
            {
                figure(
                    &mut html,
                    png,
                    &format!("road reactions of run {run_id}"),
                    &format!(
                        "Road reactions R_Dj of run {run_id}, sampled every {} s.",
                        short(file.run.sample_dt_s)
                    ),
                )?;
            }
            files.extend(written);
        }
    }
    html.push_str("</section>\n");

    longest_section(&mut html, &summary);
    tables_section(&mut html, &summary)?;

    // `study_text` is `None` only when no part records a document.
    let shown = study_text.unwrap_or_else(|| "null".to_owned());
    let how = if in_file_order {
        "As recorded in the summary's metadata: the document that ran (axis maps in file order, the other keys sorted); saved as a file, it runs the same study, with the same hash and run ids."
    } else {
        "As recorded in the critical-speed table's metadata (keys sorted: the order of the axes of a grid, which numbers the combinations, is in the manifest)."
    };
    let _ = writeln!(
        html,
        "<section id=\"study\"><h2>Study file</h2>\n<p>{how}</p>\n<pre>{}</pre></section>",
        escape(&shown)
    );
    html.push_str("</main>\n</body>\n</html>\n");

    let report_dir = dir.join(REPORT_DIR);
    std::fs::create_dir_all(&report_dir)
        .map_err(OutputError::fs("create the report folder", &report_dir))?;
    let index = report_dir.join("index.html");
    write_atomic(&index, html.as_bytes())?;
    Ok(ReportOutput {
        index,
        plots: files,
        skipped: plots.skipped,
    })
}

fn findings_section(html: &mut String, summary: &Summary, study_runs: Option<u64>) {
    html.push_str("<section id=\"findings\"><h2>Findings</h2>\n<ul class=\"findings\">\n");
    for f in crate::view::findings::findings(summary, study_runs) {
        let _ = writeln!(html, "<li>{}</li>", escape(&f));
    }
    html.push_str("</ul>\n</section>\n");
}

/// Columns of the first Parquet file under `dir/sub` (or the file `dir/sub` itself): name,
/// type, unit and description from the Arrow field metadata.
fn parquet_columns(path: &Path) -> Option<Vec<(String, String, String, String)>> {
    let file = if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .ok()?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .flat_map(|p| {
                if p.is_dir() {
                    std::fs::read_dir(&p)
                        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
                        .unwrap_or_default()
                } else {
                    vec![p]
                }
            })
            .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
            .collect();
        files.sort();
        files.into_iter().next()?
    } else {
        path.to_owned()
    };
    let f = crate::dataset::output::open_regular(&file).ok()?;
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).ok()?;
    Some(
        b.schema()
            .fields()
            .iter()
            .map(|f| {
                let md = |k: &str| f.metadata().get(k).cloned().unwrap_or_default();
                (
                    f.name().clone(),
                    f.data_type().to_string(),
                    md("unit"),
                    md("description"),
                )
            })
            .collect(),
    )
}

/// Every table of the output directory with a link, its columns and their units.
fn tables_section(html: &mut String, summary: &Summary) -> Result<(), OutputError> {
    let dir = &summary.dir;
    html.push_str("<section id=\"tables\"><h2>Tables</h2>\n<p>The datasets of this directory (read them with DuckDB, Polars or pyarrow; see the README), each with its columns; units from the Arrow field metadata.</p>\n");
    let mut tables: Vec<(String, PathBuf)> = vec![
        ("summary".into(), dir.join("summary")),
        ("critical".into(), dir.join("critical")),
        ("audit".into(), dir.join("audit")),
        ("runs".into(), dir.join("runs")),
        ("timeseries".into(), dir.join("timeseries")),
    ];
    if let Ok(entries) = std::fs::read_dir(dir.join("sensitivity")) {
        let mut more: Vec<(String, PathBuf)> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
            .map(|p| {
                let name = format!(
                    "sensitivity/{}",
                    p.file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default()
                );
                (name, p)
            })
            .collect();
        more.sort();
        tables.extend(more);
    }
    for (name, path) in tables {
        if !path.exists() {
            continue;
        }
        let Some(cols) = parquet_columns(&path) else {
            continue;
        };
        let link = if path.is_dir() {
            format!("../{name}/")
        } else {
            format!("../{name}")
        };
        let _ = writeln!(
            html,
            "<details><summary><a href=\"{}\"><code>{}</code></a>: {} columns</summary>\n<table class=\"columns\"><tr><th>column</th><th>type</th><th>unit</th><th>meaning</th></tr>",
            escape(&link),
            escape(&name),
            cols.len()
        );
        for (c, t, u, d) in cols {
            let _ = writeln!(
                html,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(&c),
                escape(&t),
                escape(&u),
                escape(&d)
            );
        }
        html.push_str("</table></details>\n");
    }
    html.push_str("</section>\n");
    Ok(())
}

/// The report's lines on the audits of the manifests of `dir` (none without an audit).
fn audit_lines(html: &mut String, dir: &Path) -> Result<(), OutputError> {
    use std::fmt::Write as _;
    let (paths, _) = crate::dataset::manifest::list_manifests(dir)?;
    for path in paths {
        let Ok(m) = crate::dataset::manifest::Manifest::load(&path) else {
            continue;
        };
        let Some(a) = m.audit else { continue };
        let shard = match m.shard {
            Some(s) => format!(" of shard {}/{}", s.index, s.count),
            None => String::new(),
        };
        let worst = match (a.worst_t_lc_error_s, a.worst_run_id) {
            (Some(e), Some(id)) => format!("worst T_LC difference {e:.3e} s (run {id})"),
            _ => "no run succeeded at both settings".to_owned(),
        };
        let _ = writeln!(
            html,
            "<p id=\"audit\">Solver audit{shard}: {} re-run at a tight setting (step min(0.5 ms, step/2), 8 nodes, 4x points per wavelength) in <code>audit/</code>: {worst}.</p>",
            runs(a.runs as usize)
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_and_escape() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(
            escape("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
    }

    #[test]
    fn a_study_without_sweep_runs_makes_no_lift_off_claim() {
        let summary = Summary {
            dir: PathBuf::from("x"),
            axes: Vec::new(),
            rows: Vec::new(),
            document: None,
            critical: Some(crate::view::plot::Critical::default()),
            columns: Vec::new(),
            source: crate::view::plot::Source::Summary,
        };
        let mut html = String::new();
        longest_section(&mut html, &summary);
        assert!(
            html.contains("The study has no sweep runs, only critical-speed searches"),
            "{html}"
        );
        assert!(!html.contains("No wheel of any run lost contact"), "{html}");
    }
}
