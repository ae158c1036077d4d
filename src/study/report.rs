//! `report.md` and its figures, written from a finished [`Study`].

use super::claims::{judge, slowest_settling, Claim, Verdict};
use super::pareto::{self, Level};
use super::realistic::{self, Realistic};
use super::{io_err, FlownRun, Robustness, Study, StudyError};
use crate::log::read_run;
use crate::log::schema::StopKind;
use crate::plot::{render, runs::paper_figure};
use crate::sim::metrics::Metrics;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The realistic profile's designs and runs, with a verdict per controller.
fn realistic_section(out: &mut String, r: &Realistic) {
    let _ = writeln!(
        out,
        "\n## The realistic plant ({} Hz)\n\n\
         The JSBSim plant's `realistic` profile: servos with lag, rate limit and travel on every channel, a governed rotor with an engine power limit, \
         a C_T bound, and IMU-class sensors that the controller sees instead of the true state (`aircraft/xcell60/README.md`, parameter by parameter). \
         Every controller runs at {} Hz, behind a flight computer's rate, from Table IV's offsets at {} mph and into a {} m/s head-wind gust from trim at {} mph (at {} s); \
         the robust preset's schedule (`heli schedule --robust`: DE-robust's one gain with each speed's trim) flies the shipped 4 → 16 mph transition. \
         The paper's JSBSim designs (the section above) fly beside the robust preset's (`heli design --robust`, with its integral action on u, `int_u`): DE-robust, \
         and LQR1-d / LQR2-d, the paper's Q/R by discrete LQR on the design states (the servos at their steady state) at the same rate, \
         all judged on the same servo-and-delay models ({}). Re-fly any run with `heli run realistic/scenarios/<name>.toml`.\n",
        realistic::RATE_HZ,
        realistic::RATE_HZ,
        realistic::SPEEDS_MPH.map(|v| v.to_string()).join(", "),
        realistic::GUST_HEAD_WIND_MPS,
        realistic::GUST_SPEED_MPH,
        realistic::GUST_AT_S,
        r.model_files
            .iter()
            .map(|p| format!("`{}`", p.file_name().unwrap_or_default().to_string_lossy()))
            .collect::<Vec<_>>()
            .join(", "),
    );
    out.push_str("| controller | K (rows: coll; lon) | r_d per design point | in region at every point | min damping | max pole speed (rad/s) |\n|---|---|---|---|---|---|\n");
    for d in &r.designs {
        let per_point = d.points.as_deref().unwrap_or_default();
        let _ = writeln!(
            out,
            "| {} | `{}` | {} | {} | {:.3} | {:.1} |",
            d.name,
            gain_cell(&d.k),
            per_point
                .iter()
                .map(|p| format!("{:.4}", p.rc))
                .collect::<Vec<_>>()
                .join(" / "),
            if d.in_region { "yes" } else { "**no**" },
            d.min_damping,
            d.max_speed_radps,
        );
    }
    out.push_str("\nr_d = 0 marks a loop that is unstable at 100 Hz with the servos and one frame of delay.\n\n");
    runs_table(out, r.runs.iter().map(|(_, f)| f), "realistic/logs");
    preflight_summary(out, r.runs.iter().map(|(_, f)| f));
    out.push_str("\nVerdict per controller (a run flies when it completes with no divergence and no limit cycle):\n\n");
    let names = realistic::ROBUST_GROUP
        .iter()
        .chain(&realistic::PAPER_GROUP)
        .chain(&[realistic::ROBUST_SCHEDULE]);
    for name in names {
        let runs: Vec<&FlownRun> = r
            .runs
            .iter()
            .map(|(_, f)| f)
            .filter(|f| f.run.controller == *name)
            .collect();
        let flies = runs
            .iter()
            .filter(|f| {
                f.outcome
                    .as_ref()
                    .is_ok_and(|o| o.stop == StopKind::Completed)
            })
            .count();
        let failed: Vec<String> = runs
            .iter()
            .filter_map(|f| match &f.outcome {
                Ok(o) if o.stop == StopKind::Completed => None,
                Ok(o) => Some(format!("{} {}", f.run.name, o.stop.as_str())),
                Err(_) => Some(format!("{} failed to run", f.run.name)),
            })
            .collect();
        let verdict = if flies == runs.len() {
            "**flies every case**".to_string()
        } else if flies == 0 {
            "**flies no case**".to_string()
        } else {
            format!("flies {flies} of {} cases", runs.len())
        };
        let _ = writeln!(
            out,
            "- {name}: {verdict}{}",
            if failed.is_empty() {
                String::new()
            } else {
                format!(" ({})", failed.join(", "))
            }
        );
    }
    front_section(out, r);
}

/// The front of settling against robustness ([`pareto`]): each level's
/// design, what it predicts and how it flew, and where each series ends.
fn front_section(out: &mut String, r: &Realistic) {
    let _ = writeln!(
        out,
        "\n### Settling against robustness: the front\n\n\
         LQR1-d and LQR2-d are unstable on the servo loop (r_d 0 above), so \"DE-robust settles faster than both\" holds only because they never settle. \
         What faster settling costs is a front instead (`src/study/pareto.rs`, the ε-constraint method): the robust preset's design repeated with the region's \
         decay bound Re s ≤ −σ at each level, everything else the preset's, with and without its noise bound of {} rad/s RMS. \
         Predicted settling is the slowest state's (the run metrics' 2 % band) of the design loop itself (100 Hz, delay, servos, noise-free, unsaturated) from Table IV's offsets, \
         the worst over the design points; each design also flies Table IV's offsets at {} mph on this plant, sensor noise included.\n",
        crate::design::preset::MAX_NOISE_RATE_RADPS,
        pareto::FLOWN_SPEED_MPH,
    );
    out.push_str("| level | σ (1/s) | noise bound (rad/s RMS) | r_d (smallest over the points) | noise-driven command rate (rad/s RMS) | predicted settling (s) | flown, ideal sensors: slowest settling (s) | flown with sensor noise | its settling u / w / q / θ / a1 (s) | on its series' front | log |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let front = pareto::on_front(&r.front);
    for (level, on_front) in r.front.iter().zip(front) {
        let bound = if level.max_noise_rate_radps.is_finite() {
            format!("{}", level.max_noise_rate_radps)
        } else {
            "none".into()
        };
        let (rd, noise, predicted) = match &level.design {
            Ok(d) => (
                format!("{:.4}", d.report.rc),
                d.report
                    .noise_rate_rms_radps
                    .map_or("—".into(), |v| format!("{v:.3}")),
                d.predicted_settling_s
                    .map_or("never".into(), |t| format!("{t:.2}")),
            ),
            Err(violation) => (
                format!("no feasible gain (violation {violation:.2e})"),
                "—".into(),
                "—".into(),
            ),
        };
        let (stop, settle, log) = match level.flown.as_ref().map(|f| &f.outcome) {
            None => ("—".into(), "—".into(), "—".into()),
            Some(Err(e)) => (
                format!("**failed**: {}", e.replace('|', "/").replace('\n', " ")),
                "—".into(),
                "—".into(),
            ),
            Some(Ok(f)) => (
                f.stop.as_str().to_string(),
                f.metrics.as_ref().map_or("—".into(), settling_cell),
                log_cell(f.log.as_deref(), "realistic/logs"),
            ),
        };
        let noise_free = match level.flown_noise_free.as_ref().map(|f| &f.outcome) {
            None => "—".to_string(),
            Some(Err(_)) => "**failed**".into(),
            Some(Ok(f)) if f.stop != StopKind::Completed => f.stop.as_str().to_string(),
            Some(Ok(f)) => f
                .metrics
                .as_ref()
                .and_then(|m| slowest_settling(&m.states))
                .map_or("never".into(), |t| format!("{t:.2}")),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {bound} | {rd} | {noise} | {predicted} | {noise_free} | {stop} | {settle} | {} | {log} |",
            level.name,
            level.decay_radps,
            if on_front { "yes" } else { "no" },
        );
    }
    out.push('\n');
    for (label, bounded) in [("With the noise bound", true), ("Without it", false)] {
        let series: Vec<&Level> = r
            .front
            .iter()
            .filter(|l| l.max_noise_rate_radps.is_finite() == bounded)
            .collect();
        let fastest = series
            .iter()
            .filter_map(|l| l.design.as_ref().ok().map(|d| (l, d)))
            .max_by(|a, b| a.0.decay_radps.total_cmp(&b.0.decay_radps));
        let infeasible: Vec<String> = series
            .iter()
            .filter(|l| l.design.is_err())
            .map(|l| format!("σ = {}", l.decay_radps))
            .collect();
        let diverged: Vec<String> = series
            .iter()
            .filter(|l| {
                l.flown.as_ref().is_some_and(|f| {
                    f.outcome
                        .as_ref()
                        .map_or(true, |o| o.stop != StopKind::Completed)
                })
            })
            .map(|l| format!("σ = {}", l.decay_radps))
            .collect();
        let _ = writeln!(
            out,
            "- {label}: {}; no feasible gain at {}; did not fly to the end on the plant: {}.",
            fastest.map_or("no level is feasible".into(), |(l, d)| format!(
                "the fastest feasible level is σ = {} (r_d {:.4}, predicted settling {}, noise-driven command rate {})",
                l.decay_radps,
                d.report.rc,
                d.predicted_settling_s.map_or("never".into(), |t| format!("{t:.2} s")),
                d.report
                    .noise_rate_rms_radps
                    .map_or("—".into(), |v| format!("{v:.3} rad/s RMS")),
            )),
            if infeasible.is_empty() { "none of the levels".into() } else { infeasible.join(", ") },
            if diverged.is_empty() { "none".into() } else { diverged.join(", ") },
        );
    }
    let short: Vec<String> = r
        .front
        .iter()
        .zip(pareto::fell_short(&r.front))
        .filter_map(|(l, stricter)| {
            let rd = |l: &Level| l.design.as_ref().map_or(f64::NAN, |d| d.report.rc);
            let o = stricter?;
            Some(format!(
                "{} (r_d {:.4}, below {}'s {:.4})",
                l.name,
                rd(l),
                o.name,
                rd(o)
            ))
        })
        .collect();
    if !short.is_empty() {
        let _ = writeln!(
            out,
            "- The DE (Table II's budget, seed 1) fell short at {}: a gain that meets a stricter decay bound meets the looser one too, so the front there is at least the stricter level's r_d.",
            short.join(", ")
        );
    }
}

/// Does `heli run`'s preflight predict the flights? Its verdict (recorded,
/// not enforced: the study flies the unstable designs on purpose) against
/// how each run ended.
fn preflight_summary<'a>(out: &mut String, runs: impl IntoIterator<Item = &'a FlownRun>) {
    // (predicted stable, flew to the end without a limit cycle) → count.
    let mut counts = [[0usize; 2]; 2];
    for f in runs {
        let Ok(o) = &f.outcome else { continue };
        let Some(p) = &o.preflight else { continue };
        counts[usize::from(p.stable)][usize::from(o.stop == StopKind::Completed)] += 1;
    }
    let _ = writeln!(
        out,
        "\nThe preflight check of `heli run` (the law's small-signal loop on the host's full linearization at the run's trim, rate and delay, servos included; \
         `src/run/preflight.rs`) is recorded here, not enforced. Predicted unstable: {} runs, of which {} did not complete (diverged or limit cycle) and {} completed. \
         Predicted stable: {} runs, of which {} completed and {} did not.",
        counts[0][0] + counts[0][1],
        counts[0][0],
        counts[0][1],
        counts[1][0] + counts[1][1],
        counts[1][1],
        counts[1][0],
    );
}

/// Where the report went.
#[derive(Debug, Clone)]
pub struct Written {
    pub report: PathBuf,
    pub figures: Vec<PathBuf>,
    pub claims: Vec<Claim>,
}

fn gain_cell(k: &[Vec<f64>]) -> String {
    k.iter()
        .map(|row| {
            row.iter()
                .map(|v| format!("{v:.2}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn poles_cell(poles: &[[f64; 2]]) -> String {
    poles
        .iter()
        .filter(|p| p[1] >= 0.0)
        .map(|p| {
            if p[1] == 0.0 {
                format!("{:.2}", p[0])
            } else {
                format!("{:.2}±{:.2}j", p[0], p[1])
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn design_table(out: &mut String, designs: &[Robustness]) {
    out.push_str("| controller | K (rows: coll; lon) | r_c (E = H = I) | r_c (E = B, H = I) | in wedge | min damping | max Re | poles |\n");
    out.push_str("|---|---|---|---|---|---|---|---|\n");
    for d in designs {
        let r = &d.report;
        let _ = writeln!(
            out,
            "| {} | `{}` | {:.4} | {:.4} | {} | {:.3} | {:.3} | {} |",
            r.name,
            gain_cell(&r.k),
            r.rc,
            d.rc_input,
            if r.in_region { "yes" } else { "**no**" },
            r.min_damping,
            r.max_real,
            poles_cell(&r.poles)
        );
    }
}

/// The runs as a table; `logs` is the runs' log directory relative to the
/// report.
/// A run's log as the report names it, under `logs` (the report's
/// directory of them); `—` for a run without one.
fn log_cell(log: Option<&Path>, logs: &str) -> String {
    log.map_or("—".into(), |p| {
        format!(
            "`{logs}/{}`",
            p.file_name().unwrap_or_default().to_string_lossy()
        )
    })
}

/// Each of the paper's states' settling time (s), `never` when it did not.
fn settling_cell(m: &Metrics) -> String {
    crate::design::paper::PAPER_STATES
        .iter()
        .map(|n| {
            m.state(n)
                .and_then(|s| s.settling_time_s)
                .map_or("never".into(), |t| format!("{t:.2}"))
        })
        .collect::<Vec<_>>()
        .join(" / ")
}

fn runs_table<'a>(out: &mut String, runs: impl IntoIterator<Item = &'a FlownRun>, logs: &str) {
    out.push_str("| run | plant | speed | controller | stop | preflight (spectral radius) | settling u / w / q / θ / a1 (s) | w overshoot | peak |q| (rad/s) | saturated (s) | frames/s | log |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        let plant = if r.run.jsbsim {
            "JSBSim"
        } else {
            "paper linear"
        };
        match &r.outcome {
            Ok(f) => {
                let (settle, over, peak_q) = f.metrics.as_ref().map_or(
                    ("—".to_string(), "—".to_string(), "—".to_string()),
                    |m| {
                        let settle = settling_cell(m);
                        let over = m
                            .state("w")
                            .and_then(|s| s.overshoot)
                            .map_or("—".into(), |o| format!("{o:.3}"));
                        let q = m
                            .state("q")
                            .map_or("—".into(), |s| format!("{:.3}", s.peak_abs));
                        (settle, over, q)
                    },
                );
                let saturated: f64 = f
                    .metrics
                    .as_ref()
                    .map_or(0.0, |m| m.saturation.iter().map(|s| s.saturated_s).sum());
                let log = log_cell(f.log.as_deref(), logs);
                let preflight = f.preflight.as_ref().map_or("—".into(), |p| {
                    let verdict = if p.stable { "stable" } else { "**unstable**" };
                    format!("{verdict} ({:.4})", p.spectral_radius())
                });
                let _ = writeln!(
                    out,
                    "| {} | {plant} | {} | {} | {} | {preflight} | {settle} | {over} | {peak_q} | {saturated:.2} | {:.0} | {log} |",
                    r.run.name,
                    r.run.speed,
                    r.run.controller,
                    f.stop.as_str(),
                    f.frames_per_s()
                );
            }
            Err(e) => {
                let _ = writeln!(
                    out,
                    "| {} | {plant} | {} | {} | **failed**: {} | | | | | | | |",
                    r.run.name,
                    r.run.speed,
                    r.run.controller,
                    e.replace('|', "/").replace('\n', " ")
                );
            }
        }
    }
}

/// The closed-loop prediction's NRMSE per state (`heli run`'s
/// `closed_loop`, from the run itself): the design flown on its model.
fn closed_loop_table(out: &mut String, runs: &[FlownRun]) {
    out.push_str("| run | NRMSE u | w | q | θ | a1 |\n|---|---|---|---|---|---|\n");
    for r in runs {
        let Ok(f) = &r.outcome else { continue };
        if f.closed_loop.is_empty() {
            continue;
        }
        let cell = |name: &str| {
            f.closed_loop
                .iter()
                .find(|s| s.state == name)
                .and_then(|s| s.nrmse)
                .map_or("—".into(), percent_cell)
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            r.run.name,
            cell("u"),
            cell("w"),
            cell("q"),
            cell("theta"),
            cell("a1")
        );
    }
}

/// An NRMSE as a table cell, in percent.
fn percent_cell(v: f64) -> String {
    format!("{:.1}%", 100.0 * v)
}

fn prediction_table(out: &mut String, runs: &[FlownRun]) {
    out.push_str("| run | NRMSE u | w | q | θ | a1 | max |error| of u (m/s) at t (s) |\n|---|---|---|---|---|---|---|\n");
    for r in runs {
        let Some(c) = &r.prediction else { continue };
        let cell = |name: &str| {
            c.states
                .iter()
                .find(|s| s.name == name)
                .and_then(|s| s.nrmse)
                .map_or("—".into(), percent_cell)
        };
        let umax = c
            .states
            .iter()
            .find(|s| s.name == "u")
            .and_then(|s| s.max_abs.zip(s.t_max_s))
            .map_or("—".into(), |(m, t)| format!("{m:.3} at {t:.3}"));
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {umax} |",
            r.run.name,
            cell("u"),
            cell("w"),
            cell("q"),
            cell("theta"),
            cell("a1")
        );
    }
}

/// Renders one figure of the runs `pick` selects; `None` when none has a log.
fn figure(
    dir: &Path,
    file: &str,
    title: &str,
    runs: &[FlownRun],
    pick: impl Fn(&FlownRun) -> bool,
) -> Result<Option<PathBuf>, StudyError> {
    let data: Vec<_> = runs
        .iter()
        .filter(|r| pick(r))
        .filter_map(|r| r.outcome.as_ref().ok()?.log.as_ref())
        .filter_map(|log| read_run(log).ok())
        .collect();
    if data.is_empty() {
        return Ok(None);
    }
    let path = dir.join(file);
    render(&paper_figure(title, &data), &path).map_err(|source| StudyError::Plot {
        path: path.clone(),
        source,
    })?;
    Ok(Some(path))
}

/// Writes `report.md` and the figures into the study's output directory.
pub fn write(study: &Study) -> Result<Written, StudyError> {
    let dir = &study.options.out_dir;
    let mut figures = Vec::new();
    let mut fig_lines = String::new();
    let paper_fig = figure(
        dir,
        "fig-paper-linear.png",
        "Paper's printed gains on the paper's linear model (10 mph) — Figure 3",
        &study.runs,
        |r| !r.run.jsbsim,
    )?;
    if let Some(p) = paper_fig {
        let _ = writeln!(
            fig_lines,
            "![paper gains on the paper's model]({})\n",
            p.file_name().unwrap_or_default().to_string_lossy()
        );
        figures.push(p);
    }
    for speed in &study.options.speeds {
        let which = if *speed == study.options.nominal {
            "nominal, Figure 3"
        } else if speed.mps() < study.options.nominal.mps() {
            "perturbed, Figure 4"
        } else {
            "perturbed, Figure 5"
        };
        let file = format!(
            "fig-{}.png",
            crate::link::operating_point::model_stem(*speed, crate::link::Profile::Ideal)
        );
        let title = format!(
            "DE, LQR1, LQR2 (designed at {}) on JSBSim at {speed} ({which})",
            study.options.nominal
        );
        if let Some(p) = figure(dir, &file, &title, &study.runs, |r| {
            r.run.jsbsim && r.run.speed == *speed
        })? {
            let _ = writeln!(fig_lines, "![JSBSim at {speed}]({file})\n");
            figures.push(p);
        }
    }

    let claims = judge(study);
    let t = &study.timings;
    let mut out = String::new();
    let _ = writeln!(out, "# The paper's study on the JSBSim plant\n");
    let _ = writeln!(
        out,
        "Made by `heli study paper` ({} {}). DE seed {}; the runs are the shipped scenarios in `{}` (Table IV's offsets, u = w = 5 mph). \
         Wall time: design {:.2} s, trim {:.2} s, runs {:.2} s.\n",
        env!("CARGO_PKG_NAME"),
        env!("CARGO_PKG_VERSION"),
        study.options.seed,
        study.options.scenarios_dir.display(),
        t.design_s,
        t.trim_s,
        t.runs_s,
    );

    out.push_str("## Which of the paper's claims hold here\n\n| claim | plant | criterion | verdict | evidence |\n|---|---|---|---|---|\n");
    for c in &claims {
        let verdict = match c.verdict {
            Verdict::Holds => "holds".to_string(),
            other => format!("**{}**", other.label()),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {verdict} | {} |",
            c.claim, c.plant, c.criterion, c.evidence
        );
    }

    out.push_str("\n## Table III on the paper's model\n\n");
    out.push_str("LQR1 and LQR2 are solved from the paper's Q/R; DEFC-paper is the printed gain; DE is a fresh search with the paper's settings (Table II). \
                  Table III prints LQR1 `-3.09 -0.28 3.12 -3.06 -0.21; -0.04 3.14 0.36 3.87 9.00` and LQR2 `-9.64 -2.45 2.97 -3.82 -1.09; -2.38 9.67 0.91 2.86 15.23`. \
                  The model is used exactly as printed (its state order is inconsistent with its labels: see the model file's notes).\n\n");
    design_table(&mut out, &study.paper_designs);

    out.push_str(
        "\n## The JSBSim plant\n\nTrim residuals (max |body acceleration|, m/s² and rad/s²): ",
    );
    let trims: Vec<String> = study
        .trim_residuals
        .iter()
        .map(|(s, r)| format!("{s}: {r:.1e}"))
        .collect();
    out.push_str(&trims.join(", "));
    let _ = writeln!(
        out,
        ". Models: {}. The fresh {} linearization differs from the model file the scenarios design on by at most {} (largest |ΔA|, |ΔB|).\n\n\
         Designed by the paper's method on the {} linearization, DE with gains in ±{} (the runs make the same designs at start-up; \
         the nominal DE scenario file says why the bound differs from Table II's ±10):\n",
        study.models.iter().map(|(_, p, _)| format!("`models/{}`", p.file_name().unwrap_or_default().to_string_lossy())).collect::<Vec<_>>().join(", "),
        study.options.nominal,
        study.design_model_diff.map_or("— (not comparable)".into(), |d| format!("{d:.1e}")),
        study.options.nominal,
        study.jsbsim_de_bound,
    );
    design_table(&mut out, &study.jsbsim_designs);
    out.push_str("\nThe same gains on the other operating points' linearizations:\n\n| controller | speed | max Re | in wedge | r_c |\n|---|---|---|---|---|\n");
    for c in &study.off_design {
        let _ = writeln!(
            out,
            "| {} | {} | {:.3} | {} | {:.4} |",
            c.controller,
            c.speed,
            c.max_real,
            if c.in_region { "yes" } else { "no" },
            c.rc
        );
    }

    out.push_str("\n## Runs\n\nSettling time: the last time the error leaves its band (see `src/sim/metrics.rs`); \"never\" means it was still outside at the end.\n\n");
    runs_table(&mut out, &study.runs, "logs");
    realistic_section(&mut out, &study.realistic);
    out.push_str("\n## Linear prediction against the plant\n\n### Closed loop\n\nEach run also flies its prediction model with the same control law \
                  (`/linear/closed_loop`: the same frame, input delay, actuator limits, offsets and wind; `src/sim/closed_loop.rs`), so its \
                  difference from the plant is model error, not drift. NRMSE = RMS(closed-loop prediction − plant) / (max − min of the plant's \
                  state), per state; — where the predicted loop diverged or the run has no prediction model.\n\n");
    closed_loop_table(&mut out, &study.runs);
    out.push_str("\n### Open loop\n\nEach run logs the design model stepped alongside from the same offset with the same commands. \
                  NRMSE = RMS(prediction − plant) / (max − min of the plant's error state), per state. \
                  The prediction runs open loop on the plant's commands, so any model error accumulates: on JSBSim the five-state model \
                  leaves out the collective → yaw → u coupling and the inflow lag (see `aircraft/xcell60/README.md`), and its lightly damped \
                  slow mode carries the difference away over the run; on the paper's plant the prediction is the plant itself (0 %).\n\n");
    prediction_table(&mut out, &study.runs);
    out.push_str("\n## Figures\n\nJSBSim (or the paper's linear plant) solid, the linear prediction dashed; error states x − x_trim.\n\n");
    out.push_str(&fig_lines);
    out.push_str("\n## Notes\n\n\
        - The paper's gain bounds (±10) apply to the paper's model; on the JSBSim model the DE search uses the nominal DE scenario's bound (above). \
          LQR gains are not bounded, so an LQR entry above 10 is possible.\n\
        - The paper prints no 4 and 16 mph models; its perturbed-plant tests are repeated on the JSBSim plant at those speeds.\n\
        - Re-fly any run with `heli run scripts/scenarios/<name>.toml`; replay its log with `heli replay logs/<file>.mcap`.\n");
    let report = dir.join("report.md");
    std::fs::write(&report, out).map_err(io_err(&report))?;
    Ok(Written {
        report,
        figures,
        claims,
    })
}
