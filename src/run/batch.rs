//! Several scenarios in parallel, one plant (one JSBSim host) each, on a
//! fixed number of worker threads, with their progress (simulated time
//! against the total) on stderr ([`super::progress`]).

use super::flight::{FlightError, FlightOptions, FlightReport};
use super::fly;
use super::progress::Tracker;
use crate::link::spin_suits;
use crate::sim::scenario::Scenario;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One scenario's outcome, in the order given.
pub type Flown = Result<FlightReport, FlightError>;

/// Flies every `(scenario, file text)` on `jobs` threads (at least one).
pub fn fly_all(
    scenarios: &[(Scenario, String)],
    options: &FlightOptions,
    jobs: usize,
) -> Vec<Flown> {
    let tracker = Tracker::start(
        scenarios
            .iter()
            .map(|(s, _)| (s.name.clone(), 1.0 / s.rate_hz, s.duration_s)),
    );
    let next = AtomicUsize::new(0);
    let workers = jobs.clamp(1, scenarios.len().max(1));
    // Concurrent lockstep runs spin only while they fit the cores.
    let options = &FlightOptions {
        spin: options.spin && spin_suits(workers),
        ..options.clone()
    };
    let mut flown: Vec<(usize, Flown)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some((scenario, text)) = scenarios.get(i) else {
                            break;
                        };
                        let flying = tracker.flying(i);
                        let r = fly(scenario, text, options);
                        drop(flying);
                        mine.push((i, r));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            // A worker's panic is a bug; pass it on.
            .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    tracker.finish();
    flown.sort_by_key(|(i, _)| *i);
    flown.into_iter().map(|(_, r)| r).collect()
}
