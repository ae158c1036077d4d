//! The gain-schedule design behind `heli schedule`: the paper's DE design
//! on each linearization, with neighbouring points kept on one branch.
//!
//! DE's optimum is not unique: on the JSBSim models seed 1 finds gains at
//! 10 and 16 mph with opposite signs in several columns, and the schedule's
//! linear interpolation between them is *unstable* over most of the
//! segment (spectral abscissa up to +24 1/s at 13 mph, measured on both end
//! models), which flew the 4 → 16 mph transition into a divergence at
//! 11.4 mph. So each point after the first is designed with seeds `seed`,
//! `seed + 1`, ... (at most [`MAX_SEED_TRIES`]) until the segment to the
//! previous point is stable: the interpolated gain, on the interpolated
//! model, at [`SEGMENT_STEPS`] interior fractions, has every pole in the
//! left half plane. The interpolated model stands in for the plant between
//! the points; the transition scenario is the test on the real one.
//!
//! `heli schedule --robust` ([`robust_schedule`]) needs no seed search: the
//! robust preset's multi-point design ([`super::preset`]) gives one gain
//! for every point's servo model, so the schedule holds that gain at each
//! speed with the speed's own trim, and only the trims are interpolated.
//! Each segment is still checked, in the preset's discrete loop (rate,
//! delay, servos) on the interpolated servo model.

use super::point::{DesignPoint, Timing};
use super::preset;
use crate::control::{eigenvalues, spectral_abscissa, ControlError};
use crate::design::{
    de_design, robust_de_design, ControllerReport, DeDesign, DeOutcome, DesignError,
};
use crate::model::LinearModel;
use crate::sim::schedule::{GainPoint, GainSchedule, ScheduleError, SchedulePoint};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::path::PathBuf;
use thiserror::Error;

/// Interior fractions checked per segment: 0.1, 0.2, ..., 0.9.
pub const SEGMENT_STEPS: usize = 9;
/// Seeds tried per point before giving up on a stable segment.
pub const MAX_SEED_TRIES: u64 = 16;

#[derive(Debug, Error)]
pub enum ScheduleDesignError {
    #[error("{model}: has no trim; a schedule point needs the trim state and inputs (re-run `heli trim`)")]
    NoTrim { model: PathBuf },
    #[error("DE design on {model} (seed {seed}): {source}")]
    Design {
        model: PathBuf,
        seed: u64,
        source: DesignError,
    },
    #[error("segment check: {0}")]
    Control(#[from] ControlError),
    #[error(
        "no seed in {first}..{last} gives a stable interpolation between {from} and {to} (best spectral abscissa {best:.3} 1/s)"
    )]
    NoStableSegment {
        from: PathBuf,
        to: PathBuf,
        first: u64,
        last: u64,
        best: f64,
    },
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    #[error("no speeds to design at")]
    Empty,
}

/// One designed point and how it was found.
#[derive(Debug, Clone)]
pub struct PointDesign {
    pub model: PathBuf,
    pub seed: u64,
    pub report: ControllerReport,
    /// Worst spectral abscissa over the segment to the previous point (1/s).
    pub segment_abscissa: Option<f64>,
}

/// The schedule and its points' stories.
#[derive(Debug, Clone)]
pub struct ScheduleDesign {
    pub schedule: GainSchedule,
    pub points: Vec<PointDesign>,
}

fn lerp(a: &DMatrix<f64>, b: &DMatrix<f64>, f: f64) -> DMatrix<f64> {
    a * (1.0 - f) + b * f
}

/// The worst spectral abscissa of the interpolated closed loop between two
/// (model, gain) points, over the interior fractions.
pub fn segment_abscissa(
    from: (&LinearModel, &DMatrix<f64>),
    to: (&LinearModel, &DMatrix<f64>),
) -> Result<f64, ControlError> {
    let mut worst = f64::NEG_INFINITY;
    for i in 1..=SEGMENT_STEPS {
        let f = i as f64 / (SEGMENT_STEPS + 1) as f64;
        let a = lerp(&from.0.a, &to.0.a, f);
        let b = lerp(&from.0.b, &to.0.b, f);
        let k = lerp(from.1, to.1, f);
        worst = worst.max(spectral_abscissa(&eigenvalues(&(a - b * k))?));
    }
    Ok(worst)
}

/// The worst continuous-equivalent spectral abscissa, `ln max|z| / T`
/// (1/s), of gain `k` in the discrete loop `timing` over the interior
/// fractions of the segment between two models (servo models, with `k`
/// on their fed-back states).
pub fn discrete_segment_abscissa(
    from: &LinearModel,
    to: &LinearModel,
    k: &DMatrix<f64>,
    timing: Timing,
) -> Result<f64, DesignError> {
    let Timing::Discrete { rate_hz, .. } = timing else {
        return Ok(segment_abscissa((from, k), (to, k))?);
    };
    let mut worst = f64::NEG_INFINITY;
    for i in 1..=SEGMENT_STEPS {
        let f = i as f64 / (SEGMENT_STEPS + 1) as f64;
        let mut model = from.clone();
        model.a = lerp(&from.a, &to.a, f);
        model.b = lerp(&from.b, &to.b, f);
        let poles = DesignPoint::new(&model, timing)?
            .assess(k, &crate::control::Wedge::PAPER)?
            .poles;
        let radius = poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
        worst = worst.max(radius.ln() * rate_hz);
    }
    Ok(worst)
}

/// `heli schedule --robust`: the robust preset's one gain (DE-robust, over
/// every point's servo model at once) at each point, with each point's
/// trim on the gain's states; see the module doc. `models` are the servo
/// models, sorted by speed.
pub fn robust_schedule(
    models: &[(PathBuf, LinearModel)],
    settings: &DeDesign,
    model_ref: &dyn Fn(&PathBuf) -> String,
) -> Result<ScheduleDesign, ScheduleDesignError> {
    let first = models.first().ok_or(ScheduleDesignError::Empty)?;
    let only: Vec<LinearModel> = models.iter().map(|(_, m)| m.clone()).collect();
    let outcome = robust_de_design(&only, preset::timing(), settings, preset::NAME, &mut ())
        .map_err(|source| ScheduleDesignError::Design {
            model: first.0.clone(),
            seed: settings.seed,
            source,
        })?;
    schedule_of_robust_gain(models, &outcome, settings, model_ref)
}

/// The schedule of [`robust_schedule`] from its design `outcome`, already
/// made over `models` with `settings`.
pub fn schedule_of_robust_gain(
    models: &[(PathBuf, LinearModel)],
    outcome: &DeOutcome,
    settings: &DeDesign,
    model_ref: &dyn Fn(&PathBuf) -> String,
) -> Result<ScheduleDesign, ScheduleDesignError> {
    let first = models.first().ok_or(ScheduleDesignError::Empty)?;
    let design_err = |source| ScheduleDesignError::Design {
        model: first.0.clone(),
        seed: settings.seed,
        source,
    };
    let timing = preset::timing();
    let n_k = outcome.k.ncols();
    let per_point = outcome.report.points.clone().unwrap_or_default();
    let rate_hz = preset::RATE_HZ;
    let mut points = Vec::new();
    let mut designs = Vec::new();
    for (i, (path, model)) in models.iter().enumerate() {
        let trim = model
            .trim
            .as_ref()
            .filter(|t| t.x.len() >= n_k)
            .ok_or_else(|| ScheduleDesignError::NoTrim {
                model: path.clone(),
            })?;
        let point = per_point
            .get(i)
            .ok_or_else(|| design_err(DesignError::Point(super::point::PointError::NoPoints)))?;
        let segment = match i {
            0 => None,
            _ => {
                let s = discrete_segment_abscissa(&models[i - 1].1, model, &outcome.k, timing)
                    .map_err(design_err)?;
                if s >= 0.0 {
                    return Err(ScheduleDesignError::NoStableSegment {
                        from: models[i - 1].0.clone(),
                        to: path.clone(),
                        first: settings.seed,
                        last: settings.seed,
                        best: s,
                    });
                }
                Some(s)
            }
        };
        // The schedule's poles are in 1/s: the z-plane poles mapped by
        // s = ln z / T (a dead-beat pole at z = 0 has no s-plane image).
        let poles: Vec<Complex64> = point
            .poles
            .iter()
            .map(|[re, im]| Complex64::new(*re, *im))
            .filter(|z| z.norm() > 0.0)
            .map(|z| z.ln() * rate_hz)
            .collect();
        points.push(SchedulePoint {
            operating_point: model.operating_point.clone(),
            gains: GainPoint {
                k: outcome.k.clone(),
                x_trim: DVector::from_column_slice(&trim.x[..n_k]),
                u_trim: DVector::from_column_slice(&trim.u),
            },
            r_c: point.rc,
            poles,
            model: model_ref(path),
        });
        designs.push(PointDesign {
            model: path.clone(),
            seed: settings.seed,
            report: ControllerReport {
                rc: point.rc,
                poles: point.poles.clone(),
                in_region: point.in_region,
                min_damping: point.min_damping,
                max_real: point.max_real,
                max_speed_radps: point.max_speed_radps,
                noise_rate_rms_radps: point.noise_rate_max_radps(),
                points: None,
                ..outcome.report.clone()
            },
            segment_abscissa: segment,
        });
    }
    let schedule = GainSchedule::new(
        "de-robust-jsbsim-realistic".into(),
        first.1.states[..n_k].to_vec(),
        first.1.inputs.clone(),
        points,
        Some(format!(
            "heli schedule --robust: one {} gain, DE/rand/1/bin (Np {}, F {}, CR {}, {} generations, gains in ±{}, seed {}) \
             maximizing the smallest discrete stability radius r_d over every point's servo model at {} Hz with {} frame(s) of delay, \
             every pole in the wedge (Re s <= {}, damping >= {}) within |s| <= {} rad/s mapped by z = e^(sT); \
             the same gain at every point, trims from each point's model (r_c is that point's r_d; poles are ln z / T).",
            preset::NAME,
            settings.np,
            settings.f,
            settings.cr,
            settings.generations,
            settings.bound,
            settings.seed,
            rate_hz,
            preset::DELAY_FRAMES,
            settings.wedge.rho,
            settings.wedge.zeta,
            settings.wedge.omega_max_radps,
        )),
    )?;
    Ok(ScheduleDesign {
        schedule,
        points: designs,
    })
}

/// Designs every point (models sorted by speed); `model_ref` writes a
/// model's path as the schedule file should name it.
pub fn design_schedule(
    models: &[(PathBuf, LinearModel)],
    settings: &DeDesign,
    model_ref: &dyn Fn(&PathBuf) -> String,
) -> Result<ScheduleDesign, ScheduleDesignError> {
    let mut points: Vec<SchedulePoint> = Vec::new();
    let mut designs: Vec<PointDesign> = Vec::new();
    let mut previous: Option<(&PathBuf, &LinearModel, DMatrix<f64>)> = None;
    for (path, model) in models {
        let trim = model
            .trim
            .as_ref()
            .ok_or_else(|| ScheduleDesignError::NoTrim {
                model: path.clone(),
            })?;
        let design = |seed: u64| {
            de_design(
                model,
                &DeDesign {
                    seed,
                    ..settings.clone()
                },
                &mut (),
            )
            .map_err(|source| ScheduleDesignError::Design {
                model: path.clone(),
                seed,
                source,
            })
        };
        let (seed, outcome, segment) = match &previous {
            None => (settings.seed, design(settings.seed)?, None),
            Some((prev_path, prev_model, prev_k)) => {
                let mut best = f64::INFINITY;
                let mut found = None;
                for seed in settings.seed..settings.seed + MAX_SEED_TRIES {
                    let outcome = design(seed)?;
                    let s = segment_abscissa((prev_model, prev_k), (model, &outcome.k))?;
                    if s < 0.0 {
                        found = Some((seed, outcome, Some(s)));
                        break;
                    }
                    best = best.min(s);
                }
                found.ok_or_else(|| ScheduleDesignError::NoStableSegment {
                    from: (*prev_path).clone(),
                    to: path.clone(),
                    first: settings.seed,
                    last: settings.seed + MAX_SEED_TRIES - 1,
                    best,
                })?
            }
        };
        points.push(SchedulePoint {
            operating_point: model.operating_point.clone(),
            gains: GainPoint {
                k: outcome.k.clone(),
                x_trim: DVector::from_column_slice(&trim.x),
                u_trim: DVector::from_column_slice(&trim.u),
            },
            r_c: outcome.report.rc,
            poles: outcome
                .report
                .poles
                .iter()
                .map(|[re, im]| Complex64::new(*re, *im))
                .collect(),
            model: model_ref(path),
        });
        designs.push(PointDesign {
            model: path.clone(),
            seed,
            report: outcome.report,
            segment_abscissa: segment,
        });
        previous = Some((path, model, outcome.k));
    }
    let first = models.first().ok_or(ScheduleDesignError::Empty)?;
    let schedule = GainSchedule::new(
        "de-jsbsim".into(),
        first.1.states.clone(),
        first.1.inputs.clone(),
        points,
        Some(format!(
            "heli schedule: DE/rand/1/bin (Np {}, F {}, CR {}, {} generations, gains in ±{}) maximizing r_c \
             with every pole in Re <= {} and damping >= {}, on each linearization; trims from the same files. \
             Seeds from {} on, per point the first whose segment to the previous point interpolates stably \
             (seeds: {}).",
            settings.np,
            settings.f,
            settings.cr,
            settings.generations,
            settings.bound,
            settings.wedge.rho,
            settings.wedge.zeta,
            settings.seed,
            designs.iter().map(|d| d.seed.to_string()).collect::<Vec<_>>().join(", ")
        )),
    )?;
    Ok(ScheduleDesign {
        schedule,
        points: designs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::integral::{augment, Integral};
    use std::path::Path;

    fn model(mph: u32) -> (PathBuf, LinearModel) {
        let path = PathBuf::from(format!(
            "{}/aircraft/xcell60/linear/jsbsim-{mph}mph.json",
            env!("CARGO_MANIFEST_DIR")
        ));
        let m = LinearModel::load(&path).unwrap();
        (path, m)
    }

    #[test]
    fn a_segment_between_one_gain_is_as_stable_as_its_ends() {
        // The same stabilizing gain on both ends of one model: every
        // interior point is that closed loop.
        let (_, m) = model(10);
        let k = crate::design::paper_lqr(&m, crate::design::PaperLqr::Lqr1).unwrap();
        let s = segment_abscissa((&m, &k), (&m, &k)).unwrap();
        let own = spectral_abscissa(&eigenvalues(&(&m.a - &m.b * &k)).unwrap());
        assert!((s - own).abs() < 1e-9 && s < 0.0, "{s} vs {own}");
    }

    #[test]
    fn opposite_gains_interpolate_through_zero_feedback() {
        // K and −K: the midpoint (fraction 0.5, one of those checked) is
        // no feedback at all, so the worst abscissa is at least the open
        // loop's.
        let (_, m) = model(10);
        let k = crate::design::paper_lqr(&m, crate::design::PaperLqr::Lqr1).unwrap();
        let s = segment_abscissa((&m, &k), (&m, &(-&k))).unwrap();
        let open = spectral_abscissa(&eigenvalues(&m.a).unwrap());
        assert!(s >= open - 1e-9, "{s} vs open loop {open}");
    }

    /// The robust schedule holds one gain at each realistic point, with
    /// each point's own trim, and every segment is stable in the preset's
    /// discrete loop.
    /// The preset's servo models, augmented with `integral`.
    fn preset_models(integral: &Integral) -> Vec<(PathBuf, LinearModel)> {
        preset::models(Path::new(env!("CARGO_MANIFEST_DIR")))
            .into_iter()
            .map(|p| {
                let m = augment(&LinearModel::load(&p).unwrap(), integral).unwrap();
                (p, m)
            })
            .collect()
    }

    #[test]
    fn the_robust_schedule_holds_one_gain_with_each_points_trim() {
        let models = preset_models(&Integral::none());
        let d =
            robust_schedule(&models, &preset::settings(), &|p| p.display().to_string()).unwrap();
        let points = d.schedule.points();
        assert_eq!(points.len(), 3);
        for (p, (_, m)) in points.iter().zip(&models) {
            assert_eq!(p.gains.k, points[0].gains.k);
            assert_eq!(p.gains.k.shape(), (2, 5));
            let trim = m.trim.as_ref().unwrap();
            assert_eq!(p.gains.x_trim.as_slice(), &trim.x[..5]);
            assert!(p.r_c > 0.0, "r_d {} at {:?}", p.r_c, p.operating_point);
        }
        for p in &d.points[1..] {
            assert!(p.segment_abscissa.unwrap() < 0.0);
        }
    }

    /// `heli schedule --robust` with the preset's integral action: the
    /// schedule names `int_u` after the design states, whose trim is zero
    /// (an integrator starts empty at every point), and every point holds.
    #[test]
    fn the_robust_schedule_carries_the_integrator_by_name() {
        let integral = preset::integral();
        let models = preset_models(&integral);
        let d =
            robust_schedule(&models, &preset::settings(), &|p| p.display().to_string()).unwrap();
        let names: Vec<&str> = d
            .schedule
            .states()
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        assert_eq!(names, ["u", "w", "q", "theta", "a1", "int_u"]);
        for p in d.schedule.points() {
            assert_eq!(p.gains.k.shape(), (2, 6));
            assert_eq!(p.gains.x_trim[5], 0.0);
            assert!(p.r_c > 0.0, "r_d {} at {:?}", p.r_c, p.operating_point);
        }
    }

    #[test]
    fn the_jsbsim_schedule_interpolates_stably() {
        let models = vec![model(4), model(10), model(16)];
        let settings = DeDesign {
            bound: 2.0,
            ..DeDesign::default()
        };
        let d = design_schedule(&models, &settings, &|p| p.display().to_string()).unwrap();
        assert_eq!(d.schedule.points().len(), 3);
        for p in &d.points[1..] {
            assert!(p.segment_abscissa.unwrap() < 0.0);
        }
    }
}
