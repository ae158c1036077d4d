//! The differential evolution solver: settings ([`DifferentialEvolution`]),
//! the generation loop, stopping rules and the result ([`Solution`]).
//!
//! A run: draw `Np` vectors uniformly in the bounds and evaluate them; then,
//! each generation, build all `Np` trials from the current population
//! (sequentially, from one seeded ChaCha8 generator), evaluate them in
//! parallel, and select sequentially: trial `i` replaces target `i` when it
//! wins under the feasibility rules. This is generation-synchronous
//! ("deferred") updating, as in Storn–Price and scipy's
//! `updating='deferred'`: no trial sees a vector selected in its own
//! generation.
//!
//! Stopping, checked after the initial population and after every
//! generation, in this order: the best is feasible with cost `≤ target_cost`;
//! the best has not strictly improved for `stall_generations` generations;
//! `max_generations` generations have run.

use super::observer::{GenerationReport, Observer};
use super::population::Population;
use super::variation::Variation;
use super::{Evaluation, OptimError, Problem};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How the mutant's base vector is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Strategy {
    /// DE/rand/1/bin: a random population member (the paper's choice).
    #[default]
    #[serde(rename = "rand1bin")]
    Rand1Bin,
    /// DE/best/1/bin: the current best (faster, greedier).
    #[serde(rename = "best1bin")]
    Best1Bin,
}

/// DE settings. [`Default`] gives the paper's Table II: `Np = 100`,
/// `F = 0.5`, `CR = 0.9`, 200 generations, DE/rand/1/bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DifferentialEvolution {
    /// `Np`, the number of vectors, `≥ 4`.
    pub population_size: usize,
    /// `F`, the weight of the difference vector, in `(0, 2]`.
    pub mutation_factor: f64,
    /// `CR`, the probability of taking a component from the mutant, in `[0, 1]`.
    pub crossover_rate: f64,
    /// Generations after the initial population.
    pub max_generations: usize,
    pub strategy: Strategy,
    pub seed: u64,
    /// Stop as soon as the best vector is feasible with cost `≤` this.
    pub target_cost: Option<f64>,
    /// Stop after this many generations without strict improvement of the
    /// best vector (feasibility rules), `≥ 1`.
    pub stall_generations: Option<usize>,
}

impl Default for DifferentialEvolution {
    fn default() -> Self {
        DifferentialEvolution {
            population_size: 100,
            mutation_factor: 0.5,
            crossover_rate: 0.9,
            max_generations: 200,
            strategy: Strategy::Rand1Bin,
            seed: 0,
            target_cost: None,
            stall_generations: None,
        }
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    MaxGenerations,
    TargetReached,
    Stalled,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The best vector found (feasibility rules).
    pub x: Vec<f64>,
    /// Its exact evaluation.
    pub evaluation: Evaluation,
    /// Generations run after the initial population.
    pub generations: usize,
    /// Candidate vectors evaluated: `Np · (generations + 1)`.
    pub evaluations: usize,
    /// Trials the problem rejected early with a proven lower bound.
    pub early_rejections: usize,
    pub stop: Termination,
    pub elapsed_s: f64,
}

/// Evaluation chunks per worker thread: enough to balance uneven evaluation
/// times, few enough that ~100 evaluations of a few µs each are not
/// dominated by rayon's per-task cost (about a µs). The robust preset's
/// trials range from one eigenvalue problem (a region violation at the
/// first point) to three noise solves and three level sets, 50 times
/// more: a chunk of three trials or so keeps one expensive chunk from
/// leaving the other thread idle at the end of the generation.
const CHUNKS_PER_THREAD: usize = 16;

impl DifferentialEvolution {
    /// Minimizes `problem` without an observer.
    pub fn minimize<P: Problem + ?Sized>(&self, problem: &P) -> Result<Solution, OptimError> {
        self.minimize_observed(problem, &mut ())
    }

    /// Minimizes `problem`, reporting every generation to `observer`.
    ///
    /// Evaluations run on the rayon pool of the calling context: call inside
    /// `ThreadPool::install` to choose the thread count. The result (all but
    /// `elapsed_s`) depends on the settings and the problem only, never on
    /// the thread count.
    pub fn minimize_observed<P, O>(
        &self,
        problem: &P,
        observer: &mut O,
    ) -> Result<Solution, OptimError>
    where
        P: Problem + ?Sized,
        O: Observer + ?Sized,
    {
        let start = Instant::now();
        self.validate(problem)?;
        let bounds = problem.bounds();
        let np = self.population_size;
        let dim = bounds.len();
        let variation = Variation {
            strategy: self.strategy,
            mutation_factor: self.mutation_factor,
            crossover_rate: self.crossover_rate,
            bounds,
        };

        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut pop = Population::uniform(np, bounds, &mut rng);
        let x = &pop.x;
        par_fill(&mut pop.eval, |i| {
            exact_evaluation(problem, &x[i * dim..(i + 1) * dim])
        });
        pop.update_best();

        let mut trials = vec![0.0; np * dim];
        let mut trial_eval = vec![Evaluation::WORST; np];
        let mut generation = 0;
        let mut early_rejections = 0;
        let mut stalled_for = 0;
        observer.observe(&report(&pop, 0, start));

        let stop = loop {
            if let Some(reason) = self.stop_reason(&pop.best_eval(), generation, stalled_for) {
                break reason;
            }
            variation.build_trials(&pop, &mut rng, &mut trials);
            let incumbents = &pop.eval;
            par_fill(&mut trial_eval, |i| {
                evaluate_trial(problem, &trials[i * dim..(i + 1) * dim], &incumbents[i])
            });

            let previous_best = pop.best_eval();
            for (i, trial) in trial_eval.iter().enumerate() {
                // `evaluate_trial` keeps an inexact result only when its bounds
                // lose to this very incumbent, so it is never selected.
                if !trial.exact {
                    early_rejections += 1;
                } else if trial.wins_against(&pop.eval[i]) {
                    pop.x[i * dim..(i + 1) * dim].copy_from_slice(&trials[i * dim..(i + 1) * dim]);
                    pop.eval[i] = *trial;
                }
            }
            pop.update_best();
            stalled_for = if pop.best_eval().is_better_than(&previous_best) {
                0
            } else {
                stalled_for + 1
            };
            generation += 1;
            observer.observe(&report(&pop, generation, start));
        };

        Ok(Solution {
            x: pop.best_row().to_vec(),
            evaluation: pop.best_eval(),
            generations: generation,
            evaluations: np * (generation + 1),
            early_rejections,
            stop,
            elapsed_s: start.elapsed().as_secs_f64(),
        })
    }

    /// Checks the settings and the problem's dimension and bounds.
    pub fn validate<P: Problem + ?Sized>(&self, problem: &P) -> Result<(), OptimError> {
        if self.population_size < 4 {
            return Err(OptimError::PopulationTooSmall {
                population_size: self.population_size,
            });
        }
        let f = self.mutation_factor;
        if !(f > 0.0 && f <= 2.0) {
            return Err(OptimError::MutationFactor { mutation_factor: f });
        }
        let cr = self.crossover_rate;
        if !(0.0..=1.0).contains(&cr) {
            return Err(OptimError::CrossoverRate { crossover_rate: cr });
        }
        if let Some(target_cost) = self.target_cost.filter(|t| t.is_nan()) {
            return Err(OptimError::TargetCost { target_cost });
        }
        if self.stall_generations == Some(0) {
            return Err(OptimError::ZeroStallGenerations);
        }
        let dim = problem.dim();
        if dim == 0 {
            return Err(OptimError::ZeroDimension);
        }
        let bounds = problem.bounds();
        if bounds.len() != dim {
            return Err(OptimError::BoundsLength {
                dim,
                bounds: bounds.len(),
            });
        }
        // Two flat `Np × D` buffers of f64 must be addressable.
        let too_large = self
            .population_size
            .checked_mul(dim)
            .is_none_or(|n| n > isize::MAX as usize / 16);
        if too_large {
            return Err(OptimError::PopulationTooLarge {
                population_size: self.population_size,
                dim,
            });
        }
        for (index, &(lower, upper)) in bounds.iter().enumerate() {
            // A finite width keeps `lower + (upper − lower)·u` finite.
            if !(lower < upper && (upper - lower).is_finite()) {
                return Err(OptimError::Bound {
                    index,
                    lower,
                    upper,
                });
            }
        }
        Ok(())
    }

    fn stop_reason(
        &self,
        best: &Evaluation,
        generation: usize,
        stalled_for: usize,
    ) -> Option<Termination> {
        if self
            .target_cost
            .is_some_and(|t| best.is_feasible() && best.cost <= t)
        {
            Some(Termination::TargetReached)
        } else if self.stall_generations.is_some_and(|n| stalled_for >= n) {
            Some(Termination::Stalled)
        } else if generation >= self.max_generations {
            Some(Termination::MaxGenerations)
        } else {
            None
        }
    }
}

fn report(pop: &Population, generation: usize, start: Instant) -> GenerationReport<'_> {
    let best = pop.best_eval();
    GenerationReport {
        generation,
        evaluations: pop.len() * (generation + 1),
        best_cost: best.cost,
        best_violation: best.violation,
        best_x: pop.best_row(),
        feasible_count: pop.feasible_count(),
        elapsed_s: start.elapsed().as_secs_f64(),
    }
}

/// `evaluate`'s result, sanitized and marked exact (the population holds
/// exact evaluations only).
fn exact_evaluation<P: Problem + ?Sized>(problem: &P, x: &[f64]) -> Evaluation {
    Evaluation {
        exact: true,
        ..problem.evaluate(x).sanitized()
    }
}

/// A trial's evaluation under the early-rejection contract of
/// [`Problem::evaluate_against`]: an inexact result is kept only when its
/// lower bounds prove the trial loses to the incumbent; otherwise the trial
/// is evaluated exactly. So a kept inexact result always loses selection.
fn evaluate_trial<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    incumbent: &Evaluation,
) -> Evaluation {
    let e = problem.evaluate_against(x, incumbent);
    if e.exact {
        e.sanitized()
    } else if e.proves_loss_to(incumbent) {
        e
    } else {
        exact_evaluation(problem, x)
    }
}

/// Fills `out[i] = f(i)` in parallel, in a few contiguous chunks per thread.
/// Each slot depends on its index only, so the result is thread-count free.
fn par_fill<F>(out: &mut [Evaluation], f: F)
where
    F: Fn(usize) -> Evaluation + Sync,
{
    let threads = rayon::current_num_threads();
    let rows = if threads <= 1 {
        out.len()
    } else {
        out.len().div_ceil(threads * CHUNKS_PER_THREAD)
    }
    .max(1);
    out.par_chunks_mut(rows).enumerate().for_each(|(c, chunk)| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            *slot = f(c * rows + k);
        }
    });
}
