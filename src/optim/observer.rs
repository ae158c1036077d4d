//! Watching a run: the per-generation [`GenerationReport`], the [`Observer`]
//! trait, and the [`History`] observer that records best-so-far curves.
//!
//! The solver calls its observer once after evaluating the initial
//! population (generation 0) and once after every generation's selection,
//! from the calling thread. Observers see the run; they cannot change it.

/// The state of a run after one generation.
#[derive(Debug, Clone, Copy)]
pub struct GenerationReport<'a> {
    /// 0 for the initial population, then 1, 2, …
    pub generation: usize,
    /// Candidate vectors evaluated so far (`Np · (generation + 1)`).
    pub evaluations: usize,
    /// Cost of the best vector so far (feasibility rules).
    pub best_cost: f64,
    /// Total constraint violation of the best vector so far.
    pub best_violation: f64,
    /// The best vector so far.
    pub best_x: &'a [f64],
    /// How many vectors of the current population are feasible.
    pub feasible_count: usize,
    /// Wall-clock seconds since the run started.
    pub elapsed_s: f64,
}

/// Something that is told about every generation of a run.
pub trait Observer {
    fn observe(&mut self, report: &GenerationReport<'_>);
}

/// No observer.
impl Observer for () {
    fn observe(&mut self, _report: &GenerationReport<'_>) {}
}

/// Two observers, told in order: lets a caller combine e.g. a progress bar
/// with a [`History`].
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe(&mut self, report: &GenerationReport<'_>) {
        self.0.observe(report);
        self.1.observe(report);
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn observe(&mut self, report: &GenerationReport<'_>) {
        (**self).observe(report);
    }
}

/// One generation's best-so-far, as recorded by [`History`].
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryEntry {
    pub generation: usize,
    pub evaluations: usize,
    pub best_cost: f64,
    pub best_violation: f64,
    pub best_x: Vec<f64>,
    pub feasible_count: usize,
    pub elapsed_s: f64,
}

/// Records the best-so-far of every generation (convergence curves).
#[derive(Debug, Clone, Default)]
pub struct History {
    entries: Vec<HistoryEntry>,
}

impl History {
    pub fn new() -> Self {
        Self::default()
    }

    /// One entry per report, generation 0 first.
    pub fn entries(&self) -> &[HistoryEntry] {
        &self.entries
    }
}

impl Observer for History {
    fn observe(&mut self, r: &GenerationReport<'_>) {
        self.entries.push(HistoryEntry {
            generation: r.generation,
            evaluations: r.evaluations,
            best_cost: r.best_cost,
            best_violation: r.best_violation,
            best_x: r.best_x.to_vec(),
            feasible_count: r.feasible_count,
            elapsed_s: r.elapsed_s,
        });
    }
}
