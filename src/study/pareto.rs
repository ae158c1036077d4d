//! The study's front of settling against robustness: what the robust
//! preset gives up when it is asked to settle faster, and where it can go
//! no faster.
//!
//! The paper's claim "DEFC responds faster than LQR1 and LQR2" needs LQRs
//! that fly. On the realistic plant the paper's Q/R by discrete LQR
//! (LQR1-d, LQR2-d) are unstable on the servo loop, so the claim holds only
//! because they never settle. The designer's real question is what faster
//! settling costs, and that is a front, not a claim.
//!
//! # How the front is made
//!
//! By the ε-constraint method (Haimes, Lasdon & Wismer, "On a bicriterion
//! formulation of the problems of integrated system identification and
//! system optimization", IEEE Trans. SMC 1(3), 1971; Chankong & Haimes,
//! *Multiobjective Decision Making*, 1983, §4.3): one objective is kept
//! (the smallest r_d over the design points, which the DE maximizes) and
//! the other becomes a constraint swept over levels. The constraint is the
//! region's decay bound, every pole at Re s ≤ −σ: a loop whose slowest
//! mode decays as e^{−σt} settles within about 4/σ (its 2 % time). Each
//! level is the robust preset's design ([`crate::design::preset`]: the
//! same points, rate, delay, integral action, ±bound, damping and speed
//! limit, DE settings and seed) with only `rho = −σ` changed, in two
//! series:
//!
//! - **with the preset's noise bound** at [`NOISE_BOUNDED_DECAYS_RADPS`]:
//!   the designs the preset could ship;
//! - **without it** at [`UNBOUNDED_DECAYS_RADPS`]: what the noise bound
//!   costs, and what the plant does with a design that ignores it.
//!
//! A level where the DE finds no gain that meets every constraint is kept
//! as "no feasible gain": that is where the series ends.
//!
//! # How each design is judged
//!
//! - **Predicted settling**: the slowest design state's settling time
//!   (the run metrics' 2 % band and floors, [`crate::sim::metrics`]; the
//!   law's integrators left out, as the claims do) of the design loop
//!   itself, ZOH at the preset's rate with its delay and servos, from
//!   Table IV's offsets, noise-free and unsaturated, the worst over the
//!   design points: the settling the design asks of the aircraft.
//! - **Flown**: from Table IV's offsets at [`FLOWN_SPEED_MPH`] on the
//!   realistic plant, as the section's other runs (its sensor noise
//!   included), with each state's settling time.
//!
//! - **Flown with ideal sensors**: the same run with `[noise] model =
//!   "none"`. With the IMU-class noise, states that start at zero (a1)
//!   jitter about their 1 mrad settling floor, so their flown settling
//!   measures the noise, not the design.
//!
//! A design is on its series' front when no other feasible design of the
//! series is at least as robust (r_d) and as fast (predicted settling),
//! and better in one. The true front's r_d does not grow with σ (a gain
//! that meets a stricter decay bound meets every looser one); a level
//! below a stricter one is where the DE, a stochastic search with Table
//! II's budget, fell short, and the report says so.

use super::FlownRun;
use crate::design::gains::{DeRecord, GainsFile};
use crate::design::integral::integrated_state;
use crate::design::paper::{TABLE_IV_U_MPH, TABLE_IV_W_MPH};
use crate::design::point::{DesignPoint, PointError};
use crate::design::{self, preset, ControllerReport, DeDesign, DeOutcome, DesignError};
use crate::model::LinearModel;
use crate::sim::metrics::{state_floors, StateTracker};
use crate::units::{si_factor, MPS_PER_MPH};
use nalgebra::{DMatrix, DVector};
use std::path::Path;

/// The decay bounds σ (1/s) of the series with the preset's noise bound.
/// The preset's own σ = 1 (Table II) is among them; past 2 no gain met the
/// noise bound at the preset's ±bound (`heli design --robust --rho -2
/// --json`: no feasible gain).
pub const NOISE_BOUNDED_DECAYS_RADPS: [f64; 8] = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0];
/// The decay bounds σ (1/s) of the series without a noise bound: from the
/// noise-bounded series' end to where the ±bound alone gives out.
pub const UNBOUNDED_DECAYS_RADPS: [f64; 3] = [2.0, 3.0, 4.0];
/// The speed every front design is flown at (mph): the paper's nominal.
pub const FLOWN_SPEED_MPH: f64 = 10.0;
/// How long the predicted settling is simulated (s): the flown runs'
/// length, so both judge within the same window.
pub const PREDICTION_S: f64 = super::realistic::DURATION_S;

/// What one level's design achieved.
#[derive(Debug, Clone)]
pub struct Designed {
    /// r_d, region, noise rate, over the design points.
    pub report: ControllerReport,
    pub gains: GainsFile,
    /// The slowest design state's predicted settling time (s), the worst
    /// over the points; `None` when a state is still outside its band at
    /// [`PREDICTION_S`].
    pub predicted_settling_s: Option<f64>,
}

/// One level of the front.
#[derive(Debug, Clone)]
pub struct Level {
    /// The report's and the gains file's name, e.g. `front-1.5`.
    pub name: String,
    /// The decay bound σ (1/s): every pole at Re s ≤ −σ.
    pub decay_radps: f64,
    /// The noise bound (rad/s RMS), infinite for none.
    pub max_noise_rate_radps: f64,
    /// The design, or the DE's best total constraint violation when no
    /// gain met every constraint.
    pub design: Result<Designed, f64>,
    /// The flown runs, once flown (feasible levels only): with the
    /// profile's sensors, and with ideal ones.
    pub flown: Option<FlownRun>,
    pub flown_noise_free: Option<FlownRun>,
}

/// Which of `levels` are on their series' front (module doc): feasible,
/// and no other feasible level under the same noise bound at least as
/// robust and as fast, and better in one. The series are apart: a design
/// without the noise bound does not meet the bounded series' constraint.
pub fn on_front(levels: &[Level]) -> Vec<bool> {
    let scores: Vec<Option<Score>> = levels
        .iter()
        .map(|l| {
            l.design.as_ref().ok().map(|d| Score {
                series: l.max_noise_rate_radps,
                robustness: d.report.rc,
                settling_s: d.predicted_settling_s.unwrap_or(f64::INFINITY),
            })
        })
        .collect();
    front_of(&scores)
}

/// A feasible level's place in the trade: its series (the noise bound),
/// its robustness (larger is better) and settling (shorter is better).
#[derive(Debug, Clone, Copy)]
struct Score {
    series: f64,
    robustness: f64,
    settling_s: f64,
}

/// Whether each score (`None`: infeasible) is dominated by no other score
/// of its series.
fn front_of(scores: &[Option<Score>]) -> Vec<bool> {
    let dominates = |o: &Score, s: &Score| {
        o.series == s.series
            && o.robustness >= s.robustness
            && o.settling_s <= s.settling_s
            && (o.robustness > s.robustness || o.settling_s < s.settling_s)
    };
    scores
        .iter()
        .map(|s| s.is_some_and(|s| !scores.iter().flatten().any(|o| dominates(o, &s))))
        .collect()
}

/// For each of `levels`: the level of its series with a stricter decay
/// bound and the largest r_d above its own, when there is one. A gain that
/// meets a stricter bound meets every looser one (module doc), so such a
/// level marks where the DE fell short, and the front there is at least
/// that stricter level's r_d.
pub fn fell_short(levels: &[Level]) -> Vec<Option<&Level>> {
    let scores: Vec<Option<(f64, f64, f64)>> = levels
        .iter()
        .map(|l| {
            let d = l.design.as_ref().ok()?;
            Some((l.max_noise_rate_radps, l.decay_radps, d.report.rc))
        })
        .collect();
    stricter_and_more_robust(&scores)
        .into_iter()
        .map(|i| i.map(|i| &levels[i]))
        .collect()
}

/// For each `(series, decay, robustness)` (`None`: infeasible): the index
/// of the most robust score of its series with a larger decay and a larger
/// robustness.
fn stricter_and_more_robust(scores: &[Option<(f64, f64, f64)>]) -> Vec<Option<usize>> {
    scores
        .iter()
        .map(|s| {
            let (series, decay, r) = (*s)?;
            scores
                .iter()
                .enumerate()
                .filter_map(|(i, o)| o.map(|o| (i, o)))
                .filter(|&(_, (so, dec, ro))| so == series && dec > decay && ro > r)
                .max_by(|a, b| a.1 .2.total_cmp(&b.1 .2))
                .map(|(i, _)| i)
        })
        .collect()
}

/// The name of the level at `decay_radps`, with or without the noise bound.
fn level_name(decay_radps: f64, noise_bounded: bool) -> String {
    if noise_bounded {
        format!("front-{decay_radps}")
    } else {
        format!("front-{decay_radps}-no-noise-bound")
    }
}

/// Designs every level of both series on the preset's `models` (augmented
/// as the preset designs), the gains bound to `models[0]` read from
/// `file0`. `preset_design` is the preset's own design on them: the level
/// with the preset's settings is that design (the DE is deterministic), so
/// it is not searched again.
pub fn design_front(
    models: &[LinearModel],
    file0: &Path,
    preset_design: &DeOutcome,
) -> Result<Vec<Level>, DesignError> {
    let preset_settings = preset::settings();
    let series = NOISE_BOUNDED_DECAYS_RADPS
        .iter()
        .map(|&s| (s, true))
        .chain(UNBOUNDED_DECAYS_RADPS.iter().map(|&s| (s, false)));
    let points = design::design_points(models, preset::timing())?;
    let mut levels = Vec::new();
    for (decay_radps, noise_bounded) in series {
        let settings = DeDesign {
            wedge: crate::control::Wedge {
                rho: -decay_radps,
                ..preset_settings.wedge
            },
            max_noise_rate_radps: if noise_bounded {
                preset_settings.max_noise_rate_radps
            } else {
                f64::INFINITY
            },
            ..preset_settings.clone()
        };
        let name = level_name(decay_radps, noise_bounded);
        let outcome = if settings == preset_settings {
            Ok(DeOutcome {
                k: preset_design.k.clone(),
                report: ControllerReport {
                    name: name.clone(),
                    ..preset_design.report.clone()
                },
            })
        } else {
            design::robust_de_design(models, preset::timing(), &settings, &name, &mut ())
        };
        let design = match outcome {
            Ok(de) => {
                let predicted_settling_s = worst_settling(&points, &de.k)?;
                let gains = GainsFile::of_report(&de.report, &models[0], file0)
                    .with_de(DeRecord::of("rand1bin", &settings));
                Ok(Designed {
                    report: de.report,
                    gains,
                    predicted_settling_s,
                })
            }
            Err(DesignError::NoFeasibleGain { violation }) => Err(violation),
            Err(e) => return Err(e),
        };
        levels.push(Level {
            name,
            decay_radps,
            max_noise_rate_radps: settings.max_noise_rate_radps,
            design,
            flown: None,
            flown_noise_free: None,
        });
    }
    Ok(levels)
}

/// The worst over `points` of [`predicted_settling`]; `None` when any
/// point does not settle.
fn worst_settling(points: &[DesignPoint], k: &DMatrix<f64>) -> Result<Option<f64>, PointError> {
    let mut worst = Some(0.0f64);
    for p in points {
        worst = match (worst, predicted_settling(p, k, PREDICTION_S)?) {
            (Some(w), Some(t)) => Some(w.max(t)),
            _ => None,
        };
    }
    Ok(worst)
}

/// The slowest design state's settling time of `point`'s loop closed by
/// `k`, from Table IV's offsets on `u` and `w` (the rest of the loop at
/// zero), simulated frame by frame for `duration_s`; `None` when a state is
/// still outside its band at the end. The law's integrators are not judged
/// (module doc). Continuous points are not simulated: `None`.
pub fn predicted_settling(
    point: &DesignPoint,
    k: &DMatrix<f64>,
    duration_s: f64,
) -> Result<Option<f64>, PointError> {
    let Some(dt_s) = point.timing.dt_s() else {
        return Ok(None);
    };
    let a_cl = point.closed_loop(k)?;
    let states = point.fed_back_states();
    let mut x = DVector::zeros(point.size());
    for (i, s) in states.iter().enumerate() {
        let offset_mph = match s.name.as_str() {
            "u" => TABLE_IV_U_MPH,
            "w" => TABLE_IV_W_MPH,
            _ => continue,
        };
        x[i] = offset_mph * MPS_PER_MPH / si_factor(s.unit).1;
    }
    let judged: Vec<usize> = (0..states.len())
        .filter(|&i| integrated_state(&states[i].name).is_none())
        .collect();
    let floors = state_floors(states);
    let mut trackers: Vec<StateTracker> = judged
        .iter()
        .map(|&i| StateTracker::new(floors[i].0.clone(), floors[i].1, dt_s))
        .collect();
    // Frame k at t = k·dt, the last at `duration_s`, as a run records them.
    let frames = (duration_s / dt_s).round() as usize;
    for frame in 0..=frames {
        let t_s = frame as f64 * dt_s;
        for (tracker, &i) in trackers.iter_mut().zip(&judged) {
            tracker.push(t_s, x[i]);
        }
        x = &a_cl * x;
    }
    Ok(trackers
        .iter()
        .filter_map(StateTracker::finish)
        .map(|m| m.settling_time_s)
        .try_fold(0.0f64, |acc, t| t.map(|t| acc.max(t))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::point::Timing;

    /// A scalar discrete loop x⁺ = 0.9·x from u = 5 mph settles when
    /// 0.9^k·|e₀| first stays within 2 % of |e₀|: k = ⌈ln 0.02 / ln 0.9⌉
    /// = 38 frames, the settling time being the frame after the last one
    /// outside the band (`sim::metrics`).
    #[test]
    fn a_geometric_decay_settles_at_its_two_percent_frame() {
        let dt_s = 0.01;
        // x' = a·x with e^{a·dt} = 0.9, and no input effect (B = 0).
        let a = 0.9f64.ln() / dt_s;
        let model = LinearModel::from_json_str(&format!(
            r#"{{"format": "heli-linear-model/1", "name": "scalar", "source": "test",
                "operating_point": {{"speed": 10, "unit": "mph"}},
                "states": [{{"name": "u", "unit": "m/s"}}],
                "inputs": [{{"name": "delta", "unit": "rad"}}],
                "a": [[{a}]], "b": [[0.0]]}}"#
        ))
        .unwrap();
        let point = DesignPoint::new(
            &model,
            Timing::Discrete {
                rate_hz: 1.0 / dt_s,
                delay_frames: 0,
            },
        )
        .unwrap();
        let k = DMatrix::zeros(1, 1);
        let last_outside = (0.02f64.ln() / 0.9f64.ln()).floor() as usize; // 37
        let t = predicted_settling(&point, &k, 1.0).unwrap().unwrap();
        assert!(
            (t - (last_outside + 1) as f64 * dt_s).abs() < 1e-12,
            "settled at {t} s"
        );
        // Too short a window: still outside the band at its end.
        assert_eq!(predicted_settling(&point, &k, 0.2).unwrap(), None);
    }

    #[test]
    fn a_point_is_dominated_by_one_of_its_series_as_robust_as_fast_and_better_in_one() {
        let score = |series: f64, robustness: f64, settling_s: f64| {
            Some(Score {
                series,
                robustness,
                settling_s,
            })
        };
        let inf = f64::INFINITY;
        let front = front_of(&[
            score(0.13, 0.3, 5.0),
            score(0.13, 0.2, 3.0),
            score(0.13, 0.1, 4.0),  // dominated by 0.2 / 3 s
            score(0.13, 0.25, inf), // never settles: dominated by 0.3 / 5 s
            score(0.13, 0.2, 3.0),  // a tie dominates neither twin
            None,                   // infeasible
            score(inf, 0.35, 1.0),  // would dominate all, but is another series
            score(inf, 0.05, 2.0),  // dominated within its series
        ]);
        assert_eq!(front, [true, true, false, false, true, false, true, false]);
    }

    #[test]
    fn a_level_below_a_stricter_one_of_its_series_is_where_the_de_fell_short() {
        let inf = f64::INFINITY;
        let short = stricter_and_more_robust(&[
            Some((0.13, 1.0, 0.23)),
            Some((0.13, 1.5, 0.12)), // below both 1.75 and 2: the best of them
            Some((0.13, 1.75, 0.16)),
            Some((0.13, 2.0, 0.14)),
            None,                   // infeasible
            Some((inf, 2.5, 0.30)), // another series: no bearing on the others
            Some((inf, 3.0, 0.09)),
        ]);
        assert_eq!(short, [None, Some(2), None, None, None, None, None]);
    }
}
