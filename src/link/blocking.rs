//! A synchronous facade over [`Session`](super::Session) for callers that
//! are not async (the CLI, a sync simulation loop): the session plus its own
//! current-thread tokio runtime, each call a `block_on`.
//!
//! A current-thread runtime keeps the hot path on the caller's thread: no
//! cross-thread wake-ups per frame.

use super::error::{LinkError, StderrTail};
use super::host::HostConfig;
use super::perturbation::PlantPerturbation;
use super::protocol::{
    BenchReply, Commands, HelloReply, LinearizeReply, State, TrimRequest, WindReply,
};
use super::session::{HostTrim, Session, Timeouts};
use std::process::ExitStatus;
use tokio::runtime::{Builder, Runtime};

/// A blocking session. Methods mirror [`Session`]'s.
#[derive(Debug)]
pub struct BlockingSession {
    // Declared before `runtime` so that the session (and the host it kills
    // on drop) goes first, while its runtime still exists.
    session: Session,
    runtime: Runtime,
}

impl BlockingSession {
    /// Starts the host and connects (see [`Session::connect`]).
    pub fn connect(config: &HostConfig, timeouts: Timeouts) -> Result<Self, LinkError> {
        let runtime = Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(LinkError::Runtime)?;
        let session = runtime.block_on(Session::connect(config, timeouts))?;
        Ok(BlockingSession { session, runtime })
    }

    pub fn info(&self) -> &HelloReply {
        self.session.info()
    }

    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.session.state_index(name)
    }

    pub fn host_pid(&self) -> Option<u32> {
        self.session.host_pid()
    }

    pub fn stderr_tail(&self) -> StderrTail {
        self.session.stderr_tail()
    }

    pub fn trim(&mut self, request: &TrimRequest) -> Result<HostTrim, LinkError> {
        self.runtime.block_on(self.session.trim(request))
    }

    pub fn linearize(&mut self) -> Result<LinearizeReply, LinkError> {
        self.runtime.block_on(self.session.linearize())
    }

    pub fn reset(
        &mut self,
        offsets: &[(&str, f64)],
        controls: Option<&Commands>,
    ) -> Result<&State, LinkError> {
        self.runtime.block_on(self.session.reset(offsets, controls))
    }

    pub fn reset_perturbed(
        &mut self,
        offsets: &[(&str, f64)],
        controls: Option<&Commands>,
        perturbation: Option<&PlantPerturbation>,
    ) -> Result<&State, LinkError> {
        self.runtime.block_on(
            self.session
                .reset_perturbed(offsets, controls, perturbation),
        )
    }

    pub fn step(&mut self, k: u64, commands: &Commands) -> Result<&State, LinkError> {
        self.runtime.block_on(self.session.step(k, commands))
    }

    pub fn send_step(&mut self, k: u64, commands: &Commands) -> Result<(), LinkError> {
        self.runtime.block_on(self.session.send_step(k, commands))
    }

    pub fn receive_step(&mut self) -> Result<&State, LinkError> {
        self.runtime.block_on(self.session.receive_step())
    }

    pub fn bench(&mut self, steps: u64) -> Result<BenchReply, LinkError> {
        self.runtime.block_on(self.session.bench(steps))
    }

    pub fn wind(&mut self, u_mps: f64, w_mps: f64) -> Result<WindReply, LinkError> {
        self.runtime.block_on(self.session.wind(u_mps, w_mps))
    }

    pub fn bye(self) -> Result<ExitStatus, LinkError> {
        let BlockingSession { session, runtime } = self;
        runtime.block_on(session.bye())
    }
}
