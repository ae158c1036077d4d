//! `heli plot` streams its logs (`heli::plot::stream`): on a short log the
//! picture is the whole-log path's (`heli::plot::runs::figure` on
//! `read_run`) byte for byte; on a long one a one-frame spike is still
//! drawn, to the same pixel, with the same axes; damaged and cut logs give
//! the reader's errors and exit codes.

use heli::design::paper::{PAPER_INPUTS, PAPER_STATES};
use heli::log::{
    read_run, LogFrame, PlantKind, RunHeader, RunLogWriter, RunMetadata, ScenarioText, StopKind,
    TrimPoint, Versions,
};
use heli::plot::runs::{figure, Layout, PlotOptions};
use heli::plot::{render, stream, Figure};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const DT_S: f64 = 0.01;

fn heli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .output()
        .expect("heli runs")
}

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// A linear run shaped like heli's: the paper's states and inputs, the
/// commands as `<input>_rad` plant fields.
fn header(name: &str) -> RunHeader {
    let commands = ["delta_coll_rad", "delta_lon_rad"];
    RunHeader {
        setup: RunMetadata {
            plant_kind: PlantKind::Linear,
            dt_s: DT_S,
            duration_s: 1.0,
            trim: TrimPoint {
                airspeed_mps: 4.4704,
                x: PAPER_STATES.iter().map(|s| (s.to_string(), 0.0)).collect(),
                u: BTreeMap::from([("delta_coll".into(), 0.1), ("delta_lon".into(), -0.05)]),
            },
            initial_offsets: BTreeMap::new(),
            state_fields: strings(&["u_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"]),
            command_fields: strings(&commands),
            model_states: strings(&PAPER_STATES),
            model_inputs: strings(&PAPER_INPUTS),
            model_state_units: strings(&["m/s", "m/s", "rad/s", "rad", "rad"]),
            model_input_units: strings(&["rad", "rad"]),
        },
        versions: Versions::current(None, None),
        scenario: ScenarioText {
            name: format!("{name}.toml"),
            text: format!("name = \"{name}\"\n"),
        },
        controller_json: format!(r#"{{"name":"{name}"}}"#),
        models: BTreeMap::new(),
    }
}

/// Writes `frames` frames of damped responses (the prediction a little
/// off the plant, the trim drifting per frame, a NaN stretch in w), with
/// `q` set to `spike` at frame `spike_at`.
fn write_log(path: &Path, name: &str, frames: u64, spike: Option<(u64, f64)>) -> PathBuf {
    let header = header(name);
    let mut w = RunLogWriter::create(path, &header).unwrap();
    for k in 0..frames {
        let t = k as f64 * DT_S;
        let decay = (-1.5 * t).exp();
        let mut x: Vec<f64> = (0..5)
            .map(|i| decay * ((2.0 + i as f64) * t).cos() / (1.0 + i as f64))
            .collect();
        if (200..230).contains(&k) {
            x[1] = f64::NAN;
        }
        if let Some((at, v)) = spike {
            if k == at {
                x[2] = v;
            }
        }
        let p: Vec<f64> = x.iter().map(|v| v * 1.1).collect();
        let trim = [0.1 + 1e-4 * t, -0.05];
        let commands = [trim[0] + 0.3 * x[0], trim[1] - 0.2 * x[2]];
        w.frame(&LogFrame {
            k,
            t_s: t,
            plant_state: &x,
            commands: &commands,
            saturated: &[false, false],
            airspeed_mps: 4.4704,
            x_err: &x,
            u_cmd: &commands,
            u_trim: &trim,
            gains: &[0.0; 10],
            prediction: &p,
            closed_loop: &p,
            measured: &x,
            pose: None,
        })
        .unwrap();
    }
    w.finish(StopKind::Completed, "hand-made").unwrap();
    path.to_path_buf()
}

/// The figure as `heli plot` builds it, streamed.
fn streamed(logs: &[PathBuf], options: &PlotOptions) -> Figure {
    let surveyed: Vec<_> = logs
        .iter()
        .map(|p| stream::survey(p, options).unwrap())
        .collect();
    stream::figure("t", &surveyed, options).unwrap()
}

/// The figure from the whole logs in memory.
fn whole(logs: &[PathBuf], options: &PlotOptions) -> Figure {
    let runs: Vec<_> = logs.iter().map(|p| read_run(p).unwrap()).collect();
    figure("t", &runs, options)
}

fn rendered(figure: &Figure, path: &Path) -> Vec<u8> {
    render(figure, path).unwrap();
    std::fs::read(path).unwrap()
}

fn option_sets() -> Vec<PlotOptions> {
    vec![
        PlotOptions::default(),
        PlotOptions {
            layout: Layout::Paper,
            degrees: true,
            ..PlotOptions::default()
        },
        PlotOptions {
            keys: Some(strings(&["u", "w", "delta_lon"])),
            time_s: Some((Some(1.0), Some(4.0))),
            ..PlotOptions::default()
        },
        PlotOptions {
            time_s: Some((Some(2.0), None)),
            degrees: true,
            ..PlotOptions::default()
        },
    ]
}

#[test]
fn a_short_log_draws_the_same_bytes_as_the_whole_log_path() {
    let dir = tempfile::tempdir().unwrap();
    // 600 frames per series: fewer than the pixel columns of a panel.
    let logs = [
        write_log(&dir.path().join("a.mcap"), "DEFC", 600, None),
        write_log(&dir.path().join("b.mcap"), "LQR1", 450, Some((100, 3.0))),
    ];
    for (n, options) in option_sets().iter().enumerate() {
        for ext in ["png", "svg"] {
            let (s, w) = (streamed(&logs, options), whole(&logs, options));
            assert_eq!(s.time_s, w.time_s, "options {n}");
            let a = rendered(&s, &dir.path().join(format!("s{n}.{ext}")));
            let b = rendered(&w, &dir.path().join(format!("w{n}.{ext}")));
            assert!(a == b, "options {n}, {ext}: the pictures differ");
        }
    }
    // The command line draws the streamed figure.
    let out = dir.path().join("cli.png");
    let args = ["plot", logs[0].to_str().unwrap(), "--title", "t"];
    let cli = heli(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert!(cli.status.success(), "{cli:?}");
    let expected = rendered(
        &whole(&logs[..1], &PlotOptions::default()),
        &dir.path().join("expected.png"),
    );
    assert!(std::fs::read(&out).unwrap() == expected);
}

/// The topmost pixel row any line of run 0 reaches in an SVG (its legend
/// swatch, a two-point line, left out).
fn top_of_run0(svg: &str) -> f64 {
    svg.split("<polyline")
        .filter(|e| e.contains(r##"stroke="#0072B2""##))
        .filter_map(|e| e.split("points=\"").nth(1)?.split('"').next())
        .filter(|points| points.split_whitespace().count() > 2)
        .flat_map(|points| points.split_whitespace())
        .filter_map(|p| p.split_once(',')?.1.parse::<f64>().ok())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_one_frame_spike_in_a_long_log_is_drawn_with_the_same_axes() {
    let dir = tempfile::tempdir().unwrap();
    // 20,000 frames per series: far more than the ~676 pixel columns, so
    // the streamed figure holds envelopes.
    let spike_at = 12_345;
    let long = [write_log(
        &dir.path().join("long.mcap"),
        "DEFC",
        20_000,
        Some((spike_at, 4.0)),
    )];
    let options = PlotOptions {
        keys: Some(strings(&["q"])),
        time_s: Some((Some(0.0), None)),
        ..PlotOptions::default()
    };
    let (s, w) = (streamed(&long, &options), whole(&long, &options));
    assert_eq!(s.time_s, w.time_s);
    let plant = &s.panels[0].series[0];
    assert!(
        plant.t_s.len() < 20_000 / 2,
        "{} samples kept",
        plant.t_s.len()
    );
    let spike_t = spike_at as f64 * DT_S;
    assert!(plant
        .t_s
        .iter()
        .zip(&plant.y)
        .any(|(&t, &y)| t == spike_t && y == 4.0));
    // Drawn: the line reaches the same pixel row as the whole log's, the
    // spike's, which is above the rest of the line.
    let svg =
        |f: &Figure, name: &str| String::from_utf8(rendered(f, &dir.path().join(name))).unwrap();
    let (top_s, top_w) = (
        top_of_run0(&svg(&s, "s.svg")),
        top_of_run0(&svg(&w, "w.svg")),
    );
    assert_eq!(top_s, top_w);
    let calm = [write_log(
        &dir.path().join("calm.mcap"),
        "DEFC",
        20_000,
        None,
    )];
    let mut calm_figure = streamed(&calm, &options);
    // On the spiky log's axes, so that the pixel rows compare.
    calm_figure.panels[0]
        .series
        .push(s.panels[0].series[1].clone());
    calm_figure.panels[0].series[1].run = 1;
    assert!(top_of_run0(&svg(&calm_figure, "calm.svg")) > top_s + 50.0);
    // The automatic axis is the whole log's too.
    let auto = PlotOptions::default();
    assert_eq!(streamed(&long, &auto).time_s, whole(&long, &auto).time_s);
}

#[test]
fn cut_and_damaged_logs_give_the_readers_errors_and_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let good = write_log(&dir.path().join("good.mcap"), "DEFC", 3_000, None);
    let bytes = std::fs::read(&good).unwrap();
    let out = dir.path().join("out.png");
    let plot = |log: &Path| {
        heli(&[
            "plot",
            log.to_str().unwrap(),
            "--title",
            "t",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let mut cases = 0;
    for cut in [9, 200, bytes.len() / 3, bytes.len() / 2, bytes.len() - 30] {
        cases += 1;
        let log = dir.path().join(format!("cut{cut}.mcap"));
        std::fs::write(&log, &bytes[..cut]).unwrap();
        let answer = plot(&log);
        let stderr = String::from_utf8_lossy(&answer.stderr);
        match read_run(&log) {
            Err(e) => {
                assert_eq!(answer.status.code(), Some(2), "cut at {cut}: {stderr}");
                assert!(stderr.contains(&e.to_string()), "cut at {cut}: {stderr}");
            }
            Ok(run) => {
                assert_eq!(answer.status.code(), Some(0), "cut at {cut}: {stderr}");
                assert!(run.truncated && stderr.contains("is cut short"), "{stderr}");
                let expected = rendered(
                    &figure("t", &[run], &PlotOptions::default()),
                    &dir.path().join("expected.png"),
                );
                assert!(std::fs::read(&out).unwrap() == expected, "cut at {cut}");
            }
        }
    }
    // A byte changed inside the data: the chunk's CRC or the frame's JSON
    // fails, as in the reader.
    for at in [bytes.len() / 4, bytes.len() / 2] {
        cases += 1;
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x55;
        let log = dir.path().join(format!("flip{at}.mcap"));
        std::fs::write(&log, &damaged).unwrap();
        let answer = plot(&log);
        let stderr = String::from_utf8_lossy(&answer.stderr);
        let expected_code = if read_run(&log).is_err() { 2 } else { 0 };
        assert_eq!(answer.status.code(), Some(expected_code), "{stderr}");
    }
    println!("{cases} cut or damaged logs plotted as the reader reads them");
}
