//! A [`Plant`] with extra input delay: each delayed command reaches the
//! inner plant a fixed number of frames after it was sent, the trim
//! commands filling the line before the first one arrives; the other
//! commands pass through in their own frame. Delay-margin trials fly
//! through it with the controller's commands delayed (the loop whose
//! margin is measured made slower by whole frames), the held and
//! stabilizer commands not: the predicted margin's loop has only the
//! controller's inputs ([`crate::control::margins`]).

use crate::sim::runner::{Plant, PlantError};
use std::collections::VecDeque;

/// `inner` with `frames` more frames of input delay.
pub struct DelayedPlant<'a> {
    inner: &'a mut dyn Plant,
    frames: usize,
    trim: Vec<f64>,
    /// Per command field: whether it is delayed.
    delayed: Vec<bool>,
    line: VecDeque<Vec<f64>>,
}

impl<'a> DelayedPlant<'a> {
    /// `trim` (per command field) is what the plant gets until the first
    /// delayed command arrives; `delayed` (per command field) says which
    /// fields are delayed (a shorter mask leaves the rest undelayed).
    pub fn new(
        inner: &'a mut dyn Plant,
        frames: usize,
        trim: Vec<f64>,
        delayed: Vec<bool>,
    ) -> Self {
        DelayedPlant {
            inner,
            frames,
            trim,
            delayed,
            line: VecDeque::with_capacity(frames + 1),
        }
    }
}

impl Plant for DelayedPlant<'_> {
    fn state_fields(&self) -> &[String] {
        self.inner.state_fields()
    }

    fn command_fields(&self) -> &[String] {
        self.inner.command_fields()
    }

    fn reset(&mut self, offsets: &[f64]) -> Result<Vec<f64>, PlantError> {
        self.line.clear();
        self.line
            .extend(std::iter::repeat_n(self.trim.clone(), self.frames));
        self.inner.reset(offsets)
    }

    fn send_step(&mut self, k: u64, commands: &[f64]) -> Result<(), PlantError> {
        self.line.push_back(commands.to_vec());
        let mut due = self
            .line
            .pop_front()
            .expect("the line holds `frames` entries before the push");
        for (j, (d, c)) in due.iter_mut().zip(commands).enumerate() {
            if !self.delayed.get(j).copied().unwrap_or(false) {
                *d = *c;
            }
        }
        self.inner.send_step(k, &due)
    }

    fn receive_step(&mut self) -> Result<Vec<f64>, PlantError> {
        self.inner.receive_step()
    }

    fn set_wind_body(&mut self, u_mps: f64, w_mps: f64) -> Result<(), PlantError> {
        self.inner.set_wind_body(u_mps, w_mps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::LinearModel;
    use crate::sim::runner::LinearPlantSim;

    #[test]
    fn commands_arrive_the_given_frames_late() {
        // The same model with one frame of its own delay and two extra here
        // equals the model with three frames of its own.
        let model = LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ))
        .unwrap();
        let mut own = LinearPlantSim::new(&model, 0.01, 3).unwrap();
        let mut inner = LinearPlantSim::new(&model, 0.01, 1).unwrap();
        let mut delayed = DelayedPlant::new(&mut inner, 2, vec![0.0, 0.0], vec![true, true]);
        let x0 = [1.0, 0.0, 0.0, 0.0, 0.0];
        own.reset(&x0).unwrap();
        delayed.reset(&x0).unwrap();
        for k in 0..50 {
            let u = [0.01 * (k as f64).sin(), -0.02 * (k % 3) as f64];
            own.send_step(k, &u).unwrap();
            delayed.send_step(k, &u).unwrap();
            // Same products in the same order: bit for bit.
            assert_eq!(own.receive_step().unwrap(), delayed.receive_step().unwrap());
        }
    }

    #[test]
    fn undelayed_fields_pass_in_their_own_frame() {
        // Delaying nothing is the inner plant itself; delaying only the
        // second input shifts only it.
        let model = LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ))
        .unwrap();
        let mut own = LinearPlantSim::new(&model, 0.01, 0).unwrap();
        let mut inner = LinearPlantSim::new(&model, 0.01, 0).unwrap();
        let mut delayed = DelayedPlant::new(&mut inner, 2, vec![0.0, 0.0], vec![false, true]);
        let x0 = [1.0, 0.0, 0.0, 0.0, 0.0];
        own.reset(&x0).unwrap();
        delayed.reset(&x0).unwrap();
        let u = |k: u64| [0.01 * (k as f64).sin(), -0.02 * (k % 3) as f64];
        for k in 0..50 {
            // What the inner plant must get: input 0 now, input 1 from k − 2.
            let late = if k >= 2 { u(k - 2)[1] } else { 0.0 };
            own.send_step(k, &[u(k)[0], late]).unwrap();
            delayed.send_step(k, &u(k)).unwrap();
            assert_eq!(own.receive_step().unwrap(), delayed.receive_step().unwrap());
        }
    }
}
