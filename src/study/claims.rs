//! The paper's claims, each turned into a test with a stated criterion and
//! judged on what the study measured. A claim the study has no data for
//! (a run that failed) is "not tested", never silently passed.

use super::{realistic, FlownRun, Robustness, Study};
use crate::design::integral::integrated_state;
use crate::design::ControllerReport;
use crate::sim::metrics::StateMetrics;
use crate::units::Speed;

/// The outcome of one claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Holds,
    DoesNotHold,
    NotTested,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NotTested => "not tested",
        }
    }

    fn of(ok: bool) -> Self {
        if ok {
            Verdict::Holds
        } else {
            Verdict::DoesNotHold
        }
    }
}

/// One claim, where it was tested, how, and what came out.
#[derive(Debug, Clone)]
pub struct Claim {
    pub claim: String,
    pub plant: String,
    pub criterion: String,
    pub verdict: Verdict,
    pub evidence: String,
}

fn design<'a>(designs: &[&'a ControllerReport], name: &str) -> Option<&'a ControllerReport> {
    designs.iter().copied().find(|d| d.name == name)
}

fn reports(designs: &[Robustness]) -> Vec<&ControllerReport> {
    designs.iter().map(|d| &d.report).collect()
}

/// How a run the claims need ended.
#[derive(Debug, Clone, Copy)]
enum Ended<'a> {
    /// Flew its whole length: its metrics.
    Completed(&'a [StateMetrics]),
    /// Diverged or fell into a limit cycle: it never settles.
    Unstable,
}

impl<'a> Ended<'a> {
    fn of(run: &'a FlownRun) -> Option<Self> {
        use crate::log::schema::StopKind;
        let report = run.outcome.as_ref().ok()?;
        match report.stop {
            StopKind::Completed => report
                .metrics
                .as_ref()
                .map(|m| Ended::Completed(m.states.as_slice())),
            StopKind::Diverged | StopKind::LimitCycle => Some(Ended::Unstable),
            _ => None,
        }
    }

    fn states(self) -> Option<&'a [StateMetrics]> {
        match self {
            Ended::Completed(s) => Some(s),
            Ended::Unstable => None,
        }
    }

    /// The slowest state's settling time; `None` for a run that never
    /// settles (a state still outside its band, or unstable).
    fn settling(self) -> Option<f64> {
        self.states().and_then(slowest_settling)
    }
}

/// The run of a controller at a speed on one plant; `None` when it was not
/// flown to an end the claims can judge (it failed to run, or stopped on an
/// error or interrupt).
type Lookup<'a> = dyn Fn(&str, Speed) -> Option<Ended<'a>> + 'a;

/// The slowest state's settling time (`None`: a state never settled).
/// The law's integrators (`int_u`) are not the aircraft's states: they
/// settle on the integral of the error flown, not back to zero, so they
/// are not judged.
pub(super) fn slowest_settling(states: &[StateMetrics]) -> Option<f64> {
    states
        .iter()
        .filter(|s| integrated_state(&s.name).is_none())
        .map(|s| s.settling_time_s)
        .try_fold(0.0f64, |acc, t| t.map(|t| acc.max(t)))
}

fn state<'a>(states: &'a [StateMetrics], name: &str) -> Option<&'a StateMetrics> {
    states.iter().find(|s| s.name == name)
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".to_string(), |v| format!("{v:.digits$}"))
}

/// The radius claim on one set of designs: `names[0]` (and any `also`)
/// beats both LQRs `names[1]`, `names[2]` on the measure `measure`
/// (`report.rc`: r_c, or r_d in discrete time), described by `how`.
fn radius_claim(
    designs: &[&ControllerReport],
    names: [&str; 3],
    also: &[&str],
    plant: &str,
    (measure, how): (&str, &str),
) -> Claim {
    let [de, l1n, l2n] = names;
    let rc = |n: &str| design(designs, n).map(|d| d.rc);
    let (l1, l2) = (rc(l1n), rc(l2n));
    let mut evidence = format!(
        "{measure}: {l1n} {}, {l2n} {}",
        fmt_opt(l1, 4),
        fmt_opt(l2, 4)
    );
    let mut ok = l1.is_some() && l2.is_some();
    for name in std::iter::once(&de).chain(also) {
        let v = rc(name);
        evidence += &format!(", {name} {}", fmt_opt(v, 4));
        ok &= matches!((v, l1, l2), (Some(v), Some(a), Some(b)) if v > a && v > b);
    }
    Claim {
        claim: "The DE design has a larger complex stability radius than LQR1 and LQR2".into(),
        plant: plant.into(),
        criterion: format!("{measure} ({how}) of {de} above {l1n}'s and {l2n}'s"),
        verdict: Verdict::of(ok),
        evidence,
    }
}

/// The region claim: `names[0]` inside the region, the LQR `names[2]`
/// outside (`names[1]` reported).
fn region_claim(
    designs: &[&ControllerReport],
    names: [&str; 3],
    plant: &str,
    region: &str,
) -> Claim {
    let [de, l1n, l2n] = names;
    let inside = |n: &str| design(designs, n).map(|d| d.in_region);
    let (d, l1, l2) = (inside(de), inside(l1n), inside(l2n));
    let yes_no = |v: Option<bool>| v.map_or("—", |b| if b { "inside" } else { "outside" });
    Claim {
        claim: "The DE gain's poles lie in the wedge (ζ ≥ 0.7, Re ≤ −1); LQR2's do not".into(),
        plant: plant.into(),
        criterion: format!("pole region check of each closed loop ({region})"),
        verdict: Verdict::of(d == Some(true) && l2 == Some(false)),
        evidence: format!(
            "{de} {}, {l1n} {}, {l2n} {}",
            yes_no(d),
            yes_no(l1),
            yes_no(l2)
        ),
    }
}

/// Judges every claim on `study`: on the paper's model, on the JSBSim
/// plant's `ideal` profile, and on its `realistic` profile with the robust
/// preset's designs in the paper's roles.
pub fn judge(study: &Study) -> Vec<Claim> {
    let nominal = study.options.nominal;
    let (paper, jsbsim_designs) = (
        reports(&study.paper_designs),
        reports(&study.jsbsim_designs),
    );
    let rc = ("r_c", "E = H = I");
    let wedge = "the paper's wedge";
    let mut claims = vec![
        radius_claim(
            &paper,
            ["DEFC-paper", "LQR1", "LQR2"],
            &["DE"],
            "paper's model",
            rc,
        ),
        radius_claim(
            &jsbsim_designs,
            ["DE", "LQR1", "LQR2"],
            &[],
            "JSBSim 10 mph linearization",
            rc,
        ),
        region_claim(
            &paper,
            ["DEFC-paper", "LQR1", "LQR2"],
            "paper's model",
            wedge,
        ),
        region_claim(
            &jsbsim_designs,
            ["DE", "LQR1", "LQR2"],
            "JSBSim 10 mph linearization",
            wedge,
        ),
    ];
    let on = |jsbsim: bool| {
        move |controller: &str, speed: Speed| {
            study
                .runs
                .iter()
                .find(|r| {
                    r.run.controller == controller && r.run.jsbsim == jsbsim && r.run.speed == speed
                })
                .and_then(Ended::of)
        }
    };
    let perturbed: Vec<Speed> = study
        .options
        .speeds
        .iter()
        .copied()
        .filter(|s| *s != nominal)
        .collect();
    claims.extend(nominal_claims(
        "paper's linear model, 10 mph",
        ["DEFC-paper", "LQR1-paper", "LQR2-paper"],
        nominal,
        &on(false),
    ));
    let jsbsim = ["DE", "LQR1", "LQR2"];
    claims.extend(nominal_claims("JSBSim, 10 mph", jsbsim, nominal, &on(true)));
    claims.extend(perturbed_claims("JSBSim", jsbsim, &perturbed, &on(true)));

    let r = &study.realistic;
    let plant = format!("JSBSim realistic, {} Hz", realistic::RATE_HZ);
    let robust = realistic::ROBUST_GROUP;
    let designs: Vec<&ControllerReport> = r.designs.iter().collect();
    let points = "discrete stability radius, the smallest over the 4/10/16 mph servo models at 100 Hz with one frame of delay";
    claims.push(radius_claim(&designs, robust, &[], &plant, ("r_d", points)));
    claims.push(region_claim(
        &designs,
        robust,
        &plant,
        "the wedge ∩ |s| ≤ 30 rad/s mapped to z, at every point",
    ));
    let flown = |controller: &str, speed: Speed| {
        r.run(controller, realistic::Case::Offsets, speed.value)
            .filter(|f| f.run.speed.unit == speed.unit)
            .and_then(Ended::of)
    };
    let mph = realistic::mph;
    let realistic_nominal = mph(realistic::GUST_SPEED_MPH);
    let realistic_perturbed: Vec<Speed> = realistic::SPEEDS_MPH
        .iter()
        .map(|v| mph(*v))
        .filter(|s| *s != realistic_nominal)
        .collect();
    claims.extend(nominal_claims(
        &format!("{plant}, {realistic_nominal}"),
        robust,
        realistic_nominal,
        &flown,
    ));
    claims.extend(perturbed_claims(
        &plant,
        robust,
        &realistic_perturbed,
        &flown,
    ));
    let gust = r
        .run(robust[0], realistic::Case::Gust, realistic::GUST_SPEED_MPH)
        .and_then(Ended::of);
    let claim = format!(
        "{} flies through a {} m/s head-wind gust",
        robust[0],
        realistic::GUST_HEAD_WIND_MPS
    );
    let gust_plant = format!("{plant}, {realistic_nominal}");
    claims.push(match gust {
        Some(ended) => Claim {
            claim,
            plant: gust_plant,
            // The wind is a step that stays: only the preset's integrated
            // `u` can return to trim (its `w` is proportional), so the
            // criterion asks that the run holds and the evidence shows the
            // final errors.
            criterion: "the gust run completes: no divergence, no limit cycle".into(),
            verdict: Verdict::of(matches!(ended, Ended::Completed(_))),
            evidence: match ended.states() {
                Some(states) => {
                    let last = |n: &str| state(states, n).map(|m| m.final_error);
                    format!(
                        "completed; final error u {} m/s, w {} m/s",
                        fmt_opt(last("u"), 3),
                        fmt_opt(last("w"), 3)
                    )
                }
                None => "the run diverged or limit-cycled".into(),
            },
        },
        None => not_tested(&claim, &gust_plant),
    });
    let claim = format!(
        "{} flies the speed change of `{}`",
        realistic::ROBUST_SCHEDULE,
        realistic::TRANSITION_SCENARIO
    );
    let run = r
        .runs
        .iter()
        .find(|(c, _)| *c == realistic::Case::Transition)
        .and_then(|(_, f)| Ended::of(f));
    claims.push(match run {
        Some(ended) => Claim {
            claim,
            plant: plant.clone(),
            criterion: "the transition run completes: no divergence, no limit cycle".into(),
            verdict: Verdict::of(matches!(ended, Ended::Completed(_))),
            evidence: match ended.states() {
                Some(states) => format!(
                    "completed; final error u {} m/s",
                    fmt_opt(state(states, "u").map(|m| m.final_error), 3)
                ),
                None => "the run diverged or limit-cycled".into(),
            },
        },
        None => not_tested(&claim, &plant),
    });
    claims
}

/// The claims on the nominal plant's responses, DEFC's role played by
/// `names[0]` against the two LQRs `names[1]`, `names[2]`.
fn nominal_claims(plant: &str, names: [&str; 3], nominal: Speed, get: &Lookup) -> Vec<Claim> {
    let [de, l1, l2] = names;
    let (d, a, b) = (get(de, nominal), get(l1, nominal), get(l2, nominal));
    let faster = "DEFC responds faster than LQR1 and LQR2 on the nominal plant";
    let overshoot = "DEFC overshoots w and q a bit more than the LQRs";
    let mut claims = Vec::new();
    claims.push(match (d, a, b) {
        (Some(d), Some(a), Some(b)) => {
            let (sd, sa, sb) = (d.settling(), a.settling(), b.settling());
            // An LQR that never settles (or is unstable) is slower than a
            // DEFC that does.
            let slower = |t: Option<f64>| {
                matches!((sd, t), (Some(x), Some(y)) if x < y) || (sd.is_some() && t.is_none())
            };
            let unstable = |e: Ended| {
                if matches!(e, Ended::Unstable) {
                    " (unstable)"
                } else {
                    ""
                }
            };
            // Against two loops that never settle the comparison tests
            // nothing: the study shows a front of settling against
            // robustness instead (`pareto`), where it has one.
            let vacuous = matches!((a, b), (Ended::Unstable, Ended::Unstable));
            Claim {
                claim: faster.into(),
                plant: plant.into(),
                criterion: "settling time of the slowest state (Table IV offsets) below both LQRs'"
                    .into(),
                verdict: if vacuous {
                    Verdict::NotTested
                } else {
                    Verdict::of(slower(sa) && slower(sb))
                },
                evidence: format!(
                    "{}slowest settling: {de} {} s{}, {l1} {} s{}, {l2} {} s{}",
                    if vacuous {
                        "both LQRs are unstable, so there is no settling to compare (see the front of settling against robustness); "
                    } else {
                        ""
                    },
                    fmt_opt(sd, 3),
                    unstable(d),
                    fmt_opt(sa, 3),
                    unstable(a),
                    fmt_opt(sb, 3),
                    unstable(b)
                ),
            }
        }
        _ => not_tested(faster, plant),
    });
    let states = (
        d.and_then(Ended::states),
        a.and_then(Ended::states),
        b.and_then(Ended::states),
    );
    claims.push(match states {
        (Some(d), Some(a), Some(b)) => {
            let over = |s: &[StateMetrics]| state(s, "w").and_then(|m| m.overshoot).unwrap_or(0.0);
            let peak_q = |s: &[StateMetrics]| state(s, "q").map_or(0.0, |m| m.peak_abs);
            let ok = over(d) > over(a) && over(d) > over(b) && peak_q(d) > peak_q(a) && peak_q(d) > peak_q(b);
            Claim {
                claim: overshoot.into(),
                plant: plant.into(),
                criterion: "w overshoot and peak |q| of DEFC above both LQRs'".into(),
                verdict: Verdict::of(ok),
                evidence: format!(
                    "w overshoot {de} {:.3}, {l1} {:.3}, {l2} {:.3}; peak |q| {:.3}, {:.3}, {:.3} rad/s",
                    over(d),
                    over(a),
                    over(b),
                    peak_q(d),
                    peak_q(a),
                    peak_q(b)
                ),
            }
        }
        _ => not_tested(overshoot, plant),
    });
    claims
}

/// The claims at the perturbed speeds (the slowest, the fastest, and all).
fn perturbed_claims(
    plant: &str,
    names: [&str; 3],
    perturbed: &[Speed],
    get: &Lookup,
) -> Vec<Claim> {
    let [de, l1, l2] = names;
    let mut claims = Vec::new();
    if let Some(slow) = perturbed
        .iter()
        .copied()
        .min_by(|a, b| a.mps().total_cmp(&b.mps()))
    {
        let plant = format!("{plant}, {slow}");
        let claim = format!("At {slow} LQR1 and LQR2 still show an error at 1 s, DEFC does not");
        let get = |c: &str| get(c, slow).map(Ended::settling);
        claims.push(match (get(de), get(l1), get(l2)) {
            (Some(d), Some(a), Some(b)) => {
                let late = |t: Option<f64>| t.is_none_or(|t| t > 1.0);
                Claim {
                    claim,
                    plant,
                    criterion: format!("slowest state settled by 1 s for {de}, not for either LQR"),
                    verdict: Verdict::of(!late(d) && late(a) && late(b)),
                    evidence: format!(
                        "slowest settling: {de} {} s, {l1} {} s, {l2} {} s",
                        fmt_opt(d, 3),
                        fmt_opt(a, 3),
                        fmt_opt(b, 3)
                    ),
                }
            }
            _ => not_tested(&claim, &plant),
        });
    }
    if let Some(fast) = perturbed
        .iter()
        .copied()
        .max_by(|a, b| a.mps().total_cmp(&b.mps()))
    {
        let plant = format!("{plant}, {fast}");
        let claim = format!("At {fast} LQR2 gives a high pitch rate");
        let get = |c: &str| {
            get(c, fast)
                .and_then(Ended::states)
                .and_then(|s| state(s, "q"))
                .map(|m| m.peak_abs)
        };
        claims.push(match (get(de), get(l1), get(l2)) {
            (Some(d), Some(a), Some(b)) => Claim {
                claim,
                plant,
                criterion: format!("peak |q| of {l2} above {de}'s and {l1}'s"),
                verdict: Verdict::of(b > d && b > a),
                evidence: format!("peak |q|: {de} {d:.3}, {l1} {a:.3}, {l2} {b:.3} rad/s"),
            },
            _ => not_tested(&claim, &plant),
        });
    }
    let speeds: Vec<String> = perturbed.iter().map(|s| s.to_string()).collect();
    let claim = "The DE design stays stable and settles when the speed changes";
    let plant = format!("{plant}, {}", speeds.join(", "));
    let ended: Option<Vec<(Speed, Ended)>> = perturbed
        .iter()
        .map(|s| get(de, *s).map(|e| (*s, e)))
        .collect();
    claims.push(match ended {
        Some(ended) => Claim {
            claim: claim.into(),
            plant,
            criterion: "the run completes and every state settles".into(),
            verdict: Verdict::of(ended.iter().all(|(_, e)| e.settling().is_some())),
            evidence: ended
                .iter()
                .map(|(s, e)| match e {
                    Ended::Completed(_) => {
                        format!("{s}: slowest settling {} s", fmt_opt(e.settling(), 3))
                    }
                    Ended::Unstable => format!("{s}: unstable"),
                })
                .collect::<Vec<_>>()
                .join("; "),
        },
        None => not_tested(claim, &plant),
    });
    claims
}

fn not_tested(claim: &str, plant: &str) -> Claim {
    Claim {
        claim: claim.into(),
        plant: plant.into(),
        criterion: "needs the runs on this plant".into(),
        verdict: Verdict::NotTested,
        evidence: "a run this claim needs did not complete (see the runs table)".into(),
    }
}
