//! What switches on and off during a run: gusts (body-axis wind steps),
//! doublets on a controller input, the cruise-speed transition, and actuator
//! saturation; each switch is a [`RunEvent`] for the recorder.

use super::lockstep::{rec, RunError};
use super::plant::Plant;
use super::record::{Recorder, RunEvent};
use crate::model::Signal;
use crate::units::Quantity;
use crate::units::Speed;

/// A disturbance; quantities are converted to the target signal's unit
/// when the run binds them.
#[derive(Debug, Clone, PartialEq)]
pub enum Disturbance {
    /// Body-axis wind step (m/s) from `at_s`, for `duration_s` or to the end.
    Gust {
        at_s: f64,
        duration_s: Option<f64>,
        u_mps: f64,
        w_mps: f64,
    },
    /// `+amplitude` on `input` during `[start, start + h)`, `−amplitude`
    /// during `[start + h, start + 2h)`.
    Doublet {
        input: String,
        amplitude: Quantity,
        start_s: f64,
        half_period_s: f64,
    },
}

/// A cruise-speed change: linear ramp of the commanded speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub from: Speed,
    pub to: Speed,
    pub start_s: f64,
    pub duration_s: f64,
}

impl Transition {
    /// The commanded speed (m/s) at time `t_s`.
    pub fn speed_mps(&self, t_s: f64) -> f64 {
        let frac = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        self.from.mps() + frac * (self.to.mps() - self.from.mps())
    }
}

/// A doublet bound to a controller input's index and unit.
struct Doublet {
    input: usize,
    name: String,
    amplitude: f64,
    start_s: f64,
    half_period_s: f64,
}

impl Doublet {
    fn value(&self, t_s: f64) -> f64 {
        let tau = t_s - self.start_s;
        if tau < 0.0 || tau >= 2.0 * self.half_period_s {
            0.0
        } else if tau < self.half_period_s {
            self.amplitude
        } else {
            -self.amplitude
        }
    }
}

/// Binds the doublets among `disturbances` to the controller's `inputs`.
fn bind_doublets(
    disturbances: &[Disturbance],
    inputs: &[Signal],
) -> Result<Vec<Doublet>, RunError> {
    disturbances
        .iter()
        .filter_map(|d| match d {
            Disturbance::Doublet {
                input,
                amplitude,
                start_s,
                half_period_s,
            } => Some((input, amplitude, *start_s, *half_period_s)),
            Disturbance::Gust { .. } => None,
        })
        .map(|(name, amp, start_s, half_period_s)| {
            let err = || RunError::DoubletInput { name: name.clone() };
            let input = inputs
                .iter()
                .position(|s| &s.name == name)
                .ok_or_else(err)?;
            let amplitude = amp.in_unit(inputs[input].unit).ok_or_else(err)?;
            Ok(Doublet {
                input,
                name: name.clone(),
                amplitude,
                start_s,
                half_period_s,
            })
        })
        .collect()
}

/// Wind in effect at `t_s`: the sum of the gusts active then.
fn wind_at(disturbances: &[Disturbance], t_s: f64) -> [f64; 2] {
    disturbances.iter().fold([0.0, 0.0], |[u, w], d| match d {
        Disturbance::Gust {
            at_s,
            duration_s,
            u_mps,
            w_mps,
        } if t_s >= *at_s && duration_s.is_none_or(|dur| t_s < at_s + dur) => {
            [u + u_mps, w + w_mps]
        }
        _ => [u, w],
    })
}

/// What switches on and off during a run, and the events it raises.
pub(super) struct Events {
    disturbances: Vec<Disturbance>,
    transition: Option<Transition>,
    doublets: Vec<Doublet>,
    /// The body wind in effect (m/s).
    pub(super) wind: [f64; 2],
    doublet_on: Vec<bool>,
    transition_phase: u8,
    saturated: Vec<bool>,
    input_offsets: Vec<f64>,
}

impl Events {
    /// The disturbances and transition of a run whose law drives `inputs`
    /// through `commands` plant command fields.
    pub(super) fn new(
        disturbances: &[Disturbance],
        transition: Option<&Transition>,
        inputs: &[Signal],
        commands: usize,
    ) -> Result<Self, RunError> {
        let doublets = bind_doublets(disturbances, inputs)?;
        Ok(Events {
            disturbances: disturbances.to_vec(),
            transition: transition.cloned(),
            wind: [0.0, 0.0],
            doublet_on: vec![false; doublets.len()],
            doublets,
            transition_phase: 0,
            saturated: vec![false; commands],
            input_offsets: vec![0.0; inputs.len()],
        })
    }

    /// Applies the wind due at `t_s`, reports transition phases, and returns
    /// the doublet offsets per controller input.
    pub(super) fn before_law(
        &mut self,
        t_s: f64,
        plant: &mut dyn Plant,
        recorder: &mut dyn Recorder,
    ) -> Result<&[f64], RunError> {
        let wind = wind_at(&self.disturbances, t_s);
        if wind != self.wind {
            self.wind = wind;
            plant.set_wind_body(wind[0], wind[1])?;
            rec(recorder.event(&RunEvent::WindChanged {
                t_s,
                u_mps: wind[0],
                w_mps: wind[1],
            }))?;
        }
        if let Some(tr) = &self.transition {
            let phase = u8::from(t_s >= tr.start_s) + u8::from(t_s >= tr.start_s + tr.duration_s);
            while self.transition_phase < phase {
                self.transition_phase += 1;
                rec(recorder.event(&if self.transition_phase == 1 {
                    RunEvent::TransitionStarted {
                        t_s,
                        to_mps: tr.to.mps(),
                    }
                } else {
                    RunEvent::TransitionEnded { t_s }
                }))?;
            }
        }
        self.input_offsets.fill(0.0);
        for (d, on) in self.doublets.iter().zip(self.doublet_on.iter_mut()) {
            let v = d.value(t_s);
            self.input_offsets[d.input] += v;
            if (v != 0.0) != *on {
                *on = v != 0.0;
                let input = d.name.clone();
                rec(recorder.event(&if *on {
                    RunEvent::DoubletStarted { t_s, input }
                } else {
                    RunEvent::DoubletEnded { t_s, input }
                }))?;
            }
        }
        Ok(&self.input_offsets)
    }

    /// The doublet offsets per controller input of the last
    /// [`Events::before_law`].
    pub(super) fn input_offsets(&self) -> &[f64] {
        &self.input_offsets
    }

    /// Reports saturation starting and ending per command field.
    pub(super) fn after_law(
        &mut self,
        t_s: f64,
        saturated: &[bool],
        command_fields: &[String],
        recorder: &mut dyn Recorder,
    ) -> Result<(), RunError> {
        for ((field, now), before) in command_fields
            .iter()
            .zip(saturated)
            .zip(self.saturated.iter_mut())
        {
            if now != before {
                *before = *now;
                let field = field.clone();
                rec(recorder.event(&if *now {
                    RunEvent::SaturationStarted { t_s, field }
                } else {
                    RunEvent::SaturationEnded { t_s, field }
                }))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gusts_add_up_and_end_after_their_duration() {
        let d = vec![
            Disturbance::Gust {
                at_s: 1.0,
                duration_s: Some(1.0),
                u_mps: 1.0,
                w_mps: 0.0,
            },
            Disturbance::Gust {
                at_s: 1.5,
                duration_s: None,
                u_mps: 0.5,
                w_mps: -1.0,
            },
        ];
        assert_eq!(wind_at(&d, 0.5), [0.0, 0.0]);
        assert_eq!(wind_at(&d, 1.0), [1.0, 0.0]);
        assert_eq!(wind_at(&d, 1.7), [1.5, -1.0]);
        assert_eq!(wind_at(&d, 2.0), [0.5, -1.0]);
    }

    #[test]
    fn transition_ramps_between_speeds() {
        let t = Transition {
            from: "4 mph".parse().unwrap(),
            to: "16 mph".parse().unwrap(),
            start_s: 1.0,
            duration_s: 6.0,
        };
        assert_eq!(t.speed_mps(0.0), 4.0 * 0.44704);
        // Half-way: 10 mph.
        assert!((t.speed_mps(4.0) - 10.0 * 0.44704).abs() < 1e-12);
        assert_eq!(t.speed_mps(100.0), 16.0 * 0.44704);
    }
}
