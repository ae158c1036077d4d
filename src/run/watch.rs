//! What a flight watches beside its log: every frame the runner records
//! also feeds the limit-cycle detector ([`crate::sim::limit_cycle`]), so a
//! run ends with its limit cycle flagged.
//!
//! The detector sees the commands sent (against the law's limits) and the
//! controller's state errors `x − x_trim(reference)` of the true state.

use crate::sim::law::ControlLaw;
use crate::sim::limit_cycle::{Criteria, Detector, LimitCycle};
use crate::sim::metrics::state_floors;
use crate::sim::runner::{FrameRecord, Recorder, RecorderError, RunEvent, RunLayout};

/// A recorder that watches the run and passes every call on to `inner`.
pub struct Watch<'a> {
    inner: &'a mut dyn Recorder,
    law: &'a ControlLaw,
    detector: Detector,
}
impl<'a> Watch<'a> {
    pub fn new(
        inner: &'a mut dyn Recorder,
        law: &'a ControlLaw,
        command_fields: &[String],
        dt_s: f64,
    ) -> Self {
        Watch {
            inner,
            law,
            detector: Detector::new(
                Criteria::default(),
                dt_s,
                &law.limits(command_fields),
                &state_floors(&law.spec().states),
            ),
        }
    }

    /// The limit cycle found, if any.
    pub fn limit_cycle(&self) -> Option<LimitCycle> {
        self.detector.found().cloned()
    }
}

impl Recorder for Watch<'_> {
    fn start(&mut self, layout: &RunLayout) -> Result<(), RecorderError> {
        self.inner.start(layout)
    }

    fn frame(&mut self, f: &FrameRecord<'_>) -> Result<(), RecorderError> {
        if !f.commands.is_empty() {
            let errors = self.law.deviation(f.state, f.reference_speed_mps);
            self.detector.push(f.commands, errors.as_slice());
        }
        self.inner.frame(f)
    }

    fn event(&mut self, event: &RunEvent) -> Result<(), RecorderError> {
        self.inner.event(event)
    }
}
