//! The state-feedback control law `u = u_trim(V) − K(V) (x − x_trim(V))`
//! with actuator limits, written onto the plant's command fields.
//!
//! - The controller is either fixed gains with their trim, or a gain
//!   schedule. With a schedule, the gain follows the *measured* airspeed
//!   (the schedule variable, read as [`AirspeedSource`] says) and the trim
//!   point follows the *reference* speed the caller passes (the commanded
//!   cruise speed during a transition): the reference says where the
//!   aircraft should be, the measurement says which linearization it is at.
//! - Model inputs are written to plant command fields through the
//!   [`FieldMap`] (by name, with unit conversion, no sign change); plant
//!   commands the model does not drive (the lateral/directional ones on
//!   JSBSim) must be *held*: at their trim value, or by an optional
//!   stabilizer `u_lat = u_lat_trim − K_lat (x_lat − x_lat_trim)` on named
//!   plant state fields (e.g. `v_mps p_radps r_radps phi_rad psi_rad`).
//! - Limits are per plant command field, in that field's unit; a command
//!   outside is clipped and flagged as saturated for that frame.
//! - Integral action: a controller state `int_<x>` is the law's own
//!   integrator of `x`'s error ([`crate::sim::integrator`]: forward Euler
//!   at the frame, clamping anti-windup), not a plant field. The law is
//!   therefore stateful: [`ControlLaw::compute`] advances the integrators,
//!   [`ControlLaw::reset`] zeroes them for a new run.

use crate::model::Signal;
use crate::sim::fields::{parse_field, AirspeedSource, FieldError, FieldMap};
use crate::sim::integrator::{IntegratorError, Integrators, Saturation};
use crate::sim::schedule::{GainPoint, GainSchedule};
use crate::units::{Quantity, UnitError};
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Errors from assembling a control law against a plant.
#[derive(Debug, Error)]
pub enum LawError {
    #[error(transparent)]
    Field(#[from] FieldError),
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    #[error("controller has {found} {what}, the signal list has {expected}")]
    Shape {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("plant command field `{0}` is neither driven by the model nor held")]
    Undriven(String),
    #[error("plant command field `{0}` is both driven by the model and held")]
    DrivenTwice(String),
    #[error("no plant {kind} field `{name}` (plant has: {available})")]
    UnknownField {
        kind: &'static str,
        name: String,
        available: String,
    },
    #[error("a gain schedule needs the measured airspeed, but the plant has no airspeed or body-velocity field (plant has: {0})")]
    NoAirspeed(String),
    #[error("lateral stabilizer gain is {rows}×{cols} with {trims} trims and {wraps} wrap entries, expected {held}×{states} (held commands × lateral states) and {states} of each")]
    StabilizerShape {
        rows: usize,
        cols: usize,
        trims: usize,
        wraps: usize,
        held: usize,
        states: usize,
    },
    #[error("limit for `{name}`: {source}")]
    LimitValue { name: String, source: UnitError },
    #[error("limit for `{name}`: lower {lo} is not below upper {hi}")]
    LimitOrder { name: String, lo: f64, hi: f64 },
    #[error("limit for `{name}`: no plant command field is called `{name}_<unit>` (plant has: {available})")]
    LimitField { name: String, available: String },
}

/// Where the gains come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Controller {
    /// One gain and its trim (a design at one speed, the paper's gains).
    Fixed(GainPoint),
    /// Gains and trim interpolated on airspeed.
    Schedule(GainSchedule),
}

impl Controller {
    /// The gain at `gain_speed_mps` with the trim at `trim_speed_mps`.
    pub fn at(&self, gain_speed_mps: f64, trim_speed_mps: f64) -> GainPoint {
        match self {
            Controller::Fixed(g) => g.clone(),
            Controller::Schedule(s) => {
                let trim = s.at(trim_speed_mps);
                GainPoint {
                    k: s.at(gain_speed_mps).k,
                    ..trim
                }
            }
        }
    }

    /// The same controller with input loop `input`'s gain row scaled by
    /// `g` at every speed (a gain-margin trial); `None` when there is no
    /// such input.
    pub fn with_loop_gain(&self, input: usize, g: f64) -> Option<Controller> {
        let scale = |p: &GainPoint| {
            let mut p = p.clone();
            p.k.row_mut(input).scale_mut(g);
            p
        };
        if input >= self.shape().0 {
            return None;
        }
        Some(match self {
            Controller::Fixed(p) => Controller::Fixed(scale(p)),
            Controller::Schedule(s) => {
                let points = s
                    .points()
                    .iter()
                    .map(|pt| crate::sim::schedule::SchedulePoint {
                        gains: scale(&pt.gains),
                        ..pt.clone()
                    })
                    .collect();
                // Scaling a row keeps every check of the schedule (shapes,
                // speeds, finiteness for a finite g).
                Controller::Schedule(
                    GainSchedule::new(
                        s.name().to_string(),
                        s.states().to_vec(),
                        s.inputs().to_vec(),
                        points,
                        s.notes().map(str::to_string),
                    )
                    .ok()?,
                )
            }
        })
    }

    fn shape(&self) -> (usize, usize) {
        match self {
            Controller::Fixed(g) => g.k.shape(),
            Controller::Schedule(s) => (s.inputs().len(), s.states().len()),
        }
    }
}

/// A plant command the model does not drive, held at `trim` (field units).
#[derive(Debug, Clone, PartialEq)]
pub struct HeldCommand {
    pub field: String,
    pub trim: f64,
}

/// Optional feedback on the held commands from lateral plant states.
#[derive(Debug, Clone, PartialEq)]
pub struct LateralStabilizer {
    /// Plant state field names, e.g. `["v_mps", "p_radps", "r_radps", "phi_rad"]`.
    pub states: Vec<String>,
    /// Their trim values, in field units.
    pub x_trim: Vec<f64>,
    /// held.len() × states.len(), field units.
    pub k: DMatrix<f64>,
    /// Per state: the period of an angle whose deviation is wrapped to
    /// (−period/2, period/2] (the heading, 2π in rad), in field units;
    /// None for the others.
    pub wrap: Vec<Option<f64>>,
}

impl LateralStabilizer {
    /// The deviation of state `c` from its trim, wrapped when it is an
    /// angle that goes round.
    fn deviation(&self, c: usize, x: f64) -> f64 {
        let d = x - self.x_trim[c];
        match self.wrap[c] {
            Some(period) => d - period * (d / period).round(),
            None => d,
        }
    }
}

/// Lower and upper limit of one plant command field, in its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorLimit {
    pub field: String,
    pub lo: f64,
    pub hi: f64,
}

impl ActuatorLimit {
    /// Reads `lo`/`hi` texts with units (`"-12.5 deg"`) for the command
    /// whose field is `<name>_<unit>` among `command_fields`, converted to
    /// that field's unit.
    pub fn parse(
        name: &str,
        lo: &str,
        hi: &str,
        command_fields: &[String],
    ) -> Result<Self, LawError> {
        let (field, unit) = command_fields
            .iter()
            .find_map(|f| {
                parse_field(f)
                    .filter(|(base, _)| *base == name)
                    .map(|(_, u)| (f.clone(), u))
            })
            .ok_or_else(|| LawError::LimitField {
                name: name.to_string(),
                available: command_fields.join(", "),
            })?;
        let value = |t: &str| {
            Quantity::parse_in(t, unit).map_err(|source| LawError::LimitValue {
                name: name.to_string(),
                source,
            })
        };
        let (lo, hi) = (value(lo)?, value(hi)?);
        if lo >= hi {
            return Err(LawError::LimitOrder {
                name: name.to_string(),
                lo,
                hi,
            });
        }
        Ok(ActuatorLimit { field, lo, hi })
    }
}

/// Everything that defines the law, in names; [`ControlLaw::new`] binds it
/// to a plant's fields.
#[derive(Debug, Clone, PartialEq)]
pub struct LawSpec {
    /// The controller's state and input signals (columns and rows of `K`).
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub controller: Controller,
    pub held: Vec<HeldCommand>,
    pub stabilizer: Option<LateralStabilizer>,
    pub limits: Vec<ActuatorLimit>,
}

/// The state feedback of one frame, in model units, before it is written
/// onto the plant's command fields: what the log's `/controller` shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Feedback {
    /// The gain and trim in effect (the fixed ones, or the schedule's at
    /// the frame's speeds).
    pub point: GainPoint,
    /// `x − x_trim` as the gain saw it (an integrator's entry is its value).
    pub x_dev: DVector<f64>,
    /// `−K x_dev`: the feedback alone, without `u_trim` and doublets.
    pub u_feedback: DVector<f64>,
    /// The schedule variable used for the gain (m/s; NaN when the plant has
    /// no airspeed and the gains are fixed).
    pub gain_speed_mps: f64,
}

/// What the law commands in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LawOutput {
    /// One per plant command field, after limits.
    pub commands: Vec<f64>,
    /// One per plant command field: clipped this frame.
    pub saturated: Vec<bool>,
    /// The model inputs actually applied (after limits), model units.
    pub u_applied: DVector<f64>,
    /// The feedback the commands were made of.
    pub feedback: Feedback,
}

/// A control law bound to a plant's state and command fields.
#[derive(Debug, Clone)]
pub struct ControlLaw {
    spec: LawSpec,
    state_map: FieldMap,
    input_map: FieldMap,
    airspeed: Option<AirspeedSource>,
    held_fields: Vec<usize>,
    stabilizer_fields: Vec<usize>,
    /// Per command field: (lo, hi), infinite when unlimited.
    bounds: Vec<(f64, f64)>,
    n_commands: usize,
    /// The controller states that are the law's own (integral action).
    integrators: Integrators,
}

fn index_of(kind: &'static str, name: &str, fields: &[String]) -> Result<usize, LawError> {
    fields
        .iter()
        .position(|f| f == name)
        .ok_or_else(|| LawError::UnknownField {
            kind,
            name: name.to_string(),
            available: fields.join(", "),
        })
}

impl ControlLaw {
    /// Binds `spec` to the plant's fields, checking that every model signal
    /// has a field, every command field is driven exactly once, and the
    /// shapes agree.
    pub fn new(
        spec: LawSpec,
        state_fields: &[String],
        command_fields: &[String],
    ) -> Result<Self, LawError> {
        let (m, n) = spec.controller.shape();
        if n != spec.states.len() {
            return Err(LawError::Shape {
                what: "gain columns (states)",
                found: n,
                expected: spec.states.len(),
            });
        }
        if m != spec.inputs.len() {
            return Err(LawError::Shape {
                what: "gain rows (inputs)",
                found: m,
                expected: spec.inputs.len(),
            });
        }
        if let Controller::Fixed(g) = &spec.controller {
            if g.x_trim.len() != n || g.u_trim.len() != m {
                return Err(LawError::Shape {
                    what: "trim entries",
                    found: g.x_trim.len() + g.u_trim.len(),
                    expected: n + m,
                });
            }
        }
        let integrators = Integrators::new(&spec.states)?;
        let state_map = FieldMap::new("state", integrators.plant_states(), state_fields)?;
        let input_map = FieldMap::new("input", &spec.inputs, command_fields)?;
        let airspeed = AirspeedSource::find(state_fields);
        if matches!(spec.controller, Controller::Schedule(_)) && airspeed.is_none() {
            return Err(LawError::NoAirspeed(state_fields.join(", ")));
        }
        let held_fields = spec
            .held
            .iter()
            .map(|h| index_of("command", &h.field, command_fields))
            .collect::<Result<Vec<_>, _>>()?;
        let mut driven = vec![0usize; command_fields.len()];
        for i in input_map
            .links
            .iter()
            .map(|l| l.field)
            .chain(held_fields.iter().copied())
        {
            driven[i] += 1;
        }
        if let Some(i) = driven.iter().position(|&c| c == 0) {
            return Err(LawError::Undriven(command_fields[i].clone()));
        }
        if let Some(i) = driven.iter().position(|&c| c > 1) {
            return Err(LawError::DrivenTwice(command_fields[i].clone()));
        }
        let stabilizer_fields = match &spec.stabilizer {
            None => vec![],
            Some(s) => {
                if s.k.shape() != (held_fields.len(), s.states.len())
                    || s.x_trim.len() != s.states.len()
                    || s.wrap.len() != s.states.len()
                {
                    return Err(LawError::StabilizerShape {
                        rows: s.k.nrows(),
                        cols: s.k.ncols(),
                        trims: s.x_trim.len(),
                        wraps: s.wrap.len(),
                        held: held_fields.len(),
                        states: s.states.len(),
                    });
                }
                s.states
                    .iter()
                    .map(|f| index_of("state", f, state_fields))
                    .collect::<Result<Vec<_>, _>>()?
            }
        };
        let mut bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); command_fields.len()];
        for l in &spec.limits {
            bounds[index_of("command", &l.field, command_fields)?] = (l.lo, l.hi);
        }
        Ok(ControlLaw {
            spec,
            state_map,
            input_map,
            airspeed,
            held_fields,
            stabilizer_fields,
            bounds,
            n_commands: command_fields.len(),
            integrators,
        })
    }

    /// Zeroes the integrators: the law as at the start of a run.
    pub fn reset(&mut self) {
        self.integrators.reset();
    }

    /// The law's state from plant state field values: the plant states in
    /// model units with the integrators' values.
    fn state(&self, measured: &[f64]) -> DVector<f64> {
        self.integrators.state(&self.state_map.to_model(measured))
    }

    pub fn spec(&self) -> &LawSpec {
        &self.spec
    }

    /// Per plant command field: its command field name and `(lo, hi)`
    /// limits (infinite when unlimited).
    pub fn limits(&self, command_fields: &[String]) -> Vec<(String, f64, f64)> {
        command_fields
            .iter()
            .zip(&self.bounds)
            .map(|(f, (lo, hi))| (f.clone(), *lo, *hi))
            .collect()
    }

    pub fn state_map(&self) -> &FieldMap {
        &self.state_map
    }

    pub fn input_map(&self) -> &FieldMap {
        &self.input_map
    }

    /// The measured airspeed (m/s) from plant state fields, when the plant
    /// has one.
    pub fn airspeed_mps(&self, measured: &[f64]) -> Option<f64> {
        self.airspeed.as_ref().map(|a| a.airspeed_mps(measured))
    }

    /// `x − x_trim(reference)` of a plant state, model units: the error the
    /// run's metrics judge (the true state, not the measurement).
    pub fn deviation(&self, state: &[f64], trim_speed_mps: f64) -> DVector<f64> {
        let x_trim = self
            .spec
            .controller
            .at(trim_speed_mps, trim_speed_mps)
            .x_trim;
        self.state(state) - x_trim
    }

    /// The commands at zero error: trim inputs at `trim_speed_mps` and held
    /// commands at their trim (before limits).
    pub fn trim_commands(&self, trim_speed_mps: f64) -> Vec<f64> {
        let g = self.spec.controller.at(trim_speed_mps, trim_speed_mps);
        let mut commands = vec![0.0; self.n_commands];
        self.input_map
            .write_fields(g.u_trim.as_slice(), &mut commands);
        for (&field, h) in self.held_fields.iter().zip(&self.spec.held) {
            commands[field] = h.trim;
        }
        commands
    }

    /// The commands for one frame of `dt_s`. `measured` are plant state
    /// field values, `trim_speed_mps` the reference speed, `input_offsets`
    /// per model input (model units; doublets) added before the limits.
    /// The integrators then advance by the frame.
    pub fn compute(
        &mut self,
        measured: &[f64],
        trim_speed_mps: f64,
        input_offsets: &[f64],
        dt_s: f64,
    ) -> LawOutput {
        let feedback = self.feedback(measured, trim_speed_mps);
        let mut u = &feedback.point.u_trim + &feedback.u_feedback;
        for (ui, off) in u.iter_mut().zip(input_offsets) {
            *ui += off;
        }
        let mut commands = vec![0.0; self.n_commands];
        self.input_map.write_fields(u.as_slice(), &mut commands);
        for (j, (&field, h)) in self.held_fields.iter().zip(&self.spec.held).enumerate() {
            let feedback = match &self.spec.stabilizer {
                None => 0.0,
                Some(s) => self
                    .stabilizer_fields
                    .iter()
                    .enumerate()
                    .map(|(c, &f)| s.k[(j, c)] * s.deviation(c, measured[f]))
                    .sum(),
            };
            commands[field] = h.trim - feedback;
        }
        let mut saturated = vec![false; self.n_commands];
        for ((c, sat), (lo, hi)) in commands
            .iter_mut()
            .zip(saturated.iter_mut())
            .zip(&self.bounds)
        {
            let clipped = c.clamp(*lo, *hi);
            // A NaN command (from a NaN measurement) is left as NaN so the
            // runner's divergence check stops the run with that reason.
            *sat = clipped != *c && !c.is_nan();
            *c = clipped;
        }
        let u_applied = DVector::from_vec(self.input_map.to_model(&commands));
        if !self.integrators.is_empty() {
            let inputs: Vec<Saturation> = self
                .input_map
                .links
                .iter()
                .map(|l| {
                    match (
                        saturated[l.field],
                        commands[l.field] >= self.bounds[l.field].1,
                    ) {
                        (false, _) => Saturation::Free,
                        (true, true) => Saturation::Upper,
                        (true, false) => Saturation::Lower,
                    }
                })
                .collect();
            self.integrators
                .step(&feedback.x_dev, &feedback.point.k, &inputs, dt_s);
        }
        LawOutput {
            commands,
            saturated,
            u_applied,
            feedback,
        }
    }

    /// The state feedback for plant state field values `measured` at the
    /// reference speed `trim_speed_mps` (the gain at the measured airspeed).
    pub fn feedback(&self, measured: &[f64], trim_speed_mps: f64) -> Feedback {
        let gain_speed_mps = self.airspeed_mps(measured).unwrap_or(f64::NAN);
        let point = self.spec.controller.at(gain_speed_mps, trim_speed_mps);
        let x_dev = self.state(measured) - &point.x_trim;
        let u_feedback = -(&point.k * &x_dev);
        Feedback {
            point,
            x_dev,
            u_feedback,
            gain_speed_mps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sig;
    use crate::model::OperatingPoint;
    use crate::sim::schedule::SchedulePoint;
    use crate::units::SpeedUnit;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// A 2-state, 1-input law with K = [2, 1], x_trim = [5, 0], u_trim = [0.1].
    fn spec() -> LawSpec {
        LawSpec {
            states: vec![sig("u", "m/s"), sig("theta", "rad")],
            inputs: vec![sig("delta_lon", "rad")],
            controller: Controller::Fixed(GainPoint {
                k: DMatrix::from_row_slice(1, 2, &[2.0, 1.0]),
                x_trim: DVector::from_column_slice(&[5.0, 0.0]),
                u_trim: DVector::from_column_slice(&[0.1]),
            }),
            held: vec![HeldCommand {
                field: "delta_lat_rad".into(),
                trim: 0.02,
            }],
            stabilizer: None,
            limits: vec![],
        }
    }

    const TOL: f64 = 1e-12;

    #[test]
    fn computes_the_law_through_the_field_map() {
        let states = names(&["u_mps", "theta_deg", "phi_rad"]);
        let cmds = names(&["delta_lat_rad", "delta_lon_deg"]);
        let mut law = ControlLaw::new(spec(), &states, &cmds).unwrap();
        // u = 5.1 m/s, theta = 0.5 deg: u = 0.1 - (2·0.1 + 1·0.5π/180) rad.
        let theta_rad = 0.5f64.to_radians();
        let out = law.compute(&[5.1, 0.5, 0.0], 0.0, &[0.0], 0.01);
        let expect_rad = 0.1 - (2.0 * 0.1 + theta_rad);
        assert!((out.commands[1] - expect_rad.to_degrees()).abs() < 1e-9);
        assert!((out.u_applied[0] - expect_rad).abs() < TOL);
        assert_eq!(out.commands[0], 0.02);
        assert_eq!(out.saturated, vec![false, false]);
        // At trim the law commands its trim: 0.1 rad on delta_lon, in deg.
        let trim = law.trim_commands(0.0);
        assert_eq!(trim[0], 0.02);
        assert!((trim[1] - 0.1f64.to_degrees()).abs() < 1e-12);
        let at_trim = law.compute(&[5.0, 0.0, 0.0], 0.0, &[0.0], 0.01);
        assert_eq!(at_trim.commands, trim);
    }

    #[test]
    fn limits_clip_and_flag() {
        let states = names(&["u_mps", "theta_rad"]);
        let cmds = names(&["delta_lat_rad", "delta_lon_rad"]);
        let mut s = spec();
        s.limits
            .push(ActuatorLimit::parse("delta_lon", "-8 deg", "8 deg", &cmds).unwrap());
        let mut law = ControlLaw::new(s, &states, &cmds).unwrap();
        // x_dev = [1, 0] → u = 0.1 − 2 = −1.9 rad, clipped to −8°.
        let out = law.compute(&[6.0, 0.0], 0.0, &[0.0], 0.01);
        assert!((out.commands[1] + 8f64.to_radians()).abs() < TOL);
        assert_eq!(out.saturated, vec![false, true]);
        assert!((out.u_applied[0] + 8f64.to_radians()).abs() < TOL);
        assert!(ActuatorLimit::parse("delta_lon", "1 deg", "-1 deg", &cmds).is_err());
        assert!(ActuatorLimit::parse("delta_lon", "1 m/s", "2 m/s", &cmds).is_err());
        assert!(ActuatorLimit::parse("delta_ped", "-1 deg", "1 deg", &cmds).is_err());
    }

    /// An `int_u` state is the law's own: it integrates the u error frame
    /// by frame (reported in `x_dev` before the frame's update), holds while
    /// the command it drives sits at a limit it would push further into,
    /// unwinds when the error turns, and starts again from 0 after a reset.
    #[test]
    fn the_integrator_integrates_clamps_at_a_limit_and_resets() {
        let states = names(&["u_mps", "theta_rad"]);
        let cmds = names(&["delta_lat_rad", "delta_lon_rad"]);
        let mut s = spec();
        s.states.push(sig("int_u", "m"));
        // Integral feedback only: delta_lon = −1 rad/m · int_u.
        s.controller = Controller::Fixed(GainPoint {
            k: DMatrix::from_row_slice(1, 3, &[0.0, 0.0, 1.0]),
            x_trim: DVector::from_column_slice(&[5.0, 0.0, 0.0]),
            u_trim: DVector::from_column_slice(&[0.0]),
        });
        s.limits
            .push(ActuatorLimit::parse("delta_lon", "-0.15 rad", "0.15 rad", &cmds).unwrap());
        let mut law = ControlLaw::new(s, &states, &cmds).unwrap();
        let dt_s = 0.1;
        // u 1 m/s above trim: int_u grows 0.1 m a frame until the command
        // (−int_u) is clipped at −0.15 rad, then holds at 0.2 m.
        let ints: Vec<f64> = (0..5)
            .map(|_| law.compute(&[6.0, 0.0], 0.0, &[0.0], dt_s).feedback.x_dev[2])
            .collect();
        for (got, want) in ints.iter().zip([0.0, 0.1, 0.2, 0.2, 0.2]) {
            assert!((got - want).abs() < TOL, "{ints:?}");
        }
        // The error turns: integrating lowers int_u, which unwinds the
        // saturation, so it integrates again.
        law.compute(&[4.0, 0.0], 0.0, &[0.0], dt_s);
        let after = law.feedback(&[4.0, 0.0], 0.0).x_dev[2];
        assert!((after - 0.1).abs() < TOL, "{after}");
        law.reset();
        assert_eq!(law.feedback(&[6.0, 0.0], 0.0).x_dev[2], 0.0);
        // An integrator of a state the controller lacks cannot be provided.
        let mut bad = spec();
        bad.states[1] = sig("int_w", "m");
        assert!(matches!(
            ControlLaw::new(bad, &states, &cmds),
            Err(LawError::Integrator(_))
        ));
    }

    #[test]
    fn stabilizer_feeds_back_lateral_states() {
        let states = names(&["u_mps", "theta_rad", "phi_rad"]);
        let cmds = names(&["delta_lat_rad", "delta_lon_rad"]);
        let mut s = spec();
        s.stabilizer = Some(LateralStabilizer {
            states: vec!["phi_rad".into()],
            x_trim: vec![0.01],
            k: DMatrix::from_element(1, 1, 0.5),
            wrap: vec![None],
        });
        let mut law = ControlLaw::new(s, &states, &cmds).unwrap();
        let out = law.compute(&[5.0, 0.0, 0.11], 0.0, &[0.0], 0.01);
        // 0.02 − 0.5 · (0.11 − 0.01) = −0.03.
        assert!((out.commands[0] + 0.03).abs() < TOL);
    }

    #[test]
    fn a_heading_deviation_is_wrapped_the_short_way_round() {
        let states = names(&["u_mps", "theta_rad", "psi_deg"]);
        let cmds = names(&["delta_lat_rad", "delta_lon_rad"]);
        let mut s = spec();
        s.stabilizer = Some(LateralStabilizer {
            states: vec!["psi_deg".into()],
            x_trim: vec![179.0],
            k: DMatrix::from_element(1, 1, 0.01),
            wrap: vec![Some(360.0)],
        });
        let mut law = ControlLaw::new(s, &states, &cmds).unwrap();
        // 179° → −179° is 2° of heading, not −358°; and the other way.
        for (psi_deg, deviation_deg) in [(-179.0, 2.0), (177.0, -2.0), (539.0, 0.0)] {
            let out = law.compute(&[5.0, 0.0, psi_deg], 0.0, &[0.0], 0.01);
            let expected = 0.02 - 0.01 * deviation_deg;
            assert!(
                (out.commands[0] - expected).abs() < TOL,
                "psi {psi_deg}: {} vs {expected}",
                out.commands[0]
            );
        }
        // A wrap list of the wrong length is refused like a wrong gain.
        let mut s = spec();
        s.stabilizer = Some(LateralStabilizer {
            states: vec!["psi_deg".into()],
            x_trim: vec![0.0],
            k: DMatrix::from_element(1, 1, 0.01),
            wrap: vec![],
        });
        assert!(matches!(
            ControlLaw::new(s, &states, &cmds),
            Err(LawError::StabilizerShape { .. })
        ));
    }

    #[test]
    fn every_command_is_driven_exactly_once() {
        let states = names(&["u_mps", "theta_rad"]);
        let e = ControlLaw::new(
            spec(),
            &states,
            &names(&["delta_lat_rad", "delta_lon_rad", "delta_ped_rad"]),
        )
        .unwrap_err();
        assert!(
            matches!(e, LawError::Undriven(ref f) if f == "delta_ped_rad"),
            "{e}"
        );
        let mut s = spec();
        s.held.push(HeldCommand {
            field: "delta_lon_rad".into(),
            trim: 0.0,
        });
        let e =
            ControlLaw::new(s, &states, &names(&["delta_lat_rad", "delta_lon_rad"])).unwrap_err();
        assert!(matches!(e, LawError::DrivenTwice(_)), "{e}");
    }

    #[test]
    fn schedule_gains_follow_airspeed_and_trim_follows_the_reference() {
        let point = |mph: f64, k: f64| SchedulePoint {
            operating_point: OperatingPoint {
                speed: mph,
                unit: SpeedUnit::MilesPerHour,
                altitude_m: None,
            },
            gains: GainPoint {
                k: DMatrix::from_row_slice(1, 2, &[k, 0.0]),
                x_trim: DVector::from_column_slice(&[mph * 0.44704, 0.0]),
                u_trim: DVector::from_column_slice(&[0.0]),
            },
            r_c: 1.0,
            poles: vec![],
            model: "m.json".into(),
        };
        let sched = GainSchedule::new(
            "s".into(),
            vec![sig("u", "m/s"), sig("theta", "rad")],
            vec![sig("delta_lon", "rad")],
            vec![point(4.0, 1.0), point(16.0, 3.0)],
            None,
        )
        .unwrap();
        let mut s = spec();
        s.controller = Controller::Schedule(sched);
        s.held.clear();
        let mut law = ControlLaw::new(
            s,
            &names(&["u_mps", "theta_rad"]),
            &names(&["delta_lon_rad"]),
        )
        .unwrap();
        // Flying at 10 mph (gain 2, midway) with the reference at 16 mph
        // (trim u = 7.15264 m/s): u = −2 (4.4704 − 7.15264).
        let out = law.compute(&[4.4704, 0.0], 16.0 * 0.44704, &[0.0], 0.01);
        assert!((out.feedback.gain_speed_mps - 4.4704).abs() < TOL);
        assert!((out.commands[0] - (-2.0 * (4.4704 - 7.15264))).abs() < 1e-9);
        assert!(ControlLaw::new(
            law.spec().clone(),
            &names(&["theta_rad", "u_deg"]),
            &names(&["delta_lon_rad"])
        )
        .is_err());
    }
}
